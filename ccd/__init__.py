"""Common City Data (CCD): the hub every stage reads from and writes to.

CCD stores a city in two forms (the reference study, Sec. 2.2):

* **SHAPE** layers -- vector data (building footprints with attributes) as ESRI Shapefiles written
  with pyshp, always with a ``.prj`` (WKT from pyproj) and a ``.cpg`` (UTF-8); see :mod:`ccd.shape`.
* **GRID** layers -- raster data on a structured grid (elevation, building heights, tsunami results)
  as CF-1.8 netCDF4 through xarray; see :mod:`ccd.grid`.

Conventions: SI units, a projected CRS in metres (the scenario's ``crs``), z up. The CCD knows nothing
of solvers; scripts are the only place where CCD and solvers meet.
"""

from ccd.errors import CCDError
from ccd.crs import resolve_crs
from ccd.layers import BUILDING_FIELDS, GRID_LAYERS, H_SOURCES
from ccd.shape import BuildingLayer, read_buildings, write_buildings
from ccd.grid import GridSpec, read_grid, write_grid
from ccd.provenance import history_line, __version__

__all__ = [
    "CCDError", "resolve_crs", "BUILDING_FIELDS", "GRID_LAYERS", "H_SOURCES", "BuildingLayer",
    "read_buildings", "write_buildings", "GridSpec", "read_grid", "write_grid", "history_line",
    "__version__",
]
