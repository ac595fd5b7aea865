"""Arrow (v), CCD SHAPE -> GRID: rasterise building footprints by scanline polygon fill.

The study converts the building SHAPE layer to GRID "using the Scanline Floodfill Algorithm"
(Vandevenne 2007). This module does the equivalent scanline *polygon* fill, in numba: for every grid
row the crossings of the row with the polygon's edges are collected, sorted, and the cells between
crossing pairs are filled (even-odd rule, so holes -- interior rings -- stay empty).

Conventions
-----------
* A CCD GRID stores values at the grid **vertices** ``(x_i, y_j)`` (:mod:`ccd.grid`); the cell of a
  value is the ``dx`` square centred on its vertex (pixel-is-area). A cell belongs to a building when
  its **centre** -- the vertex ``(x_i, y_j)`` -- is inside the polygon (GDAL's default rule, without
  ``ALL_TOUCHED``); inside means even-odd over all rings of the polygon.
* **Centres exactly on an edge or a vertex** are decided by a half-open rule: the point counts as
  inside when the point displaced by an infinitesimal ``(+e, +d)`` (``0 < d << e``, i.e. slightly to
  the east and even more slightly to the north) is inside. So a cell centre on a polygon's west or
  south edge is in, on its east or north edge is out. Two buildings that share an edge therefore
  never both claim, nor both miss, a centre on that edge: the rule partitions the plane. In the
  kernel this is the edge test ``y_lo <= y < y_hi`` (rows) and "crossing ``<=`` x" (columns). The
  geometry is shifted to the grid's first vertex before any arithmetic; for projected coordinates
  within a factor two of that origin the shift is exact (Sterbenz), so ties are decided on the exact
  input numbers whenever the crossing itself is exact (vertical and horizontal edges, vertices);
  for a centre within rounding (~1e-12 of the coordinate) of a sloping edge the floating-point
  crossing decides.
* **Overlapping footprints**: the taller building wins the cell (ties: the smaller ``bid``), so the
  surface is the envelope of the buildings.
* **Footprints smaller than a cell** (no centre inside): ``small_footprints = "drop"`` leaves them out
  (what GDAL does); ``"keep_one_cell"`` gives each the one cell whose centre is nearest to a point on
  its surface (shapely ``point_on_surface``), unless a taller building already has that cell.

Outputs (GRID, same grid as the elevation): ``building_id`` (int32, ``bid``, -1 none),
``building_height`` (m, 0 none) and ``surface`` = elevation + building height (m).
"""

import logging

import numpy as np
import shapely
from numba import njit

from ccd.errors import CCDError
from ccd.grid import GridSpec, read_grid, write_grid
from ccd.provenance import history_line
from ccd.shape import read_buildings

log = logging.getLogger("rasterise_buildings")

SMALL_FOOTPRINT_POLICIES = ("drop", "keep_one_cell")
RULE_TEXT = ("cell centre (grid vertex) inside polygon, even-odd; ties by half-open rule "
             "(centre displaced by +e east, +d north, d << e); overlaps: taller wins, then smaller bid")


# --------------------------------------------------------------------------------------------------
# numba kernel
# --------------------------------------------------------------------------------------------------

@njit(cache=True)
def _scanline_fill(vx, vy, ring_off, poly_off, order, values, xl, yl, out, written):
    """Fill ``out[j, i] = values[p]`` for every polygon ``p`` (in ``order``) whose interior holds the
    centre ``(xl[i], yl[j])``; later polygons overwrite earlier ones.

    ``vx, vy``: ring vertices (no closing repeat), local coordinates; ring ``r`` is
    ``ring_off[r]:ring_off[r+1]``, polygon ``p`` owns rings ``poly_off[p]:poly_off[p+1]`` (first one
    exterior). ``xl, yl``: ascending centre coordinates in the same frame. ``written[p]`` gets the
    number of cells polygon ``p`` filled (before any later overwrite).
    """
    ny, nx = out.shape
    for q in range(order.size):
        p = order[q]
        r0, r1 = poly_off[p], poly_off[p + 1]
        # Rows of the polygon: those with ymin <= y_j < ymax (half-open, as the edge test).
        ymin, ymax = np.inf, -np.inf
        for v in range(ring_off[r0], ring_off[r0 + 1]):
            ymin = min(ymin, vy[v])
            ymax = max(ymax, vy[v])
        j_lo = np.searchsorted(yl, ymin)
        j_hi = np.searchsorted(yl, ymax)
        if j_hi <= j_lo:
            continue
        nrow = j_hi - j_lo
        count = np.zeros(nrow + 1, np.int64)
        # Pass 1: crossings per row. An edge crosses row y when y_lo <= y < y_hi.
        for r in range(r0, r1):
            a, b = ring_off[r], ring_off[r + 1]
            for v in range(a, b):
                w = v + 1 if v + 1 < b else a
                ya, yb = vy[v], vy[w]
                if ya == yb:
                    continue
                lo, hi = (ya, yb) if ya < yb else (yb, ya)
                ja = max(np.searchsorted(yl, lo), j_lo)
                jb = min(np.searchsorted(yl, hi), j_hi)
                for j in range(ja, jb):
                    count[j - j_lo + 1] += 1
        for k in range(nrow):
            count[k + 1] += count[k]
        xs = np.empty(count[nrow], np.float64)
        fill = count[:nrow].copy()
        # Pass 2: the crossing abscissae, always computed from the lower end of the edge so that a
        # vertex on a row gives exactly its own x.
        for r in range(r0, r1):
            a, b = ring_off[r], ring_off[r + 1]
            for v in range(a, b):
                w = v + 1 if v + 1 < b else a
                ya, yb = vy[v], vy[w]
                if ya == yb:
                    continue
                if ya < yb:
                    x_lo, y_lo, x_hi, y_hi = vx[v], ya, vx[w], yb
                else:
                    x_lo, y_lo, x_hi, y_hi = vx[w], yb, vx[v], ya
                ja = max(np.searchsorted(yl, y_lo), j_lo)
                jb = min(np.searchsorted(yl, y_hi), j_hi)
                slope = (x_hi - x_lo) / (y_hi - y_lo)
                for j in range(ja, jb):
                    xs[fill[j - j_lo]] = x_lo + (yl[j] - y_lo) * slope
                    fill[j - j_lo] += 1
        # Fill between crossing pairs: centres with c0 <= x < c1 (half-open in x).
        n_written = 0
        for k in range(nrow):
            seg = np.sort(xs[count[k]:count[k + 1]])
            j = j_lo + k
            for m in range(0, seg.size - 1, 2):
                i_lo = np.searchsorted(xl, seg[m])
                i_hi = np.searchsorted(xl, seg[m + 1])
                for i in range(i_lo, i_hi):
                    out[j, i] = values[p]
                n_written += i_hi - i_lo
        written[p] = n_written
    return out


