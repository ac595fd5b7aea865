"""GSI Fundamental Geospatial Data (基盤地図情報) building outlines: FG-GML ``BldA``.

Structure (FGD GML schema, namespace ``http://fgd.gsi.go.jp/spec/2008/FGD_GMLSchema``)::

    BldA/area/gml:Surface[@srsName]/gml:patches/gml:PolygonPatch/
        gml:exterior|gml:interior/gml:Ring/gml:curveMember/gml:Curve/gml:segments/
            gml:LineStringSegment/gml:posList          ("lat lon lat lon ...")

A ring may be split over several curve members and segments; consecutive pieces share their joint
point, which is dropped when they are joined. ``fguuid:jgd2011.bl`` is JGD2011 geographic
(EPSG:6668), ``fguuid:jgd2000.bl`` JGD2000 (EPSG:4612). The outlines carry no height; ``type``
(普通建物 ordinary, 堅ろう建物 robust/RC, 普通無壁舎, 堅ろう無壁舎 without walls, ...) is kept.
The file is streamed (``iterparse``), so a whole mesh of buildings stays small in memory.
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np

from ccd.errors import CCDError

from . import register_reader
from ._base import FootprintBuilder, source_crs, xy_swapped

log = logging.getLogger(__name__)

FGD = "http://fgd.gsi.go.jp/spec/2008/FGD_GMLSchema"
GML = "http://www.opengis.net/gml/3.2"
XLINK = "http://www.w3.org/1999/xlink"
SRS = {"fguuid:jgd2011.bl": "EPSG:6668", "fguuid:jgd2000.bl": "EPSG:4612"}


def _q(ns, tag):
    return f"{{{ns}}}{tag}"


def _poslist(el, path, record) -> np.ndarray:
    try:
        vals = np.array(el.text.split(), dtype=np.float64)
    except (AttributeError, ValueError) as exc:
        raise CCDError(path, f"posList is not a list of numbers ({exc})", record=record) from exc
    if vals.size % 2:
        raise CCDError(path, f"posList has an odd number ({vals.size}) of values", record=record,
                       fix="each position is 'lat lon'")
    return vals.reshape(-1, 2)


def _ring(ring_el, path, record) -> np.ndarray:
    """Join the curve members and segments of a gml:Ring into one point array (CRS axis order)."""
    pieces = []
    for member in ring_el.iter(_q(GML, "curveMember")):
        if member.get(_q(XLINK, "href")) is not None and len(member) == 0:
            raise CCDError(path, "curve given by reference (xlink:href) is not supported",
                           record=record, fix="convert the file with inline geometry")
        for pl in member.iter(_q(GML, "posList")):
            pieces.append(_poslist(pl, path, record))
    if not pieces:
        # gml:LinearRing is allowed too
        for pl in ring_el.iter(_q(GML, "posList")):
            pieces.append(_poslist(pl, path, record))
    if not pieces:
        raise CCDError(path, "ring without coordinates", record=record)
    out = [pieces[0]]
    for p in pieces[1:]:
        # Consecutive segments share their joint: keep it once (this is not a repeated vertex
        # of the data, so it is not reported as one).
        if len(p) and np.array_equal(p[0], out[-1][-1]):
            p = p[1:]
        out.append(p)
    return np.concatenate(out)


@register_reader("gsi_bld", extensions=(".xml",))
def read_gsi_bld(path, *, crs=None):
    """Read every ``BldA`` of an FG-GML file (other feature types are skipped)."""
    b = FootprintBuilder(path)
    declared = declared_srs = None
    swap = None
    n_other = 0
    try:
        context = ET.iterparse(str(path), events=("start", "end"))
        _, root = next(context)
        if root.tag != _q(FGD, "Dataset"):
            raise CCDError(path, f"root element is {root.tag}, not the FGD Dataset",
                           fix=f"expected an FG-GML file (namespace {FGD}); name the format")
        depth = 1
        for event, el in context:
            if event == "start":
                depth += 1
                continue
            depth -= 1
            if depth != 1:  # only the features, the root's children, are handled
                continue
            if el.tag == _q(FGD, "BldA"):
                gid = el.get(_q(GML, "id")) or f"BldA {len(b)}"
                record = f"BldA gml:id={gid}"
                surface = el.find(f"{_q(FGD, 'area')}/{_q(GML, 'Surface')}")
                if surface is None:
                    b.reject(record, gid, "no area/gml:Surface")
                    root.clear()
                    continue
                srs = surface.get("srsName")
                if srs is not None and srs != declared_srs:
                    if declared_srs is not None:
                        raise CCDError(path, f"srsName {srs!r} differs from the file's first "
                                             f"({declared_srs!r})", record=record,
                                       fix="split the file by CRS")
                    if srs not in SRS and not crs:
                        raise CCDError(path, f"unknown srsName {srs!r}", record=record,
                                       fix=f"known: {sorted(SRS)}; or give `crs:` for the source")
                    declared_srs, declared = srs, SRS.get(srs)
                if swap is None:
                    swap = xy_swapped(source_crs(path, declared, crs))
                parts = []
                for patch in surface.iter(_q(GML, "PolygonPatch")):
                    rings = []
                    for role in ("exterior", "interior"):
                        for holder in patch.findall(_q(GML, role)):
                            for r in holder:
                                pts = _ring(r, path, record)
                                rings.append(pts[:, ::-1] if swap else pts)
                    if rings:
                        parts.append(rings)
                btype = (el.findtext(_q(FGD, "type")) or "").strip()
                if not parts:
                    b.reject(record, gid, "surface without polygon patches")
                else:
                    b.add(parts, gid, record, type=btype)
            elif el.tag.startswith(f"{{{FGD}}}"):
                n_other += 1
            root.clear()  # stream: drop what has been read
    except ET.ParseError as exc:
        raise CCDError(path, f"XML is not well formed ({exc})",
                       record=f"line {exc.position[0]}", fix="the file is truncated or corrupt"
                       ) from exc
    if n_other:
        log.info("%s: skipped %d features that are not BldA", path, n_other)
    if len(b) == 0 and not b.events:
        raise CCDError(path, "no BldA (building outline) features in the file",
                       fix="GSI building outlines are the BldA features of FG-GML-...-BldA-*.xml")
    return b.finish(source_crs(path, declared, crs, log))
