"""Throughput of the OCM seismic response: building-steps per second.

Two cases (issue 5's performance target: 1,000 buildings of 2-10 storeys over a 300 s record at
0.01 s in under 5 minutes on 2 cores):

* ``city``: the default scenario's buildings (``results/<scenario>/ccd/buildings_intact.shp``,
  made by ``snakemake build_buildings``), designed by arrow (iii);
* ``generated``: ``--buildings`` (default 1000) random rectangular buildings, seeded: plan
  ``L_x ~ U(10, 50) m``, ``L_y ~ U(8, min(L_x, 30)) m``, footprint 70-100 % of the rectangle,
  2-10 storeys of 3.5 m.

The record is K-NET AOM005 (tests/data/ground_motion/knet, 95 s at 100 Hz, both horizontal
components) repeated three times and padded with zeros to ``--duration`` (default 300 s: 30,000
steps of 0.01 s), scaled to ``--pga`` (default 6 m/s^2, so that most buildings crack and many
yield: the Newton iterations and sub-steps of a damaging record are part of the cost). Histories
are stored every ``--output-dt`` (default 1 s). The run goes through the same driver as the
command line (design -> model file -> condensation -> kernel -> response file); ``--mpi N`` runs
``mpiexec -n N python -m mpi4py -m solvers.ocm run`` with NUMBA_NUM_THREADS=1 instead of one
process with NUMBA_NUM_THREADS threads.

    nice -n 10 python benchmarks/bench_ocm.py [--case generated|city|both] [--buildings 1000]
        [--model members|storey_chain]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from solvers.ocm import ground_motion as gm  # noqa: E402
from solvers.ocm.design import DesignConfig, design_building  # noqa: E402
from solvers.ocm.model_file import write_models  # noqa: E402
from solvers.ocm.run import run  # noqa: E402
from solvers.ocm.storey import SolverOptions  # noqa: E402

KNET = ROOT / "tests" / "data" / "ground_motion" / "knet"


def record(duration, pga, folder):
    """Two-column files (east, north) of the benchmark record; returns their paths."""
    e = gm.read_knet(KNET / "AOM0051801241951.EW")
    n = gm.read_knet(KNET / "AOM0051801241951.NS")
    e, n = gm.scale_to_pga([e, n], pga)
    npts = int(round(duration / e.dt)) + 1
    paths = []
    for comp, name in ((e, "east"), (n, "north")):
        a = np.zeros(npts)
        rep = np.tile(comp.acc, 3)[:npts]
        a[:rep.size] = rep
        p = Path(folder) / f"bench_{name}.txt"
        np.savetxt(p, np.column_stack([np.arange(npts) * e.dt, a]), fmt="%.5f %.8e",
                   header="time(s) acceleration(m/s2)")
        paths.append(str(p))
    return paths


def generated(nb, seed=1):
    rng = np.random.default_rng(seed)
    cfg = DesignConfig()
    sks = []
    for i in range(nb):
        lx = rng.uniform(10, 50)
        ly = rng.uniform(8, min(lx, 30))
        n = int(rng.integers(2, 11))
        sks.append(design_building(i + 1, lx, ly, rng.uniform(0.7, 1.0) * lx * ly, 3.5 * n, n,
                                   cfg, angle=rng.uniform(-np.pi / 2, np.pi / 2),
                                   centroid=(rng.uniform(0, 2000), rng.uniform(0, 2000))))
    return sks, cfg


def city(layer=None):
    from ccd.shape import read_buildings
    from scripts.build_ocm_models import build_skeletons

    shp = Path(layer) if layer else ROOT / "results" / "merewether" / "ccd" / "buildings_intact.shp"
    if not shp.exists():
        raise SystemExit(f"{shp} missing: run `snakemake build_buildings` first")
    cfg = DesignConfig()
    return build_skeletons(read_buildings(shp), cfg, source=shp, progress_every=0), cfg


def bench(name, make, motion, args, tmp):
    t0 = time.perf_counter()
    sks, cfg = make()
    t_design = time.perf_counter() - t0
    models = Path(tmp) / f"{name}_models.nc"
    write_models(models, sks, cfg, history="bench_ocm")
    out = Path(tmp) / f"{name}_response.nc"
    t1 = time.perf_counter()
    if args.mpi:
        env = dict(os.environ, NUMBA_NUM_THREADS="1")
        cmd = ["mpiexec", "-n", str(args.mpi), sys.executable, "-m", "mpi4py", "-m", "solvers.ocm",
               "run", str(models), "--motion", *motion, "--out", str(out), "--output-dt",
               str(args.output_dt), "--progress-s", "60", "--model", args.model]
        subprocess.run(cmd, check=True, cwd=ROOT, env=env)
        import xarray as xr
        with xr.open_dataset(out) as ds:
            summary = json.loads(ds.attrs["summary"])
    else:
        summary = run(models, motion, out, SolverOptions(output_dt=args.output_dt, window_s=60.0,
                                                         model=args.model))
    wall = time.perf_counter() - t1
    n = np.array([s.n for s in sks])
    res = {"case": name, "model": args.model, "buildings": len(sks), "storeys_total": int(n.sum()),
           "record_steps": summary["record_steps"], "building_steps": summary["building_steps"],
           "design_s": round(t_design, 2), "sra_wall_s": round(wall, 2),
           "kernel_s": round(summary["kernel_wall_s"], 2),
           "building_steps_per_s": round(summary["building_steps"] / wall),
           "kernel_building_steps_per_s": round(summary["building_steps_per_s"]),
           "failures": summary["failures"], "max_drift": round(summary["drift_max_max"], 5),
           "ranks": args.mpi or 1,
           "numba_threads": 1 if args.mpi else int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count()))}
    print(json.dumps(res))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="both", choices=["generated", "city", "both"])
    ap.add_argument("--buildings", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--pga", type=float, default=6.0)
    ap.add_argument("--output-dt", type=float, default=1.0)
    ap.add_argument("--mpi", type=int, default=0)
    ap.add_argument("--model", default="members", choices=["members", "storey_chain"],
                    help="the SRA model (seismic.solver.model)")
    ap.add_argument("--opensees", action="store_true",
                    help="instead: the member model beside the same frames in OpenSeesPy "
                         "(benchmarks/verify_members_opensees.py)")
    ap.add_argument("--layer", default=None, help="CCD building layer of the city case (default: "
                    "results/merewether/ccd/buildings_intact.shp)")
    args = ap.parse_args()
    if args.opensees:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import verify_members_opensees

        verify_members_opensees.main()
        return
    with tempfile.TemporaryDirectory() as tmp:
        motion = record(args.duration, args.pga, tmp)
        if args.case in ("city", "both"):
            bench("city", lambda: city(args.layer), motion, args, tmp)
        if args.case in ("generated", "both"):
            bench("generated", lambda: generated(args.buildings), motion, args, tmp)


if __name__ == "__main__":
    main()
