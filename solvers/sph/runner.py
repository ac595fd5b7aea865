"""The run loop: steps a :class:`~solvers.sph.solver.Simulation` to an end time and writes the outputs
of :mod:`solvers.sph.output` (frames, diagnostics, probes, checkpoints, progress, run_info.json)."""

from __future__ import annotations

import json
import logging
import math
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .output import (DIAG_COLUMNS, DIAG_UNITS, CsvTable, FrameWriter, atomic_write_bytes,
                     save_checkpoint)
from .loads import COLUMNS as LOAD_COLUMNS
from .loads import UNITS as LOAD_UNITS
from .loads import Loads
from .solver import SPHError

log = logging.getLogger("solvers.sph")


@dataclass
class RunOptions:
    """Output and control options of a run (times in s of simulated time unless said otherwise)."""

    end_time: float
    frame_interval: float | None = None      # None: first and last frame only
    diag_every: int = 10                     # diagnostics row every N steps (and at every frame)
    checkpoint_every: int | None = None      # steps between checkpoints
    checkpoint_minutes: float | None = None  # wall-clock minutes between checkpoints
    keep_checkpoints: int = 2                # periodic checkpoints kept (the final one always)
    probe_interval: float | None = None      # None: every step
    loads_interval: float | None = None      # None: every diag_every steps (and at every frame)
    loads: bool = True                       # building/body loads when the file has wall geometry
    interpolation: str = "linear"            # probes and loads: "linear" | "shepard"
    vtk: bool = True
    max_steps: int | None = None             # stop after this many steps of this invocation
    progress_seconds: float = 5.0            # wall seconds between progress lines
    threads: int | None = None               # numba threads (None: automatic, Simulation.use_threads)

    def __post_init__(self):
        if not self.end_time > 0:
            raise ValueError(f"--end-time {self.end_time} must be positive")
        for k in ("frame_interval", "checkpoint_minutes", "probe_interval", "loads_interval"):
            v = getattr(self, k)
            if v is not None and not v > 0:
                raise ValueError(f"{k}={v} must be positive")
        for k in ("checkpoint_every", "max_steps"):
            v = getattr(self, k)
            if v is not None and v < 1:
                raise ValueError(f"{k}={v} must be at least 1")
        if self.diag_every < 1:
            raise ValueError(f"diag_every={self.diag_every} must be at least 1")


