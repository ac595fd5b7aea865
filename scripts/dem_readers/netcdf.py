"""netCDF (CF) grids through xarray: projected ``x``/``y`` or geographic ``lat``/``lon`` coordinates.

* The variable is ``variable`` if given, else the only 2-D data variable, else the first of
  ``elevation, z, Band1, height, dem, topo, altitude, elev`` present.
* The x axis is the coordinate with ``standard_name`` ``projection_x_coordinate`` / ``longitude``,
  ``units`` ``degrees_east``, or named ``x, lon, longitude, easting``; likewise y. Coordinates are the
  points the values belong to and must be 1-D and evenly spaced; descending axes are flipped.
* CRS: the config's ``crs``; else the ``grid_mapping`` variable's ``crs_wkt`` / ``spatial_ref`` or its
  CF attributes; else EPSG:4326 for lat/lon axes (CF's implicit datum); else an error.
* ``_FillValue`` / ``missing_value`` become NaN (xarray's masking). A CCD GRID file reads back as is.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pyproj import CRS

from ccd.errors import CCDError
from scripts.dem_readers.registry import DemRaster, log, register, resolve_tile_crs

_NAMES = ("elevation", "z", "Band1", "height", "dem", "topo", "altitude", "elev")
_X = {"names": ("x", "lon", "longitude", "easting"), "std": ("projection_x_coordinate", "longitude",
      "grid_longitude"), "units": ("degrees_east", "degree_east")}
_Y = {"names": ("y", "lat", "latitude", "northing"), "std": ("projection_y_coordinate", "latitude",
      "grid_latitude"), "units": ("degrees_north", "degree_north")}


def _axis_dim(da, ds, spec) -> str | None:
    for dim in da.dims:
        c = ds[dim] if dim in ds.variables else None
        attrs = c.attrs if c is not None else {}
        if (dim.lower() in spec["names"] or attrs.get("standard_name") in spec["std"]
                or attrs.get("units") in spec["units"]):
            return dim
    return None


def _regular(coord: np.ndarray, path, name):
    if coord.size < 1:
        raise CCDError(path, f"the DEM is empty (coordinate {name!r} has no values)")
    if coord.size == 1:
        raise CCDError(path, f"coordinate {name!r} has a single value; the grid spacing is unknown")
    d = np.diff(coord)
    step = d.mean()
    if step == 0 or np.any(np.abs(d - step) > 1e-6 * abs(step)):
        raise CCDError(path, f"coordinate {name!r} is not evenly spaced",
                       fix="regrid the DEM to a regular grid first")
    return float(step)


@register("netcdf", extensions=(".nc", ".nc4", ".cdf", ".netcdf"), description="netCDF/CF grid (xarray)")
def read_netcdf(path, *, crs=None, variable: str | None = None, **_options) -> list[DemRaster]:
    """netCDF (CF) grid: ``variable`` (or the elevation-like 2-D variable) on x/y or lat/lon."""
    import xarray as xr

    path = Path(path)
    try:
        ds = xr.open_dataset(path, mask_and_scale=True, decode_times=False)
    except Exception as exc:
        raise CCDError(path, f"cannot open as netCDF ({exc})", fix="the file is damaged or not netCDF") from exc
    with ds:
        two_d = [n for n, v in ds.data_vars.items() if v.ndim == 2]
        if variable:
            if variable not in ds.data_vars:
                raise CCDError(path, f"variable {variable!r} not found (has {sorted(ds.data_vars)})",
                               fix="fix `variable:` in the dem source")
            name = variable
        elif len(two_d) == 1:
            name = two_d[0]
        else:
            cands = [n for n in _NAMES if n in two_d]
            if not cands:
                raise CCDError(path, f"no 2-D elevation variable among {sorted(ds.data_vars)}",
                               fix="name it with `variable:` in the dem source")
            name = cands[0]
        da = ds[name]
        if da.ndim != 2:
            raise CCDError(path, f"variable {name!r} has dims {da.dims}; a DEM needs 2",
                           fix="select a 2-D variable")
        xd, yd = _axis_dim(da, ds, _X), _axis_dim(da, ds, _Y)
        if xd is None or yd is None or xd == yd:
            raise CCDError(path, f"cannot tell the x and y axes of {name!r} (dims {da.dims})",
                           fix="use CF coordinates x/y (projection_x/y_coordinate) or lon/lat")
        da = da.transpose(yd, xd)
        x = np.asarray(ds[xd].values if xd in ds.variables else np.arange(da.shape[1]), float)
        y = np.asarray(ds[yd].values if yd in ds.variables else np.arange(da.shape[0]), float)
        values = np.asarray(da.values, dtype=np.float64)
        file_crs = None
        gm = da.attrs.get("grid_mapping") or da.encoding.get("grid_mapping")
        if gm and gm in ds.variables:
            a = ds[gm].attrs
            wkt = a.get("crs_wkt") or a.get("spatial_ref")
            try:
                file_crs = CRS.from_wkt(wkt) if wkt else CRS.from_cf(a)
            except Exception as exc:
                log.warning("%s: cannot parse the grid mapping %r (%s)", path, gm, exc)
        geographic = xd.lower() in ("lon", "longitude") or ds[xd].attrs.get("units") in _X["units"] \
            if xd in ds.variables else False
        if file_crs is None and geographic:
            file_crs = CRS.from_epsg(4326)
    if values.size == 0:
        raise CCDError(path, f"the DEM is empty (variable {name!r} has shape {values.shape})")
    dx, dy = _regular(x, path, xd), _regular(y, path, yd)
    if dx < 0:
        values, x, dx = values[:, ::-1], x[::-1], -dx
    if dy < 0:
        values, y, dy = values[::-1], y[::-1], -dy
    tile_crs = resolve_tile_crs(path, file_crs, crs)
    return [DemRaster(np.ascontiguousarray(values), float(x[0]), float(y[0]), dx, dy, tile_crs,
                      str(path), {"variable": name})]
