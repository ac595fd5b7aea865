"""ESRI Shapefile footprints, read through GDAL (pyogrio) like every OGR source (:mod:`.ogr`).

GDAL assembles the rings as the format defines them (clockwise exteriors, counter-clockwise holes of
the exterior that contains them; several exteriors make a multi-part building), takes the CRS from
the ``.prj`` (else the source's ``crs``) and the text encoding from the ``.cpg``. What GDAL does not
check is checked here first: the ``.shx`` and ``.dbf`` beside the ``.shp``, and a ``.shp`` or ``.dbf``
shorter than its header says (a truncated copy, which GDAL reads as null shapes or fewer records).
Attributes: see ``fields`` (:data:`._base.FIELD_CANDIDATES`).
"""

from __future__ import annotations

import struct

from ccd.errors import CCDError

from . import register_reader
from .ogr import read_ogr

_TRUNCATED_FIX = "the file is truncated or corrupt; re-export it"


def _check_complete(path) -> None:
    """The ``.shp`` and ``.dbf`` at least as long as their headers say (ESRI Shapefile Technical
    Description, 1998: file length in 16-bit words at byte 24, big-endian; dBASE III: record count
    at byte 4, header and record lengths at bytes 8 and 10, little-endian)."""
    for side in (".shx", ".dbf"):
        if not path.with_suffix(side).exists():
            raise CCDError(path, f"cannot open the shapefile: its {side} is missing",
                           fix=f"copy the {side} beside the .shp (a shapefile is several files)")
    with open(path, "rb") as f:
        data = f.read(100)
    if len(data) < 100 or struct.unpack(">i", data[:4])[0] != 9994:
        raise CCDError(path, "cannot open the shapefile: no shapefile header",
                       fix=f"{_TRUNCATED_FIX}, or it is not a shapefile")
    want = 2 * struct.unpack(">i", data[24:28])[0]
    have = path.stat().st_size
    if have < want:
        raise CCDError(path, f"cannot read it: {have} bytes of the {want} its header gives",
                       fix=_TRUNCATED_FIX)
    dbf = path.with_suffix(".dbf")
    with open(dbf, "rb") as f:
        head = f.read(32)
    if len(head) < 12:
        raise CCDError(path, f"cannot read its .dbf: {len(head)} bytes, shorter than a header",
                       fix=_TRUNCATED_FIX)
    n, header_len, record_len = struct.unpack("<iHH", head[4:12])
    want = header_len + n * record_len
    have = dbf.stat().st_size
    if have < want:
        raise CCDError(path, f"cannot read its .dbf: {have} bytes of the {want} its header gives "
                             f"({n} records)", fix=_TRUNCATED_FIX)


@register_reader("shapefile", extensions=(".shp",),
                 sidecars=(".shx", ".dbf", ".prj", ".cpg", ".sbn", ".sbx", ".qix", ".shp.xml",
                           ".provenance.json", ".qmd", ".gpkg"))  # .gpkg: the CCD copy of the layer
def read_shapefile(path, *, crs=None, fields=None):
    """Read the polygon records of a shapefile; null shapes are rejected (logged)."""
    _check_complete(path)
    return read_ogr(path, crs=crs, fields=fields, record_word="record")
