"""ESRI ASCII grid (``.asc``, also the ``.asc`` inside a ``.zip``).

Header (keys case-insensitive): ``ncols``, ``nrows``, ``xllcorner``/``xllcenter``,
``yllcorner``/``yllcenter``, ``cellsize`` (or GDAL's ``dx``/``dy``), optional ``NODATA_value``; then
``nrows`` rows of ``ncols`` values, the first row the northern one. Values belong to cell centres:
with ``xllcorner`` the first centre is half a cell east of it.

CRS: the ``.prj`` beside the file (or beside the zip, or inside it), as WKT or the old ARC/INFO
``Projection UTM / Zone / Datum / Yshift`` form (UTM on WGS84 and geographic WGS84 are understood);
the config's ``crs`` overrides it.

Why not GDAL's AAIGrid driver (through rasterio, a dependency): it reads a value that is not
a number (``1 x``) as 0 and ignores values beyond ``nrows x ncols``, so a damaged grid becomes a
plausible DEM with no warning (GDAL 3.10 through rasterio 1.4, checked on a 2 x 2 file). This
reader stops with an error naming the file and the bad value, or the number of values found
against the header's ``nrows x ncols``.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
from pyproj import CRS

from ccd.errors import CCDError
from scripts.dem_readers.registry import DemRaster, log, register, resolve_tile_crs

_HEADER_KEYS = {"ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize",
                "dx", "dy", "nodata_value"}


def parse_prj(text: str) -> CRS | None:
    """A CRS from a ``.prj`` text (WKT, or the old ARC/INFO key-value form); None if not understood."""
    text = text.strip()
    if not text:
        return None
    try:
        return CRS.from_user_input(text)
    except Exception:
        pass
    kv = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2:
            kv[parts[0].lower()] = parts[1].upper()
    proj, datum = kv.get("projection"), kv.get("datum", kv.get("spheroid"))
    if datum not in ("WGS84", "WGS_84"):
        return None
    if proj == "UTM" and kv.get("zone", "").lstrip("-").isdigit():
        zone = int(kv["zone"])
        south = zone < 0 or float(kv.get("yshift", "0") or 0) >= 5e6
        return CRS.from_epsg((32700 if south else 32600) + abs(zone))
    if proj in ("GEOGRAPHIC",):
        return CRS.from_epsg(4326)
    return None


def parse_esri_ascii(text: str, path, crs: CRS) -> DemRaster:
    """Parse the text of an ESRI ASCII grid into a :class:`DemRaster` (see the module docstring)."""
    tokens = text.split()
    header: dict[str, str] = {}
    k = 0
    while k + 1 < len(tokens) and tokens[k].lower() in _HEADER_KEYS:
        header[tokens[k].lower()] = tokens[k + 1]
        k += 2
    if not tokens:
        raise CCDError(path, "the DEM is empty (no header, no values)", fix="re-export the grid")
    missing = [key for key in ("ncols", "nrows") if key not in header]
    if "cellsize" not in header and not ("dx" in header and "dy" in header):
        missing.append("cellsize")
    for axis in ("x", "y"):
        if f"{axis}llcorner" not in header and f"{axis}llcenter" not in header:
            missing.append(f"{axis}llcorner")
    if missing:
        raise CCDError(path, f"ESRI ASCII header lacks {missing} (found {sorted(header)})",
                       record="header", fix="the file is not an ESRI ASCII grid or its header is damaged")
    try:
        ncols, nrows = int(header["ncols"]), int(header["nrows"])
        dx = float(header.get("dx", header.get("cellsize")))
        dy = float(header.get("dy", header.get("cellsize")))
        nodata = float(header["nodata_value"]) if "nodata_value" in header else None
        xll = float(header.get("xllcenter", header.get("xllcorner")))
        yll = float(header.get("yllcenter", header.get("yllcorner")))
    except ValueError as exc:
        raise CCDError(path, f"ESRI ASCII header value is not a number ({exc})", record="header") from exc
    if ncols <= 0 or nrows <= 0:
        raise CCDError(path, f"the DEM is empty (ncols={ncols}, nrows={nrows})", record="header")
    if "xllcorner" in header:
        xll += dx / 2
    if "yllcorner" in header:
        yll += dy / 2
    body = tokens[k:]
    if len(body) != ncols * nrows:
        raise CCDError(path, f"{len(body)} values for a {nrows} x {ncols} grid (expected {ncols * nrows})",
                       record="data", fix="the file is truncated or its header is wrong")
    try:
        values = np.array(body, dtype=np.float64).reshape(nrows, ncols)
    except ValueError as exc:
        raise CCDError(path, f"a grid value is not a number ({exc})", record="data") from exc
    if nodata is not None:
        values[np.abs(values - nodata) <= 1e-6 * max(1.0, abs(nodata))] = np.nan
    return DemRaster(values[::-1].copy(), xll, yll, dx, dy, crs, str(path),
                     meta={"ncols": ncols, "nrows": nrows, "nodata_value": nodata})


@register("esri_ascii", extensions=(".asc",), description="ESRI ASCII grid (.asc, or in a .zip)")
def read_esri_ascii(path, *, crs=None, **_options) -> list[DemRaster]:
    """ESRI ASCII grid (.asc, or an .asc inside a .zip)."""
    path = Path(path)
    prj_text = None
    if path.suffix.lower() == ".zip":
        with zipfile.ZipFile(path) as z:
            names = [n for n in z.namelist() if n.lower().endswith(".asc")]
            if not names:
                raise CCDError(path, "the zip archive holds no .asc grid")
            rasters = []
            for name in names:
                prj_name = name[:-4] + ".prj"
                member_prj = z.read(prj_name).decode("utf-8", "replace") if prj_name in z.namelist() else None
                rasters.append((name, z.read(name).decode("ascii", "replace"), member_prj))
    else:
        rasters = [(None, path.read_text(encoding="ascii", errors="replace"), None)]
    beside = path.with_suffix(".prj")
    if beside.exists():
        prj_text = beside.read_text(encoding="utf-8", errors="replace")
    out = []
    for member, text, member_prj in rasters:
        where = f"{path}!{member}" if member else str(path)
        ptxt = member_prj or prj_text
        file_crs = parse_prj(ptxt) if ptxt else None
        if ptxt and file_crs is None:
            log.warning("%s: cannot interpret the .prj; the config's crs must say", where)
        tile_crs = resolve_tile_crs(where, file_crs, crs)
        out.append(parse_esri_ascii(text, where, tile_crs))
    return out
