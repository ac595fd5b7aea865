"""Benchmarks of the distributed SPH solver (issue 7).

``python benchmarks/bench_sph_mpi.py scaling [--dx 0.02] [--steps 10] [--ranks 1 2] [--repeat 3]``
    Strong scaling of SPHERIC Test 2 (Kleefsman et al. 2005, ``solvers.sph.cases.spheric_test2``):
    the same particle file on each rank count, one numba thread per rank (so N ranks use N cores),
    ``--steps`` timed steps after 2 untimed ones (numba cache load, first halos), each rank count
    ``--repeat`` times, interleaved. Prints per rank count: wall time per step (slowest rank; best
    and median of the repeats), parallel efficiency T1 / (N T_N) from the best and from the median
    runs and in CPU time of the busiest rank, the share of the step spent inside MPI calls (mean
    over ranks; it includes waiting for a slower rank), halo particles received per rank, the fluid
    imbalance, and the machine's ceiling: T1 over the step time of N independent serial runs at once
    (what the cores leave each other before any parallel overhead; a VM's vCPUs share caches,
    memory bandwidth and clock).

``python benchmarks/bench_sph_mpi.py model [--ranks 64] [--dx 1.0]``
    Size model of the study (Fujita et al., Section 3, Table 3.1: 3,694,981 fluid + 2,218,985
    boundary particles, 1000 x 800 m at 1 m, 64 cores): a synthetic particle model of that size --
    a flat ground of 3 boundary layers over 1000 x 740 m (2.22 million) and a water block 12 m high
    over 1000 x 308 m along the y = 0 edge (3.70 million) -- is cut by the real k-d tree
    (:func:`solvers.sph.kdtree.build`), and each rank's halo (particles of other ranks within
    2h + skin of its rectangle, h = 1.3 dx) is counted exactly. Bytes per step follow from what
    :mod:`solvers.sph.mpi_domain` sends: 10 float64 per halo particle at the first exchange, 7 at
    the refresh; communication time on 10 Gb/s = bytes / 1.25e9 B/s per rank (one link per rank,
    no overlap) + 2 exchanges x neighbours x 5 us latency.

Both print a table and write JSON with ``--json PATH``. Run with ``nice -n 10`` on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


# ---------------------------------------------------------------------------------- scaling
def _rank_run(path, steps, warm, boundary_weight=0.0):
    """Inside mpiexec: time ``steps`` steps after ``warm`` ones; rank 0 prints one JSON line."""
    from solvers.sph.domain import default_domain
    from solvers.sph.solver import Simulation

    dom = default_domain(boundary_weight=boundary_weight)
    sim = Simulation.from_particle_file(path, domain=dom)
    sim.use_threads(1)
    for _ in range(warm):
        sim.step()
    c0 = getattr(dom, "comm_seconds", 0.0)
    t0 = time.perf_counter()
    p0 = time.process_time()
    halos = []
    for _ in range(steps):
        sim.step()
        halos.append(int(np.count_nonzero(sim.state.halo)))
    wall = time.perf_counter() - t0
    cpu = time.process_time() - p0
    comm = getattr(dom, "comm_seconds", 0.0) - c0
    res = {"wall": wall, "cpu": cpu, "comm": comm, "halo": float(np.mean(halos)), "n": sim.state.n,
           "imbalance": getattr(dom, "imbalance", 1.0), "rebuilds": getattr(dom, "rebuilds", 0)}
    if dom.size > 1:
        allr = dom.comm.gather(res, root=0)
    else:
        allr = [res]
    if dom.is_root:
        print("RESULT " + json.dumps(allr), flush=True)


def _launch(nr, path, steps, warm, boundary_weight, env, bind=True):
    """One run under mpiexec; ``bind``: each rank pinned to its own core (MPICH's ``-bind-to
    core``, one numba thread per rank), so that the OS does not move ranks between cores."""
    mpiexec = Path(sys.executable).parent / "mpiexec"
    cmd = [str(mpiexec), *(["-bind-to", "core"] if bind else []), "-n", str(nr), sys.executable,
           "-m", "mpi4py", __file__, "_rank", str(path), str(steps), str(warm), str(boundary_weight)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _result(proc, what):
    out, err = proc.communicate()
    line = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not line:
        raise SystemExit(f"{what} failed:\n{out[-2000:]}\n{err[-2000:]}")
    return json.loads(line[0][7:])


def scaling(dx, steps, ranks, warm=2, boundary_weight=0.0, repeat=3):
    """Runs each rank count ``repeat`` times, interleaved (1, 2, 1, 2, ...) so that a slow spell of
    a shared machine hits both alike; reports the best and the median of each. Then the machine's
    own ceiling: N independent serial runs at once (no MPI, no halos) against one alone -- what
    shared caches, memory bandwidth and clock leave of N cores before any parallel overhead."""
    from solvers.sph.cases import spheric_test2
    from solvers.sph.particle_file import write_particle_file

    arrays, attrs = spheric_test2(dx)
    n, nf = len(arrays["x"]), int(np.count_nonzero(arrays["kind"] == 0))
    tmp = Path(tempfile.mkdtemp(prefix="bench_sph_mpi_"))
    path = tmp / f"spheric2_dx{dx:g}.nc"
    write_particle_file(path, arrays, attrs)
    print(f"SPHERIC Test 2, dx = {dx:g} m: {n} particles ({nf} fluid); {steps} timed steps after "
          f"{warm}; 1 numba thread per rank; {repeat} interleaved repeats; host has "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}", flush=True)
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    runs = {nr: [] for nr in ranks}
    for _ in range(repeat):
        for nr in ranks:
            res = _result(_launch(nr, path, steps, warm, boundary_weight, env), f"{nr} ranks")
            runs[nr].append(res)
    rows = []
    for nr in ranks:
        walls = [max(x["wall"] for x in res) / steps for res in runs[nr]]
        cpus = [max(x["cpu"] for x in res) / steps for res in runs[nr]]
        best = runs[nr][int(np.argmin(walls))]
        rows.append({"ranks": nr, "s_per_step": float(np.min(walls)),
                     "s_per_step_median": float(np.median(walls)), "s_per_step_all": walls,
                     "cpu_s_per_step": float(np.min(cpus)),
                     "comm_share": float(np.mean([x["comm"] / x["wall"] for x in best])),
                     "halo_per_rank": float(np.mean([x["halo"] for x in best])),
                     "imbalance": best[0]["imbalance"], "rebuilds": best[0]["rebuilds"],
                     "per_rank": [{"held": x["n"], "comm_share": x["comm"] / x["wall"]}
                                  for x in best]})
    # ceiling: N serial runs at once vs one alone (the best of `repeat` each)
    ceiling = {}
    for nr in ranks:
        if nr < 2:
            continue
        together = []
        for _ in range(repeat):
            # not bound: each mpiexec would pin its rank 0 to the same first core
            procs = [_launch(1, path, steps, warm, boundary_weight, env, bind=False)
                     for _ in range(nr)]
            together.append(float(np.mean([_result(p, "serial copy")[0]["wall"] / steps
                                           for p in procs])))
        ceiling[nr] = rows[0]["s_per_step"] / min(together)
    r1 = rows[0]
    t1, t1m, c1 = (r1["s_per_step"] * r1["ranks"], r1["s_per_step_median"] * r1["ranks"],
                   r1["cpu_s_per_step"] * r1["ranks"])
    print(f"{'ranks':>5} {'s/step best':>11} {'median':>8} {'efficiency':>10} {'median eff.':>11} "
          f"{'cpu eff.':>8} {'comm share':>10} {'halo/rank':>9} {'imbalance':>9} {'ceiling':>7}")
    for r in rows:
        r["efficiency"] = t1 / (r["ranks"] * r["s_per_step"])
        r["efficiency_median"] = t1m / (r["ranks"] * r["s_per_step_median"])
        # CPU seconds of the busiest rank (MPICH polls while it waits, so waiting counts)
        r["efficiency_cpu"] = c1 / (r["ranks"] * r["cpu_s_per_step"])
        r["machine_ceiling"] = ceiling.get(r["ranks"], 1.0)
        print(f"{r['ranks']:>5} {r['s_per_step']:>11.4f} {r['s_per_step_median']:>8.4f} "
              f"{r['efficiency']:>10.3f} {r['efficiency_median']:>11.3f} {r['efficiency_cpu']:>8.3f} "
              f"{r['comm_share']:>10.3f} {r['halo_per_rank']:>9.0f} {r['imbalance']:>9.4f} "
              f"{r['machine_ceiling']:>7.3f}")
        if r["ranks"] > 1:
            print("      per rank (held particles incl. halos, comm share): " +
                  ", ".join(f"{p['held']} {p['comm_share']:.3f}" for p in r["per_rank"]))
    print("efficiency = T1 / (N T_N) from the best runs; ceiling = T1 / T of N independent serial "
          "runs at once (1.0 = the cores do not slow each other)")
    return {"case": "spheric_test2", "dx": dx, "boundary_weight": boundary_weight,
            "particles": n, "fluid": nf, "steps": steps, "repeat": repeat,
            "load_avg_end": os.getloadavg()[0], "rows": rows}


# ------------------------------------------------------------------------------------ model
def study_model(dx=1.0):
    """Synthetic particle model of the study's size (positions only; kind 0 fluid, 1 boundary)."""
    def lattice(nx, ny, nz, z0):
        xs = (np.arange(nx) + 0.5) * dx
        ys = (np.arange(ny) + 0.5) * dx
        zs = z0 + (np.arange(nz) + 0.5) * dx
        x, y, z = np.meshgrid(xs, ys, zs, indexing="ij")
        return x.ravel(), y.ravel(), z.ravel()

    nx = int(round(1000 / dx))
    bx, by, bz = lattice(nx, int(round(740 / dx)), 3, -3 * dx)
    fx, fy, fz = lattice(nx, int(round(308 / dx)), int(round(12 / dx)), 0.0)
    x = np.concatenate([fx, bx])
    y = np.concatenate([fy, by])
    kind = np.concatenate([np.zeros(fx.size, np.int8), np.ones(bx.size, np.int8)])
    return x, y, kind


