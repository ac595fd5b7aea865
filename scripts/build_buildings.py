"""Arrow (i): building footprints (GIS) -> CCD SHAPE layer ``buildings_intact``.

Steps, each a function below (the tests import them):

1. :func:`read_sources`: expand each configured source (file, folder or glob) and read every
   file with its reader (:mod:`scripts.building_readers`, by ``format`` or extension).
2. :func:`assemble`: reproject all coordinates with pyproj (``always_xy``) to the scenario CRS,
   then ring hygiene on the packed coordinate arrays: repeated vertices removed, unclosed rings
   closed, rings with fewer than 3 distinct vertices dropped; build shapely geometries.
3. :func:`repair`: self-intersections and other invalidity repaired with ``shapely.make_valid``
   (``method="structure"``), or the building dropped / the rule stopped (``invalid``); the
   overlapping parts of one multi-part building are merged.
4. :func:`assign_heights`: measured height when the source has one (``h_source='measured'``),
   else the statistical relation of ``height_model`` on the building's full footprint area
   (``'estimated'``); storeys from the source, else from the relation.
5. :func:`clip_to_domain`, :func:`split_parts` (multipolygons become one record per part, holes
   kept), :func:`drop_slivers` (``min_area``), :func:`remove_duplicates` (``duplicates``).
6. :func:`build_layer` numbers the buildings (``bid`` 1..n) and :func:`run` writes the layer
   atomically with :func:`ccd.shape.write_buildings`.

Every decision about a building is an event that is logged at the end with the file, the record,
the source id and the bid(s) it became (or "dropped"), so the log of the rule answers "what
happened to this building?". All lengths are metres and areas m^2 in the scenario CRS.

(No ``from __future__`` import here: Snakemake prepends its preamble to rule scripts.)

Command line (beside the Snakemake rule)::

    python -m scripts.build_buildings derive FILE... --crs EPSG:6677
        # fit the height relation to buildings with measured heights, print it as config YAML
"""


import argparse
import logging
import os
import sys
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

from ccd.crs import resolve_crs, transformer
from ccd.errors import CCDError
from ccd.layers import BUILDING_FIELDS
from ccd.shape import BuildingLayer, write_buildings
from scripts._common import expand_source_path
from scripts.building_readers import Footprints, primary_files, read_footprints, reader_for

log = logging.getLogger("build_buildings")

POLYGON_TYPE = 3  # shapely.GeometryType.POLYGON


# --------------------------------------------------------------------------- configuration

def buildings_config(**section) -> dict:
    """The ``buildings`` config section with every default filled (for tests and the CLI)."""
    from scripts.configuration import load_schema, validate_config

    schema = load_schema()["properties"]["buildings"]
    section.setdefault("sources", [{"path": "-"}])
    return validate_config(dict(section), source="buildings", schema=schema)


# --------------------------------------------------------------------------- 1. reading

def expand_source(path: str) -> list[str]:
    """A source path as files (see :func:`scripts._common.expand_source_path`)."""
    return expand_source_path(path)[0]


def read_sources(sources: list[dict]) -> list[Footprints]:
    """Read every file of every source. Sidecars (``.dbf`` beside ``.shp``) are not read on
    their own; in a folder or glob source with a ``format``, files that reader does not claim
    are skipped with a warning."""
    out = []
    for src in sources:
        path = src["path"]
        files = expand_source(path)
        many = len(files) > 1 or os.path.isdir(path)
        fmt = src.get("format") or None
        n_files = n_fp = 0
        for f in primary_files(files):
            if fmt and many and Path(f).suffix.lower() not in reader_for(f, fmt).extensions:
                log.warning("%s: skipped, not a %s file (source %s)", f, fmt, path)
                continue
            fp = read_footprints(f, format=fmt, crs=src.get("crs") or None,
                                 fields=src.get("fields") or None,
                                 footprint=src.get("footprint") or "auto")
            log.log(logging.DEBUG if many else logging.INFO, "%s: %d footprints (%s reader, "
                    "CRS %s)", f, len(fp), reader_for(f, fmt).name, fp.crs.to_string())
            out.append(fp)
            n_files, n_fp = n_files + 1, n_fp + len(fp)
        if many:
            log.info("%s: %d footprints from %d files", path, n_fp, n_files)
    return out


# --------------------------------------------------------------------------- bookkeeping

