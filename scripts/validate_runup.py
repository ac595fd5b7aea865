"""Run-up of non-breaking solitary waves on a plane beach against Synolakis' run-up law (issue 16).

The flume (:func:`solvers.sph.cases.beach_flume_2d`) holds still water ``d`` deep and ends in a
1:19.85 beach (Synolakis 1987, J. Fluid Mech. 185, 523-545: the Caltech experiments); the inflow
at its left end is driven by the analytic solitary wave of height ``H``
(:class:`~solvers.sph.open_boundaries.SolitaryForcing`), two depths before the toe. The run-up law
of the paper (its asymptotic result for non-breaking waves on a plane beach),

    R / d = 2.831 sqrt(cot beta) (H / d)^(5/4),

is the target for three heights below the paper's breaking limit H / d = 0.818 (cot beta)^(-10/9)
(0.0296 on this beach): H / d = 0.01, 0.0185 (the NTHMP benchmark's canonical case) and 0.028.
The target, within 10 % of the law, is about the scatter of the paper's laboratory run-ups of
non-breaking waves about it; the shoreline measure below resolves the run-up to a particle along
the beach (dx / cot beta in height, 1 / 57 of the law's R at H/d = 0.028 and d/dx = 20).

The shoreline is measured from the run's frames: the most landward fluid particle of the water
body (sorted along the flume from the toe, the first gap of more than ``GAP`` spacings ends it:
splash beyond is not run-up). The run-up is its rise along the beach, R(t) = (x_tip(t) -
x_tip(0)) / cot beta: at both times the tip is where the water is one particle layer thick, so
the offset of that layer from the true shoreline cancels. R is the maximum of R(t).

Variants: ``default`` (the solver's defaults) and ``study-dbc`` (the study's method) as for the
other validations; ``--terraced`` runs the beach as the terraced heightfield of a DEM (the city's
ground) instead of a plane of boundary particles. Writes ``metrics.json`` and ``runup.png``.

    python -m scripts.validate_runup --out results/validation/runup --resolution 20 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts._validation import VARIANTS, run_cli  # noqa: E402
from scripts._validation import setup_logging as _logging  # noqa: E402
from solvers.sph import cases  # noqa: E402
from solvers.sph.particle_file import write_particle_file  # noqa: E402

G = 9.81
SLOPE_COT = 19.85
HEIGHTS = (0.01, 0.0185, 0.028)   # H / d
TARGET = 0.10                     # |R / R_law - 1|
GAP = 2.0                         # spacings: a gap along the flume this wide ends the water body
FRAMES_PER_DEPTH_TIME = 2         # frames per sqrt(d / g)
log = logging.getLogger("validate_runup")


def runup_law(H_over_d: float, slope_cot: float = SLOPE_COT) -> float:
    """R / d of Synolakis (1987)'s run-up law: 2.831 sqrt(cot beta) (H / d)^(5/4)."""
    return 2.831 * math.sqrt(slope_cot) * H_over_d ** 1.25


def breaking_limit(slope_cot: float = SLOPE_COT) -> float:
    """H / d above which a solitary wave breaks on the beach (Synolakis 1987):
    0.818 (cot beta)^(-10/9)."""
    return 0.818 * slope_cot ** (-10.0 / 9.0)


def end_time(d: float, H: float, attrs: dict) -> float:
    """Simulated time (s) to past the maximum run-up: the wave's entry (its crest reaches the line
    at arccosh(10) / (k c)), its crest's travel to the toe at c and up the beach at the linear
    long-wave speed (2 d cot beta / sqrt(g d)), two wave time scales 1 / (k c) and five d / sqrt(g
    d) more."""
    k = math.sqrt(3.0 * H / (4.0 * d ** 3))
    c = math.sqrt(G * (d + H))
    flat = float(attrs["beach_toe_x"]) - float(attrs["inflow_x"])
    return (math.acosh(10.0) / (k * c) + flat / c + 2.0 * float(attrs["beach_slope_cot"])
            * math.sqrt(d / G) + 2.0 / (k * c) + 5.0 * math.sqrt(d / G))


def gauge_positions(attrs: dict) -> dict:
    """Water-height gauges (m along the flume): one depth after the inflow line, at the toe, and
    a quarter, half and three quarters of the way from the toe to the still-water shoreline."""
    d, x_toe = float(attrs["still_level"]), float(attrs["beach_toe_x"])
    span = float(attrs["shoreline_x"]) - x_toe
    return {"inflow+d": float(attrs["inflow_x"]) + d, "toe": x_toe,
            **{f"beach{q}": x_toe + q / 4 * span for q in (1, 2, 3)}}


