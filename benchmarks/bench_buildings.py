"""Benchmark of arrow (i): 100,000 synthetic footprints -> CCD SHAPE layer.

    python benchmarks/bench_buildings.py [--n 100000] [--out benchmarks/out/bench_buildings]

1. Writes ``n`` synthetic footprints as a shapefile in JGD2011 longitude/latitude (EPSG:6668,
   with ``.prj``) around Sendai: rotated rectangles of 5-25 m sides on a 30 m lattice, 30% with a
   measured HEIGHT, 10% with FLOORS only, and dirty cases as a real data set has them: 1% bow-tie
   self-intersections, 1% near-duplicates of a neighbour, 1% courtyards (holes), 0.5% two-part
   buildings, 0.5% slivers below min_area, 0.5% repeated vertices; the lattice overhangs the domain
   so about 3% are clipped or outside.
2. Runs read + reproject (to EPSG:6678) + clean + heights + write (scripts.build_buildings.run)
   in a fresh subprocess and prints its wall time, the per-step times of the rule's log and its
   peak memory (``resource.getrusage(RUSAGE_SELF).ru_maxrss``).

Target (issue 2): under 30 s and 2 GB.
"""

import argparse
import json
import logging
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CRS_SRC, CRS_DST = "EPSG:6668", "EPSG:6678"   # JGD2011 lon/lat -> JGD2011 zone X (Sendai)
SPACING = 30.0                                # m between footprint centres


def make_footprints(path: Path, n: int, seed: int = 1):
    """Write the synthetic shapefile; returns the domain (EPSG:6678, m) for the run."""
    import shapefile
    from pyproj import CRS

    from ccd.crs import transformer

    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    cx, cy = (k % side) * SPACING, (k // side) * SPACING
    x0, y0 = -10_000.0, -180_000.0             # zone X coordinates near Sendai (38.38 N, 140.73 E)
    w = rng.uniform(5, 25, n)
    h = rng.uniform(5, 25, n)
    th = rng.uniform(0, np.pi, n)
    kind = rng.random(n)
    to_ll = transformer(CRS_DST, CRS_SRC)

    def rect(i, scale=1.0, dx=0.0):
        c, s = np.cos(th[i]), np.sin(th[i])
        u = np.array([[-1, -1], [-1, 1], [1, 1], [1, -1], [-1, -1]], float) * 0.5 * scale
        u[:, 0] *= w[i]
        u[:, 1] *= h[i]
        return np.column_stack([x0 + cx[i] + dx + c * u[:, 0] - s * u[:, 1],
                                y0 + cy[i] + s * u[:, 0] + c * u[:, 1]])  # clockwise

    with shapefile.Writer(str(path), shapeType=shapefile.POLYGON) as wr:
        wr.field("ID", "C", size=12)
        wr.field("HEIGHT", "F", size=8, decimal=2)
        wr.field("FLOORS", "N", size=3)
        for i in range(n):
            r = kind[i]
            rings = [rect(i)]
            if r < 0.01:                                   # bow-tie: two corners swapped
                rings = [rings[0][[0, 2, 1, 3, 0]]]
            elif r < 0.02:                                 # courtyard
                rings.append(rect(i, 0.4)[::-1])
            elif r < 0.025:                                # second part 12 m east
                rings.append(rect(i, 0.3, dx=12.0))
            elif r < 0.03:                                 # sliver
                rings = [rect(i, 0.08)]
            elif r < 0.035:                                # repeated vertex
                rings = [rings[0][[0, 1, 1, 2, 3, 4]]]
            ll = [np.column_stack(to_ll.transform(q[:, 0], q[:, 1])).tolist() for q in rings]
            hv = float(rng.uniform(3, 40)) if r > 0.70 else 0.0
            fl = int(rng.integers(1, 10)) if 0.60 < r <= 0.70 else 0
            wr.poly(ll)
            wr.record(f"b{i}", hv, fl)
            if 0.035 <= r < 0.045:                         # near-duplicate of the same building
                wr.poly([np.column_stack(to_ll.transform(*(rect(i, 1.0, dx=0.05).T))).tolist()])
                wr.record(f"b{i}dup", 0.0, 0)
    path.with_suffix(".prj").write_text(CRS(CRS_SRC).to_wkt("WKT1_ESRI"))
    # the domain leaves out the last ~1.5% of the lattice on the east and north sides
    span = side * SPACING
    return {"xmin": x0 - 15.0, "ymin": y0 - 15.0, "xmax": x0 + 0.985 * span,
            "ymax": y0 + 0.985 * span}


def measure(src: Path, domain: dict, out: Path) -> dict:
    """Run arrow (i) on ``src`` in this (fresh) process; return timings and peak memory."""
    from scripts._common import setup_logging
    from scripts.build_buildings import buildings_config, run

    setup_logging(out.with_suffix(".log"))
    logging.getLogger().handlers[0].setLevel(logging.WARNING + 10)  # keep the console quiet
    cfg = buildings_config(sources=[{"path": str(src), "fields": {"height": "HEIGHT",
                                                                  "storeys": "FLOORS"}}])
    t0 = time.perf_counter()
    report = run(cfg["sources"], CRS_DST, domain, cfg, out, history="bench_buildings")
    seconds = time.perf_counter() - t0
    steps = {}
    for line in out.with_suffix(".log").read_text().splitlines():
        if "seconds per step:" in line:
            for item in line.split("seconds per step:")[1].split(","):
                name, val = item.strip().rsplit(" ", 1)
                steps[name] = float(val)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB -> MiB on Linux
    return {"seconds": seconds, "peak_mib": peak, "steps": steps, "report": report}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out" / "bench_buildings"))
    ap.add_argument("--measure", help=argparse.SUPPRESS)   # internal: the child process
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.measure:
        spec = json.loads(args.measure)
        res = measure(Path(spec["src"]), spec["domain"], out / "buildings_bench.shp")
        print(json.dumps(res, default=int))
        return 0
    out.mkdir(parents=True, exist_ok=True)
    src = out / f"synthetic_{args.n}.shp"
    t0 = time.perf_counter()
    domain = make_footprints(src, args.n)
    print(f"wrote {args.n} synthetic footprints to {src} in {time.perf_counter() - t0:.1f} s")
    child = subprocess.run([sys.executable, __file__, "--n", str(args.n), "--out", str(out),
                            "--measure", json.dumps({"src": str(src), "domain": domain})],
                           capture_output=True, text=True, cwd=ROOT)
    if child.returncode:
        print(child.stdout, child.stderr, file=sys.stderr)
        return child.returncode
    res = json.loads(child.stdout.strip().splitlines()[-1])
    rep = res["report"]
    print(f"arrow (i) on {rep['read']} footprints: {res['seconds']:.2f} s, "
          f"peak memory {res['peak_mib']:.0f} MiB (target < 30 s, < 2048 MiB)")
    print("  steps (s): " + ", ".join(f"{k} {v:.2f}" for k, v in res["steps"].items())
          + f", write {res['seconds'] - sum(res['steps'].values()):.2f}")
    print("  " + ", ".join(f"{k}={v}" for k, v in rep.items()))
    ok = res["seconds"] < 30 and res["peak_mib"] < 2048
    print("PASS" if ok else "FAIL: over target")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