@dataclass
class Journal:
    """Events about buildings, logged at the end with the bids they became."""

    labels: list[str] = field(default_factory=list)
    n_outside: int = 0
    events: list[tuple[int, str, int, str]] = field(default_factory=list)  # origin, kind, level

    def add(self, origin: int, kind: str, message: str, level: int = logging.INFO):
        self.events.append((int(origin), kind, level, message))

    def counts(self) -> Counter:
        return Counter(kind for _, kind, _, _ in self.events)

    def emit(self, bids_of_origin: dict[int, list[int]], logger=log):
        for origin, kind, level, message in self.events:
            label = self.labels[origin] if origin >= 0 else ""
            bids = bids_of_origin.get(origin, [])
            where = (f" -> bid {', '.join(map(str, bids))}" if bids else " (dropped)")
            logger.log(level, "%s%s [%s]: %s", label, where if origin >= 0 else "", kind,
                       message)

    def messages(self, kind: str | None = None) -> list[str]:
        """The event messages with their building labels (tests read these)."""
        return [f"{self.labels[o] if o >= 0 else ''}: {m}" for o, k, _, m in self.events
                if kind is None or k == kind]


@dataclass
class Candidates:
    """Buildings in the scenario CRS with their attributes, one row per geometry."""

    geoms: np.ndarray          # shapely geometries
    origin: np.ndarray         # index of the source building (Journal.labels)
    src_id: np.ndarray
    height: np.ndarray         # m, NaN = none from the source
    storeys: np.ndarray        # 0 = unknown
    type: np.ndarray
    h_source: np.ndarray | None = None

    def __len__(self):
        return len(self.geoms)

    def take(self, idx) -> "Candidates":
        idx = np.asarray(idx)
        return Candidates(self.geoms[idx], self.origin[idx], self.src_id[idx], self.height[idx],
                          self.storeys[idx], self.type[idx],
                          None if self.h_source is None else self.h_source[idx])


def _offsets(counts) -> np.ndarray:
    out = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=out[1:])
    return out


# --------------------------------------------------------------------------- 2. assemble

def reproject_coords(coords: np.ndarray, src, dst, path="coordinates") -> np.ndarray:
    """``coords`` (n, 2; x = easting/longitude) from CRS ``src`` to ``dst`` with pyproj."""
    src, dst = resolve_crs(src), resolve_crs(dst)
    if len(coords) == 0 or src == dst:
        return np.array(coords, dtype=np.float64, copy=True)
    if src.is_geographic:
        lon, lat = coords[:, 0], coords[:, 1]
        if np.any(np.abs(lat) > 90) or np.any(np.abs(lon) > 360):
            k = int(np.flatnonzero((np.abs(lat) > 90) | (np.abs(lon) > 360))[0])
            raise CCDError(path, f"coordinate {coords[k].tolist()} is not a longitude, latitude "
                                 f"in {src.name}", fix="the file's CRS or axis order is wrong; "
                                                       "set `crs:` for this source")
    x, y = transformer(src, dst).transform(coords[:, 0], coords[:, 1])
    out = np.column_stack([x, y])
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise CCDError(path, f"{int(bad.sum())} coordinates cannot be transformed from "
                             f"{src.to_string()} to {dst.to_string()} (first {coords[k].tolist()})",
                       fix="check the source's CRS and the scenario's crs")
    return out


def clean_rings(coords: np.ndarray, ring_len: np.ndarray, tol: float):
    """Ring hygiene on packed rings (vectorised).

    Returns ``(coords, ring_len, was_open, n_repeated, degenerate)``: the rings closed (first
    vertex repeated at the end), consecutive vertices closer than ``tol`` merged (also across the
    closing joint), per input ring whether it had been open, how many repeated vertices were
    removed, and whether fewer than 3 distinct vertices remain (such rings come back empty).
    """
    ring_len = np.asarray(ring_len, dtype=np.int64)
    nr, n = len(ring_len), len(coords)
    off = _offsets(ring_len)
    rid = np.repeat(np.arange(nr), ring_len)
    first, last = off[:-1], off[1:] - 1
    ne = ring_len > 0
    closed = np.zeros(nr, dtype=bool)
    gap = np.hypot(*(coords[last[ne]] - coords[first[ne]]).T) if ne.any() else np.empty(0)
    closed[ne] = (gap <= tol) & (ring_len[ne] > 1)
    keep = np.ones(n, dtype=bool)
    keep[last[closed]] = False  # work on open rings; the closing vertex is added back below
    # consecutive repeats within a ring
    k = np.flatnonzero(keep)
    if len(k) > 1:
        d = np.hypot(*(coords[k[1:]] - coords[k[:-1]]).T)
        rep = (rid[k[1:]] == rid[k[:-1]]) & (d <= tol)
        keep[k[1:][rep]] = False
    # a repeat across the joint (last kept vertex equal to the first)
    k = np.flatnonzero(keep)
    if len(k):
        kr = rid[k]
        starts = np.flatnonzero(np.r_[True, kr[1:] != kr[:-1]])
        ends = np.r_[starts[1:], len(k)] - 1
        multi = ends > starts
        s, e = k[starts[multi]], k[ends[multi]]
        joint = np.hypot(*(coords[e] - coords[s]).T) <= tol
        keep[e[joint]] = False
    new_len = np.bincount(rid[keep], minlength=nr).astype(np.int64)
    n_repeated = ring_len - closed.astype(np.int64) - new_len
    degenerate = new_len < 3
    keep &= ~degenerate[rid]
    kept = coords[keep]
    new_len = np.where(degenerate, 0, new_len)
    koff = _offsets(new_len)
    good = ~degenerate
    # insert each ring's first vertex after its last one
    out = np.insert(kept, koff[1:][good], kept[koff[:-1][good]], axis=0)
    out_len = np.where(good, new_len + 1, 0)
    return out, out_len, ~closed & ne, n_repeated, degenerate


