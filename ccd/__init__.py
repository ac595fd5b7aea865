"""Common City Data (CCD): the hub every stage reads from and writes to.

CCD stores a city in two forms (the reference study, Sec. 2.2):

* **SHAPE** layers -- vector data (building footprints with attributes) as ESRI Shapefiles written
  with pyshp, always with a ``.prj`` (WKT from pyproj) and a ``.cpg`` (UTF-8); see :mod:`ccd.shape`.
* **GRID** layers -- raster data on a structured grid (elevation, building heights, tsunami results)
  as CF-1.8 netCDF4 through xarray; see :mod:`ccd.grid`.

Conventions: SI units, a projected CRS in metres (the scenario's ``crs``), z up. The CCD knows nothing
of solvers; scripts are the only place where CCD and solvers meet.
"""

import importlib

# The names below are loaded on first use (PEP 562), so that ``from ccd.errors import CCDError``
# (the workflow's config check, parsed by every Snakemake start: twice per SLURM job) does not
# import xarray and pandas.
_EXPORTS = {
    "CCDError": "ccd.errors", "resolve_crs": "ccd.crs", "BUILDING_FIELDS": "ccd.layers",
    "GRID_LAYERS": "ccd.layers", "H_SOURCES": "ccd.layers", "BuildingLayer": "ccd.shape",
    "read_buildings": "ccd.shape", "write_buildings": "ccd.shape", "GridSpec": "ccd.grid",
    "read_grid": "ccd.grid", "write_grid": "ccd.grid", "history_line": "ccd.provenance",
    "__version__": "ccd.provenance",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'ccd' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
