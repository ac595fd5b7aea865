"""Driver: models + ground motion -> response file, with MPI over buildings.

Every rank reads the model file and the record; buildings are dealt to ranks by a greedy
longest-processing-time rule on their cost (``storeys + 2``: the kernel's work per step is linear in
the storeys, plus a fixed overhead), each rank condenses and integrates its share (numba threads
over its buildings), and rank 0 gathers and writes the response. Only rank 0 logs progress.
"""

from __future__ import annotations

import json
import logging
import math
import time

import numpy as np

from solvers.ocm import ground_motion as gm
from solvers.ocm.condense import condense_building
from solvers.ocm.model_file import read_models
from solvers.ocm.response import BUILDING_OUT, options_json, write_response
from solvers.ocm.storey import SolverOptions, StoreyModel, simulate

log = logging.getLogger("solvers.ocm")

REDUCTION = ("members condensed once per building to storey springs per direction: lumped planar "
             "frames, Ai-pattern static condensation (initial and Sugano yield-secant stiffness), "
             "nodal moment distribution for the yield strength, column shear springs in series "
             "(solvers/ocm/condense.py); Newmark average acceleration with Newton iterations")


def load_motion(paths, fmt="auto", units="auto", scale_pga=None, baseline_order=None,
                duration=None, window_start="arias"):
    """East (and north) components -> (ag_east, ag_north, dt, meta) in m/s^2.

    Order: read, baseline-correct (whole record), put both on one time axis, cut the window
    (:func:`solvers.ocm.ground_motion.cut_window`: ``duration`` seconds from ``window_start``, a
    time in s or ``"arias"`` for the strongest shaking), then scale the window to ``scale_pga``.
    """
    if not paths or len(paths) > 2:
        raise ValueError("give one or two ground-motion files: EAST [NORTH]")
    comps = [gm.read_motion(p, fmt, units) for p in paths]
    if baseline_order is not None and baseline_order >= 0:
        comps = [gm.baseline_correct(c, int(baseline_order)) for c in comps]
    east, north = comps[0], (comps[1] if len(comps) > 1 else None)
    ae, an, dt = gm.horizontal_pair(east, north)
    record_s = (ae.size - 1) * dt
    ae, an_w, t0 = gm.cut_window(ae, an if north is not None else None, dt, duration, window_start)
    an = an_w if an_w is not None else np.zeros_like(ae)
    factor = 1.0
    if scale_pga:
        peak = max(float(np.max(np.abs(ae))), float(np.max(np.abs(an))))
        if peak == 0.0:
            raise ValueError(f"{paths[0]}: the ground-motion window from {t0:g} s is all zeros; "
                             "cannot scale it to a PGA -- fix: another window_start or duration")
        factor = float(scale_pga) / peak
        ae, an = ae * factor, an * factor
    meta = {"files": [str(p) for p in paths], "components": [c.meta.get("component") for c in comps],
            "stations": [c.meta.get("station", "") for c in comps],
            "pga_east": float(np.max(np.abs(ae))), "pga_north": float(np.max(np.abs(an))),
            "scale_factor": factor, "baseline_order": baseline_order, "dt": dt,
            "record_duration": record_s, "window_start": t0,
            "window_start_rule": window_start if isinstance(window_start, str) else "given",
            "duration": (ae.size - 1) * dt,
            "window_start_utc": gm.first_sample_utc(comps[0].meta, t0)}
    return ae, an, dt, meta


def balance(costs, nranks) -> list[np.ndarray]:
    """Greedy LPT assignment of items with ``costs`` to ``nranks`` (indices sorted per rank)."""
    costs = np.asarray(costs, float)
    loads = np.zeros(nranks)
    parts = [[] for _ in range(nranks)]
    for i in np.argsort(-costs, kind="stable"):
        r = int(np.argmin(loads))
        parts[r].append(i)
        loads[r] += costs[i]
    return [np.array(sorted(p), dtype=np.int64) for p in parts]


MEMBERS = ("member-level OCM: per direction the lumped planar frame of the designed skeleton, "
           "Giberson members with Takeda end and shear springs in series, rigid joint zones, "
           "column axial springs, gravity first (solvers/ocm/members.py); Newmark average "
           "acceleration with Newton iterations")


def building_cost(sk, model="members") -> float:
    """Relative cost of one building per record step (the load-balancing weight)."""
    if model == "storey_chain":
        return sk.n + 2.0
    m = len(sk.xs) + len(sk.ys)
    return sk.n * (2.0 * m - 2.0) + 2.0  # elements of both frames, plus a fixed overhead