def assemble(footprints: list[Footprints], crs, tol: float = 0.001,
             journal: Journal | None = None) -> tuple[Candidates, Journal]:
    """Reproject, clean the rings of and build geometries for all footprints (see module doc)."""
    journal = journal or Journal()
    crs = resolve_crs(crs)
    coords, ring_len, part_nrings, geom_nparts = [], [], [], []
    src_id, height, storeys, btype, origin_base = [], [], [], [], []
    for fp in footprints:
        base = len(journal.labels)
        journal.labels += [f"{fp.path} {r} [{s}]" for r, s in zip(fp.record, fp.src_id)]
        for idx, kind, msg in fp.events:
            if idx < 0:
                journal.add(-1, kind, f"{fp.path} {msg}", logging.WARNING)
            else:
                journal.add(base + idx, kind, msg)
        coords.append(reproject_coords(fp.coords, fp.crs, crs, fp.path))
        ring_len.append(np.diff(fp.ring_offsets))
        part_nrings.append(np.diff(fp.part_offsets))
        geom_nparts.append(np.diff(fp.geom_offsets))
        src_id.append(fp.src_id)
        height.append(fp.height)
        storeys.append(fp.storeys)
        btype.append(fp.type)
        origin_base.append(np.arange(len(fp)) + base)
    cat = (lambda xs, dt: np.concatenate(xs) if xs else np.empty(0, dtype=dt))
    coords = np.concatenate(coords) if coords else np.empty((0, 2))
    ring_len, part_nrings = cat(ring_len, np.int64), cat(part_nrings, np.int64)
    geom_nparts = cat(geom_nparts, np.int64)
    origin = cat(origin_base, np.int64)
    nb, npart = len(geom_nparts), len(part_nrings)

    coords, rlen, was_open, n_rep, degen = clean_rings(coords, ring_len, tol)
    part_of_ring = np.repeat(np.arange(npart), part_nrings)
    geom_of_part = np.repeat(np.arange(nb), geom_nparts)
    geom_of_ring = geom_of_part[part_of_ring]
    is_shell = np.zeros(len(ring_len), dtype=bool)
    is_shell[_offsets(part_nrings)[:-1][part_nrings > 0]] = True
    for b, cnt in _group_counts(geom_of_ring[was_open]).items():
        journal.add(origin[b], "closed", f"{cnt} unclosed ring(s) closed")
    rep_b = np.bincount(geom_of_ring, weights=n_rep, minlength=nb).astype(int)
    for b in np.flatnonzero(rep_b):
        journal.add(origin[b], "repeated", f"{rep_b[b]} repeated vertice(s) removed")
    # a degenerate exterior drops its part; a degenerate hole only itself
    part_ok = np.ones(npart, dtype=bool)
    part_ok[part_of_ring[degen & is_shell]] = False
    for b, cnt in _group_counts(geom_of_ring[degen & is_shell]).items():
        journal.add(origin[b], "degenerate", f"{cnt} part(s) with fewer than 3 distinct "
                                             "vertices dropped", logging.WARNING)
    for b, cnt in _group_counts(geom_of_ring[degen & ~is_shell & part_ok[part_of_ring]]).items():
        journal.add(origin[b], "degenerate", f"{cnt} hole(s) with fewer than 3 distinct "
                                             "vertices dropped", logging.WARNING)
    ring_ok = ~degen & part_ok[part_of_ring]
    # build rings -> polygons -> one MultiPolygon per building (shapely's `indices` must be
    # dense, so the surviving rings, parts and buildings are renumbered 0..k-1)
    nonempty = rlen > 0
    rings = (shapely.linearrings(coords, indices=np.repeat(np.arange(nonempty.sum()),
                                                           rlen[nonempty]))
             if len(coords) else np.empty(0, dtype=object))
    ring_index = np.cumsum(nonempty) - 1           # position of ring r in `rings`
    sel = np.flatnonzero(ring_ok)
    geoms = np.empty(nb, dtype=object)
    has = np.zeros(nb, dtype=bool)
    if len(sel):
        kept_parts, part_dense = np.unique(part_of_ring[sel], return_inverse=True)
        polys = shapely.polygons(rings[ring_index[sel]], indices=part_dense)
        owners, geom_dense = np.unique(geom_of_part[kept_parts], return_inverse=True)
        geoms[owners] = shapely.multipolygons(polys, indices=geom_dense)
        has[owners] = True
    for b in np.flatnonzero(~has):
        journal.add(origin[b], "rejected", "no valid ring left", logging.WARNING)
    cand = Candidates(geoms, origin, cat(src_id, object), cat(height, np.float64),
                      cat(storeys, np.int64), cat(btype, object))
    return cand.take(np.flatnonzero(has)), journal


