"""Command line of the OCM seismic response solver.

    python -m solvers.ocm run MODELS.nc --motion EAST [NORTH] --out RESPONSE.nc [options]
    mpiexec -n N python -m mpi4py -m solvers.ocm run ...     (buildings spread over the ranks)
    python -m solvers.ocm info MODELS.nc                      (summary of a model file)

``--motion`` takes the component along the CRS x axis (east) and optionally the one along y (north);
formats K-NET ASCII (``.NS/.EW/.UD``), PEER ``.AT2`` or two-column text, detected by extension
unless ``--format`` says. Threads: ``NUMBA_NUM_THREADS``. Only rank 0 logs (``--log FILE`` too).
"""

from __future__ import annotations

import argparse
import logging
import sys


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m solvers.ocm", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="time-history analysis of every building of a model file")
    r.add_argument("models", help="OCM model file (solvers/ocm/model_file.py)")
    r.add_argument("--motion", nargs="+", required=True, metavar="FILE",
                   help="ground motion: EAST [NORTH] component files")
    r.add_argument("--out", required=True, help="response netCDF file (solvers/ocm/response.py)")
    r.add_argument("--ranks", type=int, default=None,
                   help="MPI ranks this run was launched with: stop if the MPI world differs "
                        "(the workflow passes it; srun/mpiexec task counts are checked anyway)")
    r.add_argument("--format", default="auto", choices=["auto", "knet", "at2", "two_column"])
    r.add_argument("--units", default="auto", help="units of two-column files: g | gal | m/s2")
    r.add_argument("--scale-pga", type=float, default=None,
                   help="scale both components by one factor so the larger PGA is this (m/s2)")
    r.add_argument("--baseline-order", type=int, default=None,
                   help="polynomial baseline correction order 0-3 (default: none)")
    r.add_argument("--duration", type=float, default=None,
                   help="run a window of S seconds of the record (default: all of it)")
    r.add_argument("--window-start", default="arias",
                   help="start of that window, s from the first sample, or 'arias' (default): "
                        "the S seconds of strongest shaking (largest Arias intensity)")
    r.add_argument("--model", default="members", choices=["members", "storey_chain"],
                   help="member-level frames (default) or the condensed storey chain (faster)")
    r.add_argument("--damping-ratio", type=float, default=0.03)
    r.add_argument("--damping", default="stiffness", choices=["stiffness", "rayleigh"])
    r.add_argument("--no-p-delta", action="store_true", help="ignore the P-Delta effect")
    r.add_argument("--substeps", type=int, default=1, help="solver steps per record step")
    r.add_argument("--max-level", type=int, default=6,
                   help="halve the step up to this many times when Newton fails")
    r.add_argument("--tol", type=float, default=1e-6, help="residual tolerance / building weight")
    r.add_argument("--max-iter", type=int, default=20, help="Newton iterations per step")
    r.add_argument("--output-dt", type=float, default=0.1,
                   help="interval of the stored displacement histories, s")
    r.add_argument("--progress-s", type=float, default=10.0,
                   help="simulated seconds between progress lines")
    r.add_argument("--log", default=None, help="log file (rank 0)")
    i = sub.add_parser("info", help="summary of a model file")
    i.add_argument("models")
    return ap


def setup_logging(path, rank):
    lg = logging.getLogger("solvers.ocm")
    lg.setLevel(logging.INFO if rank == 0 else logging.WARNING)
    for h in list(lg.handlers):
        lg.removeHandler(h)
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s")
    handlers = [logging.StreamHandler(sys.stderr)]
    if path and rank == 0:
        handlers.append(logging.FileHandler(path, mode="w"))
    for h in handlers:
        h.setFormatter(fmt)
        lg.addHandler(h)
    lg.propagate = False
    return lg


def _comm():
    if "mpi4py" not in sys.modules and "mpi4py.MPI" not in sys.modules:
        try:
            import mpi4py  # noqa: F401
        except ImportError:
            return None
    from mpi4py import MPI
    return MPI.COMM_WORLD


def _window_start(text):
    if text == "arias":
        return text
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"--window-start {text!r} is neither seconds nor 'arias' -- fix: e.g. "
                         "--window-start 20 or --window-start arias") from None


def cmd_run(a, comm) -> int:
    from .run import run
    from .storey import SolverOptions

    opt = SolverOptions(damping_ratio=a.damping_ratio, damping=a.damping, p_delta=not a.no_p_delta,
                        substeps=a.substeps, max_level=a.max_level, tol=a.tol, max_iter=a.max_iter,
                        output_dt=a.output_dt, window_s=a.progress_s, model=a.model)
    history = "python -m solvers.ocm " + " ".join(sys.argv[1:])
    run(a.models, a.motion, a.out, opt, a.format, a.units, a.scale_pga, a.baseline_order,
        a.duration, comm=comm if comm is not None and comm.Get_size() > 1 else None,
        history=history, window_start=_window_start(a.window_start))
    return 0


def cmd_info(a) -> int:
    import numpy as np

    from .model_file import read_models

    sks, cfg, attrs = read_models(a.models)
    n = np.array([s.n for s in sks])
    ok = np.array([s.design["ok"] for s in sks])
    print(f"{a.models}: {len(sks)} buildings, storeys {n.min()}-{n.max()} (total {n.sum()}), "
          f"members {sum(s.members['kind'].size for s in sks)}, design ok {ok.sum()}/{ok.size}")
    return 0


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    comm = _comm() if a.command == "run" else None
    rank = comm.Get_rank() if comm is not None else 0
    lg = setup_logging(getattr(a, "log", None), rank)
    try:
        if a.command == "run":
            from ..mpi_launch import check_world_size

            check_world_size(comm.Get_size() if comm is not None else 1, a.ranks,
                             "python -m solvers.ocm run")
            return cmd_run(a, comm)
        if a.command == "info":
            return cmd_info(a)
    except ValueError as exc:
        lg.error("%s", exc)
        if comm is not None and comm.Get_size() > 1:
            comm.Abort(2)
        return 2
    return 1


if __name__ == "__main__":
    sys.exit(main())
