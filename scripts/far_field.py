"""The far field: a 2D shallow-water run of the approach to the city (ANUGA), written as the water
level and velocity along the SPH inflow side (arrow CCD GRID -> far-field model -> boundary time
series -> SPH; ``tsunami.inflow.forcing: {type: far_field}``, config ``tsunami.far_field``).

Model: ANUGA (Geoscience Australia's finite-volume shallow-water model, ``pip install anuga``:
binary wheels for Linux, macOS and Windows, so it installs from a fresh clone in seconds and runs the
approach in tens of seconds on one core; GeoClaw through ``clawpack`` builds Fortran at install time
and runs from a Makefile, which a rule of the DAG should not need). Mesh: ANUGA's rectangular cross
grid of ``cell_size`` over the CCD domain extended by ``extension`` m beyond the inflow side. Bed:
the CCD elevation GRID inside the domain (its vertices bilinearly; the buildings are not in the far
field: the SPH model resolves them), and beyond the side a synthetic approach that falls linearly
from the side's elevation profile to ``offshore_depth`` below ``sea_level`` at the far end (replace
it with a real bathymetry GRID where you have one). Still water at ``sea_level`` where the bed is
below it, dry land elsewhere; Manning friction ``friction``. Forcing at the far end: the stage of an
offshore solitary wave, ``sea_level + A sech^2(k c (t - t_peak))`` with ``k = sqrt(3 A / (4 d^3))``,
``c = sqrt(g (d + A))``, ``d = offshore_depth`` (an incident-stage boundary that lets the normal
momentum out: ANUGA's ``Transmissive_n_momentum_zero_t_momentum_set_stage_boundary``); the other
sides reflect.

Output: stations every ``station_spacing`` m along the inflow side of the CCD domain (CF-1.8
timeSeries netCDF of :mod:`solvers.sph.boundary_series`): ``eta`` = stage (m) and ``u`` = the
depth-averaged velocity into the domain (momentum / depth, desingularised, 0 where the depth is
below 0.1 m), on the
SPH clock: SPH t = 0 is the far-field time ``lead`` s before the wave first wets a station (depth >
0.1 m), so the SPH run starts just before the wave arrives. A dry station (depth below 1 mm) gets a
level 1 m below the lowest ground of the side and velocity 0, so that it is dry for the SPH inflow
wherever its bed lies. A figure shows the series at the first,
middle and last station.
"""


import logging
import math
import os
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ccd.errors import CCDError

log = logging.getLogger("far_field")
G = 9.81
SIDES = ("north", "south", "east", "west")
WET_DEPTH = 0.1    # m: a station is reached by the wave when its depth exceeds this
DRY_DEPTH = 1e-3   # m: thinner is dry (level written below the ground, velocity 0)
H0 = 0.01          # m: desingularisation depth of the velocity


def bilinear(spec, z, x, y):
    """Bilinear interpolation of grid vertices ``z[ny, nx]`` at points (clamped to the grid)."""
    fx = np.clip((np.asarray(x) - spec.x0) / spec.dx, 0, spec.nx - 1 - 1e-9)
    fy = np.clip((np.asarray(y) - spec.y0) / spec.dx, 0, spec.ny - 1 - 1e-9)
    i, j = np.floor(fx).astype(int), np.floor(fy).astype(int)
    tx, ty = fx - i, fy - j
    return ((1 - tx) * (1 - ty) * z[j, i] + tx * (1 - ty) * z[j, i + 1]
            + (1 - tx) * ty * z[j + 1, i] + tx * ty * z[j + 1, i + 1])


@contextmanager
def anuga_threads(threads: int):
    """ANUGA's OpenMP kernels on ``threads`` threads for the block; the process's
    ``OMP_NUM_THREADS`` restored after it (ANUGA writes it, and every child process started later,
    ``nproc`` and the solvers' OpenMP libraries included, would inherit it)."""
    import anuga

    saved = os.environ.get("OMP_NUM_THREADS")
    try:
        anuga.set_omp_num_threads(max(int(threads), 1), verbose=False)
        yield
    finally:
        if saved is None:
            os.environ.pop("OMP_NUM_THREADS", None)
        else:
            os.environ["OMP_NUM_THREADS"] = saved


