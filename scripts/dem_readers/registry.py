"""The DEM raster every reader returns, and the registry that picks a reader by name or extension.

A reader is a function ``reader(path, *, crs=None, **options) -> list[DemRaster]`` (a file may hold
several tiles, e.g. a GSI download zip). Register one with :func:`register`; choose it in the config
with ``format: <name>``, or let the file extension choose, or give ``format: "package.module:function"``
to use a reader from outside the project without registering it.
"""

from __future__ import annotations

import importlib
import logging
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from pyproj import CRS

from ccd.crs import resolve_crs
from ccd.errors import CCDError

log = logging.getLogger("dem_readers")


@dataclass
class DemRaster:
    """Elevation samples on a regular, axis-aligned lattice of points.

    ``values[j, i]`` (float64, metres, NaN = no data) is the elevation at the point
    ``(x0 + i * dx, y0 + j * dy)`` in ``crs`` (axis order x = easting or longitude, y = northing or
    latitude). Both axes ascend: row 0 is the *southern* row, whatever the file's order. The points are
    where the values belong -- for pixel-is-area formats (ESRI ASCII, GeoTIFF, GSI) the cell centres;
    the cells' outer edge is :attr:`footprint`.
    """

    values: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float
    crs: CRS
    path: str
    meta: dict = field(default_factory=dict)

    @property
    def ny(self) -> int:
        return self.values.shape[0]

    @property
    def nx(self) -> int:
        return self.values.shape[1]

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(self.nx)

    @property
    def y(self) -> np.ndarray:
        return self.y0 + self.dy * np.arange(self.ny)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the sample points."""
        return (self.x0, self.y0, self.x0 + self.dx * (self.nx - 1), self.y0 + self.dy * (self.ny - 1))

    @property
    def footprint(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the cells around the points (half a spacing beyond them)."""
        b = self.bounds
        return (b[0] - self.dx / 2, b[1] - self.dy / 2, b[2] + self.dx / 2, b[3] + self.dy / 2)

    @property
    def geotransform(self) -> tuple[float, float, float, float, float, float]:
        """GDAL geotransform of the north-up, pixel-is-area view (row 0 north): (x_left, dx, 0, y_top, 0, -dy)."""
        xmin, _, _, ymax = self.footprint
        return (xmin, self.dx, 0.0, ymax, 0.0, -self.dy)

    def north_up(self) -> np.ndarray:
        """The values with row 0 the northern row (the order of most files and images)."""
        return self.values[::-1]


@dataclass(frozen=True)
class ReaderInfo:
    name: str
    func: Callable
    extensions: tuple[str, ...]
    description: str


_READERS: dict[str, ReaderInfo] = {}


def register(name: str, extensions=(), description: str = ""):
    """Decorator: make ``func`` the reader called ``name`` for files ending in ``extensions``."""

    def deco(func):
        exts = tuple(e.lower() if e.startswith(".") else "." + e.lower() for e in extensions)
        _READERS[name] = ReaderInfo(name, func, exts, description or (func.__doc__ or "").strip().split("\n")[0])
        return func

    return deco


def unregister(name: str) -> None:
    _READERS.pop(name, None)


def readers() -> dict[str, ReaderInfo]:
    """The registered readers by name."""
    return dict(_READERS)


def _known() -> str:
    return ", ".join(f"{r.name} ({' '.join(r.extensions) or 'by name only'})" for r in _READERS.values())


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _sniff_zip(path: Path) -> str | None:
    """The reader for a .zip archive, from the extensions of its members (first match wins)."""
    try:
        with zipfile.ZipFile(path) as z:
            members = [m for m in z.namelist() if not m.endswith("/")]
    except (zipfile.BadZipFile, OSError) as exc:
        raise CCDError(path, f"cannot open the zip archive ({exc})", fix="re-download the file") from exc
    for r in _READERS.values():
        if any(Path(m).suffix.lower() in r.extensions for m in members):
            return r.name
    return None


