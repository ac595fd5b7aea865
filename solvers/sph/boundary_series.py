"""Water level and velocity along an open boundary in time: the forcing of an inflow boundary
(:mod:`solvers.sph.open_boundaries`). One reader and one writer for each layout.

Contents (SI units, z up): stations at horizontal positions ``(x, y)`` (m, the particle model's
coordinates) along the boundary, times ``t`` (s of simulated time, t = 0 the start of the SPH run),
the water level ``eta`` (m, absolute elevation of the free surface, the particle model's datum) and
the depth-averaged velocity ``u`` (m/s) normal to the boundary, positive into the domain.

Layouts:

* **CF-1.8 timeSeries netCDF** (``.nc``, the layout of :mod:`ccd.timeseries`): a station dimension
  (``station``), ``time(time)`` in ``seconds since <time origin>`` (the offset from the origin is the
  simulated time), ``x`` and ``y`` of each station (m), ``eta(station, time)`` and ``u(station,
  time)``. :func:`write_netcdf` writes it.
* **CSV** (``.csv``): a header ``time,x,y,eta,u`` (lines starting with ``#`` are comments), then one
  row per station and time in any order; a station is its ``(x, y)``, and every station must have
  the same times.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CSV_COLUMNS = ("time", "x", "y", "eta", "u")


@dataclass
class BoundarySeries:
    """``eta[station, time]`` and ``u[station, time]`` at stations ``(x, y)`` and times ``t``."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    eta: np.ndarray
    u: np.ndarray
    source: str = "series"

    def __post_init__(self):
        self.t = np.asarray(self.t, np.float64).ravel()
        self.x = np.asarray(self.x, np.float64).ravel()
        self.y = np.asarray(self.y, np.float64).ravel()
        self.eta = np.asarray(self.eta, np.float64).reshape(self.x.size, self.t.size)
        self.u = np.asarray(self.u, np.float64).reshape(self.x.size, self.t.size)
        if self.t.size < 1 or self.x.size < 1:
            raise ValueError(f"{self.source}: no times or no stations")
        if self.y.size != self.x.size:
            raise ValueError(f"{self.source}: {self.x.size} x but {self.y.size} y station coordinates")
        if np.any(np.diff(self.t) <= 0):
            i = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise ValueError(f"{self.source}: times must increase (time {i + 1}: {self.t[i + 1]:g} s "
                             f"after {self.t[i]:g} s) -- fix: sort the records by time")
        for name in ("t", "x", "y", "eta", "u"):
            a = getattr(self, name)
            if not np.all(np.isfinite(a)):
                bad = np.argwhere(~np.isfinite(a))[0]
                raise ValueError(f"{self.source}: {name} is not finite at index {tuple(int(b) for b in bad)}"
                                 " -- fix: fill the gap (the forcing must be defined at every time)")

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(eta, u) of every station at time ``t`` (s), linear in time, held at the first and last
        record outside the series."""
        tt = self.t
        if t <= tt[0] or tt.size == 1:
            return self.eta[:, 0].copy(), self.u[:, 0].copy()
        if t >= tt[-1]:
            return self.eta[:, -1].copy(), self.u[:, -1].copy()
        i = int(np.searchsorted(tt, t, side="right")) - 1
        w = (t - tt[i]) / (tt[i + 1] - tt[i])
        return ((1.0 - w) * self.eta[:, i] + w * self.eta[:, i + 1],
                (1.0 - w) * self.u[:, i] + w * self.u[:, i + 1])


def read(path) -> BoundarySeries:
    """The series of a ``.nc`` or ``.csv`` file (module docstring); errors name the file and the
    record."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{p}: boundary time series file does not exist -- fix: the path of a .nc "
                         "or .csv file (solvers/sph/boundary_series.py)")
    if p.suffix.lower() == ".csv":
        return _read_csv(p)
    if p.suffix.lower() in (".nc", ".nc4", ".cdf"):
        return _read_netcdf(p)
    raise ValueError(f"{p}: unknown boundary series format {p.suffix!r} -- fix: .nc (CF timeSeries) "
                     "or .csv (time,x,y,eta,u)")


