"""GPU benchmark of the SPH solver (``--backend cuda``): SPHERIC Test 2 and a study-sized model.

Cases: SPHERIC Test 2 (``solvers.sph.cases.spheric_test2``, h = 1.3 dx, default physics: mDBC,
Fourtakas diffusion) at dx = 0.02, 0.01 and 0.0075 m (0.18, 1.3 and 3.0 million particles) and,
with ``--study``, the same tank at dx = 0.0045 m (about 9.4 million particles, the study's 3D model
having 5.9 million and the issue's 9.5 million). For every case and precision: particle-steps per
second, pair interactions per second (PIPS: the ordered pairs closer than 2h, counted once on the
host with scipy's cKDTree, times two evaluations per step), device memory per particle (the
backend's arrays, and the device's used memory before and after), and the CPU backend's figure for
the same case and its threads (``--cpu-steps 0`` skips it). The study projection: the hours for
9.5 million particles x 30,000 steps (50 s of flow at c0 near 190 m/s) at the measured rate.
``--agree-steps N``: N steps of SPHERIC Test 2 at dx = 0.02 m on both backends in double precision,
and the largest position difference relative to the tank's size (the issue's bound: 1e-6).

    python benchmarks/bench_sph_gpu.py [--steps 50] [--study] [--precision double,single]
        [--dx 0.02,0.01,0.0075] [--cpu-steps 5] [--agree-steps 1000]

Needs a GPU and the ``gpu`` extra (pip install -e '.[gpu]'); under ``NUMBA_ENABLE_CUDASIM=1`` it
runs on the simulator (only for checking the script: ``--dx 0.1 --steps 1``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

STUDY_PARTICLES = 9.5e6
STUDY_STEPS = 30000
STUDY_DX = 0.0045


def pairs_within(arrays, h: float) -> int:
    """Ordered pairs (i, j), i != j, closer than 2h (each target's neighbours)."""
    from scipy.spatial import cKDTree

    pts = np.column_stack([arrays["x"], arrays["y"], arrays["z"]])
    tree = cKDTree(pts)
    return int(tree.count_neighbors(tree, 2.0 * h)) - len(pts)  # (it counts (i, i) too)


def device_used() -> float | None:
    from numba import cuda

    try:
        free, total = cuda.current_context().get_memory_info()
        return float(total - free)
    except Exception:  # the simulator has no memory info
        return None


def run_case(arrays, attrs, backend: str, precision: str, steps: int, threads: int | None):
    from solvers.sph.params import SPHParams
    from solvers.sph.solver import Simulation

    before = device_used() if backend == "cuda" else None
    sim = Simulation.from_arrays(arrays, attrs, SPHParams(backend=backend, precision=precision))
    if backend == "cpu":
        sim.use_threads(threads)
    for _ in range(2):  # compiles the kernels on the first case; caches warm
        sim.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    sim.diagnostics()  # the step's reductions already synchronise; this reads the device once more
    wall = time.perf_counter() - t0
    res = {"backend": backend, "precision": precision, "particles": sim.state.n, "steps": steps,
           "wall_s": wall, "particle_steps_per_s": sim.state.n * steps / wall, "dt": sim.dt_last}
    if backend == "cuda":
        res["backend_bytes_per_particle"] = sim.backend.device_bytes()
        after = device_used()
        if before is not None and after is not None and np.isfinite(after - before):
            res["device_bytes_per_particle"] = (after - before) / sim.state.n
    return res, sim


def agreement(steps: int) -> dict:
    """``steps`` steps of SPHERIC Test 2 (dx 0.02 m) on both backends in double precision."""
    from solvers.sph import cases

    arrays, attrs = cases.spheric_test2(dx=0.02)
    out = {}
    sims = {}
    for backend in ("cpu", "cuda"):
        res, sim = run_case(arrays, attrs, backend, "double", steps - 2, None)
        sim.sync_host()
        sims[backend] = sim
        out[backend] = res
    a, b = sims["cpu"].state, sims["cuda"].state
    oa, ob = np.argsort(a.pid), np.argsort(b.pid)
    size = float(np.ptp(arrays["x"]))
    err = max(np.abs(getattr(a, k)[oa] - getattr(b, k)[ob]).max() for k in ("x", "y", "z"))
    return {"steps": steps, "max_position_difference_m": err, "relative_to_tank": err / size}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dx", default="0.02,0.01,0.0075", help="comma-separated spacings (m)")
    ap.add_argument("--study", action="store_true",
                    help=f"also the study-sized model (dx = {STUDY_DX} m, ~9.4 million particles)")
    ap.add_argument("--precision", default="double,single")
    ap.add_argument("--steps", type=int, default=50, help="timed steps per GPU case")
    ap.add_argument("--cpu-steps", type=int, default=5, help="timed steps of the CPU figure (0: skip)")
    ap.add_argument("--threads", type=int, default=None, help="CPU backend threads (default all)")
    ap.add_argument("--agree-steps", type=int, default=0,
                    help="steps of the double-precision agreement check (0: skip; the issue: 1000)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out" / "sph_gpu.json"))
    a = ap.parse_args(argv)

    from solvers.sph import cases
    from solvers.sph.backends import cuda as CB

    if not CB.available():
        raise SystemExit("no CUDA device (or numba-cuda missing) -- fix: pip install -e '.[gpu]' on "
                         "a machine with an NVIDIA GPU, or NUMBA_ENABLE_CUDASIM=1 to check the script")
    import numba

    threads = a.threads or numba.config.NUMBA_NUM_THREADS
    spacings = [float(v) for v in a.dx.split(",") if v]
    if a.study:
        spacings.append(STUDY_DX)
    results = []
    for dx in spacings:
        arrays, attrs = cases.spheric_test2(dx=dx)
        n = len(arrays["x"])
        pairs = pairs_within(arrays, float(attrs["h"]))
        print(f"SPHERIC 2 dx={dx:g} m: {n} particles, {pairs / n:.1f} neighbours per particle",
              flush=True)
        cpu = None
        if a.cpu_steps > 0:
            cpu, _ = run_case(arrays, attrs, "cpu", "double", a.cpu_steps, threads)
            print(f"  cpu    double: {cpu['particle_steps_per_s']:.4g} particle-steps/s on "
                  f"{threads} threads ({cpu['particle_steps_per_s'] / threads:.4g} per thread)",
                  flush=True)
        for precision in a.precision.split(","):
            res, _ = run_case(arrays, attrs, "cuda", precision, a.steps, None)
            res.update(dx=dx, pairs=pairs, pips=pairs * 2 * a.steps / res["wall_s"],
                       cpu=cpu, study_hours=STUDY_PARTICLES * STUDY_STEPS
                       / res["particle_steps_per_s"] / 3600.0)
            mem = res.get("device_bytes_per_particle")
            print(f"  cuda {precision:6s}: {res['particle_steps_per_s']:.4g} particle-steps/s, "
                  f"PIPS {res['pips']:.4g}, {res['backend_bytes_per_particle']:.0f} B/particle "
                  f"(backend arrays; device used {mem:.0f} B/particle)" if mem else
                  f"  cuda {precision:6s}: {res['particle_steps_per_s']:.4g} particle-steps/s, "
                  f"PIPS {res['pips']:.4g}, {res['backend_bytes_per_particle']:.0f} B/particle",
                  flush=True)
            if cpu:
                print(f"    {res['particle_steps_per_s'] / cpu['particle_steps_per_s']:.1f} x the "
                      f"CPU backend on {threads} threads", flush=True)
            print(f"    study projection: {STUDY_PARTICLES:.3g} particles x {STUDY_STEPS} steps in "
                  f"{res['study_hours']:.2f} h at this rate", flush=True)
            results.append(res)
    out = {"cases": results}
    if a.agree_steps:
        out["agreement"] = agreement(a.agree_steps)
        ag = out["agreement"]
        print(f"agreement after {ag['steps']} steps (double): max position difference "
              f"{ag['max_position_difference_m']:.3g} m = {ag['relative_to_tank']:.3g} of the tank")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