def reader_for(path, fmt: str | None = None) -> tuple[str, Callable]:
    """(name, function) of the reader for ``path``: by ``fmt`` if given, else by the extension."""
    path = Path(path)
    if fmt:
        if fmt in _READERS:
            return fmt, _READERS[fmt].func
        if ":" in fmt:  # a plug-in "package.module:function"
            mod, _, attr = fmt.partition(":")
            try:
                return fmt, getattr(importlib.import_module(mod), attr)
            except (ImportError, AttributeError) as exc:
                raise CCDError(path, f"cannot import the reader {fmt!r} ({exc})",
                               fix="give 'package.module:function' importable from the working directory") from exc
        raise CCDError(path, f"unknown DEM format {fmt!r}",
                       fix=f"use one of: {_known()}; or 'package.module:function'")
    ext = _suffix(path)
    if ext == ".zip" and path.exists():
        name = _sniff_zip(path)
        if name:
            return name, _READERS[name].func
        raise CCDError(path, "the zip archive holds no file of a known DEM format",
                       fix=f"known formats: {_known()}")
    for r in _READERS.values():
        if ext in r.extensions:
            return r.name, r.func
    raise CCDError(path, f"unknown DEM file format (extension {ext or 'none'!r})",
                   fix=f"name the reader with `format:` in the dem source; known: {_known()}")


def resolve_tile_crs(path, file_crs, config_crs) -> CRS:
    """The CRS of a tile: the config's ``crs`` if given (overriding the file, with a warning when they
    differ), else the file's; neither is an error naming the file."""
    if config_crs:
        crs = resolve_crs(config_crs, source=str(path))
        if file_crs is not None:
            f = resolve_crs(file_crs, source=str(path))
            same = f.equals(crs, ignore_axis_order=True) or (
                f.to_epsg() is not None and f.to_epsg() == crs.to_epsg())
            if not same:
                log.warning("%s: the file says CRS %r but the config says %r; using the config's",
                            path, f.name, crs.name)
        return crs
    if file_crs is not None:
        return resolve_crs(file_crs, source=str(path))
    raise CCDError(path, "the DEM has no CRS and the config names none",
                   fix="add `crs: EPSG:....` to this source in the dem section of the config")


def validate_raster(r: DemRaster) -> DemRaster:
    """Check what every reader must return; an empty or all-no-data tile is an error naming the file."""
    v = np.asarray(r.values)
    if v.ndim != 2 or v.size == 0:
        raise CCDError(r.path, f"the DEM is empty (values of shape {v.shape})",
                       fix="the file holds no grid; re-download or re-export it")
    if not (np.isfinite(r.dx) and np.isfinite(r.dy) and r.dx > 0 and r.dy > 0):
        raise CCDError(r.path, f"invalid grid spacing dx={r.dx}, dy={r.dy}")
    if not (np.isfinite(r.x0) and np.isfinite(r.y0)):
        raise CCDError(r.path, f"invalid grid origin ({r.x0}, {r.y0})")
    if r.crs is None:
        raise CCDError(r.path, "the DEM has no CRS and the config names none",
                       fix="add `crs: EPSG:....` to this source in the dem section of the config")
    r.crs = resolve_crs(r.crs, source=r.path)
    r.values = np.ascontiguousarray(v, dtype=np.float64)
    n_valid = int(np.isfinite(r.values).sum())
    if n_valid == 0:
        raise CCDError(r.path, f"the DEM holds no valid elevation ({v.size} points, all no-data)",
                       fix="this tile is useless: remove it from dem.sources or use the right file")
    r.meta.setdefault("valid", n_valid)
    r.meta.setdefault("nodata", int(v.size - n_valid))
    return r


def read_dem(path, format: str | None = None, crs=None, **options) -> list[DemRaster]:
    """Read the DEM tile(s) in ``path`` with the reader for ``format`` (or the extension).

    ``crs`` overrides the file's CRS; ``options`` go to the reader (``sea_level`` for GSI, ``variable``
    for netCDF, ...), which ignores those it does not know. Raises :class:`CCDError` naming the file.
    """
    path = Path(path)
    name, func = reader_for(path, format)
    if not path.exists():
        raise CCDError(path, "file does not exist", fix="fix the path in dem.sources")
    if path.stat().st_size == 0:
        raise CCDError(path, "the DEM file is empty (0 bytes)", fix="re-download or re-export it")
    try:
        rasters = func(path, crs=crs, **options)
    except CCDError:
        raise
    except Exception as exc:  # a reader's parse error becomes one that names the file and the reader
        raise CCDError(path, f"cannot read as {name} ({type(exc).__name__}: {exc})",
                       fix="check that the file is complete and in this format") from exc
    if not rasters:
        raise CCDError(path, f"the {name} reader found no DEM tile in the file")
    for r in rasters:
        r.meta.setdefault("format", name)
        validate_raster(r)
    return rasters
