"""DEM readers for arrow (ii): each format is a small module that registers itself.

>>> from scripts.dem_readers import read_dem
>>> tiles = read_dem("tile.xml")                      # reader chosen by the extension
>>> tiles = read_dem("grid.zip", format="esri_ascii", crs="EPSG:32756")

Every reader returns a list of :class:`DemRaster` (float64 values, NaN for no-data, ascending x/y
point lattice, pyproj CRS). Built in: ``esri_ascii`` (.asc, .zip), ``gsi_dem`` (.xml, .zip),
``geotiff`` (.tif), ``netcdf`` (.nc). Add one with::

    from scripts.dem_readers import register, DemRaster

    @register("my_format", extensions=(".xyz",))
    def read_my_format(path, *, crs=None, **options) -> list[DemRaster]: ...

or point the config at it without registering: ``format: "mypackage.mymodule:read_my_format"``.
"""

from scripts.dem_readers.registry import (DemRaster, read_dem, reader_for, readers, register,
                                          resolve_tile_crs, unregister, validate_raster)
from scripts.dem_readers import esri_ascii, geotiff, gsi_dem, netcdf  # noqa: F401  (they register)

__all__ = ["DemRaster", "read_dem", "reader_for", "readers", "register", "unregister",
           "resolve_tile_crs", "validate_raster"]
