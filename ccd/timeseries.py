"""CF-1.8 ``timeSeries`` files: the one writer of the project's station time series (gauges,
building loads).

Layout (CF conventions 1.8, section 9 and appendix H.2.1, orthogonal multidimensional array):

* dimension ``<station>`` (``gauge``, ``building``) with an integer coordinate of the same name
  (a gauge's number, a building's CCD ``bid``); the station's name, when it has one, is the string
  variable ``<station>_name`` with ``cf_role = timeseries_id`` (else the integer carries it),
  written as a char array (dimension ``<station>_name_strlen``, UTF-8) rather than the netCDF-4
  ``string`` type, which CF 1.8 allows but cfchecks 4.1 refuses ("vlen types not supported") and
  classic netCDF readers cannot read; xarray reads it back as strings. String coordinates are
  avoided because CF checkers and GDAL refuse them; the integer coordinate has ``units = "1"``;
* ``x(<station>)``, ``y(<station>)``: projected coordinates in m with the ``crs`` grid mapping;
* ``time(time)``: ``seconds since <time_origin>`` (``standard_name = time``, standard calendar),
  where the origin is the date the simulation's t = 0 stands for (config ``products.time_origin``);
* data variables ``(<station>, time)`` or ``(<station>,)`` with units, ``coordinates`` and
  ``grid_mapping``; no ``_FillValue`` on coordinates (NaN fill only on float data).

xarray decodes ``time`` to datetimes on reading; :func:`seconds` gives the simulated seconds back.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

from .atomic import atomic_path
from .crs import resolve_crs
from .errors import CCDError
from .grid import grid_mapping_attrs


def time_units(origin: str) -> str:
    """``seconds since <origin>`` for an ISO 8601 date-time (UTC if no offset is given)."""
    try:
        t = _dt.datetime.fromisoformat(str(origin).replace("Z", "+00:00"))
    except ValueError:
        raise CCDError("config products.time_origin", f"{origin!r} is not an ISO 8601 date-time",
                       fix="give it as e.g. 2011-03-11T05:46:24Z") from None
    if t.tzinfo is not None:
        t = t.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return f"seconds since {t.strftime('%Y-%m-%d %H:%M:%S')}"


def write_timeseries(path, *, station: str, ids, x, y, crs, times, variables: dict,
                     attrs: dict, time_origin: str, names=None, id_long_name: str = "",
                     xy_long_name: str = "") -> Path:
    """Write one CF timeSeries file atomically (module docstring).

    ``variables``: name -> (dims, values, {"units", "long_name", ...}) with dims ``(station, "time")``
    or ``(station,)``; ``times``: simulated seconds from t = 0; ``names``: station names or None.
    """
    import xarray as xr

    ids = np.asarray(ids, np.int32)
    coords = {
        station: (station, ids, {"long_name": id_long_name or f"{station} number", "units": "1"}),
        "x": (station, np.asarray(x, np.float64),
              {"units": "m", "standard_name": "projection_x_coordinate", "axis": "X",
               "long_name": f"x of the {station}{xy_long_name}", "grid_mapping": "crs"}),
        "y": (station, np.asarray(y, np.float64),
              {"units": "m", "standard_name": "projection_y_coordinate", "axis": "Y",
               "long_name": f"y of the {station}{xy_long_name}", "grid_mapping": "crs"}),
        "time": ("time", np.asarray(times, np.float64),
                 {"standard_name": "time", "units": time_units(time_origin), "calendar": "standard",
                  "axis": "T", "long_name": "simulated time (t = 0 at the time origin)"}),
    }
    data = {"crs": ((), np.int32(0), grid_mapping_attrs(resolve_crs(crs)))}
    if names is not None:
        data[f"{station}_name"] = (station, np.array([str(n) for n in names], dtype=object),
                                   {"long_name": f"{station} name", "cf_role": "timeseries_id"})
    else:
        coords[station][2]["cf_role"] = "timeseries_id"
    for name, (dims, values, vattrs) in variables.items():
        if dims not in ((station, "time"), (station,)):
            raise ValueError(f"{name}: dims {dims} (must be ({station!r}, 'time') or ({station!r},))")
        data[name] = (dims, np.asarray(values), {**vattrs, "coordinates": "x y",
                                                 "grid_mapping": "crs"})
    ds = xr.Dataset(data, coords=coords,
                    attrs={"Conventions": "CF-1.8", "featureType": "timeSeries",
                           "time_origin": str(time_origin), **attrs})
    encoding = {k: {"_FillValue": None} for k in (station, "x", "y", "time")}
    encoding["time"]["dtype"] = "float64"
    if names is not None:
        encoding[f"{station}_name"] = {"dtype": "S1", "char_dim_name": f"{station}_name_strlen"}
    for name, (_, values, _) in variables.items():
        if np.asarray(values).dtype.kind == "f":
            encoding[name] = {"_FillValue": np.asarray(values).dtype.type(np.nan)}
    path = Path(path)
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, format="NETCDF4", encoding=encoding)
    return path


def seconds(ds) -> np.ndarray:
    """Simulated seconds since the time origin of a timeSeries dataset opened with or without
    time decoding."""
    t = ds["time"]
    if np.issubdtype(t.dtype, np.datetime64):
        utc = time_units(ds.attrs["time_origin"])[len("seconds since "):]
        origin = np.datetime64(utc.replace(" ", "T"), "ns")
        return (t.values - origin) / np.timedelta64(1, "ns") * 1e-9
    return np.asarray(t.values, np.float64)