def _local_results(skeletons, idx, cfg, ae, an, dt, opt, progress):
    if idx.size == 0:
        return {"idx": idx}
    if opt.model == "members":
        from solvers.ocm.members import build_member_model, simulate_members

        model = build_member_model([skeletons[i] for i in idx], cfg)
        res = simulate_members(model, ae, an, dt, opt, progress)
        out = _storey_outputs(model, res, idx)
        out["members"] = _member_outputs(model, res)
        return out
    cond = [condense_building(skeletons[i], cfg) for i in idx]
    model = StoreyModel.from_buildings(cond)
    res = simulate(model, ae, an, dt, opt, progress)
    return _storey_outputs(model, res, idx)


def _member_outputs(model, res) -> dict:
    """Per member (of the lumped frames): identity, peak spring deformations, hinge times."""
    nf = model.n_lines.size
    frame = np.repeat(np.arange(nf), np.diff(model.el_off))
    fy = res.first_yield
    return {"building": frame // 2, "direction": frame % 2, "kind": model.el_kind.copy(),
            "level": model.el_level.copy(), "line": model.el_line.copy(),
            "rotation_max_a": res.spring_max[:, 0], "rotation_max_b": res.spring_max[:, 1],
            "shear_deformation_max": res.spring_max[:, 2],
            "yield_time_a": np.where(fy[:, 0] >= 0, fy[:, 0], np.nan),
            "yield_time_b": np.where(fy[:, 1] >= 0, fy[:, 1], np.nan),
            "shear_ultimate_time": np.where(fy[:, 2] >= 0, fy[:, 2], np.nan)}


def _storey_outputs(model, res, idx) -> dict:
    so = model.s_off
    nb = idx.size
    out = {"idx": idx, "time": res.time, "wall": res.wall_s,
           "solver_steps": res.counts[:, 1].copy(), "failures": res.counts[:, 0].copy()}
    out["drift_max"] = np.array([res.drift_max[so[b]:so[b + 1]].max() for b in range(nb)])
    out["drift_max_x"] = np.array([res.drift_dir_max[so[b]:so[b + 1], 0].max() for b in range(nb)])
    out["drift_max_y"] = np.array([res.drift_dir_max[so[b]:so[b + 1], 1].max() for b in range(nb)])
    out["roof_drift_max"] = res.roof_max
    out["roof_drift_max_x"] = res.roof_dir_max[:, 0]
    out["roof_drift_max_y"] = res.roof_dir_max[:, 1]
    out["t_peak"] = res.t_peak
    out["T1_x"] = res.periods[:, 0, 0]
    out["T1_y"] = res.periods[:, 1, 0]
    out["storey_drift_max"] = res.drift_max
    out["storey_drift_max_x"] = res.drift_dir_max[:, 0]
    out["storey_drift_max_y"] = res.drift_dir_max[:, 1]
    out["disp_peak"] = res.u_peak
    ct, st = np.cos(model.angle), np.sin(model.angle)
    bidx = np.repeat(np.arange(nb), np.diff(so))
    rx, ry = res.residual[:, 0], res.residual[:, 1]
    out["residual"] = np.stack([ct[bidx] * rx - st[bidx] * ry, st[bidx] * rx + ct[bidx] * ry], 1)
    out["disp"] = res.disp
    out["s_off"] = so
    return out