# --------------------------------------------------------------------------------------------------
# Python API
# --------------------------------------------------------------------------------------------------

def pack_polygons(polygons, x0: float, y0: float):
    """Flatten shapely polygons into the kernel's ring arrays, shifted by ``(x0, y0)``.

    Returns ``(vx, vy, ring_off, poly_off)``: vertices without the closing repeat, ring ``r`` is
    ``ring_off[r]:ring_off[r+1]``, polygon ``p`` owns rings ``poly_off[p]:poly_off[p+1]``.
    """
    polys = np.asarray(polygons, dtype=object)
    n_rings = np.where(shapely.is_empty(polys), 0, shapely.get_num_interior_rings(polys) + 1)
    poly_off = np.concatenate([[0], np.cumsum(n_rings)]).astype(np.int64)
    rings = shapely.get_rings(polys)                  # exterior then holes, polygon by polygon
    xy, ring_index = shapely.get_coordinates(rings, return_index=True)
    n_pts = np.bincount(ring_index, minlength=len(rings))
    keep = np.ones(len(xy), bool)
    keep[np.cumsum(n_pts)[n_pts > 0] - 1] = False     # the closing vertex of every ring
    ring_off = np.concatenate([[0], np.cumsum(n_pts - (n_pts > 0))]).astype(np.int64)
    return (np.ascontiguousarray(xy[keep, 0] - x0), np.ascontiguousarray(xy[keep, 1] - y0),
            ring_off, poly_off)


def rasterise_polygons(polygons, x, y, order=None, values=None):
    """Index raster of ``polygons`` on the centres ``x`` (ascending, nx) and ``y`` (ascending, ny).

    Returns ``(raster, written)``: ``raster[j, i]`` is ``values[p]`` of the last polygon (in
    ``order``, default 0..n-1) containing ``(x[i], y[j])``, -1 where none; ``values`` defaults to the
    polygon index. ``written[p]`` is the number of cells ``p`` filled before any overwrite.
    """
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    n = len(polygons)
    order = np.arange(n, dtype=np.int64) if order is None else np.asarray(order, np.int64)
    values = np.arange(n, dtype=np.int32) if values is None else np.asarray(values, np.int32)
    out = np.full((y.size, x.size), -1, np.int32)
    written = np.zeros(n, np.int64)
    if n == 0:
        return out, written
    x0, y0 = float(x[0]), float(y[0])
    vx, vy, ring_off, poly_off = pack_polygons(polygons, x0, y0)
    # The centres in the same shifted frame, from the stored coordinate values themselves.
    _scanline_fill(vx, vy, ring_off, poly_off, order, values, x - x0, y - y0, out, written)
    return out, written


