"""Arrow (iii): CCD building layer -> OCM skeletons of every building (rule ``build_ocm_models``).

For each footprint of ``buildings_intact.shp``: its minimum rotated rectangle (shapely) gives the
building axes (x along the long side, ``angle`` from east, counter-clockwise) and the plan
``L_x x L_y``; with the CCD ``height`` and ``storeys`` and the footprint ``area``,
:func:`solvers.ocm.design.design_building` lays out the column grid (spans near 6 m), sizes and
reinforces the members to the Japanese seismic design check (C0 = 0.2, Ai, drift <= 1/200) and
computes every spring's properties -- every formula and its source is in that module's docstring.
The skeletons go to one model file (:mod:`solvers.ocm.model_file`), with the design parameters and
the provenance line in its attributes.

Bad input stops the rule with a :class:`ccd.errors.CCDError` naming the layer and the building:
height <= 0, storeys < 1, a degenerate footprint, or a building no section can make pass.

(No ``from __future__`` import here: Snakemake prepends its preamble to rule scripts.)
"""

import logging
import math
import time

import numpy as np
import shapely

from ccd.errors import CCDError
from ccd.shape import read_buildings
from solvers.ocm.design import DesignConfig, check_design, design_building
from solvers.ocm.model_file import write_models

log = logging.getLogger("build_ocm_models")


def footprint_rectangle(poly):
    """(cx, cy, lx, ly, angle) of the minimum rotated rectangle; lx >= ly, angle in (-pi/2, pi/2]."""
    rect = poly.minimum_rotated_rectangle
    if rect.geom_type != "Polygon":
        return float(poly.centroid.x), float(poly.centroid.y), 0.0, 0.0, 0.0
    xy = np.asarray(rect.exterior.coords)[:4]
    e1, e2 = xy[1] - xy[0], xy[2] - xy[1]
    l1, l2 = float(np.hypot(*e1)), float(np.hypot(*e2))
    e = e1 if l1 >= l2 else e2
    ang = math.atan2(e[1], e[0])
    if ang <= -math.pi / 2:
        ang += math.pi
    elif ang > math.pi / 2:
        ang -= math.pi
    c = xy.mean(axis=0)
    return float(c[0]), float(c[1]), max(l1, l2), min(l1, l2), ang


def design_config(model_cfg: dict | None) -> DesignConfig:
    """The ``seismic.model`` config section as a :class:`DesignConfig` (unknown keys rejected)."""
    try:
        return DesignConfig.from_dict(model_cfg)
    except ValueError as exc:
        raise CCDError("config", f"seismic.model: {exc}") from None


def build_skeletons(layer, cfg: DesignConfig, source="<layer>", progress_every=100):
    """Design every building of a CCD :class:`ccd.shape.BuildingLayer`; returns the skeletons.

    Records sharing a ``bid`` (parts of one multi-part shape) are one building: the union of the
    parts gives its rectangle and area.
    """
    a = layer.attrs
    bids = np.asarray(a["bid"], dtype=np.int64)
    order, first = np.unique(bids, return_index=True)
    out = []
    t0 = time.perf_counter()
    for k, i in enumerate(np.sort(first)):
        bid = int(bids[i])
        rec = f"bid={bid}"
        parts = np.flatnonzero(bids == bid)
        h, n = float(a["height"][i]), int(a["storeys"][i])
        if parts.size > 1:
            g = shapely.union_all([layer.geometries[p] for p in parts])
            area = float(g.area)
        else:
            g, area = layer.geometries[i], float(a["area"][i])
        if not (math.isfinite(h) and h > 0):
            raise CCDError(source, f"height {h} m is not > 0", record=rec,
                           fix="give the building a positive height (arrow i estimates missing ones)")
        if n < 1:
            raise CCDError(source, f"storeys = {n}", record=rec,
                           fix="every building needs at least one storey")
        cx, cy, lx, ly, ang = footprint_rectangle(g)
        if not (lx > 0 and ly > 0 and area > 0):
            raise CCDError(source, f"degenerate footprint ({lx:.3g} x {ly:.3g} m, {area} m2)",
                           record=rec, fix="clean the geometry (arrow i drops slivers)")
        try:
            sk = design_building(bid, lx, ly, area, h, n, cfg, angle=ang, centroid=(cx, cy),
                                 source=str(source))
        except ValueError as exc:
            raise CCDError(source, str(exc).split(": ", 1)[-1], record=rec) from None
        out.append(sk)
        if progress_every and (k + 1) % progress_every == 0:
            dt = time.perf_counter() - t0
            log.info("designed %d / %d buildings (%.1f s, ETA %.0f s)", k + 1, order.size, dt,
                     dt / (k + 1) * (order.size - k - 1))
    return out


def build_models(buildings_path, output, model_cfg: dict | None = None, history: str = ""):
    """Read the CCD layer, design every building, write the model file; returns a summary dict."""
    t0 = time.perf_counter()
    cfg = design_config(model_cfg)
    layer = read_buildings(buildings_path)
    if len(layer) == 0:
        raise CCDError(buildings_path, "the layer has no buildings", fix="check arrow (i)")
    sks = build_skeletons(layer, cfg, source=buildings_path)
    checks = [check_design(s, cfg) for s in sks]
    bad = [s.bid for s, c in zip(sks, checks) if not c["ok"]]
    if bad:
        raise CCDError(buildings_path, f"{len(bad)} generated buildings fail the design re-check",
                       record=f"bid={bad[:10]}", fix="report this: the generator and the check "
                       "disagree")
    write_models(output, sks, cfg, history=history,
                 attrs={"buildings_layer": str(buildings_path)})
    n = np.array([s.n for s in sks])
    drift = np.array([c["drift_ratio"] for c in checks])
    summary = {"buildings": len(sks), "storeys_min": int(n.min()), "storeys_max": int(n.max()),
               "members": int(sum(s.members["kind"].size for s in sks)),
               "max_design_drift_ratio": float(drift.max()),
               "column_sizes": sorted({round(s.design["Dc"], 3) for s in sks}),
               "seconds": time.perf_counter() - t0}
    log.info("wrote %s: %d buildings (%d-%d storeys, %d members), all pass the design check "
             "(max drift %.2f of the limit), columns %s m, %.1f s", output, summary["buildings"],
             summary["storeys_min"], summary["storeys_max"], summary["members"],
             summary["max_design_drift_ratio"], summary["column_sizes"], summary["seconds"])
    return summary


if "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    try:
        build_models(smk.input.buildings, smk.output.models, smk.params.model,
                     history=snakemake_history(smk))
    except CCDError as exc:
        log.error("%s", exc)
        raise