class Stations:
    """Points read from the ANUGA triangle holding each: its centroid values are the scheme's
    conserved ones (vertex values are reconstructions: on steep dry ground their stage and bed
    disagree by centimetres, which would make dry hills look wet). ``ground``: the model's bed there
    (m); :meth:`read` gives (stage (m), x momentum, y momentum (m^2/s))."""

    def __init__(self, domain, pts):
        self.tri = np.array([domain.get_triangle_containing_point(list(p)) for p in pts], np.int64)
        self.q = domain.quantities
        self.ground = np.asarray(self.q["elevation"].centroid_values[self.tri], np.float64)

    def read(self):
        q, t = self.q, self.tri
        return (np.asarray(q["stage"].centroid_values[t], np.float64),
                np.asarray(q["xmomentum"].centroid_values[t], np.float64),
                np.asarray(q["ymomentum"].centroid_values[t], np.float64))


class Approach:
    """Geometry of the far-field domain: the CCD domain ``spec`` extended beyond ``side``."""

    def __init__(self, spec, elevation, side: str, cfg: dict):
        if side not in SIDES:
            raise CCDError("config (tsunami.inflow.side)", f"{side!r} is not a side", fix=f"one of {SIDES}")
        self.spec, self.z, self.side = spec, np.asarray(elevation, np.float64), side
        self.ext = float(cfg["extension"])
        self.sea = float(cfg["sea_level"])
        self.depth = float(cfg["offshore_depth"])
        if not (self.ext > 0 and self.depth > 0):
            raise CCDError("config (tsunami.far_field)", "extension and offshore_depth must be positive")
        if not np.all(np.isfinite(self.z)):
            raise CCDError("elevation.nc", "the elevation has gaps (NaN): the far field needs a bed "
                           "everywhere", fix="fill the DEM (dem.fill) before the far field")
        x0, y0, x1, y1 = spec.bounds
        e = self.ext
        self.box = {"north": (x0, y0, x1, y1 + e), "south": (x0, y0 - e, x1, y1),
                    "east": (x0, y0, x1 + e, y1), "west": (x0 - e, y0, x1, y1)}[side]

    def beyond(self, x, y):
        """Distance (m) beyond the CCD domain's side (0 inside)."""
        x0, y0, x1, y1 = self.spec.bounds
        d = {"north": y - y1, "south": y0 - y, "east": x - x1, "west": x0 - x}[self.side]
        return np.maximum(d, 0.0)

    def bed(self, x, y):
        """Bed elevation (m): the CCD grid inside, the synthetic approach beyond the side."""
        x0, y0, x1, y1 = self.spec.bounds
        xc, yc = np.clip(x, x0, x1), np.clip(y, y0, y1)
        edge = bilinear(self.spec, self.z, xc, yc)
        f = self.beyond(x, y) / self.ext
        return (1.0 - f) * edge + f * (self.sea - self.depth)

    def stations(self, spacing: float):
        """(x, y) of stations every ``spacing`` m along the side of the CCD domain, ends included."""
        x0, y0, x1, y1 = self.spec.bounds
        if self.side in ("north", "south"):
            n = max(int(math.ceil((x1 - x0) / spacing)), 1) + 1
            xs = np.linspace(x0, x1, n)
            return xs, np.full(n, y1 if self.side == "north" else y0)
        n = max(int(math.ceil((y1 - y0) / spacing)), 1) + 1
        ys = np.linspace(y0, y1, n)
        return np.full(n, x1 if self.side == "east" else x0), ys

    @property
    def inward(self):
        return {"north": (0.0, -1.0), "south": (0.0, 1.0), "east": (-1.0, 0.0), "west": (1.0, 0.0)}[self.side]

    @property
    def offshore_tag(self):
        # ANUGA's rectangular_cross tags: left (x min), right (x max), bottom (y min), top (y max)
        return {"north": "top", "south": "bottom", "east": "right", "west": "left"}[self.side]


