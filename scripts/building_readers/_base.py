"""What every footprint reader shares: the raw footprint table and small helpers.

A reader turns one file into a :class:`Footprints` table in the file's own CRS. It does no cleaning
(that is :mod:`scripts.build_buildings`' job, the same for every format); it only records what it
had to decide while parsing (a record without geometry, a height it could not use) as events, so
that the rule's log names them.

Coordinates are always stored in *x, y* order (easting/longitude first), whatever the axis order
of the source CRS: GML ``posList`` values follow the CRS axis order (``lat lon`` for JGD2011) and
are swapped by the reader (:func:`xy_swapped`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pyproj import CRS

from ccd.crs import resolve_crs
from ccd.errors import CCDError

# An event is (building index in the table, or -1 when the record was rejected while reading,
# kind, message). The message names the record; the cleaning stage adds the file and the bid.
Event = tuple[int, str, str]

# Attribute names tried (case-insensitively) when a source does not map a field explicitly.
FIELD_CANDIDATES: dict[str, tuple[str, ...]] = {
    "id": ("src_id", "id", "fid", "gml_id", "osm_id", "bid"),
    "height": ("height", "measuredheight", "measured_height", "bldg_h", "hgt"),
    "storeys": ("storeys", "stories", "storeysaboveground", "floors", "levels", "building:levels",
                "n_floors"),
    "type": ("type", "usage", "building", "use", "class"),
}


@dataclass
class Footprints:
    """Building footprints of one source file, as ragged coordinate arrays (GeoArrow layout).

    ``coords[ring_offsets[r]:ring_offsets[r+1]]`` is ring ``r``; rings
    ``part_offsets[p]:part_offsets[p+1]`` form polygon part ``p`` (the first is its exterior, the
    others holes); parts ``geom_offsets[b]:geom_offsets[b+1]`` form building ``b``. Units are those
    of ``crs`` (degrees for geographic CRSs, metres for projected ones).

    Per building: ``src_id`` (id in the source), ``record`` (where it is in the file, for
    messages), ``height`` (m, NaN when the source has none), ``storeys`` (0 when unknown),
    ``type`` ('' when unknown).
    """

    path: str
    crs: CRS
    coords: np.ndarray
    ring_offsets: np.ndarray
    part_offsets: np.ndarray
    geom_offsets: np.ndarray
    src_id: np.ndarray
    record: np.ndarray
    height: np.ndarray
    storeys: np.ndarray
    type: np.ndarray
    events: list[Event] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.src_id)


class FootprintBuilder:
    """Accumulates buildings record by record, then packs them into a :class:`Footprints`."""

    def __init__(self, path):
        self.path = str(path)
        self._chunks: list[np.ndarray] = []
        self._ring_len: list[int] = []
        self._part_nrings: list[int] = []
        self._geom_nparts: list[int] = []
        self.src_id: list[str] = []
        self.record: list[str] = []
        self.height: list[float] = []
        self.storeys: list[int] = []
        self.type: list[str] = []
        self.events: list[Event] = []

    def __len__(self) -> int:
        return len(self.src_id)

    def add(self, parts, src_id, record, height=math.nan, storeys=0, type="") -> int:
        """Add one building made of ``parts`` (each a list of rings, exterior first; a ring is an
        array-like of ``(x, y[, z])`` rows in x, y order). Returns its index."""
        nparts = 0
        for part in parts:
            if len(part) == 0:
                continue
            for ring in part:
                arr = np.asarray(ring, dtype=np.float64)
                if arr.ndim != 2 or arr.shape[1] < 2:
                    raise CCDError(self.path, f"ring of shape {arr.shape} is not a list of points",
                                   record=record)
                self._chunks.append(arr[:, :2])
                self._ring_len.append(len(arr))
            self._part_nrings.append(len(part))
            nparts += 1
        self._geom_nparts.append(nparts)
        self.src_id.append(str(src_id))
        self.record.append(str(record))
        self.height.append(float(height) if height is not None else math.nan)
        self.storeys.append(int(storeys) if storeys else 0)
        self.type.append(str(type or ""))
        return len(self.src_id) - 1

    def event(self, index: int, kind: str, message: str):
        """Note something decided while reading (``index`` -1: the record was not added)."""
        self.events.append((index, kind, message))

    def reject(self, record, src_id, reason: str):
        """A record that cannot become a building (no geometry, not a polygon, ...)."""
        self.events.append((-1, "rejected", f"{record} ({src_id}): rejected: {reason}"))

    def finish(self, crs: CRS) -> Footprints:
        coords = (np.concatenate(self._chunks) if self._chunks
                  else np.empty((0, 2), dtype=np.float64))
        return Footprints(
            path=self.path, crs=crs, coords=np.ascontiguousarray(coords),
            ring_offsets=_offsets(self._ring_len), part_offsets=_offsets(self._part_nrings),
            geom_offsets=_offsets(self._geom_nparts),
            src_id=np.array(self.src_id, dtype=object), record=np.array(self.record, dtype=object),
            height=np.array(self.height, dtype=np.float64),
            storeys=np.array(self.storeys, dtype=np.int64),
            type=np.array(self.type, dtype=object), events=list(self.events))


def _offsets(counts) -> np.ndarray:
    out = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(np.asarray(counts, dtype=np.int64), out=out[1:])
    return out


def xy_swapped(crs: CRS) -> bool:
    """True when the CRS's first axis points north or south (``lat lon``, ``northing easting``):
    GML coordinates in such a CRS must be swapped to x, y order."""
    axes = crs.axis_info
    return bool(axes) and axes[0].direction.lower() in ("north", "south")


def horizontal(crs: CRS) -> CRS:
    """The 2-D horizontal part of a compound CRS (EPSG:6697 -> EPSG:6668); others unchanged."""
    if crs.is_compound:
        return crs.sub_crs_list[0]
    return crs


def source_crs(path, declared, configured, logger=None) -> CRS:
    """Decide a file's CRS: the one the file declares, else the configured one, else an error.

    When both are given and differ, the file wins and a warning says so (a stale config entry is
    more likely than a lying file).
    """
    if declared is not None:
        crs = horizontal(declared if isinstance(declared, CRS)
                         else resolve_crs(declared, source=str(path)))
        if configured:
            conf = horizontal(resolve_crs(configured, source=f"{path} (config crs)"))
            if conf != crs and logger is not None:
                logger.warning("%s: the file declares %s but the config says %s; using the "
                               "file's", path, crs.to_string(), conf.to_string())
        return crs
    if configured:
        return horizontal(resolve_crs(configured, source=f"{path} (config crs)"))
    raise CCDError(path, "the file does not say which CRS its coordinates are in",
                   fix="give `crs:` for this source in the config (e.g. 'EPSG:32756')")


def resolve_fields(path, available, mapping: dict | None) -> dict[str, str | None]:
    """Map the roles id/height/storeys/type to attribute names of a table-like source.

    An explicit mapping must name an existing attribute (else :class:`CCDError`); an empty entry
    means: try :data:`FIELD_CANDIDATES` case-insensitively.
    """
    mapping = mapping or {}
    lower = {a.lower(): a for a in available}
    out: dict[str, str | None] = {}
    for role, candidates in FIELD_CANDIDATES.items():
        name = mapping.get(role) or ""
        if name:
            if name not in available:
                raise CCDError(path, f"attribute {name!r} (fields.{role}) does not exist",
                               fix=f"the file has {sorted(available)}")
            out[role] = name
        else:
            out[role] = next((lower[c] for c in candidates if c in lower), None)
    unknown = set(mapping) - set(FIELD_CANDIDATES)
    if unknown:
        raise CCDError(path, f"unknown field roles {sorted(unknown)}",
                       fix=f"allowed: {sorted(FIELD_CANDIDATES)}")
    return out


def to_float(value) -> float:
    """An attribute value as a float (NaN for missing, empty or non-numeric)."""
    if value is None or isinstance(value, bool):
        return math.nan
    try:
        v = float(value)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def to_storeys(value) -> int:
    """An attribute value as a storey count (0 for missing/invalid)."""
    v = to_float(value)
    if math.isnan(v) or v < 1 or v >= 9999:  # 9999: PLATEAU's 'unknown'
        return 0
    return int(round(v))


def table_attributes(row: dict, cols: dict[str, str | None], index: int):
    """(src_id, height, storeys, type) of one attribute row; heights a CCD layer marked as
    estimated are dropped so they are re-estimated, not passed off as measured."""
    src_id = row.get(cols["id"]) if cols["id"] else None
    src_id = str(src_id) if src_id not in (None, "") else str(index)
    height = to_float(row.get(cols["height"])) if cols["height"] else math.nan
    hs = next((v for k, v in row.items() if k.lower() == "h_source"), None)
    if hs is not None and str(hs).strip().lower() == "estimated":
        height = math.nan
    storeys = to_storeys(row.get(cols["storeys"])) if cols["storeys"] else 0
    btype = row.get(cols["type"]) if cols["type"] else ""
    return src_id, height, storeys, "" if btype is None else str(btype).strip()


def signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a ring (positive when counter-clockwise), in squared CRS units."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

