"""GeoJSON footprints (RFC 7946).

A FeatureCollection, a single Feature or a bare geometry. Coordinates are lon/lat (OGC:CRS84) per
RFC 7946 unless the file carries a legacy ``crs`` member (GeoJSON 2008) or the source names a
``crs``. Polygon and MultiPolygon features are buildings; features with other or no geometry are
rejected (logged). Attributes come from ``properties`` (see ``fields``).
"""

from __future__ import annotations

import json
import logging

from ccd.errors import CCDError

from . import register_reader
from ._base import FootprintBuilder, resolve_fields, source_crs, table_attributes

log = logging.getLogger(__name__)


def _declared_crs(doc, path):
    crs = doc.get("crs") if isinstance(doc, dict) else None
    if not crs:
        return None
    try:
        if crs.get("type") == "name":
            return crs["properties"]["name"]
        if crs.get("type") == "EPSG":
            return f"EPSG:{crs['properties']['code']}"
    except (KeyError, TypeError, AttributeError):
        pass
    raise CCDError(path, f"cannot understand the crs member {json.dumps(crs)[:120]}",
                   fix='use {"type": "name", "properties": {"name": "EPSG:xxxx"}} or drop it')


@register_reader("geojson", extensions=(".geojson", ".json"))
def read_geojson(path, *, crs=None, fields=None):
    """Read the polygon features of a GeoJSON file."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except json.JSONDecodeError as exc:
        raise CCDError(path, f"not valid JSON: {exc.msg}", record=f"line {exc.lineno}, "
                       f"column {exc.colno}", fix="repair or re-export the file") from exc
    except UnicodeDecodeError as exc:
        raise CCDError(path, f"not UTF-8 text ({exc})", fix="GeoJSON must be UTF-8") from exc
    if not isinstance(doc, dict) or "type" not in doc:
        raise CCDError(path, "not a GeoJSON object (no 'type')",
                       fix="expected a FeatureCollection, Feature or geometry")
    if doc["type"] == "FeatureCollection":
        features = doc.get("features")
        if not isinstance(features, list):
            raise CCDError(path, "FeatureCollection without a 'features' list")
    elif doc["type"] == "Feature":
        features = [doc]
    else:
        features = [{"type": "Feature", "geometry": doc, "properties": {}}]
    names = sorted({k for f in features if isinstance(f, dict)
                    for k in (f.get("properties") or {})})
    cols = resolve_fields(path, names, fields)
    b = FootprintBuilder(path)
    for i, feat in enumerate(features):
        record = f"feature {i}"
        if not isinstance(feat, dict):
            raise CCDError(path, "a feature is not an object", record=record)
        props = dict(feat.get("properties") or {})
        if cols["id"] is None and feat.get("id") is not None:
            props["_feature_id"] = feat["id"]
            src_id, height, storeys, btype = table_attributes(props, {**cols, "id": "_feature_id"}, i)
        else:
            src_id, height, storeys, btype = table_attributes(props, cols, i)
        geom = feat.get("geometry")
        gtype = geom.get("type") if isinstance(geom, dict) else None
        if gtype == "Polygon":
            polys = [geom.get("coordinates")]
        elif gtype == "MultiPolygon":
            polys = geom.get("coordinates")
        else:
            b.reject(record, src_id, f"geometry {gtype or 'null'} is not a (multi)polygon")
            continue
        try:
            parts = [[[tuple(map(float, pt[:2])) for pt in ring] for ring in poly if ring]
                     for poly in polys if poly]
        except (TypeError, ValueError, IndexError) as exc:
            raise CCDError(path, f"bad coordinates ({exc})", record=record,
                           fix="each position must be [x, y] numbers") from exc
        if not parts:
            b.reject(record, src_id, "empty geometry")
            continue
        b.add(parts, src_id, record, height, storeys, btype)
    declared = _declared_crs(doc, path)
    if declared is None and not crs:
        declared = "OGC:CRS84"  # RFC 7946: WGS 84 longitude, latitude
    return b.finish(source_crs(path, declared, crs, log))
