"""PLATEAU CityGML 2.0 buildings (国土交通省 Project PLATEAU ``bldg`` tiles).

Each ``bldg:Building`` is one building; when it ``consistsOfBuildingPart``, every
``bldg:BuildingPart`` with its own geometry is a separate footprint (``src_id``
``<building gml:id>/<k>``) with its own height, because parts of one building are often of
different heights. The footprint is, by ``footprint``:

* ``auto`` (default): ``bldg:lod0FootPrint``, else the base of ``bldg:lod1Solid``, else
  ``bldg:lod0RoofEdge`` (an approximation, logged);
* ``lod0``: ``lod0FootPrint`` only; ``lod1``: the base of ``lod1Solid`` only.

The base of the LOD1 solid is the set of its faces lying at the solid's lowest height (within
:data:`BASE_TOLERANCE`). Coordinates are EPSG:6697 ``lat lon h`` (JGD2011 + JGD2011 height); the
horizontal CRS EPSG:6668 is used. Attributes: ``bldg:measuredHeight`` (m; the LOD1 solid's
vertical extent when absent, logged), ``bldg:storeysAboveGround`` (9999 = unknown),
``bldg:usage`` as ``"<code> <label>"`` from the PLATEAU Building_usage code list; a part without
an attribute inherits its building's.
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET

import numpy as np

from ccd.errors import CCDError

from . import register_reader
from ._base import FootprintBuilder, source_crs, to_float, to_storeys, xy_swapped

log = logging.getLogger(__name__)

CORE = "http://www.opengis.net/citygml/2.0"
BLDG = "http://www.opengis.net/citygml/building/2.0"
GMLS = ("http://www.opengis.net/gml", "http://www.opengis.net/gml/3.2")
BASE_TOLERANCE = 0.01  # m: faces of the LOD1 solid within this of its lowest height are its base

# PLATEAU code list Building_usage.xml (建物利用現況 / 用途).
USAGE = {
    "401": "業務施設", "402": "商業施設", "403": "宿泊施設", "404": "商業系複合施設",
    "411": "住宅", "412": "共同住宅", "413": "店舗等併用住宅", "414": "店舗等併用共同住宅",
    "415": "作業所併用住宅", "421": "官公庁施設", "422": "文教厚生施設", "431": "運輸倉庫施設",
    "441": "工場", "451": "農林漁業用施設", "452": "供給処理施設", "453": "防衛施設",
    "454": "その他", "461": "不明",
}


def _b(tag):
    return f"{{{BLDG}}}{tag}"


def _gml_children(el, tag):
    return [c for ns in GMLS for c in el.iter(f"{{{ns}}}{tag}")]


def _polygons(container, dim, swap, path, record):
    """(x, y, z) rings of every gml:Polygon under ``container``: [[exterior, holes...], ...]."""
    polys = []
    for poly in _gml_children(container, "Polygon"):
        rings = []
        for role in ("exterior", "interior"):
            for ns in GMLS:
                for holder in poly.findall(f"{{{ns}}}{role}"):
                    pls = _gml_children(holder, "posList")
                    if not pls:
                        raise CCDError(path, f"polygon {role} without posList", record=record,
                                       fix="only posList coordinates are supported")
                    pl = pls[0]
                    d = int(pl.get("srsDimension") or dim)
                    try:
                        v = np.array(pl.text.split(), dtype=np.float64)
                    except (AttributeError, ValueError) as exc:
                        raise CCDError(path, f"posList is not numeric ({exc})",
                                       record=record) from exc
                    if v.size % d:
                        raise CCDError(path, f"posList length {v.size} is not a multiple of "
                                             f"its dimension {d}", record=record)
                    v = v.reshape(-1, d)
                    xy = v[:, 1::-1] if swap else v[:, :2]
                    z = v[:, 2] if d >= 3 else np.zeros(len(v))
                    rings.append(np.column_stack([xy, z]))
        if rings:
            polys.append(rings)
    return polys


def _solid_base(polys):
    """The faces of a LOD1 solid at its lowest height, and the solid's vertical extent."""
    if not polys:
        return [], math.nan
    zs = np.concatenate([r[:, 2] for p in polys for r in p])
    zmin, zmax = float(zs.min()), float(zs.max())
    base = [p for p in polys if np.all(np.abs(p[0][:, 2] - zmin) <= BASE_TOLERANCE)]
    return base, zmax - zmin


def _text(unit, tag, parent=None):
    t = unit.findtext(_b(tag))
    if (t is None or not t.strip()) and parent is not None:
        t = parent.findtext(_b(tag))
    return t.strip() if t else None


