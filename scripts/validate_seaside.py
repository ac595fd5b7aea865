"""The Seaside OSU urban tsunami benchmark, both halves nested (Park et al. 2013, Coastal Eng. 79,
9-21; NTHMP currents benchmark 4; data/seaside_osu): the 2D far field (ANUGA, as
scripts/validate_seaside_far_field.py runs it) carries the laboratory wave from x = 5 m across the
basin; its water level and depth-averaged cross-shore velocity along the line x = ``--x-inflow``
(the still-water shoreline, before the town) drive the inflow boundary of a 3D SPH model of a strip
of the town around the gauge line B (arrow: far field -> boundary time series -> SPH). Depth, cross-
shore speed and momentum flux h u^2 at B1, B4, B6 and B9 are compared with the measurements, for
the SPH model and for the far field alone.

SPH model (:func:`build_case`): a dry tank (:func:`solvers.sph.cases.tank_case` with ``bed``) over
x = 31.0 m .. 43.6 m (the basin's end wall) and y = ``--y-range`` (default -1.6 .. 0.6 m: the
street of B1-B5 and the blocks of B6-B9 with 0.5 m on each side), the ground and the buildings the
terraced heightfield of the basin raster (its mean over each dx x dx column, the buildings in it as
blocks: their sides are steps of the heightfield, as the city's ground is built from its DEM), mDBC
ghosts mirrored across the local slope; the strip's sides are walls (free-slip in the sense of the
default scheme's wall terms): the flow along the B line is mostly cross-shore, and what the walls
miss is the water that would leave or enter the strip sideways. The inflow line lies 4 dx inside
the seaward wall; the forcing there is the far field's stage and x velocity at stations every
``--station-spacing`` m (a dry station's level is set 1 m under the ground, so its buffer is dry).
SPH t = 0 is the basin time ``lead`` s before the far field first wets the line (depth > 5 mm);
the run ends at basin time ``--end-time`` (default 32 s: the first wave at all four gauges; the
measured records then show the reflections of a basin longer than the raster).

Gauges (probes): ``height`` at the gauge over the SPH ground there (the column top), and the
``velocity`` (Shepard over the kernel) one spacing above that ground; M = h u_x^2. Metrics: the
peaks over the first wave (basin time up to ``--end-time``) of h, u_x and M against the measured
peaks over the same span (relative errors), the arrival (depth first above 5 mm) and the RMS
difference of h over the wet span, for the SPH model and the far field. Writes ``metrics.json``,
``series.csv`` (SPH on the basin clock), ``seaside.png`` and the run in ``sph/``.

    python -m scripts.validate_seaside --out results/validation/seaside --dx 0.05 --threads 2
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts import validate_seaside_far_field as FF  # noqa: E402
from scripts._validation import VARIANTS, run_cli  # noqa: E402
from scripts._validation import setup_logging as _logging  # noqa: E402

G = 9.81
X_RANGE = (31.0, 43.6)       # m: from before the shoreline to the basin's end wall
FLOOR, TOP = 0.90, 1.55      # m: the tank's floor (below the strip's lowest ground) and wall tops
INFLOW_LAYERS = 4
ARRIVAL_DEPTH = FF.ARRIVAL_DEPTH
WET_LINE = 0.005             # m: the wave has reached the inflow line (level rise)
DRY_STATION = 1e-3           # m: a station thinner than this is dry for the SPH inflow
log = logging.getLogger("validate_seaside")


class RasterBed:
    """The basin raster's mean over a square of side ``size`` (m) centred at (x, y): the mean of
    the 1 cm pixels whose centres lie in the square (a summed-area table), so a column of the SPH
    lattice reads the mean of the raster over it. Elevations in m on the raster's datum (still
    water at 0.97 m)."""

    def __init__(self, size: float):
        import rasterio

        with rasterio.open(FF.DATA / "bathy_raster.tif") as r:
            z = r.read(1).astype(np.float64)
            tr = r.transform
            nod = r.nodata
        if nod is not None:
            z[z == nod] = np.nan
        z = np.where(np.isfinite(z), z, np.nanmax(z))      # no-data: solid (the basin's rim)
        self.x0, self.y_top, self.px = tr.c, tr.f, tr.a    # rows run north to south
        self.ny, self.nx = z.shape
        self.sat = np.zeros((self.ny + 1, self.nx + 1))
        self.sat[1:, 1:] = z.cumsum(0).cumsum(1)
        self.size = float(size)

    def __call__(self, x, y=None):
        x = np.asarray(x, float)
        y = np.zeros_like(x) if y is None else np.asarray(y, float)
        s2, px = 0.5 * self.size, self.px

        def first(v):   # the first pixel whose centre is at or beyond v (pixel units from the edge)
            return np.clip(np.ceil(v / px - 0.5).astype(np.int64), 0, None)

        i0 = np.minimum(first(x - s2 - self.x0), self.nx)
        i1 = np.minimum(first(x + s2 - self.x0), self.nx)
        j0 = np.minimum(first(self.y_top - (y + s2)), self.ny)
        j1 = np.minimum(first(self.y_top - (y - s2)), self.ny)
        s = self.sat
        area = np.maximum((i1 - i0) * (j1 - j0), 1)
        return (s[j1, i1] - s[j0, i1] - s[j1, i0] + s[j0, i0]) / area


def build_case(dx: float, y_range: tuple, c0: float, bed: RasterBed | None = None):
    """The dry 3D tank over the strip of the town (module docstring): (arrays, attrs, bed)."""
    from solvers.sph import cases

    bed = bed or RasterBed(dx)
    lo = (X_RANGE[0], y_range[0], FLOOR)
    hi = (X_RANGE[1], y_range[1], TOP)
    arrays, attrs = cases.tank_case(3, (lo, hi), None, dx, bed=lambda X, Y: bed(X, Y) - FLOOR,
                                    c0=c0, top_margin=0.3, case="seaside_town")
    attrs["inflow_x"] = X_RANGE[0] + INFLOW_LAYERS * dx
    attrs["still_level"] = FF.STILL
    return arrays, attrs, bed


def ground_top(bed: RasterBed, x: float, y: float, dx: float, y0: float) -> float:
    """The SPH ground at (x, y): the lattice face nearest the column's mean raster elevation (the
    column of :func:`solvers.sph.cases.tank_case`, whose lattice starts at (X_RANGE[0], ``y0``))."""
    x_c = X_RANGE[0] + (math.floor((x - X_RANGE[0]) / dx) + 0.5) * dx
    y_c = y0 + (math.floor((y - y0) / dx) + 0.5) * dx
    return FLOOR + dx * round((float(bed(x_c, y_c)) - FLOOR) / dx)


def line_stations(x: float, y_range: tuple, spacing: float) -> np.ndarray:
    """(x, y) of the far-field stations along the inflow line, both ends included."""
    n = max(int(math.ceil((y_range[1] - y_range[0]) / spacing - 1e-9)), 1)
    ys = np.linspace(y_range[0], y_range[1], n + 1)
    return np.column_stack([np.full(ys.size, x), ys])


def boundary_series(line: dict, stations: np.ndarray, lead: float):
    """(t0, series rows) of the inflow's forcing from the far field's line record: SPH t = 0 is
    ``lead`` s before the line is first wet. Returns the basin time of SPH t = 0 and the CSV rows
    ``time,x,y,eta,u`` (:mod:`solvers.sph.boundary_series`)."""
    t, ground = np.asarray(line["t"]), np.asarray(line["ground"])
    stage, u = np.asarray(line["stage"]), np.asarray(line["u"])
    depth = stage - ground
    # the wave's arrival: the level first WET_LINE above the line's initial one (the still water's
    # film, thinner than a particle, lies seaward of the shoreline)
    wet = np.flatnonzero((stage - stage[0] > WET_LINE).any(axis=1))
    if wet.size == 0:
        raise RuntimeError("the far field never wets the inflow line -- fix: a later --end-time or "
                           "an inflow line nearer the sea (--x-inflow)")
    t0 = max(float(t[wet[0]]) - lead, float(t[0]))
    keep = t >= t0 - 1e-9
    dry = depth <= DRY_STATION
    eta = np.where(dry, ground - 1.0, stage)
    uu = np.where(dry, 0.0, u)
    rows = [(float(tk - t0), float(stations[s, 0]), float(stations[s, 1]), float(eta[k, s]),
             float(uu[k, s])) for k, tk in enumerate(t) if keep[k] for s in range(stations.shape[0])]
    return t0, rows


def far_field(ff_dir: Path, stations: np.ndarray, a) -> tuple[dict, float]:
    """The far field's gauge metrics and line record (``line.npz`` + ``metrics.json`` in
    ``ff_dir``), from an earlier run with the same settings if there is one, else from a new run
    of :func:`scripts.validate_seaside_far_field.run`; and the run's wall time (s)."""
    settings = {"cell": a.cell, "friction": a.friction, "time_shift": a.time_shift,
                "end_time": a.end_time, "stations": stations.round(9).tolist()}
    saved = ff_dir / "line.npz"
    if saved.exists() and (ff_dir / "metrics.json").exists():
        with np.load(saved) as z:
            if json.loads(str(z["settings"])) == settings:
                log.info("far field: reusing %s (same settings)", saved)
                ff = json.loads((ff_dir / "metrics.json").read_text())
                ff["line"] = {k: z[k] for k in ("t", "ground", "stage", "u")}
                return ff, float(ff["wall_s"])
    ff = FF.run(SimpleNamespace(out=str(ff_dir), cell=a.cell, friction=a.friction,
                                time_shift=a.time_shift, end_time=a.end_time, output_interval=0.05,
                                threads=a.threads, line=stations))
    tmp = ff_dir / "line.tmp.npz"
    np.savez(tmp, settings=json.dumps(settings), **ff["line"])
    tmp.replace(saved)
    return ff, float(ff["wall_s"])


