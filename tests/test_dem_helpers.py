"""Builders of small synthetic DEM files for the DEM tests (GSI FG-GML, ESRI ASCII); no tests here."""

from __future__ import annotations

from pathlib import Path

import numpy as np

GSI_TEMPLATE = """<?xml version="1.0" encoding="{encoding}"?>
<Dataset xmlns:gml="http://www.opengis.net/gml/3.2" xmlns="http://fgd.gsi.go.jp/spec/2008/FGD_GMLSchema" gml:id="Dataset1">
<DEM gml:id="DEM001">
<type>5mメッシュ（標高）</type>
<mesh>{mesh}</mesh>
<coverage gml:id="DEM001-3">
<gml:boundedBy><gml:Envelope srsName="{srs}">
<gml:lowerCorner>{lat0} {lon0}</gml:lowerCorner>
<gml:upperCorner>{lat1} {lon1}</gml:upperCorner>
</gml:Envelope></gml:boundedBy>
<gml:gridDomain><gml:Grid dimension="2" gml:id="DEM001-4"><gml:limits><gml:GridEnvelope>
<gml:low>0 0</gml:low><gml:high>{hx} {hy}</gml:high>
</gml:GridEnvelope></gml:limits><gml:axisLabels>x y</gml:axisLabels></gml:Grid></gml:gridDomain>
<gml:rangeSet><gml:DataBlock><gml:rangeParameters><gml:QuantityList uom="DEM構成点"></gml:QuantityList></gml:rangeParameters>
<gml:tupleList>
{tuples}
</gml:tupleList>
</gml:DataBlock></gml:rangeSet>
<gml:coverageFunction><gml:GridFunction>
<gml:sequenceRule order="{order}">Linear</gml:sequenceRule>
<gml:startPoint>{sx} {sy}</gml:startPoint>
</gml:GridFunction></gml:coverageFunction>
</coverage>
</DEM>
</Dataset>
"""


def gsi_xml(tuples, nx, ny, lat0, lon0, lat1, lon1, start=(0, 0), order="+x-y",
            srs="fguuid:jgd2011.bl", encoding="UTF-8", mesh="00000000") -> bytes:
    """An FG-GML DEM document; ``tuples`` is a list of (type, value-string) pairs."""
    text = GSI_TEMPLATE.format(encoding=encoding, mesh=mesh, srs=srs, lat0=lat0, lon0=lon0, lat1=lat1,
                               lon1=lon1, hx=nx - 1, hy=ny - 1, order=order, sx=start[0], sy=start[1],
                               tuples="\n".join(f"{k},{v}" for k, v in tuples))
    return text.encode(encoding)


def gsi_from_grid(north_up: np.ndarray, lat0, lon0, lat1, lon1, **kw) -> bytes:
    """A full +x-y tuple list from an array whose row 0 is the northern row (NaN -> データなし)."""
    ny, nx = north_up.shape
    tuples = [("データなし", "-9999.") if np.isnan(v) else ("地表面", f"{v:.2f}") for v in north_up.ravel()]
    return gsi_xml(tuples, nx, ny, lat0, lon0, lat1, lon1, **kw)


def write_asc(path, north_up: np.ndarray, xll, yll, cell, nodata=-9999.0, corner=True) -> Path:
    """An ESRI ASCII grid with ``north_up`` (row 0 north; NaN -> NODATA_value)."""
    ny, nx = north_up.shape
    kx, ky = ("xllcorner", "yllcorner") if corner else ("xllcenter", "yllcenter")
    a = np.where(np.isnan(north_up), nodata, north_up)
    rows = "\n".join(" ".join(repr(float(v)) for v in r) for r in a)
    Path(path).write_text(f"ncols {nx}\nnrows {ny}\n{kx} {xll!r}\n{ky} {yll!r}\ncellsize {cell!r}\n"
                          f"NODATA_value {nodata}\n{rows}\n")
    return Path(path)