def rasterise_layer(layer, spec: GridSpec, small_footprints: str = "keep_one_cell",
                    source: str = "<buildings>"):
    """Rasterise a :class:`ccd.shape.BuildingLayer` onto ``spec``.

    Returns ``(building_id int32 [ny, nx], building_height float32 [ny, nx], stats dict)``.
    """
    if small_footprints not in SMALL_FOOTPRINT_POLICIES:
        raise CCDError(source, f"small_footprints={small_footprints!r} is not a policy",
                       fix=f"use one of {SMALL_FOOTPRINT_POLICIES}")
    bid = np.asarray(layer.attrs["bid"], np.int64)
    height = np.asarray(layer.attrs["height"], np.float64)
    bad = np.flatnonzero(~np.isfinite(height) | (height < 0))
    if bad.size:
        raise CCDError(source, f"building height {height[bad[0]]} is not a finite value >= 0",
                       record=f"bid={bid[bad[0]]}", fix="re-run build_buildings (heights are estimated there)")
    if bid.size and (bid.min() < 0 or bid.max() > np.iinfo(np.int32).max):
        raise CCDError(source, "bid outside 0..2^31-1 cannot be stored as int32")
    x, y = spec.x, spec.y
    # Ascending height, then descending bid: the last writer (the tallest, smallest bid) wins.
    order = np.lexsort((-bid, height))
    idx, written = rasterise_polygons(layer.geometries, x, y, order=order)
    # No centre inside: either wholly off the grid's cells, or smaller/thinner than a cell.
    cells = shapely.box(spec.x0 - spec.dx / 2, spec.y0 - spec.dx / 2,
                        spec.x0 + (spec.nx - 0.5) * spec.dx, spec.y0 + (spec.ny - 0.5) * spec.dx)
    on_grid = shapely.intersects(np.asarray(layer.geometries, dtype=object), cells)
    small = np.flatnonzero((written == 0) & on_grid)
    kept = outside = 0
    if small_footprints == "keep_one_cell" and small.size:
        pts = shapely.point_on_surface(np.asarray(layer.geometries, dtype=object)[small])
        px, py = shapely.get_x(pts), shapely.get_y(pts)
        # Nearest centre; a point exactly half-way goes east/north as in the half-open rule.
        ii = np.floor((px - spec.x0) / spec.dx + 0.5).astype(np.int64)
        jj = np.floor((py - spec.y0) / spec.dx + 0.5).astype(np.int64)
        for p, i, j in sorted(zip(small, ii, jj), key=lambda t: (height[t[0]], -bid[t[0]])):
            if not (0 <= i < spec.nx and 0 <= j < spec.ny):
                outside += 1
                continue
            cur = idx[j, i]
            if cur < 0 or (height[cur], -bid[cur]) < (height[p], -bid[p]):
                idx[j, i] = p
                kept += 1
    has = idx >= 0
    building_id = np.where(has, bid[np.maximum(idx, 0)], -1).astype(np.int32)
    building_height = np.where(has, height[np.maximum(idx, 0)], 0.0).astype(np.float32)
    present = np.unique(idx[has])
    stats = {"buildings": len(layer), "rasterised": int(present.size),
             "smaller_than_cell": int(small.size), "kept_one_cell": int(kept),
             "small_outside_grid": int(outside), "off_grid": int((~on_grid).sum()),
             "cells": int(has.sum()),
             "absent": int(len(layer) - present.size)}
    return building_id, building_height, stats


def same_crs(a, b) -> bool:
    if a.equals(b, ignore_axis_order=True):
        return True
    ea, eb = a.to_epsg(), b.to_epsg()
    return ea is not None and ea == eb


def rasterise_buildings(buildings_path, elevation_path, out_path, small_footprints="keep_one_cell",
                        case="intact", rule="rasterise_buildings", params=None):
    """The rule: read SHAPE + elevation GRID, write the building GRID layers on the same grid."""
    ds = read_grid(elevation_path, ["elevation"])
    spec = ds.attrs["grid_spec"]
    layer = read_buildings(buildings_path)
    if not same_crs(layer.crs, ds.attrs["crs"]):
        raise CCDError(buildings_path, f"CRS {layer.crs.name!r} differs from the elevation grid's "
                       f"{ds.attrs['crs'].name!r} ({elevation_path})",
                       fix="both layers must be in the scenario's crs; re-run the city rules")
    elevation = ds["elevation"].values.astype(np.float32)
    building_id, building_height, stats = rasterise_layer(layer, spec, small_footprints,
                                                          source=str(buildings_path))
    surface = (elevation + building_height).astype(np.float32)
    log.info("%s: %d buildings, %d rasterised on %d cells (%d smaller than a cell: %d kept as one "
             "cell, policy %s), %d off the grid, %d absent from the raster (off the grid, dropped "
             "or under a taller building)", case, stats["buildings"], stats["rasterised"],
             stats["cells"], stats["smaller_than_cell"], stats["kept_one_cell"], small_footprints,
             stats["off_grid"], stats["absent"])
    hist = [ds.attrs.get("history", "")] + list(layer.history) + [
        history_line(rule, [str(buildings_path), str(elevation_path)],
                     params or {"small_footprints": small_footprints, "case": case})]
    write_grid(out_path, spec, {"building_id": building_id, "building_height": building_height,
                                "surface": surface}, ds.attrs["crs"],
               history=[h for h in hist if h],
               attrs={"case": case, "small_footprints": small_footprints,
                      "rasterisation_rule": RULE_TEXT,
                      **{f"n_{k}": v for k, v in stats.items()}})
    return stats


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    rasterise_buildings(smk.input.buildings, smk.input.elevation, smk.output[0],
                        small_footprints=smk.params.small_footprints, case=smk.wildcards.case,
                        rule=smk.rule, params=dict(smk.params.items()))