def write_series_csv(path: Path, rows, provenance: str) -> None:
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w") as f:
        f.write(f"# {provenance}\n# time [s of SPH time], x [m], y [m], eta [m, raster datum], "
                "u [m/s, +x]\ntime,x,y,eta,u\n")
        for r in rows:
            f.write("%.6g,%.6g,%.6g,%.6g,%.6g\n" % r)
    tmp.replace(path)


def peaks(t, h, u, t_end, M=None) -> dict:
    """Peaks of h, u_x and the momentum flux M over t <= t_end (NaN read as dry), and the arrival
    (depth first above 5 mm). ``M``: a measured series of it (the benchmark's, from the raw
    signals); default h u_x^2 of the series given."""
    t = np.asarray(t, float)
    w = t <= t_end + 1e-9
    h = np.nan_to_num(np.asarray(h, float))[w]
    u = np.nan_to_num(np.asarray(u, float))[w]
    m = h * u * u if M is None else np.nan_to_num(np.asarray(M, float))[w]
    wet = np.flatnonzero(h > ARRIVAL_DEPTH)
    return {"h": float(h.max()) if h.size else math.nan, "u": float(u.max()) if u.size else math.nan,
            "M": float(m.max()) if m.size else math.nan,
            "arrival": float(t[w][wet[0]]) if wet.size else math.nan}