def _group_counts(idx) -> dict[int, int]:
    u, c = np.unique(idx, return_counts=True)
    return dict(zip(u.tolist(), c.tolist()))


# --------------------------------------------------------------------------- 3. repair

def repair(cand: Candidates, journal: Journal, policy: str = "repair") -> Candidates:
    """Make every geometry valid, or drop it, or stop (``policy`` repair / drop / error)."""
    if len(cand) == 0:
        return cand
    geoms = cand.geoms.copy()
    invalid = np.flatnonzero(~shapely.is_valid(geoms))
    if len(invalid) == 0:
        return cand
    reasons = shapely.is_valid_reason(geoms[invalid])
    # The parts of a multi-part building may overlap each other although each part is valid:
    # that is not a broken polygon but one footprint given in pieces; union them.
    nparts = shapely.get_num_geometries(geoms[invalid])
    parts_valid = np.array([n > 1 and bool(shapely.is_valid(shapely.get_parts(g)).all())
                            for g, n in zip(geoms[invalid], nparts)], dtype=bool)
    keep = np.ones(len(geoms), dtype=bool)
    for i in invalid[parts_valid]:
        geoms[i] = shapely.union_all(shapely.get_parts(geoms[i]))
        journal.add(cand.origin[i], "merged", "overlapping/touching parts merged into "
                                              f"{shapely.get_num_geometries(geoms[i])} polygon(s)")
    broken = invalid[~parts_valid]
    why = dict(zip(invalid.tolist(), reasons.tolist()))
    if len(broken) and policy == "error":
        i = broken[0]
        raise CCDError(journal.labels[cand.origin[i]], f"invalid footprint: {why[i]}",
                       fix="repair the source, or set buildings.invalid to repair or drop")
    if len(broken) and policy == "drop":
        for i in broken:
            keep[i] = False
            journal.add(cand.origin[i], "rejected", f"invalid footprint ({why[i]}): dropped "
                                                    "(invalid: drop)", logging.WARNING)
    elif len(broken):
        fixed = shapely.make_valid(geoms[broken], method="structure", keep_collapsed=False)
        for i, g in zip(broken, fixed):
            poly = _polygonal(g)
            if poly is None:
                keep[i] = False
                journal.add(cand.origin[i], "rejected", f"invalid footprint ({why[i]}) has no "
                            "area left after make_valid: rejected", logging.WARNING)
            else:
                geoms[i] = poly
                journal.add(cand.origin[i], "repaired",
                            f"invalid footprint ({why[i]}) repaired by make_valid into "
                            f"{shapely.get_num_geometries(poly)} polygon(s), "
                            f"{shapely.area(poly):.2f} m2", logging.WARNING)
    out = Candidates(geoms, cand.origin, cand.src_id, cand.height, cand.storeys, cand.type,
                     cand.h_source)
    return out.take(np.flatnonzero(keep))


def _polygonal(g):
    """The polygonal part of a geometry as a (Multi)Polygon, or None if it has no area."""
    parts = shapely.get_parts(g)
    parts = parts[(shapely.get_type_id(parts) == POLYGON_TYPE) & (shapely.area(parts) > 0)]
    if len(parts) == 0:
        return None
    return parts[0] if len(parts) == 1 else shapely.MultiPolygon(list(parts))


# --------------------------------------------------------------------------- 4. heights

def estimate_storeys(area, model: dict) -> np.ndarray:
    """Storeys from footprint area (m^2): round(c * area^p), clipped to [min, max]."""
    a = np.maximum(np.asarray(area, dtype=np.float64), 1e-9)
    s = np.floor(model["storeys_coef"] * a ** model["storeys_exponent"] + 0.5)
    return np.clip(s, model["min_storeys"], model["max_storeys"]).astype(np.int64)


def height_from_storeys(storeys, model: dict) -> np.ndarray:
    """Height (m) of a building with ``storeys`` storeys: roof_height + storey_height * storeys."""
    return model["roof_height"] + model["storey_height"] * np.asarray(storeys, dtype=np.float64)


