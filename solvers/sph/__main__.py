"""Command line of the SPH solver.

    python -m solvers.sph run PARTICLES.nc --out DIR --end-time T [options]
    mpiexec -n N python -m mpi4py -m solvers.sph run ...   (same code path, k-d tree over N ranks)

The time step is adaptive unless ``--dt`` is given; a fixed dt is checked against the CFL, force and
viscous conditions at every step and the run stops with an error when it violates one. Physical and
numerical options default to the validated scheme; the study's method is one set of options away
(see :mod:`solvers.sph.params`). ``--restart CKPT``
(a checkpoint file, or a run folder: its latest checkpoint) continues bit-identically with the
options stored in the checkpoint; giving a different physical option with it is an error.
Threads: ``NUMBA_NUM_THREADS`` (or ``--threads``).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from pathlib import Path

def _onoff(v: str) -> bool:
    if v not in ("on", "off"):
        raise argparse.ArgumentTypeError(f"{v!r}: on or off")
    return v == "on"


PHYSICS = {  # CLI name -> (SPHParams field, type, help)
    "--xsph-eps": ("xsph_eps", float, "XSPH coefficient epsilon (default 0: off; the study 0.5)"),
    "--nu": ("nu", float, "kinematic viscosity, m^2/s (default 1e-6, Lo & Shao term)"),
    "--gamma": ("gamma", float, "Tait exponent (default 7)"),
    "--alpha": ("alpha", float, "Monaghan artificial viscosity (default 0.02; 0 = the study)"),
    "--wall-viscosity": ("wall_viscosity", float,
                         "factor on --alpha for fluid-wall pairs (default 1; 0: no numerical wall "
                         "friction; DualSPHysics' ViscoBoundFactor)"),
    "--wall-viscosity-direction": ("wall_viscosity_direction", str,
                                   "pair (default): fluid-wall artificial viscosity along each "
                                   "pair's line | normal: on the wall-normal velocity only (damps "
                                   "impacts, no numerical friction along walls)"),
    "--wall-friction": ("wall_friction", float,
                        "C_f of a quadratic bed-shear law rho C_f |u|^2 on the fluid at walls "
                        "(Manning's n: C_f = g n^2 / d^(1/3) at depth d; default 0: off; with "
                        "--wall-viscosity-direction normal the only friction along walls)"),
    "--riemann-limiter": ("riemann_limiter", float,
                          "Riemann dissipation of Zhang, Hu & Adams 2017 with their low-"
                          "dissipation limiter (3 in the paper; default 0: off)"),
    "--shifting": ("shifting", float,
                   "particle shifting coefficient A (Skillen et al. 2013, DualSPHysics' Fickian "
                   "shift; 2 is DualSPHysics' ShiftCoef -2; default 0: off)"),
    "--shifting-tfs": ("shifting_tfs", float,
                       "div r below which a particle is not shifted (free surface; default 1.5 "
                       "in 2D, 2.75 in 3D)"),
    "--density-diffusion": ("density_diffusion", str,
                            "fourtakas (default) | molteni | none (the study)"),
    "--delta": ("delta", float, "density diffusion coefficient (default 0.1)"),
    "--boundary-rho-floor": ("boundary_rho_floor", _onoff,
                             "on (default): boundary densities >= rho0 | off"),
    "--boundary": ("boundary", str, "wall treatment: mdbc (default; modified DBC, English et al. "
                                    "2022) | adami (Adami, Hu & Adams 2012) | dbc (dynamic "
                                    "boundary particles, the study)"),
    "--mdbc-extrapolation": ("mdbc_extrapolation", str,
                             "mdbc ghost -> boundary particle: gradient | hydrostatic"),
    "--cfl": ("cfl", float, "CFL number of the adaptive step and the fixed-step check (default 0.25)"),
    "--reach": ("reach", int, "cells per kernel support 2h, 1-3 (default 2)"),
    "--max-speed": ("max_speed", float, "stop when a fluid speed exceeds this, m/s (default c0)"),
    # not physics, but an option of the run that travels with it (checkpoints, run_info.json)
    "--backend": ("backend", str, "where the kernels run: cpu (default; numba on the host's "
                                  "cores) | cuda (numba-cuda, one GPU per rank); "
                                  "solvers/sph/backends"),
    "--precision": ("precision", str, "floats of the particle state: double (default) | single "
                                      "(cuda only)"),
}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m solvers.sph", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a particle file to an end time")
    r.add_argument("particles", help="particle netCDF file (solvers/sph/particle_file.py)")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--end-time", type=float, required=True, help="simulated end time, s")
    r.add_argument("--dt", type=float, default=None, help="fixed time step, s (default: adaptive)")
    r.add_argument("--c0", default=None,
                   help="speed of sound, m/s, or 'auto' (10 x estimated max speed); default: the "
                        "file's c0 attribute")
    for flag, (_, typ, hlp) in PHYSICS.items():
        r.add_argument(flag, type=typ, default=None, help=hlp)
    r.add_argument("--rho-band", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                   help="stop when a density leaves [LO, HI] x rho0 (default 0.5 1.5)")
    r.add_argument("--frame-interval", type=float, default=None,
                   help="simulated seconds between frames (default: first and last only)")
    r.add_argument("--diag-every", type=int, default=10, help="steps between diagnostics rows")
    r.add_argument("--checkpoint-every", type=int, default=None, help="steps between checkpoints")
    r.add_argument("--checkpoint-minutes", type=float, default=None,
                   help="wall-clock minutes between checkpoints")
    r.add_argument("--restart", default=None, help="checkpoint file or run folder to continue from")
    r.add_argument("--work", default=None,
                   help="folder the run writes into while it runs (default: --out); a run that "
                        "reaches --end-time moves everything from there into --out, so that an "
                        "interrupted run leaves --out empty and its checkpoints in --work")
    r.add_argument("--resume", action="store_true",
                   help="continue from the newest checkpoint in the work folder when it was "
                        "written from this particle file (same SHA-256) with the same options; "
                        "otherwise start afresh and log why (the workflow's run_sph uses this)")
    r.add_argument("--probes", default=None, help="probe CSV (name,quantity,x,y,z)")
    r.add_argument("--open-boundaries", default=None, metavar="SPEC.json",
                   help="inflow / outflow zones and their forcing (solvers/sph/open_boundaries.py)")
    r.add_argument("--probe-interval", type=float, default=None,
                   help="simulated seconds between probe samples (default: every step)")
    r.add_argument("--interpolation", choices=("linear", "shepard"), default="linear",
                   help="probes and loads: first-order corrected (default) or Shepard "
                        "interpolation of the fluid at a point (solvers/sph/interpolation.py)")
    r.add_argument("--loads-interval", type=float, default=None,
                   help="simulated seconds between load samples (loads.csv; default: every "
                        "--diag-every steps and at every frame)")
    r.add_argument("--no-loads", action="store_true",
                   help="no loads.csv even when the particle file has the wall geometry")
    r.add_argument("--no-vtk", action="store_true", help="netCDF frames only")
    r.add_argument("--max-steps", type=int, default=None, help="stop after N steps of this run")
    r.add_argument("--threads", type=int, default=None,
                   help="numba threads, at most NUMBA_NUM_THREADS (default: all of them, or one "
                        "for runs of fewer than 20000 particles)")
    r.add_argument("--progress-seconds", type=float, default=5.0,
                   help="wall seconds between progress lines")
    r.add_argument("--quiet", action="store_true", help="log to the file only")
    r.add_argument("--ranks", type=int, default=None,
                   help="MPI ranks this run was launched with: stop if the MPI world differs "
                        "(the workflow passes it; srun/mpiexec task counts are checked anyway)")
    r.add_argument("--rebalance-threshold", type=float, default=1.1,
                   help="MPI: rebuild the k-d decomposition when the fluid count max/mean over "
                        "ranks exceeds this (default 1.1)")
    r.add_argument("--boundary-weight", type=float, default=0.0,
                   help="MPI: load of a boundary particle relative to a fluid one in the balance "
                        "(default 0: balance fluid particles, the study's rule)")
    return ap


def setup_logging(out: Path, quiet: bool, append: bool, rank: int = 0) -> None:
    lg = logging.getLogger("solvers.sph")
    lg.setLevel(logging.INFO)
    for h in list(lg.handlers):
        lg.removeHandler(h)
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s")
    out.mkdir(parents=True, exist_ok=True)
    if rank > 0:  # MPI: rank 0 writes run.log; the others print their warnings and errors
        sh = logging.StreamHandler(sys.stderr)
        sh.setFormatter(logging.Formatter(f"%(asctime)s rank {rank} %(levelname)s %(message)s"))
        sh.setLevel(logging.WARNING)
        lg.addHandler(sh)
        lg.propagate = False
        return
    fh = logging.FileHandler(out / "run.log", mode="a" if append else "w")
    fh.setFormatter(fmt)
    lg.addHandler(fh)
    if not quiet:
        sh = logging.StreamHandler(sys.stderr)
        sh.setFormatter(fmt)
        lg.addHandler(sh)
    lg.propagate = False


def find_checkpoints(path) -> list[Path]:
    """Checkpoints to restart from, newest first: the file itself, or every ``ckpt_*.npz`` of a run
    folder (so that a corrupt newest one, from a run killed while writing, falls back to the one
    before)."""
    p = Path(path)
    if p.is_dir():
        found = sorted(p.glob("checkpoints/ckpt_*.npz")) or sorted(p.glob("ckpt_*.npz"))
        if not found:
            raise ValueError(f"{p}: no checkpoints/ckpt_*.npz in this folder")
        return found[::-1]
    return [p]


def load_newest_checkpoint(path, log) -> tuple[Path, dict, dict]:
    """(path, arrays, meta) of the newest readable checkpoint of ``path`` (file or run folder)."""
    from .output import load_checkpoint

    errors = []
    for ck in find_checkpoints(path):
        try:
            d, meta = load_checkpoint(ck)
        except ValueError as exc:
            errors.append(str(exc))
            log.warning("restart: skipping %s", exc)
            continue
        return ck, d, meta
    raise ValueError(f"--restart {path}: no readable checkpoint ({'; '.join(errors)}) -- fix: "
                     "start afresh without --restart")


def prepare_out(out: Path) -> None:
    """Create the output folder, or fail with a message that names it (not an OSError trace)."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write_test_{os.getpid()}"  # one per MPI rank
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out {out}: cannot write there ({exc.strerror or exc}) -- fix: choose a "
                         "writable folder") from None


