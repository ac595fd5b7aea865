"""2D hydrostatic tank: pressure against rho0 g (H - z) after settling, and the water at rest.

Still water H deep in a tank (:func:`solvers.sph.cases.hydrostatic_tank_2d`) is run through the
solver's command line for each variant (``default`` = the solver's defaults, ``study`` = the study's
scheme without delta-SPH or artificial viscosity). From the last frame: the largest relative pressure
error below the top two particle layers, the maximum speed over sqrt(gH) (the time history from the
diagnostics), mass balance and wall crossings. Writes ``metrics.json`` and ``hydrostatic.png``.

    python scripts/validate_hydrostatic.py --out results/validation/hydrostatic --resolution 20
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts._validation import VARIANTS, run_cli  # noqa: E402
from scripts._validation import setup_logging as _logging  # noqa: E402
from solvers.sph import cases  # noqa: E402
from solvers.sph.output import open_frames, read_csv_table  # noqa: E402
from solvers.sph.particle_file import write_particle_file  # noqa: E402

G = 9.81
log = logging.getLogger("validate_hydrostatic")


def evaluate(run_dir: Path, attrs: dict) -> dict:
    ds = open_frames(run_dir)
    H, dx = attrs["fluid_height"], attrs["dx"]
    z = ds.z.values[-1]
    p = ds.p.values[-1]
    ok = np.isfinite(z)
    z, p = z[ok], p[ok]
    deep = z < H - 2 * dx
    exact = 1000.0 * G * (H - z[deep])
    rel = np.abs(p[deep] - exact) / exact
    diag = read_csv_table(run_dir / "diagnostics.csv")
    cross = max(cases.count_wall_crossings(ds.x.values[k], ds.y.values[k], ds.z.values[k], attrs)
                for k in range(ds.sizes["time"]))
    info = json.loads((run_dir / "run_info.json").read_text())
    return {"status": info["status"], "t_end": float(ds.time.values[-1]),
            "p_rel_err_max": float(rel.max()),
            "p_rel_err_mean": float(rel.mean()),
            "max_speed_over_sqrt_gH": float(diag["max_speed"][-1] / np.sqrt(G * H)),
            "peak_speed_over_sqrt_gH": float(diag["max_speed"].max() / np.sqrt(G * H)),
            "max_wall_crossings": int(cross), "removed": info["removed"],
            "mass_balance_rel": info["mass_balance_rel"], "steps": info["steps"],
            "passes": bool(info["status"] == "completed" and rel.max() < 0.05
                           and diag["max_speed"][-1] < 0.01 * np.sqrt(G * H))}


def plot(out: Path, runs: dict, attrs: dict, metrics: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    H = attrs["fluid_height"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    zz = np.linspace(0, H, 50)
    a1.plot(1000 * G * (H - zz), zz, "k-", lw=1, label=r"$\rho_0 g (H - z)$")
    for k, (v, d) in enumerate(runs.items()):
        ds = open_frames(d)
        a1.plot(ds.p.values[-1], ds.z.values[-1], ".", ms=3, color=f"C{k}",
                label=f"{v}: max error {100 * metrics[v]['p_rel_err_max']:.1f} %")
        diag = read_csv_table(d / "diagnostics.csv")
        a2.semilogy(diag["time"], diag["max_speed"] / np.sqrt(G * H), color=f"C{k}", label=v)
    a2.axhline(0.01, color="k", ls=":", lw=1, label="1 % of sqrt(gH)")
    a1.set_xlabel("pressure [Pa]")
    a1.set_ylabel("z [m]")
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    a2.set_xlabel("t [s]")
    a2.set_ylabel("max speed / sqrt(gH)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.suptitle(f"2D hydrostatic tank, H = {H:g} m, dx = {attrs['dx']:g} m (last frame of each run)")
    fig.tight_layout()
    fig.savefig(out / "hydrostatic.png", dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/validation/hydrostatic")
    ap.add_argument("--depth", type=float, default=0.1, help="H (m)")
    ap.add_argument("--width", type=float, default=0.2, help="tank width (m)")
    ap.add_argument("--resolution", type=int, default=20, help="H / dx")
    ap.add_argument("--end-time", type=float, default=8.0)
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS), default=None)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--log", default=None)
    a = ap.parse_args(argv)
    _logging(a.log)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    dx = a.depth / a.resolution
    arrays, attrs = cases.hydrostatic_tank_2d(width=a.width, depth=a.depth, dx=dx)
    part = write_particle_file(out / "particles.nc", arrays, attrs)
    runs, metrics = {}, {}
    for v in a.variant or ["default", "study"]:
        t0 = time.monotonic()
        runs[v] = out / v
        run_cli(part, runs[v], a.end_time, ["--frame-interval", repr(a.end_time / 20), "--no-vtk",
                                            *VARIANTS[v]], a.threads, allow_failure=v != "default")
        metrics[v] = evaluate(runs[v], attrs) | {"solver_args": VARIANTS[v],
                                                  "wall_s": time.monotonic() - t0}
        log.info("%s: at t=%.4g s pressure error max %.2f%% (mean %.2f%%), max speed %.3g sqrt(gH), "
                 "%s (%s)", v, metrics[v]["t_end"], 100 * metrics[v]["p_rel_err_max"],
                 100 * metrics[v]["p_rel_err_mean"], metrics[v]["max_speed_over_sqrt_gH"],
                 "passes" if metrics[v]["passes"] else "fails", metrics[v]["status"][:200])
    head = {"case": "hydrostatic_tank_2d", "depth": a.depth, "width": a.width, "dx": dx,
            "end_time": a.end_time, "particles": int(arrays["kind"].size)}
    old = out / "metrics.json"
    if old.exists():  # keep the other variants of the same case (a run of one variant only)
        prev = json.loads(old.read_text())
        if {k: prev.get(k) for k in head} == head:
            for v, m in prev["variants"].items():
                if v not in metrics and (out / v / "run_info.json").exists():
                    metrics[v], runs[v] = m, out / v
    plot(out, runs, attrs, metrics)
    old.write_text(json.dumps(head | {"variants": metrics}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