def _read_csv(p: Path) -> BoundarySeries:
    rows = []
    with open(p, newline="") as f:
        lines = (ln for ln in f if not ln.lstrip().startswith("#") and ln.strip())
        reader = csv.reader(lines)
        try:
            header = [c.strip() for c in next(reader)]
        except StopIteration:
            raise ValueError(f"{p}: empty file -- fix: a header time,x,y,eta,u and rows") from None
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{p}: header {header} lacks {missing} -- fix: columns "
                             f"{','.join(CSV_COLUMNS)}")
        col = [header.index(c) for c in CSV_COLUMNS]
        for line_no, r in enumerate(reader, start=2):
            try:
                rows.append([float(r[c]) for c in col])
            except (ValueError, IndexError):
                raise ValueError(f"{p}: record {line_no - 1} ({','.join(r)}) is not five numbers "
                                 f"{','.join(CSV_COLUMNS)} -- fix that line") from None
    if not rows:
        raise ValueError(f"{p}: no records -- fix: rows of time,x,y,eta,u")
    a = np.array(rows)
    times = np.unique(a[:, 0])
    st, inv = np.unique(a[:, 1:3], axis=0, return_inverse=True)
    inv = inv.ravel()
    ti = np.searchsorted(times, a[:, 0])
    count = np.zeros((st.shape[0], times.size), np.int64)
    np.add.at(count, (inv, ti), 1)
    if np.any(count != 1):
        s, k = np.argwhere(count != 1)[0]
        what = "twice" if count[s, k] > 1 else "not at all"
        raise ValueError(f"{p}: station ({st[s, 0]:g}, {st[s, 1]:g}) has time {times[k]:g} s {what} "
                         "-- fix: every station needs one row at every time")
    eta = np.empty(count.shape)
    u = np.empty(count.shape)
    eta[inv, ti] = a[:, 3]
    u[inv, ti] = a[:, 4]
    return BoundarySeries(times, st[:, 0], st[:, 1], eta, u, source=str(p))


def _read_netcdf(p: Path) -> BoundarySeries:
    import xarray as xr

    from ccd.timeseries import seconds

    try:
        ds = xr.open_dataset(p, decode_times=False)
    except Exception as exc:  # noqa: BLE001 (any unreadable file: name it)
        raise ValueError(f"{p}: not a readable netCDF file ({exc})") from exc
    with ds:
        for v in ("time", "x", "y", "eta", "u"):
            if v not in ds.variables:
                raise ValueError(f"{p}: no variable {v!r} -- fix: a CF timeSeries with time, x, y, "
                                 "eta(station, time), u(station, time) (solvers/sph/boundary_series.py)")
        units = str(ds["time"].attrs.get("units", "s"))
        if not (units.startswith("seconds since") or units in ("s", "seconds")):
            raise ValueError(f"{p}: time units {units!r} -- fix: 'seconds since <reference>'")
        station = ds["eta"].dims[0] if ds["eta"].dims[1] == "time" else ds["eta"].dims[1]
        eta = ds["eta"].transpose(station, "time").values
        u = ds["u"].transpose(station, "time").values
        return BoundarySeries(seconds(ds), ds["x"].values, ds["y"].values, eta, u, source=str(p))


def write_netcdf(path, series: BoundarySeries, *, crs, time_origin: str, attrs: dict,
                 names=None) -> Path:
    """Write ``series`` as a CF-1.8 timeSeries through the project's one writer
    (:func:`ccd.timeseries.write_timeseries`, station dimension ``station``), atomically; ``attrs``
    are the provenance (source, history)."""
    from ccd.timeseries import write_timeseries

    s = series
    return write_timeseries(
        path, station="station", ids=np.arange(s.x.size), x=s.x, y=s.y, crs=crs, times=s.t,
        names=names, time_origin=time_origin, id_long_name="boundary station number",
        xy_long_name=" on the open boundary",
        variables={
            "eta": (("station", "time"), s.eta,
                    {"units": "m", "standard_name": "water_surface_height_above_reference_datum",
                     "long_name": "water level (free-surface elevation) at the open boundary"}),
            "u": (("station", "time"), s.u,
                  {"units": "m s-1", "long_name": "depth-averaged velocity normal to the boundary, "
                                                  "positive into the domain"})},
        attrs={"title": "water level and velocity along an SPH open boundary", **attrs})
