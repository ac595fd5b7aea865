"""Cost of the open boundaries per step (issue 16's target: at most 10 % over the closed domain).

A 3D channel of water (``--length`` x ``--width`` x ``--depth`` m at ``--dx``) run twice per repeat,
interleaved: closed (a tank), and with an inflow across its upstream end and an outflow across its
downstream end (:mod:`solvers.sph.open_boundaries`, water moving at ``--velocity``). Prints the
seconds per step and particle-steps per second of each, best and median over the repeats, and the
ratio open / closed. The open run holds fewer fluid particles (the buffers replace the fluid in
them), so the comparison is per step of the same domain, as the target says.

    python benchmarks/bench_open_boundaries.py --steps 30 --repeats 3 --threads 2

On a GPU: ``--backend cuda`` (and ``--precision single``); there a step of the open run also finds
the particles near the zones on the device and moves only their rows to the host and back.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def build(a):
    from solvers.sph.cases import tank_case

    top = a.dx * np.ceil(1.6 * a.depth / a.dx)
    arrays, attrs = tank_case(3, ((0, 0, 0), (a.length, a.width, top)),
                              ((0, 0, 0), (a.length, a.width, a.depth)), a.dx, case="channel")
    arrays["vx"] = np.where(arrays["kind"] == 0, a.velocity, 0.0)
    lay = 4
    xin, xout = lay * a.dx, a.length - lay * a.dx
    spec = {"inflow": [{"name": "upstream", "p0": [xin, 0.0], "p1": [xin, a.width],
                        "normal": [1.0, 0.0], "layers": lay, "bed": 0.0,
                        "forcing": {"type": "steady", "level": a.depth, "velocity": a.velocity}}],
            "outflow": [{"name": "downstream", "p0": [xout, 0.0], "p1": [xout, a.width],
                         "normal": [1.0, 0.0], "layers": lay}]}
    return arrays, attrs, spec


def timed(arrays, attrs, spec, a):
    from solvers.sph.open_boundaries import OpenBoundaries
    from solvers.sph.params import SPHParams
    from solvers.sph.solver import Simulation

    ob = OpenBoundaries(spec) if spec else None
    sim = Simulation.from_arrays(arrays, attrs, SPHParams(backend=a.backend, precision=a.precision),
                                 open_boundaries=ob)
    sim.use_threads(a.threads)
    for _ in range(3):  # warm: compiled, caches filled
        sim.step()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        sim.step()
    wall = time.perf_counter() - t0
    return wall / a.steps, sim.state.n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--length", type=float, default=1.2)
    ap.add_argument("--width", type=float, default=0.4)
    ap.add_argument("--depth", type=float, default=0.3)
    ap.add_argument("--dx", type=float, default=0.01)
    ap.add_argument("--velocity", type=float, default=0.3)
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--backend", default="cpu", help="cpu (default) | cuda")
    ap.add_argument("--precision", default="double", help="double (default) | single (cuda)")
    a = ap.parse_args(argv)
    arrays, attrs, spec = build(a)
    res = {"closed": [], "open": []}
    n = {}
    for r in range(a.repeats):
        for name, sp in (("closed", None), ("open", spec)):
            per, n[name] = timed(arrays, attrs, sp, a)
            res[name].append(per)
            print(f"repeat {r}: {name:6s} {per * 1e3:8.2f} ms/step, {n[name]} particles "
                  f"({n[name] / per:.3g} particle-steps/s)", flush=True)
    for name in res:
        print(f"{name:6s}: best {min(res[name]) * 1e3:.2f} ms/step, median "
              f"{statistics.median(res[name]) * 1e3:.2f} ms/step ({n[name]} particles held)")
    ratio_best = min(res["open"]) / min(res["closed"])
    ratio_med = statistics.median(res["open"]) / statistics.median(res["closed"])
    print(f"open / closed per step: best {ratio_best:.3f}, median {ratio_med:.3f} "
          "(target <= 1.10)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