def offshore_stage(cfg: dict):
    """The incident stage at the far end (s -> m) and its parameters."""
    w = cfg["wave"]
    a, d, sea = float(w["amplitude"]), float(cfg["offshore_depth"]), float(cfg["sea_level"])
    if not a > 0:
        raise CCDError("config (tsunami.far_field.wave)", f"amplitude {a} must be positive")
    k = math.sqrt(3.0 * a / (4.0 * d ** 3))
    c = math.sqrt(G * (d + a))
    t_peak = float(w["t_peak"]) if w.get("t_peak") is not None else math.acosh(10.0) / (k * c)
    return (lambda t: sea + a / math.cosh(min(max(k * c * (t - t_peak), -300.0), 300.0)) ** 2), \
        {"k": k, "c": c, "t_peak": t_peak}


def run_far_field(elevation_path, out_path, figure_path, cfg: dict, side: str, crs, time_origin: str,
                  sph_end_time: float, history: str = "", work_dir=None, threads: int = 1) -> dict:
    """Run the approach on ``threads`` OpenMP threads and write the edge series (module
    docstring); returns a summary."""
    sww = Path(work_dir or Path(out_path).parent) / "far_field.sww"
    try:
        with anuga_threads(threads):
            return _run_far_field(elevation_path, out_path, figure_path, cfg, side, crs,
                                  time_origin, sph_end_time, history, work_dir)
    except BaseException:
        # ANUGA's own output of a run that did not finish (or whose wave never arrived) is
        # not a product: leave nothing half-written beside the series
        sww.unlink(missing_ok=True)
        raise