def storeys_from_height(height, model: dict) -> np.ndarray:
    """The relation inverted: storeys of a building of ``height`` m (rounded, clipped)."""
    s = np.floor((np.asarray(height, dtype=np.float64) - model["roof_height"])
                 / model["storey_height"] + 0.5)
    return np.clip(s, model["min_storeys"], model["max_storeys"]).astype(np.int64)


def assign_heights(area, height, storeys, model: dict):
    """Heights, storeys and h_source for buildings of footprint ``area`` (m^2).

    ``height`` (m; NaN, 0 or negative = none) counts as measured inside ``measured_range``; ``storeys`` (0 =
    unknown) are the source's. Missing storeys come from the relation (from the measured height
    when there is one, else from the area); missing heights from the storeys.
    Returns ``(height, storeys, h_source, out_of_range)``.
    """
    area = np.asarray(area, dtype=np.float64)
    h = np.asarray(height, dtype=np.float64)
    s = np.asarray(storeys, dtype=np.int64)
    lo, hi = model["measured_range"]
    has_h = np.isfinite(h) & (h > 0)  # 0 or negative: the usual "no value" of dBase tables
    measured = has_h & (h >= lo) & (h <= hi)
    out_of_range = has_h & ~measured
    s_out = np.where(s > 0, s, np.where(measured, storeys_from_height(np.where(measured, h, 0),
                                                                      model),
                                        estimate_storeys(area, model)))
    h_out = np.where(measured, h, height_from_storeys(s_out, model))
    h_source = np.where(measured, "measured", "estimated").astype(object)
    return h_out, s_out.astype(np.int64), h_source, out_of_range


def derive_height_model(area, height, storeys) -> dict:
    """Fit the relation to buildings with measured heights (least squares).

    ``storey_height``, ``roof_height``: slope and intercept of height on storeys over the
    buildings with both (m). ``storeys_coef``, ``storeys_exponent``: log(storeys) on log(area)
    (area in m^2). Returns those plus the sample sizes.
    """
    area, height = np.asarray(area, float), np.asarray(height, float)
    storeys = np.asarray(storeys, float)
    both = np.isfinite(height) & (height > 0) & (storeys > 0) & (area > 0)
    if both.sum() < 3 or np.unique(storeys[both]).size < 2:
        raise ValueError("deriving the height relation needs at least 3 buildings with measured "
                         "height and storeys, of at least 2 different storey counts")
    sh, roof = np.polyfit(storeys[both], height[both], 1)
    p, logc = np.polyfit(np.log(area[both]), np.log(storeys[both]), 1)
    return {"storeys_coef": float(np.exp(logc)), "storeys_exponent": float(p),
            "storey_height": float(sh), "roof_height": float(roof), "n_fit": int(both.sum()),
            "n_measured": int((np.isfinite(height) & (height > 0)).sum())}


def evaluate_height_model(area, height, model: dict) -> dict:
    """Error (m) of the area-only estimate against measured heights: mae, rmse, max, bias, n."""
    area, height = np.asarray(area, float), np.asarray(height, float)
    ok = np.isfinite(height) & (height > 0)
    est = height_from_storeys(estimate_storeys(area[ok], model), model)
    err = est - height[ok]
    return {"n": int(ok.sum()), "mae": float(np.abs(err).mean()),
            "rmse": float(np.sqrt((err ** 2).mean())), "max": float(np.abs(err).max()),
            "bias": float(err.mean())}


def leave_one_out_error(area, height, storeys, base_model: dict) -> dict:
    """Out-of-sample check of :func:`derive_height_model`: each measured building estimated by
    the relation fitted to all the others. Returns mae, rmse, max (m) and n."""
    area, height = np.asarray(area, float), np.asarray(height, float)
    storeys = np.asarray(storeys, float)
    ok = np.flatnonzero(np.isfinite(height) & (height > 0))
    err = []
    for k in ok:
        mask = np.ones(len(area), dtype=bool)
        mask[k] = False
        model = {**base_model, **derive_height_model(area[mask], height[mask], storeys[mask])}
        err.append(float(height_from_storeys(estimate_storeys(area[k:k + 1], model), model)[0]
                         - height[k]))
    err = np.array(err)
    return {"n": len(err), "mae": float(np.abs(err).mean()),
            "rmse": float(np.sqrt((err ** 2).mean())), "max": float(np.abs(err).max())}


# --------------------------------------------------------------------------- 5. geometry

def domain_box(domain: dict):
    try:
        x0, y0, x1, y1 = (float(domain[k]) for k in ("xmin", "ymin", "xmax", "ymax"))
    except (KeyError, TypeError, ValueError) as exc:
        raise CCDError("config", f"domain needs numbers xmin, ymin, xmax, ymax ({exc})") from exc
    if not (x1 > x0 and y1 > y0):
        raise CCDError("config", f"domain is empty: x {x0}..{x1}, y {y0}..{y1}",
                       fix="xmax > xmin and ymax > ymin (m, scenario CRS)")
    return shapely.box(x0, y0, x1, y1)