def rms_depth(t_m, h_m, t_o, h_o, t_lo, t_hi) -> float:
    """RMS of model minus measured depth over the measured wet span t_lo..t_hi (m)."""
    tt = np.asarray(t_o, float)
    w = (tt >= t_lo) & (tt <= t_hi)
    if not w.any():
        return math.nan
    hm = np.interp(tt[w], np.asarray(t_m, float), np.nan_to_num(np.asarray(h_m, float)))
    return float(np.sqrt(np.mean((hm - np.nan_to_num(np.asarray(h_o, float))[w]) ** 2)))


def compare(model: dict, t_end: float) -> dict:
    """Per gauge: the model's peaks against the measured ones over the first wave."""
    out = {}
    for g in FF.GAUGES:
        obs = FF.measured(g)
        po = peaks(obs["t"], obs["h"], obs["u"], t_end, obs["M"])
        pm = peaks(model[g]["t"], model[g]["h"], model[g]["u"], t_end)
        m = {}
        for q in ("h", "u", "M"):
            m[f"peak_{q}_measured"], m[f"peak_{q}_model"] = po[q], pm[q]
            m[f"peak_{q}_rel_err"] = pm[q] / po[q] - 1.0 if po[q] > 0 else None
        m["arrival_measured_s"], m["arrival_model_s"] = po["arrival"], pm["arrival"]
        m["arrival_err_s"] = pm["arrival"] - po["arrival"]
        m["h_rms_m"] = rms_depth(model[g]["t"], model[g]["h"], obs["t"], obs["h"],
                                 po["arrival"], t_end)
        out[g] = m
    return out


def sph_gauges(run_dir: Path, t0: float) -> dict:
    from solvers.sph.output import read_csv_table

    tab = read_csv_table(run_dir / "probes.csv")
    t = np.asarray(tab["time"], float) + t0
    return {g: {"t": t, "h": np.asarray(tab[f"{g}_h"], float),
                "u": np.asarray(tab[f"{g}_u_vx"], float)} for g in FF.GAUGES}


