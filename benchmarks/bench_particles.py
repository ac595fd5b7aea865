"""Benchmark of arrows (v) and (vi) at the study's size (Sec. 3, Table 3.1).

A 1,000 m x 800 m domain at 1 m (1001 x 801 vertices) with 10,000 synthetic buildings (one rotated
rectangle of about 4-6 m per 7.5 m x 6.4 m plot, 3-25 m high) on a coastal ramp, and an input block 12 m
high over the 385 m wide sea strip along the west side: 385 x 801 columns x 12 levels = 3.70 million
fluid particles (the study: 3,694,981).

Timed (after a small warm-up that loads numba's cache): ``rasterise_layer`` (target < 5 s) and
``generate_particles`` (target < 60 s, < 2 GB peak memory); writing the particle file is timed on its
own (``--no-write`` skips it). Peak memory: tracemalloc's peak of the numpy arrays allocated during
the stage and the process's peak resident set (``resource.getrusage``, includes the interpreter,
numba and the inputs). Bytes per particle: the tracemalloc peak of the generation / particles.

    nice -n 10 python benchmarks/bench_particles.py [--no-write]
"""

import argparse
import json
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import shapely  # noqa: E402

from ccd import BuildingLayer, GridSpec, resolve_crs  # noqa: E402
from scripts.build_particles import Settings, generate_particles  # noqa: E402
from scripts.rasterise_buildings import rasterise_layer  # noqa: E402
from solvers.sph.particle_file import write_particle_file  # noqa: E402

SEA = 385.0          # m: width of the sea strip holding the input block


def synthetic_city(n_buildings=10_000, seed=1):
    rng = np.random.default_rng(seed)
    spec = GridSpec(0.0, 0.0, 1.0, 1001, 801)
    X, Y = np.meshgrid(spec.x, spec.y)
    land = X > SEA
    # Flat sea floor at 0 m, then a ramp of 1 % with ripples of +-0.5 m on land.
    elevation = np.where(land, 0.01 * (X - SEA) + 0.5 * np.sin(X / 17.0) * np.cos(Y / 23.0) ** 2, 0.0)
    # One building per plot of a jittered 80 x 125 lattice of plots on land (7.5 m x 6.4 m plots,
    # roads in between), 55-85 % of the plot, rotated by up to +-20 degrees.
    nxp, nyp = 80, n_buildings // 80
    px0, pw, ph = SEA + 10.0, (1000.0 - SEA - 15.0) / nxp, 800.0 / nyp
    ii, jj = np.meshgrid(np.arange(nxp), np.arange(nyp))
    cx = px0 + pw * (ii.ravel() + 0.5) + rng.uniform(-0.05, 0.05, n_buildings) * pw
    cy = ph * (jj.ravel() + 0.5) + rng.uniform(-0.05, 0.05, n_buildings) * ph
    w = pw * rng.uniform(0.55, 0.85, n_buildings)
    d = ph * rng.uniform(0.55, 0.85, n_buildings)
    ang = np.radians(rng.uniform(-20, 20, n_buildings))
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) / 2
    px = cx[:, None] + corners[None, :, 0] * w[:, None] * np.cos(ang)[:, None] - corners[None, :, 1] * d[:, None] * np.sin(ang)[:, None]
    py = cy[:, None] + corners[None, :, 0] * w[:, None] * np.sin(ang)[:, None] + corners[None, :, 1] * d[:, None] * np.cos(ang)[:, None]
    polys = list(shapely.polygons(np.stack([px, py], axis=-1)))
    heights = rng.uniform(3, 25, n_buildings)
    n = n_buildings
    layer = BuildingLayer(polys, {
        "bid": np.arange(1, n + 1), "src_id": np.array([""] * n, object),
        "area": shapely.area(np.asarray(polys, object)), "height": heights,
        "storeys": np.ones(n, int), "h_source": np.array(["estimated"] * n, object),
        "type": np.array([""] * n, object)}, resolve_crs("EPSG:32654"))
    return spec, elevation.astype(np.float32), layer