def run(models_path, motion_paths, out_path, opt: SolverOptions | None = None, fmt="auto",
        units="auto", scale_pga=None, baseline_order=None, duration=None, comm=None,
        history="", window_start="arias") -> dict | None:
    """Run the SRA (module docstring). Returns a summary dict on rank 0, None elsewhere."""
    opt = opt or SolverOptions()
    opt.validate()
    rank, size = (comm.Get_rank(), comm.Get_size()) if comm is not None else (0, 1)
    t0 = time.perf_counter()
    skeletons, cfg, mattrs = read_models(models_path)
    ae, an, dt, mmeta = load_motion(motion_paths, fmt, units, scale_pga, baseline_order, duration,
                                    window_start)
    nb = len(skeletons)
    costs = [building_cost(sk, opt.model) for sk in skeletons]
    parts = balance(costs, size)
    mine = parts[rank]
    nt = ae.size - 1
    if rank == 0:
        log.info("SRA: %d buildings (%d storeys in all) on %d rank(s); record %s: %d steps of "
                 "%.4g s, PGA east %.3f north %.3f m/s2", nb, sum(sk.n for sk in skeletons), size,
                 mmeta["files"], nt, dt, mmeta["pga_east"], mmeta["pga_north"])
        log.info("model: %s; rank loads (relative cost): %s", opt.model,
                 [float(np.sum(np.asarray(costs)[p])) for p in parts])
    nbl = mine.size

    def progress(t_done, t_total, wall):
        if rank == 0 and wall > 0:
            rate = nbl * (t_done / dt) / wall
            eta = wall * (t_total - t_done) / max(t_done, 1e-12)
            log.info("t = %.1f / %.1f s simulated, %.3g building-steps/s on rank 0, ETA %.0f s",
                     t_done, t_total, rate, eta)

    local = _local_results(skeletons, mine, cfg, ae, an, dt, opt, progress)
    gathered = comm.gather(local, root=0) if comm is not None else [local]
    if rank != 0:
        return None
    nout = nt // max(1, int(round(opt.output_dt / dt))) + 1
    n_st = np.array([sk.n for sk in skeletons])
    f_off = np.concatenate([[0], np.cumsum(n_st)])
    nf = int(f_off[-1])
    out = {"bid": np.array([sk.bid for sk in skeletons], np.int64), "storeys": n_st,
           "height": np.array([sk.height for sk in skeletons]),
           "angle": np.array([sk.angle for sk in skeletons]),
           "centroid_x": np.array([sk.centroid[0] for sk in skeletons]),
           "centroid_y": np.array([sk.centroid[1] for sk in skeletons]),
           "floor_level": np.concatenate([np.arange(1, n + 1) for n in n_st]),
           "floor_z": np.concatenate([np.arange(1, sk.n + 1) * sk.storey["h"][0]
                                      for sk in skeletons]),
           "disp": np.zeros((nf, 2, nout), np.float32), "disp_peak": np.zeros((nf, 2)),
           "residual": np.zeros((nf, 2)), "time": None}
    for k in BUILDING_OUT:
        out.setdefault(k, np.zeros(nb, np.int64) if k in ("failures", "solver_steps")
                       else np.zeros(nb))
    for k in ("storey_drift_max", "storey_drift_max_x", "storey_drift_max_y"):
        out[k] = np.zeros(nf)
    walls = []
    member_parts = []
    for part in gathered:
        if "members" in part:
            mp = dict(part["members"])
            mp["building"] = part["idx"][mp["building"]]
            member_parts.append(mp)
        idx = part["idx"]
        if idx.size == 0:
            continue
        walls.append(part["wall"])
        out["time"] = part["time"]
        for k in ("drift_max", "drift_max_x", "drift_max_y", "roof_drift_max", "roof_drift_max_x",
                  "roof_drift_max_y", "t_peak", "T1_x", "T1_y", "failures", "solver_steps"):
            out[k][idx] = part[k]
        so = part["s_off"]
        for lb, gb in enumerate(idx):
            src = slice(so[lb], so[lb + 1])
            dst = slice(f_off[gb], f_off[gb + 1])
            for k in ("storey_drift_max", "storey_drift_max_x", "storey_drift_max_y"):
                out[k][dst] = part[k][src]
            out["disp"][dst] = part["disp"][src]
            out["disp_peak"][dst] = part["disp_peak"][src]
            out["residual"][dst] = part["residual"][src]
    wall = time.perf_counter() - t0
    bsteps = nb * nt
    summary = {"buildings": nb, "record_steps": nt, "building_steps": bsteps,
               "wall_s": wall, "kernel_wall_s": max(walls) if walls else 0.0,
               "building_steps_per_s": bsteps / max(max(walls) if walls else wall, 1e-12),
               "drift_max_max": float(out["drift_max"].max()),
               "failures": int(out["failures"].sum()), "ranks": size}
    attrs = {"motion": json.dumps(mmeta), "solver_options": options_json(opt),
             "reduction": REDUCTION, "models": str(models_path),
             "history": history or f"solvers.ocm.run.run({str(models_path)!r}, ...) (Python API)",
             "summary": json.dumps(summary)}
    if member_parts:
        mem = {k: np.concatenate([mp[k] for mp in member_parts]) for k in member_parts[0]}
        order = np.lexsort((mem["line"], mem["level"], mem["kind"], mem["direction"],
                            mem["building"]))
        out["members"] = {k: v[order] for k, v in mem.items()}
        yielded = np.isfinite(out["members"]["yield_time_a"]) | np.isfinite(
            out["members"]["yield_time_b"])
        summary["hinged_members"] = int(yielded.sum())
        attrs["summary"] = json.dumps(summary)
    attrs["reduction"] = MEMBERS if opt.model == "members" else REDUCTION
    write_response(out_path, out, attrs)
    log.info("SRA done: %d building-steps in %.1f s (kernel %.1f s, %.3g building-steps/s); max "
             "drift angle %.4g rad; %d unconverged record steps; wrote %s", bsteps, wall,
             summary["kernel_wall_s"], summary["building_steps_per_s"], summary["drift_max_max"],
             summary["failures"], out_path)
    return summary
