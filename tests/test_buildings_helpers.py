"""Helpers (no tests) for the building tests: small writers of GeoJSON and shapefile footprints."""

from __future__ import annotations

import json

import shapefile  # pyshp
from pyproj import CRS

UTM56S = "EPSG:32756"
# A domain in UTM 56 S around the synthetic footprints (x 1000..1200, y 5000..5200 offsets below)
X0, Y0 = 382000.0, 6354000.0
DOMAIN = {"xmin": X0, "ymin": Y0, "xmax": X0 + 500.0, "ymax": Y0 + 500.0}


def box(x, y, w, h):
    """Counter-clockwise closed ring of a w x h rectangle at (X0 + x, Y0 + y)."""
    x, y = X0 + x, Y0 + y
    return [[x, y], [x + w, y], [x + w, y + h], [x, y + h], [x, y]]


def feature(rings_or_parts, multi=False, **props):
    geom = ({"type": "MultiPolygon", "coordinates": rings_or_parts} if multi
            else {"type": "Polygon", "coordinates": rings_or_parts})
    return {"type": "Feature", "geometry": geom, "properties": props}


def write_geojson(path, features, crs=UTM56S):
    doc = {"type": "FeatureCollection", "features": features}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": crs}}
    path.write_text(json.dumps(doc))
    return path


def write_shapefile(path, polygons, crs=UTM56S, **fields):
    """``polygons``: list of lists of rings (x, y); ``fields``: name -> list of values."""
    with shapefile.Writer(str(path), shapeType=shapefile.POLYGON) as w:
        for name, values in fields.items():
            if isinstance(values[0], str):
                w.field(name, "C", size=40)
            elif isinstance(values[0], float):
                w.field(name, "F", size=12, decimal=3)
            else:
                w.field(name, "N", size=8)
        if not fields:
            w.field("dummy", "N", size=4)
        for k, rings in enumerate(polygons):
            w.poly(rings)
            w.record(*([v[k] for v in fields.values()] if fields else [k]))
    if crs:
        path.with_suffix(".prj").write_text(CRS(crs).to_wkt("WKT1_ESRI"))
    return path
