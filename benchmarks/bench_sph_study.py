"""The study's SPH model on this machine: seconds per step, memory, and the projected wall time.

Issue 12, item 5. The particle model of the study's size (Fujita et al., Sec. 3, Table 3.1:
1,000 m x 800 m at 1 m, 10,000 buildings, 3.7 million fluid particles, ~9.5 million in all) is
built by the project's own arrows (v) and (vi) from :func:`bench_particles.synthetic_city`
(rasterise the buildings, ``generate_particles``, ``write_particle_file``), once, into
``--particles`` (default ``benchmarks/out/study/particles.nc``; delete it to rebuild). Then, each in
its own process:

* ``serial``: one process with ``--threads`` numba threads (default: all cores), through
  ``bench_sph.py``'s child (kernels loaded on a tiny case first, peak RSS reset, the file read,
  2 warm-up steps, ``--steps`` timed steps): seconds per step, particle-steps/s per thread, the
  peak resident memory increase per particle;
* ``mpi`` (with ``--ranks N``, default 2): the same file on 1 rank and on N ranks, one numba thread
  per rank, through ``bench_sph_mpi.py``'s rank runner: the parallel efficiency
  E_N = T_1 / (N T_N) on the study model itself.

Projection of the study's 50 s of flow: steps = 50 s / dt with dt the time step of the timed steps
(the CFL limit with c0 = 10 x the block's speed changes little while the block runs; the study took
50,000 steps), on this machine (serial figure) and on 64 cores of a cluster at the measured E_N
(an assumption stated in the output: E beyond N ranks is not measured here; the halo traffic of 64
ranks, from ``bench_sph_mpi.py model``, is added at 10 Gb/s). The study's own figure: 51 h on 64
cores (Sec. 3).

    nice -n 10 python benchmarks/bench_sph_study.py [--steps 5] [--threads 2] [--ranks 2]
        [--no-mpi] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

STUDY_FLOW_S = 50.0          # s of flow simulated in the study (Sec. 3)
STUDY_HOURS_64 = 51.0        # h on 64 cores (Sec. 3)


def build(path: Path) -> dict:
    """The study-sized particle file through arrows (v) and (vi); returns its counts."""
    from bench_particles import settings, synthetic_city

    from scripts.build_particles import generate_particles
    from scripts.rasterise_buildings import rasterise_layer
    from solvers.sph.particle_file import write_particle_file

    t0 = time.perf_counter()
    spec, elevation, layer = synthetic_city()
    bid, bh, _ = rasterise_layer(layer, spec, "keep_one_cell")
    arrays, attrs, counts, _ = generate_particles(spec, elevation, bh, settings())
    arrays.pop("part")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".partial.nc")
    write_particle_file(tmp, arrays, attrs)
    tmp.replace(path)
    return {"particles": int(arrays["x"].size), "fluid": int(counts[("fluid", "all")]),
            "buildings": len(layer), "build_s": round(time.perf_counter() - t0, 1)}


def serial(path: Path, steps: int, threads: int) -> dict:
    from bench_sph import run_child

    return run_child(path, steps, threads)


def mpi(path: Path, steps: int, ranks: int) -> dict:
    from bench_sph_mpi import _launch, _result

    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    out = {}
    for nr in (1, ranks):
        res = _result(_launch(nr, path, steps, 2, 0.0, env), f"{nr} ranks")
        out[nr] = {"s_per_step": max(x["wall"] for x in res) / steps,
                   "held": [x["n"] for x in res], "halo": [x["halo"] for x in res],
                   "comm_share": [x["comm"] / x["wall"] for x in res],
                   "imbalance": res[0]["imbalance"]}
    t1, tn = out[1]["s_per_step"], out[ranks]["s_per_step"]
    return {"ranks": ranks, "runs": out, "efficiency": t1 / (ranks * tn)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--particles", default=str(ROOT / "benchmarks" / "out" / "study" / "particles.nc"))
    ap.add_argument("--steps", type=int, default=5, help="timed steps of each run (after 2 warm-up)")
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--ranks", type=int, default=2, help="rank count of the efficiency measurement")
    ap.add_argument("--no-mpi", action="store_true", help="skip the 1-rank / N-rank runs")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    if a.steps < 1 or a.threads < 1 or a.ranks < 2:
        ap.error("--steps and --threads must be >= 1 and --ranks >= 2")
    path = Path(a.particles)
    result: dict = {"particles_file": str(path), "host_cores": os.cpu_count()}
    if not path.exists():
        print(f"building the study-sized particle model into {path} ...", flush=True)
        result["build"] = build(path)
        print(f"built: {json.dumps(result['build'])}", flush=True)
    s = serial(path, a.steps, a.threads)
    result["serial"] = s
    n, dt = s["particles"], s["dt_last"]
    sps = s["wall_s"] / s["steps"]
    print(f"study model: {n:,} particles ({s['fluid']:,} fluid), {a.threads} threads: "
          f"{sps:.2f} s per step, {s['particle_steps_per_s']:.4g} particle-steps/s "
          f"({s['per_thread']:.4g} per thread), peak memory +{s['peak_rss_increase_bytes'] / 2 ** 30:.2f} "
          f"GiB = {s['bytes_per_particle']:.0f} bytes per particle; dt = {dt:.3e} s", flush=True)
    steps_50 = STUDY_FLOW_S / dt
    result["steps_for_50s"] = steps_50
    result["this_machine_hours"] = steps_50 * sps / 3600
    print(f"the study's {STUDY_FLOW_S:g} s of flow: {steps_50:,.0f} steps at this dt -> "
          f"{result['this_machine_hours']:.0f} h on this machine ({a.threads} threads)", flush=True)
    if not a.no_mpi:
        m = mpi(path, a.steps, a.ranks)
        result["mpi"] = m
        t1 = m["runs"][1]["s_per_step"]
        print(f"1 rank x 1 thread: {t1:.2f} s per step; {a.ranks} ranks x 1 thread: "
              f"{m['runs'][a.ranks]['s_per_step']:.2f} s per step (held {m['runs'][a.ranks]['held']}, "
              f"comm share {[round(c, 3) for c in m['runs'][a.ranks]['comm_share']]}): "
              f"efficiency {m['efficiency']:.3f}", flush=True)
        from bench_sph_mpi import model

        comm = model(64)["comm_s_per_step_rank_max"]
        per_step_64 = t1 / (64 * m["efficiency"]) + comm
        hours_64 = steps_50 * per_step_64 / 3600
        result["cluster_64"] = {"s_per_step": per_step_64, "hours": hours_64,
                                "assumed_efficiency": m["efficiency"], "comm_s_per_step": comm}
        print(f"projected on 64 cores at E = {m['efficiency']:.2f} (measured at {a.ranks} ranks, "
              f"assumed to hold at 64) + {comm * 1e3:.1f} ms of halo traffic per step: "
              f"{per_step_64:.3f} s per step, {hours_64:.1f} h for {STUDY_FLOW_S:g} s of flow "
              f"(the study: {STUDY_HOURS_64:g} h on 64 cores)", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