def crest_heights(run_dir: Path, attrs: dict, H: float) -> dict:
    """Crest height over H at every gauge: the highest sample over the gauge's first (the still
    water's depth as the gauge reads it; on the beach the gauges stand on the floor under it and
    read the depth over the bed)."""
    from solvers.sph.output import read_csv_table

    tab = read_csv_table(run_dir / "probes.csv")
    return {n: float((np.nanmax(np.asarray(tab[n])) - float(tab[n][0])) / H)
            for n in gauge_positions(attrs)}


def shoreline_tip(x: np.ndarray, x_from: float, dx: float, gap: float = GAP) -> float:
    """x (m) of the most landward fluid particle of the water body: from ``x_from`` landward, the
    particles sorted by x up to the first gap wider than ``gap`` spacings (splash beyond it is
    not counted). NaN when no particle lies landward of ``x_from``."""
    xs = np.sort(np.asarray(x, float)[np.asarray(x, float) >= x_from])
    if xs.size == 0:
        return math.nan
    jumps = np.flatnonzero(np.diff(xs) > gap * dx)
    return float(xs[jumps[0]] if jumps.size else xs[-1])


def shoreline_history(run_dir: Path, attrs: dict) -> tuple[np.ndarray, np.ndarray]:
    """(t, x_tip) over the run's frames (fluid particles only, one netCDF file per frame)."""
    import netCDF4

    t, tip = [], []
    dx = float(attrs["dx"])
    for f in sorted((run_dir / "frames").glob("frame_*.nc")):
        with netCDF4.Dataset(f) as ds:
            t.append(float(ds["time"][...]))
            tip.append(shoreline_tip(np.asarray(ds["x"][:]), float(attrs["beach_toe_x"]), dx))
    if not t:
        raise ValueError(f"{run_dir}: no frames/frame_*.nc -- fix: run the solver with this --out "
                         "and --frame-interval")
    return np.asarray(t), np.asarray(tip)


def evaluate(run_dir: Path, attrs: dict, H_over_d: float) -> dict:
    t, tip = shoreline_history(run_dir, attrs)
    d = float(attrs["still_level"])
    cot = float(attrs["beach_slope_cot"])
    rise = (tip - tip[0]) / cot
    i = int(np.nanargmax(rise))
    law = runup_law(H_over_d, cot)
    R = float(rise[i] / d)
    info = json.loads((run_dir / "run_info.json").read_text())
    peaked = bool(i < t.size - 3 and rise[-1] < rise[i])
    return {"H_over_d": H_over_d, "R_over_d": R,
            "crest_over_H": crest_heights(run_dir, attrs, H_over_d * d), "R_law_over_d": law, "R_rel_err": R / law - 1.0,
            "t_max_s": float(t[i]), "peaked": peaked, "status": info["status"],
            "steps": info["steps"], "wall_s": info["wall_s"],
            "mass_balance_rel": info.get("mass_balance_rel"),
            "t": t.tolist(), "R_over_d_t": (rise / d).tolist(),
            "passes": bool(info["status"] == "completed" and peaked
                           and abs(R / law - 1.0) <= TARGET)}