def plot(out: Path, far: dict, sph: dict, t_start: float, t_end: float, snapshot=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = 4 if snapshot is not None else 3
    fig = plt.figure(figsize=(15, 3.0 * rows))
    gs = fig.add_gridspec(rows, len(FF.GAUGES))
    for k, g in enumerate(FF.GAUGES):
        obs = FF.measured(g)
        for j, (q, lab) in enumerate((("h", "depth h [m]"), ("u", "u_x [m/s]"),
                                      ("M", "h u_x^2 [m3/s2]"))):
            ax = fig.add_subplot(gs[j, k])
            for src, style, name in ((obs, "k-", "Park et al. 2013"), (far[g], "C0-", "ANUGA (2D)"),
                                     (sph[g], "C3-", "SPH (3D, nested)")):
                val = src[q] if q in src else np.nan_to_num(src["h"]) * np.nan_to_num(src["u"]) ** 2
                ax.plot(src["t"], val, style, lw=0.9, label=name)
            ax.set_xlim(t_start, t_end)
            if k == 0:
                ax.set_ylabel(lab)
            if j == 0:
                ax.set_title(g)
            if j == 2:
                ax.set_xlabel("basin time t [s]")
            if j == 0 and k == 0:
                ax.legend(fontsize=7)
    if snapshot is not None:
        ax = fig.add_subplot(gs[3, :])
        x, y, speed, t_snap = snapshot
        sc = ax.scatter(x, y, c=speed, s=1, cmap="viridis", vmin=0, vmax=2.5)
        pos = FF.gauge_positions()
        for g in FF.GAUGES:
            ax.plot(*pos[g], "r+")
            ax.text(pos[g][0], pos[g][1] + 0.05, g, color="r", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"SPH fluid particles at basin t = {t_snap:.2f} s, coloured by speed (m/s)")
        fig.colorbar(sc, ax=ax, fraction=0.02)
    fig.tight_layout()
    fig.savefig(out / "seaside.png", dpi=90)


def snapshot_at(run_dir: Path, t0: float, t_basin: float):
    import netCDF4

    frames = sorted((run_dir / "frames").glob("frame_*.nc"))
    if not frames:
        return None
    best, tb = None, math.inf
    for f in frames:
        with netCDF4.Dataset(f) as ds:
            tf = float(ds["time"][...]) + t0
        if abs(tf - t_basin) < tb:
            best, tb = f, abs(tf - t_basin)
    with netCDF4.Dataset(best) as ds:
        v = np.sqrt(sum(np.asarray(ds[c][:], float) ** 2 for c in ("vx", "vy", "vz")))
        return (np.asarray(ds["x"][:]), np.asarray(ds["y"][:]), v, float(ds["time"][...]) + t0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="results/validation/seaside")
    ap.add_argument("--dx", type=float, default=0.05, help="SPH particle spacing (m)")
    ap.add_argument("--y-range", type=float, nargs=2, default=(-1.6, 0.6),
                    help="the SPH strip's extent across the basin (m)")
    ap.add_argument("--x-inflow", type=float, default=None,
                    help="x of the inflow line (m; default 4 dx inside the strip's seaward wall)")
    ap.add_argument("--cell", type=float, default=0.2,
                    help="far-field mesh spacing (m; 0.2: the level and velocity along the inflow "
                         "line within 1-2 %% of 0.1 m's, in a quarter of the time)")
    ap.add_argument("--station-spacing", type=float, default=0.2, help="m along the inflow line")
    ap.add_argument("--lead", type=float, default=0.3, help="s of SPH time before the wave arrives")
    ap.add_argument("--end-time", type=float, default=32.0, help="basin time (s) the run ends at")
    ap.add_argument("--friction", type=float, default=0.01, help="far field's Manning n")
    ap.add_argument("--time-shift", type=float, default=0.0, help="delay of the far field's forcing")
    ap.add_argument("--variant", default="default", choices=sorted(VARIANTS))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--extra", default="", help="more solver options (studies)")
    ap.add_argument("--evaluate-only", action="store_true",
                    help="evaluate and plot the SPH run already in OUT/sph (no new run)")
    ap.add_argument("--far-field-only", action="store_true",
                    help="run the far field and write the boundary series, not the SPH model")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    _logging(out / "validate_seaside.log")
    y_range = tuple(a.y_range)
    pos = FF.gauge_positions()
    for g in FF.GAUGES:
        if not (y_range[0] + 2 * a.dx <= pos[g][1] <= y_range[1] - 2 * a.dx):
            ap.error(f"--y-range {y_range}: gauge {g} at y = {pos[g][1]:g} m lies outside the strip "
                     "(or within 2 dx of its side) -- fix: a wider strip")
    # the strip must fit the lattice: say so before the far field runs (minutes), not after
    for what, length in (("x", X_RANGE[1] - X_RANGE[0]), ("y", y_range[1] - y_range[0]),
                         ("z", TOP - FLOOR)):
        n = length / a.dx
        if not (a.dx > 0 and abs(n - round(n)) < 1e-6 and round(n) > 0):
            ap.error(f"--dx {a.dx:g}: the strip's {length:g} m along {what} is not a whole number "
                     f"of spacings ({n:.4g}) -- fix: a dx that divides {X_RANGE[1] - X_RANGE[0]:g}, "
                     f"{TOP - FLOOR:g} m and the --y-range width (e.g. 0.05, 0.025 m)")
    x_in = a.x_inflow if a.x_inflow is not None else X_RANGE[0] + INFLOW_LAYERS * a.dx
    stations = line_stations(x_in, y_range, a.station_spacing)

    # 1. the far field, with the stations of the inflow line (reused when its settings match)
    ff, ff_wall = far_field(out / "far_field", stations, a)
    t0, rows = boundary_series(ff["line"], stations, a.lead)
    series_path = out / "boundary_series.csv"
    write_series_csv(series_path, rows, f"ANUGA far field of the Seaside OSU basin (cell {a.cell:g} m,"
                     f" Manning {a.friction:g}) along x = {x_in:g} m; SPH t = 0 is basin t = {t0:g} s")
    line = ff["line"]
    keep = np.asarray(line["t"]) >= t0
    depth = np.asarray(line["stage"])[keep] - np.asarray(line["ground"])
    u_line = np.asarray(line["u"])[keep]
    speed_max = float(np.max(np.where(depth > DRY_STATION, np.abs(u_line), 0.0)))
    level_max = float(np.max(np.asarray(line["stage"])[keep]))
    log.info("far field: %.0f s wall; the line wets at basin t = %.2f s; SPH t = 0 at %.2f s; at the "
             "line: level up to %.3f m, |u| up to %.2f m/s", ff_wall, t0 + a.lead, t0, level_max,
             speed_max)
    metrics = {"dx": a.dx, "y_range": list(y_range), "x_inflow": x_in, "t0_basin_s": t0,
               "end_time_basin_s": a.end_time, "far_field": {"cell_m": a.cell, "wall_s": ff_wall,
                                                             "gauges": ff["gauges"]},
               "variant": a.variant, "extra": a.extra}
    if a.far_field_only:
        (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
        return 0

    # 2. the SPH model of the strip, forced by the far field
    from solvers.sph.params import c0_for
    from solvers.sph.particle_file import write_particle_file

    bed = RasterBed(a.dx)
    z_low = float(bed(np.array([X_RANGE[0] + a.dx / 2]), np.array([y_range[0] + a.dx / 2]))[0])
    c0 = c0_for(speed_max ** 2, level_max - min(z_low, FF.STILL), G)
    arrays, attrs, _ = build_case(a.dx, y_range, c0, bed)
    part = out / "seaside_town.nc"
    write_particle_file(part, arrays, attrs)
    spec = {"inflow": [{"name": "sea", "p0": [x_in, y_range[0]], "p1": [x_in, y_range[1]],
                        "normal": [1.0, 0.0], "layers": INFLOW_LAYERS,
                        "forcing": {"type": "timeseries", "file": series_path.name}}]}
    (out / "open_boundaries.json").write_text(json.dumps(spec, indent=1))
    probes = out / "gauges.csv"
    grounds = {g: ground_top(bed, pos[g][0], pos[g][1], a.dx, y_range[0]) for g in FF.GAUGES}
    probes.write_text("name,quantity,x,y,z\n" + "".join(
        f"{g}_h,height,{pos[g][0]:.6g},{pos[g][1]:.6g},{grounds[g]:.6g}\n"
        f"{g}_u,velocity,{pos[g][0]:.6g},{pos[g][1]:.6g},{grounds[g] + a.dx:.6g}\n"
        for g in FF.GAUGES))
    run_dir = out / "sph"
    t_sph = a.end_time - t0
    log.info("SPH strip: %d particles (%d boundary), dx = %g m, c0 = %.1f m/s, %.2f s of flow",
             arrays["x"].size, int((arrays["kind"] == 1).sum()), a.dx, c0, t_sph)
    solver_args = ["--open-boundaries", str(out / "open_boundaries.json"), "--no-vtk", "--probes",
                   str(probes), "--probe-interval", "0.02", "--frame-interval", "0.5",
                   *VARIANTS[a.variant], *a.extra.split()]
    rc = 0 if a.evaluate_only else run_cli(part, run_dir, t_sph, solver_args, a.threads,
                                           allow_failure=True)
    if not (run_dir / "run_info.json").exists():
        log.error("the SPH run did not start: see %s", run_dir / "run.log")
        return 1
    info = json.loads((run_dir / "run_info.json").read_text())
    sph = sph_gauges(run_dir, t0)
    ffs = _far_series(out / "far_field" / "series.csv")
    far = {g: {"t": ffs["t"], "h": ffs[f"h_{g}"], "u": ffs[f"u_{g}"]} for g in FF.GAUGES}
    from solvers.sph.output import read_csv_table

    diag = read_csv_table(run_dir / "diagnostics.csv")
    metrics["sph"] = {"status": info["status"], "steps": info["steps"], "wall_s": info["wall_s"],
                      "boundary_particles": int(arrays["x"].size),
                      "fluid_particles_max": int(np.max(np.asarray(diag["n_fluid"]))),
                      "entered": int(np.asarray(diag["entered"])[-1]),
                      "left": int(np.asarray(diag["left"])[-1]), "c0": c0,
                      "mass_balance_rel": info.get("mass_balance_rel"),
                      "ground_at_gauges_m": grounds, "gauges": compare(sph, a.end_time)}
    metrics["far_field"]["gauges_first_wave"] = compare(far, a.end_time)
    # the inflow's check: the volume the far field carries into the strip across the line (inflow
    # only) against the volume the SPH inflow created (entered), per metre of line
    width = y_range[1] - y_range[0]
    q_in = np.maximum(depth * u_line, 0.0).mean(axis=1)
    vol_far = float(np.trapezoid(q_in, np.asarray(line["t"])[keep]))
    vol_sph = metrics["sph"]["entered"] * a.dx ** 3 / width
    metrics["inflow_volume_per_width_m2"] = {"far_field": vol_far, "sph_entered": vol_sph,
                                             "rel_err": vol_sph / vol_far - 1.0}
    log.info("volume in across the line per metre: SPH %.4f m2, far field %.4f m2 (%+.1f %%)",
             vol_sph, vol_far, 100 * (vol_sph / vol_far - 1.0))
    for g in FF.GAUGES:
        s, f = metrics["sph"]["gauges"][g], metrics["far_field"]["gauges_first_wave"][g]
        log.info("%s: h %.3f (ANUGA %.3f, measured %.3f) m; u %.2f (%.2f, %.2f) m/s; M %.3f (%.3f, "
                 "%.3f) m3/s2; arrival %.2f (%.2f, %.2f) s", g, s["peak_h_model"], f["peak_h_model"],
                 s["peak_h_measured"], s["peak_u_model"], f["peak_u_model"], s["peak_u_measured"],
                 s["peak_M_model"], f["peak_M_model"], s["peak_M_measured"], s["arrival_model_s"],
                 f["arrival_model_s"], s["arrival_measured_s"])
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    tab = np.column_stack([sph[FF.GAUGES[0]]["t"]] + [sph[g][q] for q in ("h", "u")
                                                         for g in FF.GAUGES])
    np.savetxt(out / "series.csv", tab, delimiter=",", comments="", header="time," + ",".join(
        f"{q}_{g}" for q in ("h", "u") for g in FF.GAUGES))
    t_b4 = FF.measured("B4")
    snap = snapshot_at(run_dir, t0, float(t_b4["t"][np.nanargmax(np.nan_to_num(t_b4["h"]))]))
    plot(out, far, sph, t0, a.end_time, snap)
    return 0 if rc == 0 else 1


def _far_series(path: Path) -> dict:
    """The far field's gauge series (``series.csv`` of scripts/validate_seaside_far_field.py)."""
    names = path.read_text().split("\n", 1)[0].strip().split(",")
    a = np.loadtxt(path, delimiter=",", skiprows=1)
    return {("t" if n == "time" else n): a[:, k] for k, n in enumerate(names)}


if __name__ == "__main__":
    sys.exit(main())
