"""GeoJSON footprints (RFC 7946), read through GDAL (pyogrio).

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
from .ogr import read_ogr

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
    """Read the polygon features of a GeoJSON file through GDAL (:mod:`.ogr`), after the checks GDAL
    does not make with a line and column: JSON syntax, UTF-8, a GeoJSON object, a crs member that
    can be understood."""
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
        features = [{"type": "Feature", "geometry": doc}]
    for i, feat in enumerate(features):
        if not isinstance(feat, dict):
            raise CCDError(path, "a feature is not an object", record=f"feature {i}")
    declared = _declared_crs(doc, path)
    # RFC 7946: WGS 84 longitude, latitude, unless a legacy crs member (GeoJSON 2008) or the config
    # says otherwise (GDAL reports EPSG:4326 for both the default and an explicit CRS84)
    if declared is None and not crs:
        declared = "OGC:CRS84"
    return read_ogr(path, crs=crs, fields=fields, declared_crs=declared,
                    feature_ids=[feat.get("id") for feat in features])
