"""Benchmark of arrow (ii): a 1,000 m x 800 m domain at 1 m (1001 x 801 vertices) from a 5 m DEM.

Two synthetic cases, each run in a fresh child process so its peak memory is its own:

* ``utm``: one projected 5 m ESRI ASCII tile (EPSG:6676), no reprojection;
* ``gsi``: 2 x 2 GSI FG-GML DEM5A-like meshes in JGD2011 lat/lon (0.2" ~ 5-6 m) mosaicked, the CCD
  vertices transformed to lon/lat (pyproj) and interpolated there.

Reported per case: seconds of ``build_elevation`` (read, mosaic, reproject + interpolate, fill, write
netCDF) and peak resident memory of the process (``resource.getrusage``). Target: < 30 s, < 2 GB.

    python benchmarks/bench_elevation.py            # both cases
    python benchmarks/bench_elevation.py --case gsi
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

CRS = "EPSG:6676"                       # JGD2011 plane rectangular zone VIII (origin 138.5 E, 36 N)
DOMAIN = dict(xmin=-1000.0, ymin=-80000.0, xmax=0.0, ymax=-79200.0)   # 1,000 m x 800 m
H = 5.0


def terrain(x, y):
    """A smooth synthetic landscape (m): a ramp, a hill and ripples of 40-90 m wavelength."""
    return (20.0 + 0.02 * (x - DOMAIN["xmin"]) + 15.0 * np.exp(-((x + 500.0) ** 2 + (y + 79600.0) ** 2) / 2e5)
            + 1.5 * np.sin(x / 13.0) * np.cos(y / 7.0))


def make_utm(folder: Path) -> list[dict]:
    from tests.test_dem_helpers import write_asc

    xll, yll = DOMAIN["xmin"] - 50.0, DOMAIN["ymin"] - 50.0
    nx, ny = int(1100 / H), int(900 / H)
    X, Y = np.meshgrid(xll + H * (np.arange(nx) + 0.5), yll + H * (np.arange(ny) + 0.5))
    write_asc(folder / "tile5m.asc", np.round(terrain(X, Y), 2)[::-1], xll, yll, H)
    return [{"path": str(folder / "tile5m.asc"), "crs": CRS}]


def make_gsi(folder: Path) -> list[dict]:
    from ccd.crs import transformer
    from tests.test_dem_helpers import gsi_from_grid

    to_ll = transformer(CRS, "EPSG:6668")
    to_xy = transformer("EPSG:6668", CRS)
    lon_c, lat_c = to_ll.transform(DOMAIN["xmin"] + 500.0, DOMAIN["ymin"] + 400.0)
    # the 3rd-level mesh corner nearest the domain centre; 2 x 2 meshes around it
    lon_m, lat_m = round(lon_c * 80) / 80, round(lat_c * 120) / 120
    d = 0.2 / 3600
    files = []
    for a in (-1, 0):
        for b in (-1, 0):
            lon0, lat0 = lon_m + a / 80, lat_m + b / 120
            lon = lon0 + d * (np.arange(225) + 0.5)
            lat = lat0 + d * (np.arange(150) + 0.5)
            LO, LA = np.meshgrid(lon, lat)
            z = np.round(terrain(*to_xy.transform(LO, LA)), 2)
            f = folder / f"FG-GML-mesh{a + 1}{b + 1}-DEM5A.xml"
            f.write_bytes(gsi_from_grid(z[::-1], f"{lat0:.9f}", f"{lon0:.9f}", f"{lat0 + 1 / 120:.9f}",
                                        f"{lon0 + 1 / 80:.9f}"))
            files.append(f)
    return [{"path": str(folder / "FG-GML-*.xml")}]


def run_case(case: str) -> dict:
    from scripts.build_elevation import build_elevation

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        sources = make_utm(tmp) if case == "utm" else make_gsi(tmp)
        t_make = time.perf_counter() - t0
        t0 = time.perf_counter()
        s = build_elevation(sources, tmp / "elevation.nc", crs=CRS, domain=DOMAIN, resolution=1.0,
                            nodata={"policy": "fail"})
        seconds = time.perf_counter() - t0
        # accuracy against the analytic terrain (bilinear from 5 m of a field with 40 m ripples)
        import xarray as xr

        ds = xr.open_dataset(tmp / "elevation.nc")
        X, Y = np.meshgrid(ds["x"].values, ds["y"].values)
        rms = float(np.sqrt(np.mean((ds["elevation"].values - terrain(X, Y)) ** 2)))
        ds.close()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # KiB on Linux
    return {"case": case, "vertices": s["nx"] * s["ny"], "grid": f"{s['nx']} x {s['ny']}", "tiles": s["tiles"],
            "seconds": round(seconds, 3), "peak_rss_mb": round(peak_mb, 1), "input_build_s": round(t_make, 2),
            "rms_vs_analytic_m": round(rms, 4)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", choices=["utm", "gsi"], help="run one case in this process")
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    rows = []
    for case in ("utm", "gsi"):
        out = subprocess.run([sys.executable, __file__, "--case", case], capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    print(f"{'case':5} {'grid':>11} {'tiles':>5} {'seconds':>8} {'peak RSS (MB)':>14} {'RMS vs analytic (m)':>20}")
    for r in rows:
        print(f"{r['case']:5} {r['grid']:>11} {r['tiles']:>5} {r['seconds']:8.2f} {r['peak_rss_mb']:14.1f} "
              f"{r['rms_vs_analytic_m']:20.4f}")
    ok = all(r["seconds"] < 30 and r["peak_rss_mb"] < 2048 for r in rows)
    print("target (< 30 s, < 2 GB each):", "met" if ok else "NOT met")


if __name__ == "__main__":
    main()