def clip_to_domain(cand: Candidates, domain: dict, journal: Journal,
                   mode: str = "intersect") -> Candidates:
    """Keep what lies in the domain: cut at its edge (intersect), whole footprints whose
    centroid is inside (centroid) or only those entirely inside (within)."""
    box = domain_box(domain)
    if len(cand) == 0:
        return cand
    shapely.prepare(box)
    inside = shapely.contains(box, cand.geoms)
    geoms = cand.geoms.copy()
    if mode == "within":
        keep = inside
    elif mode == "centroid":
        c = shapely.centroid(cand.geoms)
        keep = shapely.contains_xy(box, shapely.get_x(c), shapely.get_y(c))
    elif mode == "intersect":
        edge = np.flatnonzero(~inside & shapely.intersects(box, cand.geoms))
        keep = inside.copy()
        if len(edge):
            cut = shapely.intersection(cand.geoms[edge], box)
            a0, a1 = shapely.area(cand.geoms[edge]), shapely.area(cut)
            for i, g, x0, x1 in zip(edge, cut, a0, a1):
                poly = _polygonal(g)
                if poly is None:
                    continue
                geoms[i], keep[i] = poly, True
                journal.add(cand.origin[i], "clipped",
                            f"cut at the domain edge: {x0:.1f} -> {x1:.1f} m2")
    else:
        raise CCDError("config", f"unknown clip mode {mode!r}", fix="intersect, centroid, within")
    outside = np.flatnonzero(~keep)
    for i in outside:
        log.debug("%s: outside the domain, dropped", journal.labels[cand.origin[i]])
    journal.n_outside += len(outside)
    out = Candidates(geoms, cand.origin, cand.src_id, cand.height, cand.storeys, cand.type,
                     cand.h_source)
    return out.take(np.flatnonzero(keep))


def split_parts(cand: Candidates, journal: Journal) -> Candidates:
    """One row per polygon: multipolygons split into their parts (attributes repeated), holes
    (courtyards) kept and reported."""
    if len(cand) == 0:
        return cand
    parts, idx = shapely.get_parts(cand.geoms, return_index=True)
    ok = (shapely.get_type_id(parts) == POLYGON_TYPE) & ~shapely.is_empty(parts)
    parts, idx = parts[ok], idx[ok]
    n = np.bincount(idx, minlength=len(cand))
    for i in np.flatnonzero(n > 1):
        journal.add(cand.origin[i], "split", f"multipolygon split into {n[i]} parts")
    holes = shapely.get_num_interior_rings(parts)
    for k in np.flatnonzero(holes):
        journal.add(cand.origin[idx[k]], "holes", f"{holes[k]} hole(s) (courtyard) kept")
    out = cand.take(idx)
    out.geoms = parts
    return out


def drop_slivers(cand: Candidates, journal: Journal, min_area: float) -> Candidates:
    """Drop polygons smaller than ``min_area`` (m^2)."""
    if len(cand) == 0:
        return cand
    area = shapely.area(cand.geoms)
    small = area < min_area
    for i in np.flatnonzero(small):
        journal.add(cand.origin[i], "sliver",
                    f"sliver of {area[i]:.3f} m2 < min_area {min_area} m2 dropped")
    return cand.take(np.flatnonzero(~small))