def cmd_run(a) -> int:
    from .boundaries import WallTable
    from .domain import default_domain
    from .params import SPHParams
    from .probes import Probes
    from .runner import RunOptions, run
    from .solver import Simulation
    from .state import ParticleState

    from ..mpi_launch import check_world_size

    if a.resume and a.restart:
        raise ValueError("--resume and --restart: give one (--restart names the checkpoint; "
                         "--resume looks for one in the work folder)")
    domain = default_domain(rebalance_threshold=a.rebalance_threshold,
                            boundary_weight=a.boundary_weight)
    check_world_size(domain.size, a.ranks, "python -m solvers.sph")
    out = Path(a.out)
    work = Path(a.work) if a.work else out
    prepare_out(out)
    if work != out:
        prepare_out(work)
    # the particle file's digest, read once (rank 0) and shared: every rank decides alike
    digest = file_sha256(a.particles) if domain.rank == 0 and Path(a.particles).is_file() else None
    digest = domain.broadcast(digest)
    resume_from, resume_note = None, ""
    if a.resume:
        resume_from, resume_note = resumable(work, a.particles, digest)
    setup_logging(work, a.quiet, append=bool(a.restart or resume_from), rank=domain.rank)
    log = logging.getLogger("solvers.sph")
    if resume_note:
        log.info("%s", resume_note)
    given = {fld: getattr(a, flag[2:].replace("-", "_")) for flag, (fld, _, _) in PHYSICS.items()}
    given = {k: v for k, v in given.items() if v is not None}
    if a.dt is not None:
        given["dt"] = a.dt
    if a.rho_band is not None:
        given["rho_band"] = tuple(a.rho_band)
    c0_auto = False
    if a.c0 is not None:
        if a.c0 == "auto":
            c0_auto = True
        else:
            try:
                given["c0"] = float(a.c0)
            except ValueError:
                raise ValueError(f"--c0 {a.c0!r}: a speed in m/s or 'auto'") from None
    history = "python -m solvers.sph " + " ".join(sys.argv[1:])
    opts = RunOptions(end_time=a.end_time, frame_interval=a.frame_interval, diag_every=a.diag_every,
                      checkpoint_every=a.checkpoint_every, checkpoint_minutes=a.checkpoint_minutes,
                      probe_interval=a.probe_interval, vtk=not a.no_vtk, max_steps=a.max_steps,
                      progress_seconds=a.progress_seconds, threads=a.threads,
                      loads_interval=a.loads_interval, loads=not a.no_loads,
                      interpolation=a.interpolation)
    probes = Probes.from_csv(a.probes, a.interpolation) if a.probes else None
    from .open_boundaries import OpenBoundaries

    open_given = OpenBoundaries.from_file(a.open_boundaries) if a.open_boundaries else None
    restart = None
    if resume_from is not None:
        ck, d, meta = resume_from
        stored = SPHParams.from_dict(meta["params"])
        differs = option_differences(given, stored) + open_differences(open_given, d)
        if differs or c0_auto != bool(meta.get("c0_auto")):
            log.info("--resume: not resuming from %s (%s): starting afresh", ck,
                     differs[0] if differs else "--c0 auto here and there differ")
            resume_from = None
    if a.restart and resume_from is None:
        resume_from = load_newest_checkpoint(a.restart, log)
        differs = (option_differences(given, SPHParams.from_dict(resume_from[2]["params"]))
                   + (open_differences(open_given, resume_from[1]) if open_given else []))
        if differs:
            raise ValueError(f"--restart {resume_from[0]}: {differs[0]}; a restart continues with "
                             "the stored options -- fix: drop it")
    if resume_from is not None:
        ck, d, meta = resume_from
        stored = SPHParams.from_dict(meta["params"])
        if c0_auto and a.restart:
            raise ValueError("--c0 auto cannot be combined with --restart (c0 is stored)")
        arrays = {k[len("state_"):]: v for k, v in d.items() if k.startswith("state_")}
        state = ParticleState.from_arrays(arrays, pid=arrays["pid"])
        restore = getattr(domain, "restore", None)
        if restore is not None:
            same = restore(d)
            log.info("restart: %s", "the checkpoint's decomposition (same ranks: bit-identical)"
                     if same else "a new decomposition (the checkpoint was made on "
                     f"{int(d.get('domain_nranks', 0)) or 'an unknown number of'} ranks)")
        stored.c0 = float(d["c0"])
        sim = Simulation(state, meta["attrs"], stored, domain=domain, source=meta["source"],
                         walls=WallTable.from_checkpoint(d),
                         open_boundaries=OpenBoundaries.from_checkpoint(d, str(ck)))
        sim.restore_clock(d)
        if Path(a.particles).resolve() != Path(meta["source"]).resolve():
            log.warning("restart: the checkpoint was made from %s, not %s", meta["source"],
                        a.particles)
        restart = meta
        log.info("restart from %s: t=%.9g s, step %d", ck, sim.t, sim.step_count)
    else:
        params = SPHParams(**given)
        sim = Simulation.from_particle_file(a.particles, params, domain=domain, c0_auto=c0_auto,
                                            open_boundaries=open_given)
    sim.source_digest = digest
    sim.c0_auto = c0_auto
    if sim.t >= opts.end_time:
        log.info("t=%.6g s is already at or past --end-time %.6g s: nothing to do", sim.t, opts.end_time)
    info = run(sim, work, opts, probes=probes, restart=restart, history=history)
    if work != out and info is not None and info.get("t_end", 0.0) >= opts.end_time * (1 - 1e-12):
        domain.barrier()  # every rank has closed its files
        if domain.rank == 0:
            move_run(work, out)
            log.info("moved the finished run from %s to %s", work, out)
    return 0


