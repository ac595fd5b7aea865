"""Benchmarks of the distributed SPH solver (issue 7).

``python benchmarks/bench_sph_mpi.py scaling [--dx 0.02] [--steps 10] [--ranks 1 2]``
    Strong scaling of SPHERIC Test 2 (Kleefsman et al. 2005, ``solvers.sph.cases.spheric_test2``):
    the same particle file on each rank count, one numba thread per rank (so N ranks use N cores),
    ``--steps`` timed steps after 2 untimed ones (numba cache load, first halos). Prints per rank
    count: wall time per step (slowest rank), parallel efficiency T1 / (N T_N) in wall time and in CPU
    time of the busiest rank (the figure for dedicated cores on a shared machine), the share of the step
    spent inside MPI calls (mean over ranks; it includes waiting for a slower rank), halo particles
    received per rank and the fluid imbalance.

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


def scaling(dx, steps, ranks, warm=2, boundary_weight=0.0):
    from solvers.sph.cases import spheric_test2
    from solvers.sph.particle_file import write_particle_file

    arrays, attrs = spheric_test2(dx)
    n, nf = len(arrays["x"]), int(np.count_nonzero(arrays["kind"] == 0))
    tmp = Path(tempfile.mkdtemp(prefix="bench_sph_mpi_"))
    path = tmp / f"spheric2_dx{dx:g}.nc"
    write_particle_file(path, arrays, attrs)
    print(f"SPHERIC Test 2, dx = {dx:g} m: {n} particles ({nf} fluid); {steps} timed steps after "
          f"{warm}; 1 numba thread per rank; host has {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.2f}", flush=True)
    mpiexec = Path(sys.executable).parent / "mpiexec"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    rows = []
    for nr in ranks:
        cmd = [str(mpiexec), "-n", str(nr), sys.executable, "-m", "mpi4py", __file__, "_rank",
               str(path), str(steps), str(warm), str(boundary_weight)]
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
        if r.returncode != 0 or not line:
            raise SystemExit(f"{nr} ranks failed:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
        res = json.loads(line[0][7:])
        wall = max(x["wall"] for x in res)
        rows.append({"ranks": nr, "s_per_step": wall / steps,
                     "cpu_s_per_step": max(x["cpu"] for x in res) / steps,
                     "comm_share": float(np.mean([x["comm"] / x["wall"] for x in res])),
                     "halo_per_rank": float(np.mean([x["halo"] for x in res])),
                     "imbalance": res[0]["imbalance"], "rebuilds": res[0]["rebuilds"],
                     "load_avg": os.getloadavg()[0],
                     "per_rank": [{"held": x["n"], "comm_share": x["comm"] / x["wall"]}
                                  for x in res]})
    t1 = rows[0]["s_per_step"] * rows[0]["ranks"]
    c1 = rows[0]["cpu_s_per_step"] * rows[0]["ranks"]
    print(f"{'ranks':>5} {'s/step':>9} {'efficiency':>10} {'cpu eff.':>9} {'comm share':>10} "
          f"{'halo/rank':>10} {'imbalance':>9} {'load':>5}")
    for r in rows:
        r["efficiency"] = t1 / (r["ranks"] * r["s_per_step"])
        # CPU seconds of the busiest rank: what a dedicated core per rank would take (MPICH polls
        # while it waits, so waiting counts as CPU time); on a shared machine wall time also holds
        # the time a rank was descheduled for other processes
        r["efficiency_cpu"] = c1 / (r["ranks"] * r["cpu_s_per_step"])
        print(f"{r['ranks']:>5} {r['s_per_step']:>9.4f} {r['efficiency']:>10.3f} "
              f"{r['efficiency_cpu']:>9.3f} "
              f"{r['comm_share']:>10.3f} {r['halo_per_rank']:>10.0f} {r['imbalance']:>9.4f} "
              f"{r['load_avg']:>5.2f}")
        if r["ranks"] > 1:
            print("      per rank (held particles incl. halos, comm share): " +
                  ", ".join(f"{p['held']} {p['comm_share']:.3f}" for p in r["per_rank"]))
    return {"case": "spheric_test2", "dx": dx, "boundary_weight": boundary_weight,
            "particles": n, "fluid": nf, "steps": steps,
            "rows": rows}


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
    s.add_argument("--json", default=None)
    m = sub.add_parser("model")
    m.add_argument("--ranks", type=int, default=64)
    m.add_argument("--dx", type=float, default=1.0)
    m.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    if a.cmd == "scaling":
        res = scaling(a.dx, a.steps, a.ranks, boundary_weight=a.boundary_weight)
    else:
        res = model(a.ranks, a.dx)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "_rank":
        _rank_run(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]))
    else:
        main()