def remove_duplicates(cand: Candidates, journal: Journal, iou: float = 0.9,
                      contained: float = 0.95, aggregates: str = "keep_parts") -> Candidates:
    """Resolve overlapping footprints (STRtree of all polygons, vectorised overlap areas).

    * intersection over union >= ``iou``: the same building twice; keep the one with a measured
      height, else the first read;
    * a footprint with >= ``contained`` of its area inside a larger one: if the larger one is
      covered (to ``contained``) by such footprints it is an *aggregate* of them and
      ``aggregates`` decides which side stays; otherwise the contained one is dropped;
    * other overlaps are kept and reported.
    """
    n = len(cand)
    if n < 2:
        return cand
    g = cand.geoms
    area = shapely.area(g)
    i, j = shapely.STRtree(g).query(g, predicate="intersects")
    m = i < j
    i, j = i[m], j[m]
    inter = shapely.area(shapely.intersection(g[i], g[j])) if len(i) else np.empty(0)
    pos = inter > 1e-9 * np.maximum(area[i], area[j])
    i, j, inter = i[pos], j[pos], inter[pos]
    union = area[i] + area[j] - inter
    measured = np.isfinite(cand.height) & (cand.h_source == "measured") \
        if cand.h_source is not None else np.isfinite(cand.height)
    drop = np.zeros(n, dtype=bool)
    label = (lambda k: f"{journal.labels[cand.origin[k]]}")
    # 1. duplicates, in reading order
    ratio = inter / union
    dup = ratio >= iou
    for a, b, r in sorted(zip(i[dup].tolist(), j[dup].tolist(), ratio[dup].tolist())):
        if drop[a] or drop[b]:
            continue
        lose, win = (b, a) if (measured[a] or not measured[b]) else (a, b)
        drop[lose] = True
        journal.add(cand.origin[lose], "duplicate",
                    f"duplicate of {label(win)} (IoU {r:.3f}): dropped")
    # 2. containment and aggregates
    rest = ~dup & ~drop[i] & ~drop[j]
    i2, j2, inter2 = i[rest], j[rest], inter[rest]
    small = np.where(area[i2] <= area[j2], i2, j2)
    big = np.where(area[i2] <= area[j2], j2, i2)
    frac = inter2 / area[small]
    cont = frac >= contained
    inside_of = defaultdict(list)
    for s_, b_, x in zip(small[cont].tolist(), big[cont].tolist(), inter2[cont].tolist()):
        inside_of[b_].append((s_, x))
    for b_, members in sorted(inside_of.items()):
        if drop[b_]:
            continue
        cover = sum(x for _, x in members) / area[b_]
        names = ", ".join(label(s_) for s_, _ in members)
        if len(members) > 1 and cover >= contained:
            if aggregates == "keep_parts":
                drop[b_] = True
                journal.add(cand.origin[b_], "aggregate",
                            f"aggregate of {len(members)} footprints ({names}; they cover "
                            f"{100 * cover:.1f}%): dropped, the parts are kept (keep_parts)")
            else:
                for s_, _ in members:
                    drop[s_] = True
                    journal.add(cand.origin[s_], "aggregate",
                                f"part of the aggregate {label(b_)}: dropped (keep_aggregate)")
        else:
            for s_, x in members:
                if not drop[s_]:
                    drop[s_] = True
                    journal.add(cand.origin[s_], "contained",
                                f"{100 * x / area[s_]:.1f}% inside the larger {label(b_)}: "
                                "dropped")
    # 3. remaining overlaps: reported
    for a, b, x in zip(i2[~cont].tolist(), j2[~cont].tolist(), inter2[~cont].tolist()):
        if not (drop[a] or drop[b]):
            journal.add(cand.origin[b], "overlap", f"overlaps {label(a)} by {x:.2f} m2: kept",
                        logging.WARNING)
    return cand.take(np.flatnonzero(~drop))


# --------------------------------------------------------------------------- 6. layer

def _fit(text, nbytes: int) -> str:
    """Truncate to a dBase field of ``nbytes`` UTF-8 bytes without splitting a character."""
    b = str(text).encode("utf-8")
    return b[:nbytes].decode("utf-8", errors="ignore") if len(b) > nbytes else str(text)


def build_layer(cand: Candidates, crs) -> BuildingLayer:
    """The CCD building layer of the candidates (bid 1..n in order)."""
    n = len(cand)
    attrs = {
        "bid": np.arange(1, n + 1, dtype=np.int64),
        "src_id": np.array([_fit(s, BUILDING_FIELDS["src_id"][1]) for s in cand.src_id],
                           dtype=object),
        "area": shapely.area(cand.geoms) if n else np.empty(0),
        "height": np.asarray(cand.height, dtype=np.float64),
        "storeys": np.asarray(cand.storeys, dtype=np.int64),
        "h_source": np.asarray(cand.h_source, dtype=object),
        "type": np.array([_fit(t, BUILDING_FIELDS["type"][1]) for t in cand.type],
                         dtype=object),
    }
    return BuildingLayer(list(cand.geoms), attrs, resolve_crs(crs, require_projected=True))


