"""GSI Fundamental Geospatial Data DEM (基盤地図情報 数値標高モデル, FG-GML: DEM5A/5B/5C, DEM10A/10B).

One ``<DEM>`` per file (a download ``.zip`` holds one file per mesh; each becomes a tile):

* ``gml:Envelope`` ``lowerCorner`` / ``upperCorner`` are "lat lon" in ``fguuid:jgd2011.bl`` (EPSG:6668)
  or ``fguuid:jgd2000.bl`` (EPSG:4612). ``jgd2024.bl`` has no EPSG code in PROJ yet: give ``crs:``.
* ``gml:GridEnvelope`` ``low``/``high`` give the point counts (225 x 150 for a 5 m mesh).
* **Cell-centre convention**: the envelope is the outer edge of the cells and each value belongs to
  its cell's centre (the same convention as GSI's own viewer and the common converters, e.g.
  fgddem.py, whose GeoTIFFs put the envelope corner at the pixel corner). So the cell size is
  span / count and the first point is half a cell inside the NW corner.
* The corners are printed rounded ("35.258333333"); mesh corners are multiples of 15 arc-seconds,
  so a corner within 1e-6 deg (0.1 m) of such a multiple is snapped to it, which makes the tiles of
  adjacent meshes share one lattice exactly.
* ``gml:tupleList``: one ``種別,標高`` (type, elevation) per point. ``-9999.`` and the type
  ``データなし`` are no-data (NaN); ``海水面`` (sea surface, always -9999.) is set to ``sea_level``
  (m; None keeps it no-data); ``内水面`` (inland water, -9999. in the product) is no-data for the
  fill policy to close from the banks. Counts per type are kept in ``meta["types"]``.
* ``gml:sequenceRule order="+x-y"``: row-major from the NW corner, x fastest, rows north to south
  (any ``±x±y`` order is accepted). ``gml:startPoint "x y"`` is the grid index of the first value: the
  offset applies to the first row only, so the values fill the flat list from ``y * nx + x`` on. A list
  shorter than the grid leaves the missing tail no-data; a longer one is an error.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np

from ccd.errors import CCDError
from scripts.dem_readers.registry import DemRaster, log, register, resolve_tile_crs

FGD = "{http://fgd.gsi.go.jp/spec/2008/FGD_GMLSchema}"
GML = "{http://www.opengis.net/gml/3.2}"
SRS = {"fguuid:jgd2011.bl": "EPSG:6668", "fguuid:jgd2000.bl": "EPSG:4612"}
NODATA_TYPES = {"データなし"}
SEA_TYPES = {"海水面"}
KNOWN_TYPES = {"地表面", "表層面", "海水面", "内水面", "データなし", "その他", "海水底面"}
CREDIT = "出典：国土地理院 基盤地図情報 数値標高モデル (Source: GSI Fundamental Geospatial Data, DEM)"
_SNAP_STEP = 1.0 / 240.0  # 15 arc-seconds, a divisor of every mesh corner (30"x45" and 5'x7.5')
_SNAP_TOL = 1e-6


def _snap(v: float) -> float:
    k = round(v / _SNAP_STEP)
    return k * _SNAP_STEP if abs(v - k * _SNAP_STEP) < _SNAP_TOL else v


def _spacing(a: float, b: float, n: int) -> float:
    """(b - a) / n; for snapped corners from their integer multiples of 15", so that adjacent tiles
    of one product get bit-identical spacings (35.2541667 - 35.25 loses digits; 1 / 18000 does not)."""
    ka, kb = a / _SNAP_STEP, b / _SNAP_STEP
    if ka == round(ka) and kb == round(kb):
        return (round(kb) - round(ka)) / (240.0 * n)
    return (b - a) / n


def _decode(data: bytes) -> str:
    """The XML text with its declaration removed (ElementTree rejects multi-byte encodings like Shift_JIS)."""
    m = re.match(rb"\s*<\?xml[^>]*encoding=[\"']([A-Za-z0-9_\-]+)[\"'][^>]*\?>", data)
    enc = m.group(1).decode() if m else "utf-8"
    text = data.decode(enc)
    return re.sub(r"^\s*<\?xml[^>]*\?>", "", text, count=1)


def _text(elem, tag, where, what) -> str:
    node = elem.find(f".//{tag}")
    if node is None or node.text is None or not node.text.strip():
        raise CCDError(where, f"GSI DEM element {what} is missing or empty",
                       fix="the file is not a complete FG-GML DEM; re-download it")
    return node.text.strip()


def _numbers(text, n, where, what):
    try:
        vals = [float(t) for t in text.split()]
    except ValueError as exc:
        raise CCDError(where, f"{what} {text!r} is not {n} numbers") from exc
    if len(vals) != n:
        raise CCDError(where, f"{what} {text!r} is not {n} numbers")
    return vals


def parse_dem_element(dem, where: str, sea_level: float | None, crs) -> DemRaster:
    """One ``<DEM>`` element as a :class:`DemRaster` in lon/lat (see the module docstring)."""
    env = dem.find(f".//{GML}Envelope")
    if env is None:
        raise CCDError(where, "GSI DEM has no gml:Envelope", fix="re-download the file")
    srs = env.get("srsName", "")
    lat0, lon0 = _numbers(_text(env, f"{GML}lowerCorner", where, "gml:lowerCorner"), 2, where, "lowerCorner")
    lat1, lon1 = _numbers(_text(env, f"{GML}upperCorner", where, "gml:upperCorner"), 2, where, "upperCorner")
    lat0, lon0, lat1, lon1 = map(_snap, (lat0, lon0, lat1, lon1))
    lo = _numbers(_text(dem, f"{GML}low", where, "gml:low"), 2, where, "gml:low")
    hi = _numbers(_text(dem, f"{GML}high", where, "gml:high"), 2, where, "gml:high")
    nx, ny = int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1
    if nx <= 0 or ny <= 0 or not (lon1 > lon0 and lat1 > lat0):
        raise CCDError(where, f"the DEM is empty or inverted: {nx} x {ny} points, envelope "
                              f"lat {lat0}-{lat1}, lon {lon0}-{lon1}", record="gml:coverage")
    rule = dem.find(f".//{GML}sequenceRule")
    order = (rule.get("order") if rule is not None else None) or "+x-y"
    m = re.fullmatch(r"([+-])x([+-])y", order.strip())
    if not m:
        raise CCDError(where, f"unsupported gml:sequenceRule order {order!r}",
                       fix="only x-fastest orders (+x-y, +x+y, -x-y, -x+y) are supported")
    sp = dem.find(f".//{GML}startPoint")
    sx, sy = (int(v) for v in _numbers(sp.text, 2, where, "gml:startPoint")) if sp is not None and sp.text else (0, 0)
    tl = dem.find(f".//{GML}tupleList")
    tokens = (tl.text or "").split() if tl is not None else []
    kinds, vals = [], []
    for k, tok in enumerate(tokens):
        kind, sep, val = tok.partition(",")
        try:
            vals.append(float(val))
        except ValueError:
            raise CCDError(where, f"tuple {k + 1} {tok!r} is not 'type,elevation'",
                           record=f"gml:tupleList line {k + 1}", fix="the file is damaged; re-download it")
        kinds.append(kind)
    start = sy * nx + sx
    n = len(vals)
    if not (0 <= sx < nx and 0 <= sy < ny):
        raise CCDError(where, f"gml:startPoint {sx} {sy} lies outside the {nx} x {ny} grid")
    if start + n > nx * ny:
        raise CCDError(where, f"{n} tuples from startPoint {sx} {sy} overflow the {nx} x {ny} grid",
                       record="gml:tupleList", fix="the file is damaged; re-download it")
    v = np.asarray(vals, dtype=np.float64)
    k = np.asarray(kinds, dtype=object)
    types = {t: int(c) for t, c in zip(*np.unique(k, return_counts=True))} if n else {}
    unknown = sorted(set(types) - KNOWN_TYPES)
    if unknown:
        log.warning("%s: unknown point types %s kept with their values", where, unknown)
    v[v <= -9998.0] = np.nan
    v[np.isin(k, list(NODATA_TYPES))] = np.nan
    sea = np.isin(k, list(SEA_TYPES))
    v[sea] = np.nan if sea_level is None else float(sea_level)
    flat = np.full(nx * ny, np.nan)
    flat[start:start + n] = v
    grid = flat.reshape(ny, nx)
    if m.group(1) == "-":
        grid = grid[:, ::-1]
    if m.group(2) == "-":  # rows north to south -> flip to ascending latitude
        grid = grid[::-1]
    dlon, dlat = _spacing(lon0, lon1, nx), _spacing(lat0, lat1, ny)
    file_crs = SRS.get(srs)
    if file_crs is None and not crs:
        raise CCDError(where, f"unknown srsName {srs!r} (known: {sorted(SRS)})",
                       fix="add `crs:` to this dem source (e.g. EPSG:6668 for JGD2011 lat/lon)")
    tile_crs = resolve_tile_crs(where, file_crs, crs)
    meta = {"mesh": (dem.findtext(f"{FGD}mesh") or "").strip(),
            "product": (dem.findtext(f"{FGD}type") or "").strip(), "types": types,
            "tuples": n, "start_point": (sx, sy), "order": order, "srs": srs,
            "envelope_latlon": (lat0, lon0, lat1, lon1), "credit": CREDIT,
            "sea_points": int(sea.sum()), "sea_level": sea_level}
    return DemRaster(np.ascontiguousarray(grid), lon0 + dlon / 2, lat0 + dlat / 2, dlon, dlat,
                     tile_crs, where, meta)


def parse_gsi_xml(data: bytes, where: str, sea_level=0.0, crs=None, require=True) -> list[DemRaster]:
    """All ``<DEM>`` elements of one FG-GML document (``require``: none is an error)."""
    try:
        root = ET.fromstring(_decode(data))
    except (ET.ParseError, UnicodeDecodeError, LookupError) as exc:
        raise CCDError(where, f"not well-formed XML ({exc})", fix="the file is truncated; re-download it") from exc
    dems = list(root.iter(f"{FGD}DEM"))
    if not dems and require:
        raise CCDError(where, "no <DEM> element in the FGD namespace",
                       fix="this is not a GSI FG-GML DEM file (BldA and metadata files are not DEMs)")
    return [parse_dem_element(d, where, sea_level, crs) for d in dems]


@register("gsi_dem", extensions=(".xml",), description="GSI FG-GML DEM5A/5B/10B (.xml, or a .zip of them)")
def read_gsi_dem(path, *, crs=None, sea_level: float | None = 0.0, **_options) -> list[DemRaster]:
    """GSI FG-GML DEM (.xml, or a download .zip of them); ``sea_level`` (m) for 海水面 points."""
    path = Path(path)
    if path.suffix.lower() == ".zip":
        out = []
        with zipfile.ZipFile(path) as z:
            for name in sorted(n for n in z.namelist() if n.lower().endswith(".xml")):
                tiles = parse_gsi_xml(z.read(name), f"{path}!{name}", sea_level, crs, require=False)
                if not tiles:
                    log.info("%s!%s: no <DEM> element, skipped (metadata?)", path, name)
                out += tiles
        if not out:
            raise CCDError(path, "the zip archive holds no GSI DEM .xml", fix="use the DEM download zip")
        return out
    return parse_gsi_xml(path.read_bytes(), str(path), sea_level, crs)