def file_sha256(path) -> str:
    """SHA-256 hex digest of a file (the particle file a checkpoint was written from)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


def option_differences(given: dict, stored) -> list[str]:
    """'option k=v differs from the checkpoint's sv' for every given physics option that does."""
    out = []
    for k, v in given.items():
        sv = getattr(stored, k)
        if (tuple(v) if isinstance(v, (list, tuple)) else v) != (
                tuple(sv) if isinstance(sv, (list, tuple)) else sv):
            out.append(f"option {k}={v!r} differs from the checkpoint's {sv!r}")
    return out


def open_differences(given, d: dict) -> list[str]:
    """'the open boundaries differ ...' when ``--open-boundaries`` names other zones or forcing
    than the checkpoint ``d`` holds (or the checkpoint has none, or it has some and none is given)."""
    import json

    stored = json.loads(bytes(d["ob_spec_json"]).decode()) if "ob_spec_json" in d else None
    mine = given.spec if given is not None else None
    if mine == stored:
        return []
    return ["the open boundaries (--open-boundaries) differ from the checkpoint's "
            f"({'none' if stored is None else 'its own specification'})"]


def resumable(work: Path, particles, digest) -> tuple[tuple | None, str]:
    """((checkpoint path, arrays, meta) or None, why) for ``--resume`` in ``work``: the newest
    readable checkpoint there, if it was written from a particle file of the same SHA-256 (the
    options are compared by the caller, which knows them)."""
    from .output import load_checkpoint

    cks = find_checkpoints(work) if (work / "checkpoints").is_dir() else []
    if not cks:
        return None, f"--resume: no checkpoint in {work}: starting from t = 0"
    skipped = []
    for ck in cks:
        try:
            d, meta = load_checkpoint(ck)
        except ValueError as exc:
            skipped.append(str(exc))
            continue
        if digest is None or meta.get("source_sha256") != digest:
            return None, (f"--resume: {ck} was written from another particle file than {particles} "
                          "(SHA-256 differs): starting from t = 0")
        note = f"--resume: continuing from {ck}"
        if skipped:
            note += f" (skipped unreadable: {'; '.join(skipped)})"
        return (ck, d, meta), note
    return None, f"--resume: no readable checkpoint in {work} ({'; '.join(skipped)}): starting from t = 0"


def move_run(work: Path, out: Path) -> None:
    """Move every file and folder of a finished run from ``work`` into ``out`` (replacing what is
    there), then remove ``work``."""
    import shutil

    out.mkdir(parents=True, exist_ok=True)
    for entry in sorted(work.iterdir()):
        dest = out / entry.name
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        elif dest.exists() or dest.is_symlink():
            dest.unlink()
        os.replace(entry, dest)
    work.rmdir()


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    from .solver import SPHError

    try:
        if a.command == "run":
            return cmd_run(a)
    except (SPHError, ValueError) as exc:
        lg = logging.getLogger("solvers.sph")
        if lg.handlers:
            lg.error("%s", exc)
        if not lg.handlers or getattr(a, "quiet", False):
            print(f"error: {exc}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