def settings():
    return Settings.from_config({
        "particle_spacing": 1.0, "water": {"height": 12.0, "level": None},
        "input_region": {"box": {"xmin": -0.5, "ymin": -0.5, "xmax": SEA - 0.5, "ymax": 800.5},
                         "polygon": None, "side": None},
        "initial_velocity": [5.0, 0.0, 0.0], "side_walls": ["west"],
        "trim": {"rule": "head", "head_factor": 3.0}})


def timed(fn, *args, **kw):
    tracemalloc.start()
    tracemalloc.reset_peak()
    t0 = time.perf_counter()
    out = fn(*args, **kw)
    sec = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, sec, peak


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-write", action="store_true", help="do not time writing the particle file")
    args = ap.parse_args()

    # Warm-up: load (or compile) the numba kernels on a tiny case so that they are not timed.
    t0 = time.perf_counter()
    s_spec = GridSpec(0.0, 0.0, 1.0, 41, 31)
    s_e = np.zeros((31, 41))
    generate_particles(s_spec, s_e, s_e, Settings.from_config({"input_region": {"side": "west", "width": 5.0}}))
    rasterise_layer(BuildingLayer([shapely.box(3, 3, 9, 9)], {"bid": np.array([1]), "height": np.array([5.0])},
                                  resolve_crs("EPSG:32654")), s_spec, "keep_one_cell")
    warm = time.perf_counter() - t0

    t0 = time.perf_counter()
    spec, elevation, layer = synthetic_city()
    t_make = time.perf_counter() - t0

    (bid, bh, stats), t_rast, m_rast = timed(rasterise_layer, layer, spec, "keep_one_cell")
    (arrays, attrs, counts, info), t_gen, m_gen = timed(generate_particles, spec, elevation, bh, settings())
    n = arrays["x"].size
    nf = counts[("fluid", "all")]
    res = {
        "grid": f"{spec.nx} x {spec.ny}", "buildings": len(layer), "buildings_rasterised": stats["rasterised"],
        "building_cells": stats["cells"], "fluid": nf, "boundary": counts[("boundary", "all")],
        "boundary_by_part": {p: counts[("boundary", p)] for p in ("ground", "wall", "roof", "side_wall")},
        "closed_corners": info["closed_corners"], "trimmed": info["trimmed"],
        "warmup_s": round(warm, 2), "city_build_s": round(t_make, 2),
        "rasterise_s": round(t_rast, 3), "rasterise_peak_mb": round(m_rast / 2 ** 20, 1),
        "particles_s": round(t_gen, 2), "particles_peak_mb": round(m_gen / 2 ** 20, 1),
        "bytes_per_particle_peak": round(m_gen / n, 1),
    }
    if not args.no_write:
        with tempfile.TemporaryDirectory() as tmp:
            arrays.pop("part")
            path = Path(tmp) / "particles.nc"
            _, t_w, m_w = timed(write_particle_file, path, arrays, attrs)
            res.update({"write_s": round(t_w, 2), "write_peak_mb": round(m_w / 2 ** 20, 1),
                        "file_mb": round(path.stat().st_size / 2 ** 20, 1)})
    res["process_peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    print(json.dumps(res, indent=1))
    ok = t_rast < 5 and t_gen < 60 and res["process_peak_rss_mb"] < 2048
    print(f"rasterise {t_rast:.2f} s (target < 5 s); particles {t_gen:.2f} s (target < 60 s), "
          f"{n:,} particles ({nf:,} fluid), peak {m_gen / 2 ** 20:.0f} MB numpy / "
          f"{res['process_peak_rss_mb']:.0f} MB process RSS (target < 2 GB), {m_gen / n:.0f} bytes/particle: "
          + ("targets met" if ok else "targets NOT met"))


if __name__ == "__main__":
    main()