def model(nranks=64, dx=1.0, hdx=1.3, skin=0.1, bandwidth=1.25e9, latency=5e-6):
    from solvers.sph import kdtree

    t0 = time.perf_counter()
    x, y, kind = study_model(dx)
    f = kind == 0
    tree = kdtree.build(x[f], y[f], nranks)
    owner = tree.owner(x, y)
    h = hdx * dx
    radius = 2 * h + skin * h
    fluid = np.bincount(owner[f], minlength=nranks)
    halo = np.zeros(nranks, np.int64)
    nbrs = np.zeros(nranks, np.int64)
    for r in range(nranks):
        xlo, xhi, ylo, yhi = tree.boxes[r]
        # candidates: particles in the rectangle grown by the radius, then the exact distance
        cand = np.flatnonzero((x >= xlo - radius) & (x <= xhi + radius) & (y >= ylo - radius) &
                              (y <= yhi + radius) & (owner != r))
        d2 = tree.distance2(x[cand], y[cand], r)
        halo[r] = int(np.count_nonzero(d2 <= radius * radius))
        nbrs[r] = len(tree.neighbours(r, radius))
    per_particle = 8 * (10 + 7)  # bytes: first exchange (10 float64) + refresh (7 float64)
    bytes_rank = halo * per_particle
    t_comm = bytes_rank / bandwidth + 2 * nbrs * latency
    res = {"particles": int(x.size), "fluid": int(f.sum()), "boundary": int((~f).sum()),
           "ranks": nranks, "dx": dx, "h": h, "halo_radius": radius,
           "fluid_per_rank_min_max": [int(fluid.min()), int(fluid.max())],
           "imbalance": float(fluid.max() / fluid.mean()),
           "halo_per_rank_min_mean_max": [int(halo.min()), float(halo.mean()), int(halo.max())],
           "neighbours_per_rank_min_max": [int(nbrs.min()), int(nbrs.max())],
           "bytes_per_step_total": int(bytes_rank.sum()),
           "bytes_per_step_rank_max": int(bytes_rank.max()),
           "comm_s_per_step_rank_max": float(t_comm.max()),
           "study_s_per_step": 51 * 3600 / 50000,
           "seconds": time.perf_counter() - t0}
    print(f"study-sized model: {res['particles']} particles ({res['fluid']} fluid, "
          f"{res['boundary']} boundary), {nranks} ranks, h = {h:g} m, halo radius {radius:g} m")
    print(f"fluid per rank {fluid.min()}..{fluid.max()} (imbalance {res['imbalance']:.4f}); "
          f"neighbour ranks {nbrs.min()}..{nbrs.max()}")
    print(f"halo particles per rank: min {halo.min()}, mean {halo.mean():.0f}, max {halo.max()} "
          f"(total {halo.sum()}, {halo.sum() / x.size:.1%} of all particles)")
    print(f"bytes per step: {bytes_rank.sum() / 1e6:.1f} MB in all, {bytes_rank.max() / 1e6:.2f} MB "
          f"for the busiest rank ({per_particle} B per halo particle and step)")
    print(f"estimated communication at 10 Gb/s: {t_comm.max() * 1e3:.2f} ms per step for the busiest "
          f"rank, vs {res['study_s_per_step']:.2f} s per step in the study (51 h / 50000 steps on 64 "
          f"cores): {t_comm.max() / res['study_s_per_step']:.2%}")
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("scaling")
    s.add_argument("--dx", type=float, default=0.02)
    s.add_argument("--steps", type=int, default=10)
    s.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    s.add_argument("--boundary-weight", type=float, default=0.0,
                   help="load of a boundary particle in the k-d balance (0: fluid count, the study)")
    s.add_argument("--repeat", type=int, default=3, help="interleaved runs per rank count")
    s.add_argument("--json", default=None)
    m = sub.add_parser("model")
    m.add_argument("--ranks", type=int, default=64)
    m.add_argument("--dx", type=float, default=1.0)
    m.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    if a.cmd == "scaling":
        res = scaling(a.dx, a.steps, a.ranks, boundary_weight=a.boundary_weight, repeat=a.repeat)
    else:
        res = model(a.ranks, a.dx)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_rank":
        _rank_run(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]))
    else:
        main()
