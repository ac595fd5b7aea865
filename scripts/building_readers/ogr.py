"""Footprints from any OGR vector source through pyogrio (GDAL): GeoPackage (``.gpkg``), FlatGeobuf
(``.fgb``), GML, KML, MapInfo, ... (``format: ogr`` for extensions not registered here).

Every layer of the file is read (``layer`` of the source picks one); Polygon and MultiPolygon
features are buildings, others are rejected (logged). The CRS is the layer's, or the source's
``crs`` when the layer has none. Attributes come from the layer's fields (see ``fields``).
"""

from __future__ import annotations

import logging
import struct
import warnings

import numpy as np

from ccd.errors import CCDError

from . import register_reader
from ._base import FootprintBuilder, resolve_fields, source_crs, table_attributes

log = logging.getLogger(__name__)
_FROM_GDAL = object()  # read_ogr: the layers' CRS as GDAL reports it


def _wkb_rings(buf: bytes, path, record):
    """The rings of a (multi)polygon WKB as written, [[exterior, hole, ...], ...] of (x, y) tuples,
    for geometries GEOS refuses to build (an unclosed ring, as hand-edited GeoJSON has them): the
    cleaner closes and logs them like any other source's. ISO and EWKB type codes, Z/M dropped.
    None for a geometry of another type (rejected by the caller like any non-polygon)."""
    def parse(pos):
        order = "<" if buf[pos] == 1 else ">"
        code = struct.unpack_from(order + "I", buf, pos + 1)[0]
        pos += 5
        if code & 0x20000000:  # EWKB SRID
            pos += 4
        ndim = 2 + bool(code & 0x80000000 or (code % 10000) // 1000 in (1, 3)) \
            + bool(code & 0x40000000 or (code % 10000) // 1000 in (2, 3))
        base = (code & 0xFFFF) % 1000
        if base == 3:
            (nrings,) = struct.unpack_from(order + "I", buf, pos)
            pos += 4
            rings = []
            for _ in range(nrings):
                (npts,) = struct.unpack_from(order + "I", buf, pos)
                pos += 4
                xy = np.frombuffer(buf, dtype=order + "f8", count=npts * ndim, offset=pos)
                pos += 8 * npts * ndim
                rings.append([tuple(p) for p in xy.reshape(npts, ndim)[:, :2].tolist()])
            return [rings], pos
        if base == 6:
            (n,) = struct.unpack_from(order + "I", buf, pos)
            pos += 4
            parts = []
            for _ in range(n):
                sub, pos = parse(pos)
                parts += sub
            return parts, pos
        raise TypeError(base)

    try:
        return parse(0)[0]
    except TypeError:
        return None
    except (struct.error, ValueError, IndexError) as exc:
        raise CCDError(path, f"unreadable geometry ({exc})", record=record,
                       fix="repair or re-export the file") from exc


@register_reader("ogr", extensions=(".gpkg", ".fgb"))
def read_ogr(path, *, crs=None, fields=None, declared_crs=_FROM_GDAL, feature_ids=None,
             record_word="feature"):
    """Read the polygon features of every layer of an OGR source.

    ``declared_crs``: what the file declares, when its reader knows better than GDAL (GeoJSON: the
    crs member, or OGC:CRS84 by RFC 7946 where GDAL reports EPSG:4326; None: nothing, the source's
    ``crs`` applies); ``feature_ids``: the source ids of the features of a one-layer source when no
    id attribute is mapped (GeoJSON's feature ``id`` member); ``record_word``: what the format
    calls a feature in messages (a shapefile's "record")."""
    import pyogrio
    import shapely
    from pyogrio.raw import read

    try:
        layers = [str(name) for name, _ in pyogrio.list_layers(path)]
    except Exception as exc:
        raise CCDError(path, f"GDAL cannot open it as a vector source ({exc})",
                       fix="check the file, or name its format in the source (`format:`)") from exc
    b = FootprintBuilder(path)
    declared = None
    for layer in layers:
        try:
            with warnings.catch_warnings():  # unclosed rings: closed and logged by the cleaner
                warnings.filterwarnings("ignore", message="Non closed ring detected")
                meta, _, wkb, columns = read(path, layer=layer)
        except Exception as exc:
            raise CCDError(path, f"GDAL cannot read layer {layer!r} ({exc})",
                           fix="the file is truncated or corrupt; re-export it") from exc
        names = [str(n) for n in meta["fields"]]
        cols = resolve_fields(path, names, fields)
        layer_crs = meta.get("crs") if declared_crs is _FROM_GDAL else declared_crs
        if layer_crs:
            if declared is not None and layer_crs != declared:
                raise CCDError(path, f"layers in different CRSs ({declared}, {layer_crs})",
                               fix="reproject into one CRS, or give one layer per source")
            declared = layer_crs
        # GEOS refuses some geometries the cleaner repairs (unclosed rings): those read raw below
        geoms = shapely.from_wkb(wkb, on_invalid="ignore")
        use_ids = feature_ids is not None and cols["id"] is None
        for i, g in enumerate(geoms):
            record = f"{record_word} {i}" if len(layers) == 1 else \
                f"layer {layer!r}, {record_word} {i}"
            props = {n: columns[j][i] for j, n in enumerate(names)}
            if use_ids and feature_ids[i] is not None:
                props["_feature_id"] = feature_ids[i]
                src_id, height, storeys, btype = table_attributes(
                    props, {**cols, "id": "_feature_id"}, i)
            else:
                src_id, height, storeys, btype = table_attributes(props, cols, i)
            if g is None and wkb[i] is not None:
                rings = _wkb_rings(bytes(wkb[i]), path, record)
                if rings is None:
                    b.reject(record, src_id, "geometry is neither valid nor a (multi)polygon")
                else:
                    b.add(rings, src_id, record, height, storeys, btype)
                continue
            gtype = g.geom_type if g is not None else None
            if gtype not in ("Polygon", "MultiPolygon") or g.is_empty:
                b.reject(record, src_id, f"geometry {gtype or 'null'} is not a (multi)polygon")
                continue
            polys = [g] if gtype == "Polygon" else list(g.geoms)
            parts = [[list(map(tuple, shapely.get_coordinates(p.exterior)))] +
                     [list(map(tuple, shapely.get_coordinates(r))) for r in p.interiors]
                     for p in polys]
            b.add(parts, src_id, record, height, storeys, btype)
    return b.finish(source_crs(path, declared, crs, log))