def _run_far_field(elevation_path, out_path, figure_path, cfg, side, crs, time_origin,
                   sph_end_time, history, work_dir) -> dict:
    import anuga

    from ccd.grid import read_grid
    from solvers.sph.boundary_series import BoundarySeries, write_netcdf

    ds = read_grid(elevation_path, ["elevation"])
    spec = ds.attrs["grid_spec"]
    ap = Approach(spec, ds["elevation"].values, side, cfg)
    bx0, by0, bx1, by1 = ap.box
    cs = float(cfg["cell_size"])
    m, n = max(int(round((bx1 - bx0) / cs)), 2), max(int(round((by1 - by0) / cs)), 2)
    domain = anuga.rectangular_cross_domain(m, n, len1=bx1 - bx0, len2=by1 - by0, origin=(0.0, 0.0))
    work = Path(work_dir or Path(out_path).parent)
    work.mkdir(parents=True, exist_ok=True)
    domain.set_name("far_field")
    domain.set_datadir(str(work))
    domain.set_quantity("elevation", lambda x, y: ap.bed(x + bx0, y + by0), location="vertices")
    domain.set_quantity("friction", float(cfg["friction"]))
    domain.set_quantity("stage", lambda x, y: np.maximum(ap.bed(x + bx0, y + by0), ap.sea),
                        location="vertices")
    stage_fn, wave = offshore_stage(cfg)
    reflect = anuga.Reflective_boundary(domain)
    incident = anuga.Transmissive_n_momentum_zero_t_momentum_set_stage_boundary(
        domain, function=stage_fn)
    domain.set_boundary({t: (incident if t == ap.offshore_tag else reflect)
                         for t in ("left", "right", "top", "bottom")})
    sx, sy = ap.stations(float(cfg["station_spacing"]))
    pts = np.column_stack([sx - bx0, sy - by0])
    stations = Stations(domain, pts)
    ground = stations.ground
    dry_level = float(ground.min()) - 1.0
    duration = float(cfg["duration"])
    step = float(cfg["output_interval"])
    times, eta, un = [], [], []
    nx_, ny_ = ap.inward
    t0 = time.monotonic()
    log.info("far field: ANUGA %s, %d triangles of %.3g m over %.0f x %.0f m (the CCD domain + %.0f m "
             "beyond the %s side), offshore solitary wave A = %.3g m on d = %.3g m (c = %.3g m/s, "
             "crest at the boundary at t = %.3g s), %.0f s", anuga.__version__,
             domain.number_of_elements, cs, bx1 - bx0, by1 - by0, ap.ext, side,
             float(cfg["wave"]["amplitude"]), ap.depth, wave["c"], wave["t_peak"], duration)
    last_log = t0
    for t in domain.evolve(yieldstep=step, finaltime=duration):
        st, xm, ym = stations.read()
        h = np.maximum(st - ground, 0.0)
        # desingularised velocity (Kurganov & Petrova 2007): momentum h / (h^2 + h0^2)
        u = (xm * nx_ + ym * ny_) * h / (h * h + H0 * H0)
        times.append(float(t))
        # dry: a level below the whole side's ground (a level is undefined where there is no water)
        eta.append(np.where(h > DRY_DEPTH, st, dry_level))
        # films thinner than WET_DEPTH move at 0: no particle model resolves them, and their
        # speed (momentum over a vanishing depth) would set the SPH's speed of sound
        un.append(np.where(h > WET_DEPTH, u, 0.0))
        if time.monotonic() - last_log > 10:
            log.info("far field t = %.1f / %.0f s, highest stage at the side %.3f m", t, duration,
                     float(np.max(st)))
            last_log = time.monotonic()
    wall = time.monotonic() - t0
    times, eta, un = np.array(times), np.array(eta).T, np.array(un).T
    wet = (eta - ground[:, None]) > WET_DEPTH
    if not wet.any():
        raise CCDError("config (tsunami.far_field)", f"the wave never reaches the {side} side of the "
                       f"city within {duration:g} s (highest stage there {float(eta.max()):.3f} m, "
                       f"lowest ground {float(ground.min()):.3f} m)",
                       fix="a larger wave.amplitude, a higher sea_level or a longer duration")
    first = int(np.argmax(wet.any(axis=0)))
    t_arrive = float(times[first])
    t_start = max(t_arrive - float(cfg["lead"]), 0.0)
    keep = times >= t_start - 1e-9
    t_sph = times[keep] - t_start
    if t_sph[-1] < sph_end_time:
        log.warning("the far field ends %.3g s after the SPH start, before the SPH end time %.3g s: "
                    "the last values are held -- fix: a longer tsunami.far_field.duration",
                    t_sph[-1], sph_end_time)
    series = BoundarySeries(t_sph, sx, sy, eta[:, keep], un[:, keep], source=str(out_path))
    write_netcdf(out_path, series, crs=crs, time_origin=time_origin, names=None,
                 attrs={"source": f"ANUGA {anuga.__version__} far-field run (scripts/far_field.py)",
                        "history": history, "far_field_start_s": t_start,
                        "far_field_arrival_s": t_arrive,
                        "comment": "eta: stage; u: depth-averaged velocity into the SPH domain; "
                                   "time: s after the far-field time far_field_start_s"})
    summary = {"triangles": int(domain.number_of_elements), "wall_s": wall, "arrival_s": t_arrive,
               "sph_start_s": t_start, "eta_max": float(series.eta.max()),
               "u_max": float(series.u.max()), "stations": int(sx.size)}
    log.info("far field done in %.1f s wall: the wave reaches the side at t = %.2f s; SPH t = 0 is "
             "t = %.2f s; highest level %.3f m, fastest inflow %.3f m/s; %s", wall, t_arrive,
             t_start, summary["eta_max"], summary["u_max"], out_path)
    if figure_path:
        plot(figure_path, series, ground, side)
    return summary


def plot(path, series, ground, side):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    n = series.x.size
    for k in sorted({0, n // 2, n - 1}):
        lab = f"station {k} ({series.x[k]:.0f}, {series.y[k]:.0f})"
        a1.plot(series.t, np.maximum(series.eta[k] - ground[k], 0.0), label=lab)
        a2.plot(series.t, series.u[k], label=lab)
    a1.set_ylabel("depth at the side [m]")
    a2.set_ylabel("velocity into the domain [m/s]")
    a2.set_xlabel("SPH time [s]")
    a1.set_title(f"far field (ANUGA) at the {side} side of the SPH domain")
    a1.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__" and "snakemake" in globals():
    from ccd.provenance import history_line
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    p = smk.params
    run_far_field(smk.input.elevation, smk.output.series, smk.output.figure, dict(p.cfg), p.side,
                  p.crs, p.time_origin, float(p.sph_end_time),
                  history=history_line(smk.rule, [str(smk.input.elevation)], dict(p.cfg)),
                  threads=smk.threads)
