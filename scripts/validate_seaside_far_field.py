"""The far-field half of the Seaside OSU benchmark (Park et al. 2013; NTHMP currents benchmark 4):
the 2D model of ``tsunami.inflow.forcing: {type: far_field}`` (ANUGA, as scripts/far_field.py runs
it) carries the laboratory wave from x = 5 m across the basin into the 1:50 town, and its depth,
cross-shore velocity and momentum flux at the town gauges B1, B4, B6 and B9 are compared with the
measurements (data/seaside_osu, README there).

Set-up: the basin's bathymetry raster (1 cm, the buildings in it as blocks) block-averaged to
``--cell`` and sampled bilinearly on ANUGA's rectangular cross mesh of that spacing over x = 5 m ..
43.6 m (the wavemaker side cut at the forcing line, as the benchmark says), still water at 0.97 m,
Manning n = ``--friction`` (0.01, smooth concrete); at x = 5 m the given incident stage
(``ts_5m.txt``, delayed by ``--time-shift`` s, default 0: modellers report a shift of about 0.7 s
to match the offshore gauges; here the arrivals come out 0.6-1.2 s late with +0.7 s), the other
sides reflect. Metrics: at the basin gauges WG3 and WG4 (x = 18.6 m, before the town: what the far
field hands to the SPH model) the peak elevation, its time and the RMS over 10-30 s; at the town
gauges the peak depth, speed and momentum flux h u^2 against the measured peaks (relative error)
and the arrival time (depth first above 5 mm). The town's streets (0.2-0.3 m wide) need cells of
0.05 m or less in 2D; the far field is not meant to resolve them (the SPH model covers the town).
Writes ``metrics.json``, ``series.csv`` and ``seaside_far_field.png``.

    python -m scripts.validate_seaside_far_field --out results/validation/seaside_far_field
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DATA = ROOT / "data" / "seaside_osu"
STILL = 0.97          # m, still-water level on the raster's datum
GAUGES = ("B1", "B4", "B6", "B9")
WAVE_GAUGES = {"wg3": (18.618, 0.0), "wg4": (18.618, 2.86)}   # in the basin, before the town
ARRIVAL_DEPTH = 0.005
log = logging.getLogger("validate_seaside_far_field")


def read_text_rows(path: Path) -> np.ndarray:
    """Numbers of a whitespace table with CR, LF or CRLF line ends and '%' header lines."""
    text = path.read_bytes().decode("ascii", "replace").replace("\r", "\n")
    rows = [ln.split() for ln in text.split("\n") if ln.strip() and not ln.lstrip().startswith("%")
            and not ln.lstrip().startswith('"')]
    return np.array([[float(v) for v in r] for r in rows if r])


def gauge_positions() -> dict:
    text = (DATA / "Gauge_locations_near_city.csv").read_bytes().decode().replace("\r", "\n")
    out = {}
    for ln in text.split("\n")[1:]:
        p = [v.strip().strip('"') for v in ln.split(",")]
        if len(p) == 4:
            out[f"{p[1]}{p[0]}"] = (float(p[2]), float(p[3]))
    return out


def measured(name: str) -> dict:
    # the files' lines end in CR only and the header lines start with '%'
    text = (DATA / f"Location_{name}.txt").read_bytes().decode("ascii", "replace")
    text = text.replace("\r", "\n")
    nums = []
    for ln in text.split("\n"):
        s = ln.strip()
        if not s:
            continue
        if "%" in s:  # header text runs into the data on one line
            s = s.split("M(m^3/s^2)")[-1] if "M(m^3/s^2)" in s else ""
        nums += s.split()
    a = np.array([float(v) for v in nums]).reshape(-1, 4)
    return {"t": a[:, 0], "h": a[:, 1], "u": a[:, 2], "M": a[:, 3]}


def bathymetry(cell: float):
    """(x, y, z[ny, nx]) of the raster block-averaged to ``cell`` (m), rows south to north."""
    import rasterio

    with rasterio.open(DATA / "bathy_raster.tif") as r:
        z = r.read(1).astype(np.float64)
        tr = r.transform
        nod = r.nodata
    z[z == nod] = np.nan
    k = max(int(round(cell / tr.a)), 1)
    ny, nx = (z.shape[0] // k) * k, (z.shape[1] // k) * k
    zb = np.nanmean(z[:ny, :nx].reshape(ny // k, k, nx // k, k), axis=(1, 3))
    x = tr.c + tr.a * (np.arange(nx // k) * k + 0.5 * k)
    y = tr.f + tr.e * (np.arange(ny // k) * k + 0.5 * k)   # north to south
    return x, y[::-1], zb[::-1]


def depth_velocity(stage, xmom, ground):
    """(depth h, x velocity u) at stations from ANUGA's stage and x momentum: h = max(stage -
    ground, 0), u = xmom h / (h^2 + 1e-8), desingularised where the station is dry."""
    h = np.maximum(np.asarray(stage) - ground, 0.0)
    return h, np.asarray(xmom) * h / (h * h + 1e-4 ** 2)


def run(a) -> dict:
    from scripts.far_field import anuga_threads

    with anuga_threads(a.threads):
        return _run(a)


def _run(a) -> dict:
    import anuga

    from scripts.far_field import Stations, bilinear
    from ccd import GridSpec

    x, y, z = bathymetry(a.cell)
    if np.isnan(z).any():
        z = np.where(np.isnan(z), np.nanmax(z), z)
    spec = GridSpec(float(x[0]), float(y[0]), float(x[1] - x[0]), x.size, y.size)
    x0, x1 = 5.0, float(x[-1])
    y0, y1 = float(y[0]), float(y[-1])
    m, n = int(round((x1 - x0) / a.cell)), int(round((y1 - y0) / a.cell))
    dom = anuga.rectangular_cross_domain(m, n, len1=x1 - x0, len2=y1 - y0, origin=(0.0, 0.0))
    out = Path(a.out)
    dom.set_name("seaside")
    dom.set_datadir(str(out))
    dom.set_quantity("elevation", lambda px, py: bilinear(spec, z, px + x0, py + y0),
                     location="vertices")
    dom.set_quantity("friction", a.friction)
    dom.set_quantity("stage", lambda px, py: np.maximum(bilinear(spec, z, px + x0, py + y0), STILL),
                     location="vertices")
    ts = read_text_rows(DATA / "ts_5m.txt")
    stage = lambda t: STILL + float(np.interp(t - a.time_shift, ts[:, 0], ts[:, 1]))  # noqa: E731
    bin_ = anuga.Transmissive_n_momentum_zero_t_momentum_set_stage_boundary(dom, function=stage)
    br = anuga.Reflective_boundary(dom)
    dom.set_boundary({"left": bin_, "right": br, "top": br, "bottom": br})
    pos = gauge_positions()
    pts = np.array([[pos[g][0] - x0, pos[g][1] - y0] for g in GAUGES])
    town = Stations(dom, pts)
    ground = town.ground
    wpts = np.array([[wx - x0, wy - y0] for wx, wy in WAVE_GAUGES.values()])
    basin = Stations(dom, wpts)
    line_pts = getattr(a, "line", None)
    line = Stations(dom, np.asarray(line_pts, float) - [x0, y0]) if line_pts is not None else None
    lrows = []
    wrows = []
    rows = []
    t0 = time.monotonic()
    log.info("ANUGA %s: %d triangles of %.3g m, %.0f s of basin time", anuga.__version__,
             dom.number_of_elements, a.cell, a.end_time)
    for t in dom.evolve(yieldstep=a.output_interval, finaltime=a.end_time):
        st, xm, _ = town.read()
        h, u = depth_velocity(st, xm, ground)
        rows.append([float(t), *h, *u])
        wrows.append(basin.read()[0] - STILL)
        if line is not None:
            lst, lxm, _ = line.read()
            lrows.append((lst, lxm))
    wall = time.monotonic() - t0
    r = np.array(rows)
    model = {g: {"t": r[:, 0], "h": r[:, 1 + k], "u": r[:, 1 + len(GAUGES) + k]}
             for k, g in enumerate(GAUGES)}
    metrics = {"cell_m": a.cell, "triangles": int(dom.number_of_elements), "wall_s": wall,
               "time_shift_s": a.time_shift, "friction": a.friction, "gauges": {},
               "wave_gauges": {}}
    # the basin gauges before the town: what the far field must deliver to the SPH model
    wg = read_text_rows(DATA / "Wavegage.txt")
    wr = np.array(wrows)
    for k, name in enumerate(WAVE_GAUGES):
        col = 3 + int(name[-1]) - 1 + 0  # Time, Wmdisp, Wmwg, wg1.. wg4
        t_obs, e_obs = wg[:, 0], wg[:, col]
        win = (r[:, 0] >= 10.0) & (r[:, 0] <= 30.0)
        e_obs_i = np.interp(r[win, 0], t_obs, e_obs)
        peak_o, peak_m = float(e_obs_i.max()), float(wr[win, k].max())
        t_o = float(r[win, 0][np.argmax(e_obs_i)])
        t_m = float(r[win, 0][np.argmax(wr[win, k])])
        rms = float(np.sqrt(np.mean((wr[win, k] - e_obs_i) ** 2)))
        metrics["wave_gauges"][name] = {"peak_measured": peak_o, "peak_model": peak_m,
                                        "peak_rel_err": peak_m / peak_o - 1.0,
                                        "peak_time_measured_s": t_o, "peak_time_model_s": t_m,
                                        "rms_over_peak_10_30s": rms / peak_o}
        log.info("%s: peak %.4f m (measured %.4f, %+.1f %%) at %.2f s (%.2f), RMS %.1f %% of the peak",
                 name, peak_m, peak_o, 100 * (peak_m / peak_o - 1), t_m, t_o, 100 * rms / peak_o)
    for g in GAUGES:
        obs, mod = measured(g), model[g]
        mod["M"] = mod["h"] * mod["u"] ** 2
        gm = {}
        for q in ("h", "u", "M"):
            po = float(np.nanmax(obs[q]))
            pm = float(np.nanmax(mod[q]))
            gm[f"peak_{q}_measured"] = po
            gm[f"peak_{q}_model"] = pm
            gm[f"peak_{q}_rel_err"] = pm / po - 1.0 if po > 0 else None
        def arrival(t, h):
            i = np.flatnonzero(np.nan_to_num(h) > ARRIVAL_DEPTH)
            return float(t[i[0]]) if i.size else math.nan
        gm["arrival_measured_s"] = arrival(obs["t"], obs["h"])
        gm["arrival_model_s"] = arrival(mod["t"], mod["h"])
        metrics["gauges"][g] = gm
        log.info("%s: peak depth %.4f m (measured %.4f, %+.0f %%), speed %.3f m/s (%.3f, %+.0f %%), "
                 "h u^2 %.4f (%.4f, %+.0f %%), arrival %.2f s (%.2f)", g, gm["peak_h_model"],
                 gm["peak_h_measured"], 100 * gm["peak_h_rel_err"], gm["peak_u_model"],
                 gm["peak_u_measured"], 100 * gm["peak_u_rel_err"], gm["peak_M_model"],
                 gm["peak_M_measured"], 100 * gm["peak_M_rel_err"], gm["arrival_model_s"],
                 gm["arrival_measured_s"])
    if line is not None:
        # the series along the nested model's edge (scripts/validate_seaside.py): stage and the
        # depth-averaged x velocity, desingularised as at the gauges
        st_l = np.array([s_ for s_, _ in lrows])
        _, u_l = depth_velocity(st_l, np.array([m_ for _, m_ in lrows]), line.ground)
        metrics["line"] = {"t": r[:, 0], "ground": line.ground, "stage": st_l, "u": u_l}
    (out / "metrics.json").write_text(json.dumps({k: v for k, v in metrics.items() if k != "line"},
                                                 indent=1))
    np.savetxt(out / "series.csv", r, delimiter=",", header="time," + ",".join(
        [f"h_{g}" for g in GAUGES] + [f"u_{g}" for g in GAUGES]), comments="")
    plot(out, model)
    log.info("done in %.1f s wall", wall)
    return metrics


def plot(out: Path, model: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, len(GAUGES), figsize=(14, 7), sharex=True)
    for k, g in enumerate(GAUGES):
        obs, mod = measured(g), model[g]
        for j, (q, lab) in enumerate((("h", "depth [m]"), ("u", "u [m/s]"), ("M", "h u^2 [m3/s2]"))):
            ax[j, k].plot(obs["t"], obs[q], "k-", lw=0.8, label="Park et al. 2013")
            ax[j, k].plot(mod["t"], mod[q], "C0-", lw=1.0, label="ANUGA (far field)")
            ax[j, 0].set_ylabel(lab)
        ax[0, k].set_title(g)
        ax[2, k].set_xlabel("t [s]")
        ax[0, k].set_xlim(20, 40)
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "seaside_far_field.png", dpi=100)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/validation/seaside_far_field")
    ap.add_argument("--cell", type=float, default=0.1, help="mesh spacing (m)")
    ap.add_argument("--friction", type=float, default=0.01, help="Manning's n")
    ap.add_argument("--time-shift", type=float, default=0.0, help="delay of the forcing (s)")
    ap.add_argument("--end-time", type=float, default=40.0)
    ap.add_argument("--output-interval", type=float, default=0.05)
    ap.add_argument("--threads", type=int, default=1, help="ANUGA's OpenMP threads")
    a = ap.parse_args(argv)
    Path(a.out).mkdir(parents=True, exist_ok=True)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        handlers=[logging.StreamHandler(sys.stderr),
                                  logging.FileHandler(Path(a.out) / "validate.log", mode="w")])
    run(a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