def run(sim, out_dir, opts: RunOptions, probes=None, restart: dict | None = None,
        history: str = "") -> dict:
    """Advance ``sim`` to ``opts.end_time``; returns the run summary (also in run_info.json).

    ``restart`` is the output bookkeeping of a checkpoint (frame index, next frame and probe times).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_restart = sim.t if restart else None
    # MPI: every rank computes (the reductions are collective), the root alone writes files
    root = sim.domain.is_root
    table = CsvTable if root else _NullTable
    frames = FrameWriter(out, vtk=opts.vtk, attrs={"source": sim.source})
    diag = table(out / "diagnostics.csv", DIAG_COLUMNS, restart_time=t_restart,
                 header_note="units: " + ", ".join(f"{k} [{u}]" for k, u in DIAG_UNITS.items()))
    ptab = None
    if probes is not None:
        ptab = table(out / "probes.csv", ["time"] + probes.columns(), restart_time=t_restart,
                     header_note="probe values: pressure [Pa], velocity [m/s], height and surface "
                                 "[m], *_w wetted fraction [1]")
    loads = ltab = None
    if opts.loads and getattr(sim, "walls", None) is not None:
        # the table exists whenever the file has the wall geometry (empty without bodies)
        ltab = table(out / "loads.csv", LOAD_COLUMNS, restart_time=t_restart,
                     header_note="loads of the water on each body (building_id); units: " +
                                 ", ".join(f"{k} [{u}]" for k, u in LOAD_UNITS.items()))
        loads = Loads(sim, opts.interpolation)
        if loads.empty:
            loads = None
    info = {"version": __version__, "source": sim.source,
            "source_sha256": getattr(sim, "source_digest", None), "out": str(out), "history": history,
            "params": sim.params.to_dict(), "c0": sim.c0, "dim": sim.dim, "dx": sim.dx, "h": sim.h,
            "run_options": {k: getattr(opts, k) for k in opts.__dataclass_fields__},
            "python": platform.python_version(), "restart_from_step": sim.step_count if restart else None}
    if restart:
        frame_index = int(restart["frame_index"])
        next_frame = float(restart["next_frame_time"])
        next_probe = float(restart["next_probe_time"])
        next_loads = float(restart.get("next_loads_time", sim.t))
        if root:
            frames.restart_at(frame_index)
    else:
        frame_index = 0
        next_frame = opts.frame_interval if opts.frame_interval else math.inf
        next_probe = 0.0
        next_loads = 0.0
        if root:  # a fresh run into a used folder: the old frames and checkpoints are stale
            frames.restart_at(0)
            for f in (out / "checkpoints").glob("ckpt_*.npz"):
                f.unlink()
        frames.write_boundary(sim)
    m_initial = restart["fluid_mass_initial"] if restart else sim.diagnostics()["fluid_mass"]
    last_ckpt_step = sim.step_count
    last_ckpt_wall = time.monotonic()
    ckpts: list[Path] = []

    last_frame_step = sim.step_count if restart else -1
    last_diag_step = sim.step_count if restart else -1

    def write_frame():
        nonlocal frame_index, last_frame_step
        sim.sync_host()  # a device backend copies the state to the host for frames, probes, loads
        frames.write(sim, frame_index, history=history)
        frame_index += 1
        last_frame_step = sim.step_count

    def bookkeeping(index=None):
        return {"frame_index": frame_index if index is None else index,
                "next_frame_time": next_frame,
                "next_probe_time": next_probe, "next_loads_time": next_loads,
                "fluid_mass_initial": m_initial,
                "version": __version__}

    def checkpoint(final=False, index=None):
        nonlocal last_ckpt_step, last_ckpt_wall
        p = out / "checkpoints" / f"ckpt_{sim.step_count:09d}.npz"
        save_checkpoint(p, sim, bookkeeping(index))
        last_ckpt_step, last_ckpt_wall = sim.step_count, time.monotonic()
        if not final:
            ckpts.append(p)
            while len(ckpts) > opts.keep_checkpoints:
                old = ckpts.pop(0)
                if root and old.exists():
                    old.unlink()
        return p

    def sample_probes():
        nonlocal next_probe
        if ptab is not None and sim.t >= next_probe - 1e-12:
            sim.sync_host()
            row = probes.sample(sim)
            row["time"] = sim.t
            ptab.write(row)
            next_probe = (sim.t + opts.probe_interval) if opts.probe_interval else sim.t

    def sample_loads(force=False):
        nonlocal next_loads
        if loads is None:
            return
        due = (sim.t >= next_loads - 1e-12) if opts.loads_interval else (
            force or sim.step_count % opts.diag_every == 0)
        if due:
            sim.sync_host()
            for row in loads.sample(sim):
                ltab.write(row)
            if opts.loads_interval:
                next_loads = sim.t + opts.loads_interval

    if not restart:
        write_frame()
        diag.write(sim.diagnostics())
        sample_probes()
        sample_loads(force=True)

    # all ranks' own particles (state.n is this rank's, halo copies included)
    n_particles = int(sim.domain.allreduce([float(np.count_nonzero(sim.state.halo == 0))], "sum")[0])
    threads = sim.use_threads(opts.threads)
    info["threads"] = threads
    wall0 = time.monotonic()
    last_prog_wall, last_prog_step, last_prog_t = wall0, sim.step_count, sim.t
    steps_here = 0
    status = "completed"
    collective = True
    end = opts.end_time
    log.info("run from t=%.6g s (step %d) to t=%.6g s: %d particles, %d threads, %s dt, out=%s",
             sim.t, sim.step_count, end, n_particles, threads,
             f"fixed {sim.params.dt:g} s" if sim.params.dt else f"adaptive (cfl {sim.params.cfl})", out)
    try:
        if not restart:
            try:
                sim.check()  # the input itself
            except SPHError:
                log.error("the initial state (frame 0) is not valid")
                raise
        while sim.t < end and (opts.max_steps is None or steps_here < opts.max_steps):
            try:
                sim.step()
            except SPHError:
                write_frame()
                diag.write(sim.diagnostics())
                log.error("a last frame (%d) with the state at failure is in %s/frames",
                          frame_index - 1, out)
                raise
            steps_here += 1
            n_particles = sim.state.n
            wrote_frame = False
            if sim.t >= next_frame - 1e-12:
                write_frame()
                wrote_frame = True
                while next_frame <= sim.t + 1e-12:
                    next_frame += opts.frame_interval
            if wrote_frame or sim.step_count % opts.diag_every == 0:
                diag.write(sim.diagnostics())
                last_diag_step = sim.step_count
            sample_probes()
            sample_loads(force=wrote_frame)
            if (opts.checkpoint_every and sim.step_count - last_ckpt_step >= opts.checkpoint_every) or (
                    opts.checkpoint_minutes and
                    time.monotonic() - last_ckpt_wall >= 60.0 * opts.checkpoint_minutes):
                checkpoint()
            now = time.monotonic()
            if now - last_prog_wall >= opts.progress_seconds:
                _progress(sim, end, now - last_prog_wall, sim.step_count - last_prog_step,
                          sim.t - last_prog_t)
                last_prog_wall, last_prog_step, last_prog_t = now, sim.step_count, sim.t
        # a closing frame unless one was just written; it is not a scheduled frame, so the final
        # checkpoint points a restart at its index (the restart overwrites it with the next one)
        index_before = frame_index
        if last_frame_step != sim.step_count:
            write_frame()
        if last_diag_step != sim.step_count:  # one row per step: not again if the loop wrote it
            diag.write(sim.diagnostics())
        final_ckpt = checkpoint(final=True, index=index_before)
    except Exception as exc:
        status = f"failed: {exc}"
        # a failure of one rank alone (not a collective SPHError) must not enter a collective
        collective = isinstance(exc, SPHError) or sim.domain.size == 1
        raise
    finally:
        wall = time.monotonic() - wall0
        if status == "completed" or collective:
            d = sim.diagnostics()
            if sim.domain.size > 1:  # particles of all ranks (own, no halos)
                n_particles = int(sim.domain.allreduce(
                    [np.count_nonzero(sim.state.halo == 0)], "sum")[0])
        else:
            d = {"fluid_mass": math.nan, "removed": sim.removed, "removed_mass": sim.removed_mass,
                 "entered_mass": 0.0, "left_mass": 0.0, "entered": 0, "left": 0}
        info.update(status=status, t_end=sim.t, steps=sim.step_count, steps_this_run=steps_here,
                    wall_s=wall, particles=n_particles, frames=frame_index,
                    particle_steps_per_s=(n_particles * steps_here / wall) if wall > 0 else None,
                    fluid_mass_initial=m_initial, fluid_mass=d["fluid_mass"],
                    removed=d["removed"], removed_mass=d["removed_mass"],
                    entered=d["entered"], entered_mass=d["entered_mass"], left=d["left"],
                    left_mass=d["left_mass"],
                    mass_balance_rel=((d["fluid_mass"] + d["removed_mass"] + d["left_mass"]
                                       - d["entered_mass"] - m_initial)
                                      / (m_initial + d["entered_mass"])
                                      if m_initial + d["entered_mass"] else None))
        if getattr(sim, "open", None) is not None:
            info["open_boundaries"] = sim.open.summary()
        if status == "completed":
            info["final_checkpoint"] = str(final_ckpt)
        if hasattr(sim.domain, "summary"):
            info["domain"] = sim.domain.summary()
        if root:
            atomic_write_bytes(out / "run_info.json", json.dumps(info, indent=1, default=str).encode())
        diag.close()
        for t in (ptab, ltab):
            if t is not None:
                t.close()
    log.info("done: t=%.6g s, %d steps in %.1f s wall (%.3g particle-steps/s), %d frames, "
             "%d particles removed", sim.t, steps_here, wall, info["particle_steps_per_s"] or 0,
             frame_index, d["removed"])
    return info


class _NullTable:
    """Stands in for a CSV table on the ranks that do not write files."""

    def __init__(self, *args, **kwargs):
        pass

    def write(self, row: dict) -> None:
        return None

    def close(self) -> None:
        return None


def _progress(sim, end, dwall, dsteps, dt_sim):
    frac = min(sim.t / end, 1.0)
    bar = "#" * int(20 * frac) + "." * (20 - int(20 * frac))
    rate = dsteps / dwall if dwall > 0 else 0.0
    sim_rate = dt_sim / dwall if dwall > 0 else 0.0
    eta = (end - sim.t) / sim_rate if sim_rate > 0 else math.inf
    eta_s = time.strftime("%H:%M:%S", time.gmtime(eta)) if np.isfinite(eta) and eta < 8.6e6 else "?"
    # progress is rank 0's alone (not collective): under MPI it counts rank 0's own particles
    own = int(np.count_nonzero(sim.state.halo == 0))
    count = f"n={own}" if sim.domain.size == 1 else f"rank 0 owns {own}"
    log.info("[%s] t=%.5g/%.5g s  step %d  dt=%.3g s  %.1f steps/s  ETA %s  %s removed=%d",
             bar, sim.t, end, sim.step_count, sim.dt_last, rate, eta_s, count, sim.removed)