def build_buildings(sources: list[dict], crs, domain: dict, cfg: dict):
    """Steps 1-6 without writing: returns ``(layer, journal, report)``."""
    crs = resolve_crs(crs, source="config crs", require_projected=True)
    domain_box(domain)
    clock = _Clock()
    footprints = read_sources(sources)
    n_read = sum(len(f) for f in footprints)
    clock("read")
    cand, journal = assemble(footprints, crs, cfg.get("snap_tolerance", 0.001))
    del footprints
    clock("assemble")
    cand = repair(cand, journal, cfg.get("invalid", "repair"))
    clock("repair")
    model = cfg["height_model"]
    full_area = shapely.area(cand.geoms) if len(cand) else np.empty(0)
    h, s, hs, bad = assign_heights(full_area, cand.height, cand.storeys, model)
    for k in np.flatnonzero(bad):
        journal.add(cand.origin[k], "height_range", f"measured height {cand.height[k]:.2f} m "
                    f"outside {model['measured_range']} m: estimated instead", logging.WARNING)
    cand.height, cand.storeys, cand.h_source = h, s, hs
    clock("heights")
    bounds = shapely.total_bounds(cand.geoms) if len(cand) else None
    cand = clip_to_domain(cand, domain, journal, cfg["clip"]["mode"])
    clock("clip")
    cand = split_parts(cand, journal)
    cand = drop_slivers(cand, journal, cfg["min_area"])
    clock("parts")
    d = cfg["duplicates"]
    cand = remove_duplicates(cand, journal, d["iou"], d["contained"], d["aggregates"])
    clock("duplicates")
    if len(cand) == 0:
        where = (f"the footprints span x {bounds[0]:.1f}..{bounds[2]:.1f}, "
                 f"y {bounds[1]:.1f}..{bounds[3]:.1f}" if bounds is not None
                 else "no footprint survived cleaning")
        raise CCDError(", ".join(s["path"] for s in sources),
                       f"no building left inside the domain ({where}; domain {domain})",
                       fix="check the scenario's crs and domain and each source's crs")
    layer = build_layer(cand, crs)
    bids = defaultdict(list)
    for b, o in zip(layer.attrs["bid"].tolist(), cand.origin.tolist()):
        bids[o].append(b)
    journal.emit(bids)
    clock("layer+log")
    log.info("seconds per step: %s", ", ".join(f"{k} {v:.2f}" for k, v in clock.steps.items()))
    counts = journal.counts()
    report = {"read": n_read, "written": len(layer),
              "measured": int((layer.attrs["h_source"] == "measured").sum()),
              "estimated": int((layer.attrs["h_source"] == "estimated").sum()),
              "outside": journal.n_outside, **counts}
    log.info("summary: %s", ", ".join(f"{k}={v}" for k, v in report.items()))
    return layer, journal, report


class _Clock:
    """Wall time of consecutive steps (s), for the log and the benchmark."""

    def __init__(self):
        self.t = time.perf_counter()
        self.steps: dict[str, float] = {}

    def __call__(self, name):
        now = time.perf_counter()
        self.steps[name] = now - self.t
        self.t = now


def run(sources, crs, domain, cfg, out, history: str | None = None) -> dict:
    """Build the layer and write it to ``out`` (``.shp`` and sidecars, atomically)."""
    layer, _, report = build_buildings(sources, crs, domain, cfg)
    path = write_buildings(out, layer, history=history)
    log.info("wrote %s (%d buildings)", path, len(layer))
    return report


# --------------------------------------------------------------------------- CLI: derive

def _derive_cli(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scripts.build_buildings derive",
                                 description="Fit the area -> storeys -> height relation to the "
                                             "measured buildings of some files.")
    ap.add_argument("files", nargs="+")
    ap.add_argument("--crs", required=True, help="projected CRS for the areas (e.g. EPSG:6677)")
    ap.add_argument("--format", default=None)
    args = ap.parse_args(argv)
    fps = [read_footprints(f, format=args.format) for f in args.files]
    cand, journal = assemble(fps, args.crs)
    cand = repair(cand, journal)
    area = shapely.area(cand.geoms)
    fit = derive_height_model(area, cand.height, cand.storeys)
    model = {**buildings_config()["height_model"], **fit}
    ev = evaluate_height_model(area, cand.height, model)
    loo = leave_one_out_error(area, cand.height, cand.storeys, model)
    const = float(np.abs(cand.height[np.isfinite(cand.height)]
                         - np.median(cand.height[np.isfinite(cand.height)])).mean())
    print(f"# derived from {fit['n_fit']} building units with measured height and storeys "
          f"({', '.join(args.files)})\n# area-only estimate on the {ev['n']} measured units: "
          f"MAE {ev['mae']:.2f} m, RMSE {ev['rmse']:.2f} m, max {ev['max']:.2f} m, "
          f"bias {ev['bias']:+.2f} m\n# leave-one-out: MAE {loo['mae']:.2f} m, RMSE "
          f"{loo['rmse']:.2f} m, max {loo['max']:.2f} m; constant median height: MAE {const:.2f} m")
    print("height_model:")
    for k in ("storeys_coef", "storeys_exponent", "storey_height", "roof_height"):
        print(f"  {k}: {fit[k]:.4g}")
    return 0


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "derive":
    raise SystemExit(_derive_cli(sys.argv[2:]))


if "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 (injected by Snakemake)
    setup_logging(snakemake_log(smk))
    try:
        run(smk.params.buildings["sources"], smk.params.crs, smk.params.domain,
            smk.params.buildings, smk.output[0], history=snakemake_history(smk))
    except CCDError as exc:
        log.error("%s", exc)
        raise