def plot(out: Path, metrics: dict, variants: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    d = metrics["depth"]
    for n, v in enumerate(variants):
        for j, hd in enumerate(metrics["heights"]):
            m = metrics[v][f"{hd:g}"]
            a1.plot(np.asarray(m["t"]) * math.sqrt(G / d), m["R_over_d_t"], color=f"C{j}",
                    ls=("-", "--", ":")[n % 3], lw=1, label=f"{v}, H/d = {hd:g}")
            a1.axhline(m["R_law_over_d"], color=f"C{j}", lw=0.5)
        a2.plot(metrics["heights"], [metrics[v][f"{hd:g}"]["R_over_d"] for hd in metrics["heights"]],
                "os^"[n % 3], label=v)
    hh = np.linspace(0.005, 0.035, 50)
    law = np.array([runup_law(h, metrics["slope_cot"]) for h in hh])
    a2.plot(hh, law, "k-", lw=1, label="Synolakis (1987): 2.831 sqrt(cot b) (H/d)^1.25")
    a2.fill_between(hh, (1 - TARGET) * law, (1 + TARGET) * law, color="0.9")
    a2.axvline(breaking_limit(metrics["slope_cot"]), color="k", ls=":", lw=0.8, label="breaking limit")
    a1.set_xlabel("t sqrt(g/d)")
    a1.set_ylabel("R / d (shoreline rise)")
    a1.set_title("shoreline on the beach (thin lines: the law's maximum)")
    a1.legend(fontsize=7)
    a2.set_xscale("log")
    a2.set_yscale("log")
    a2.set_xlabel("H / d")
    a2.set_ylabel("maximum run-up R / d")
    a2.set_title(f"1:{metrics['slope_cot']:g} beach ({metrics['beach']}), d/dx = "
                 f"{metrics['resolution']}")
    a2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "runup.png", dpi=110)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/validation/runup")
    ap.add_argument("--depth", type=float, default=0.2, help="still-water depth d (m)")
    ap.add_argument("--heights", type=float, nargs="+", default=list(HEIGHTS), help="H / d")
    ap.add_argument("--resolution", type=int, default=20, help="d / dx")
    ap.add_argument("--terraced", action="store_true",
                    help="the beach as the terraced heightfield of a DEM (the city's ground)")
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS), default=None)
    ap.add_argument("--threads", type=int, default=1, help="threads per solver run")
    ap.add_argument("--jobs", type=int, default=1, help="solver runs at once")
    ap.add_argument("--extra", default="", help="more solver options for every variant (studies)")
    ap.add_argument("--end-time", type=float, default=None,
                    help="simulated time (s; default: past the maximum run-up, end_time())")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    _logging(out / "validate_runup.log")
    d = a.depth
    limit = breaking_limit(SLOPE_COT)
    for hd in a.heights:
        if not 0 < hd < limit:
            ap.error(f"--heights {hd:g}: the run-up law holds for non-breaking waves, "
                     f"0 < H/d < {limit:.4f} on a 1:{SLOPE_COT:g} beach")
    arrays, attrs = cases.beach_flume_2d(depth=d, dx=d / a.resolution, slope_cot=SLOPE_COT,
                                         terraced=a.terraced)
    part = out / "beach_flume.nc"
    write_particle_file(part, arrays, attrs)
    variants = a.variant or ["default"]
    gauges = out / "gauges.csv"
    gauges.write_text("name,quantity,x,y,z\n" + "".join(
        f"{n},height,{x:.9g},0,0\n" for n, x in gauge_positions(attrs).items()))
    jobs = []
    for v in variants:
        for hd in a.heights:
            H = hd * d
            spec = cases.flume_open_boundaries(
                attrs, {"type": "solitary", "height": H, "still_level": d}, outflow=False)
            rd = out / v / f"H{hd:g}"
            rd.mkdir(parents=True, exist_ok=True)
            (rd / "open_boundaries.json").write_text(json.dumps(spec, indent=1))
            t_end = a.end_time if a.end_time else end_time(d, H, attrs)
            args = ["--open-boundaries", str(rd / "open_boundaries.json"), "--no-vtk",
                    "--probes", str(gauges), "--probe-interval", repr(0.05 * math.sqrt(d / G)),
                    "--frame-interval", repr(math.sqrt(d / G) / FRAMES_PER_DEPTH_TIME),
                    *VARIANTS[v], *a.extra.split()]
            jobs.append((v, hd, rd, t_end, args))
    log.info("%d runs on a 1:%g beach, d = %g m, d/dx = %d (%d particles), %d at once",
             len(jobs), SLOPE_COT, d, a.resolution, arrays["x"].size, a.jobs)
    with ThreadPoolExecutor(max_workers=max(a.jobs, 1)) as pool:
        list(pool.map(lambda j: run_cli(part, j[2], j[3], j[4], a.threads, allow_failure=True),
                      jobs))
    metrics = {"depth": d, "resolution": a.resolution, "slope_cot": SLOPE_COT,
               "beach": attrs["beach"], "heights": list(a.heights), "extra": a.extra,
               "breaking_limit_H_over_d": limit,
               "targets": {"R_rel_err": TARGET, "law": "Synolakis (1987): R/d = 2.831 sqrt(cot beta) (H/d)^(5/4)"}}
    for v, hd, rd, _, _ in jobs:
        m = evaluate(rd, attrs, hd)
        metrics.setdefault(v, {})[f"{hd:g}"] = m
        log.info("%s H/d = %g: R/d = %.4f (law %.4f, %+.1f %%) at %.2f s, peaked %s, passes %s",
                 v, hd, m["R_over_d"], m["R_law_over_d"], 100 * m["R_rel_err"], m["t_max_s"],
                 m["peaked"], m["passes"])
    for v in variants:
        metrics[v]["all_pass"] = all(metrics[v][f"{hd:g}"]["passes"] for hd in a.heights)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    plot(out, metrics, variants)
    return 0


if __name__ == "__main__":
    sys.exit(main())