def _units(building):
    """The building itself when it has geometry, and each of its parts that has."""
    geo = ("lod0FootPrint", "lod1Solid", "lod0RoofEdge")
    own = any(building.find(_b(g)) is not None for g in geo)
    parts = [p for cp in building.findall(_b("consistsOfBuildingPart"))
             for p in cp.findall(_b("BuildingPart"))]
    out = [(building, None)] if own or not parts else []
    out += [(p, building) for p in parts]
    return out


@register_reader("plateau", extensions=(".gml",))
def read_plateau(path, *, crs=None, footprint="auto"):
    """Read every ``bldg:Building`` (and its parts) of a PLATEAU CityGML file."""
    if footprint not in ("auto", "lod0", "lod1"):
        raise CCDError(path, f"footprint must be auto, lod0 or lod1, not {footprint!r}")
    b = FootprintBuilder(path)
    declared, dim, swap = None, 3, None
    gid_attr = [f"{{{ns}}}id" for ns in GMLS]
    try:
        context = ET.iterparse(str(path), events=("start", "end"))
        _, root = next(context)
        if root.tag != f"{{{CORE}}}CityModel":
            raise CCDError(path, f"root element is {root.tag}, not a CityGML 2.0 CityModel",
                           fix="expected a PLATEAU bldg tile (core:CityModel); name the format")
        for event, el in context:
            if event == "start":
                if declared is None and el.tag.endswith("}Envelope") and el.get("srsName"):
                    declared = el.get("srsName")
                    dim = int(el.get("srsDimension") or 3)
                continue
            if el.tag != _b("Building"):
                if el.tag == f"{{{CORE}}}cityObjectMember":
                    root.clear()
                continue
            if swap is None:
                swap = xy_swapped(source_crs(path, declared, crs))
            bid = next((el.get(a) for a in gid_attr if el.get(a)), f"Building {len(b)}")
            units = _units(el)
            if not units:
                b.reject(f"bldg:Building gml:id={bid}", bid, "no geometry")
            for k, (unit, parent) in enumerate(units):
                src_id = bid if parent is None else f"{bid}/{k + 1}"
                uid = next((unit.get(a) for a in gid_attr if unit.get(a)), src_id)
                record = (f"bldg:Building gml:id={bid}" if parent is None
                          else f"bldg:BuildingPart gml:id={uid} of {bid}")
                solid_el = unit.find(_b("lod1Solid"))
                solid = (_polygons(solid_el, dim, swap, path, record)
                         if solid_el is not None else [])
                base, extent = _solid_base(solid)
                lod0 = unit.find(_b("lod0FootPrint"))
                polys, how = [], None
                if footprint in ("auto", "lod0") and lod0 is not None:
                    polys, how = _polygons(lod0, dim, swap, path, record), "lod0FootPrint"
                if not polys and footprint in ("auto", "lod1"):
                    polys, how = base, "lod1Solid base"
                if not polys and footprint == "auto" and unit.find(_b("lod0RoofEdge")) is not None:
                    polys, how = (_polygons(unit.find(_b("lod0RoofEdge")), dim, swap, path,
                                            record), "lod0RoofEdge")
                if not polys:
                    b.reject(record, src_id, f"no footprint geometry for footprint={footprint}")
                    continue
                height = to_float(_text(unit, "measuredHeight"))
                from_extent = False
                if not (height > 0) and extent > 0:  # -9999 and missing both land here
                    height, from_extent = extent, True
                storeys = to_storeys(_text(unit, "storeysAboveGround", parent))
                usage = _text(unit, "usage", parent) or ""
                btype = f"{usage} {USAGE[usage]}" if usage in USAGE else usage
                i = b.add([[r[:, :2] for r in p] for p in polys], src_id, record,
                          height if height > 0 else math.nan, storeys, btype)
                if how == "lod0RoofEdge":
                    b.event(i, "roof_edge", "footprint approximated by lod0RoofEdge")
                if from_extent:
                    b.event(i, "height_from_lod1",
                            f"no measuredHeight: height {height:.2f} m from the lod1Solid extent")
            root.clear()
    except ET.ParseError as exc:
        raise CCDError(path, f"XML is not well formed ({exc})", record=f"line {exc.position[0]}",
                       fix="the file is truncated or corrupt") from exc
    if len(b) == 0 and not b.events:
        raise CCDError(path, "no bldg:Building in the file",
                       fix="PLATEAU building tiles are the *_bldg_*.gml files")
    return b.finish(source_crs(path, declared, crs, log))
