"""GeoTIFF (and anything else GDAL opens) through rasterio.

Band ``band`` (default 1); the band's nodata value and NaN are no-data. The transform must be
north-up or south-up without rotation. GDAL presents every raster pixel-is-area, so the values
belong to the pixel centres (for ``AREA_OR_POINT=Point`` files GDAL has already shifted the
transform by half a pixel). CRS: the file's, overridden by the config's ``crs``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pyproj import CRS

from ccd.errors import CCDError
from scripts.dem_readers.registry import DemRaster, register, resolve_tile_crs


@register("geotiff", extensions=(".tif", ".tiff", ".gtiff"), description="GeoTIFF (rasterio)")
def read_geotiff(path, *, crs=None, band: int = 1, **_options) -> list[DemRaster]:
    """GeoTIFF (rasterio): band ``band`` as elevation (m)."""
    import rasterio  # imported here so the other readers work without GDAL

    path = Path(path)
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as exc:
        raise CCDError(path, f"cannot open as GeoTIFF ({exc})", fix="the file is damaged or not a raster") from exc
    with src:
        if not 1 <= band <= src.count:
            raise CCDError(path, f"band {band} requested, the file has {src.count}")
        a, b, c, d, e, f = (src.transform.a, src.transform.b, src.transform.c,
                            src.transform.d, src.transform.e, src.transform.f)
        if b != 0 or d != 0:
            raise CCDError(path, f"rotated or sheared transform {tuple(src.transform)[:6]}",
                           fix="warp the raster to a north-up grid first (gdalwarp)")
        if src.transform.is_identity and src.crs is None:
            raise CCDError(path, "the raster has no georeferencing (identity transform, no CRS)",
                           fix="use a georeferenced GeoTIFF")
        values = src.read(band, masked=True).astype(np.float64).filled(np.nan)
        file_crs = CRS.from_wkt(src.crs.to_wkt()) if src.crs else None
        meta = {"band": band, "nodata_value": src.nodata, "driver": src.driver}
    tile_crs = resolve_tile_crs(path, file_crs, crs)
    ny, nx = values.shape
    x0 = c + 0.5 * a          # centre of column 0
    y0 = f + 0.5 * e          # centre of row 0
    if a < 0:
        values, x0, a = values[:, ::-1], x0 + (nx - 1) * a, -a
    if e < 0:                 # the usual north-up raster: row 0 is the north row
        values, y0, e = values[::-1], y0 + (ny - 1) * e, -e
    return [DemRaster(np.ascontiguousarray(values), x0, y0, a, e, tile_crs, str(path), meta)]
