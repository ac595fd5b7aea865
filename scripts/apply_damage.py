"""Arrow (iv): SRA response -> damaged CCD building layer (rule ``apply_damage``).

The study's rule (Sec. 3 and App. B.3): a building collapses when its maximum drift angle ``r``
exceeds the threshold ``r0`` (default 1/50); a collapsed building keeps ``height_factor`` (1/4) of
its height and its footprint is expanded ``footprint_factor`` (3/2) times in both horizontal
directions about the building's centroid (the debris spreads into the streets). The drift angle is
``drift_max`` of the response file -- the maximum inter-storey drift angle (``measure:
interstorey``, the CCD contract of the field) -- or, with ``measure: roof``, the roof drift angle
``max|u| / h`` that the study writes.

Output: a NEW layer ``buildings_damaged`` (the intact layer is never touched) with every
attribute of the intact one plus ``drift_max`` (rad) and ``collapsed`` (bool), ``height`` and
``area`` updated for the collapsed buildings, and a CSV with one row per building (its drifts,
periods, state and new height). A building of the layer that the response lacks stops the rule.

(No ``from __future__`` import here: Snakemake prepends its preamble to rule scripts.)
"""

import csv
import logging
import math

import numpy as np
import shapely
from shapely import affinity

from ccd.atomic import atomic_path
from ccd.errors import CCDError
from ccd.shape import BuildingLayer, read_buildings, write_buildings
from solvers.ocm.response import read_response

log = logging.getLogger("apply_damage")

DEFAULTS = {"drift_threshold": 1.0 / 50.0, "height_factor": 0.25, "footprint_factor": 1.5,
            "measure": "interstorey"}
CSV_FIELDS = ("bid", "src_id", "storeys", "height", "height_after", "area", "area_after",
              "drift_max", "roof_drift_max", "drift_max_x", "drift_max_y", "drift_used",
              "threshold", "measure", "collapsed", "T1_x", "T1_y", "t_peak")


def damage_settings(cfg: dict | None) -> dict:
    s = {**DEFAULTS, **(cfg or {})}
    unknown = sorted(set(s) - set(DEFAULTS))
    if unknown:
        raise CCDError("config", f"seismic.damage: unknown keys {unknown}",
                       fix=f"allowed: {sorted(DEFAULTS)}")
    if not s["drift_threshold"] > 0:
        raise CCDError("config", f"seismic.damage.drift_threshold {s['drift_threshold']} <= 0")
    if not (0 < s["height_factor"] <= 1 and s["footprint_factor"] >= 1):
        raise CCDError("config", "seismic.damage: need 0 < height_factor <= 1 and "
                       "footprint_factor >= 1")
    if s["measure"] not in ("interstorey", "roof"):
        raise CCDError("config", f"seismic.damage.measure {s['measure']!r}",
                       fix="'interstorey' or 'roof'")
    return s


def response_table(ds, path="<response>") -> dict[int, dict]:
    """bid -> response values of that building."""
    out = {}
    for b, bid in enumerate(ds["bid"].values.tolist()):
        out[int(bid)] = {k: float(ds[k].values[b]) for k in
                         ("drift_max", "roof_drift_max", "drift_max_x", "drift_max_y", "T1_x",
                          "T1_y", "t_peak") if k in ds}
        out[int(bid)]["failures"] = int(ds["failures"].values[b]) if "failures" in ds else 0
    return out


def apply_damage(layer: BuildingLayer, resp: dict[int, dict], settings: dict,
                 source="<layer>") -> tuple[BuildingLayer, list[dict]]:
    """Damaged copy of ``layer`` and the per-building table (module docstring)."""
    s = damage_settings(settings)
    a = layer.attrs
    bids = np.asarray(a["bid"], dtype=np.int64)
    missing = sorted(set(bids.tolist()) - set(resp))
    if missing:
        raise CCDError(source, f"{len(missing)} buildings have no SRA response",
                       record=f"bid={missing[:10]}",
                       fix="re-run build_ocm_models and run_sra on this building layer")
    key = "drift_max" if s["measure"] == "interstorey" else "roof_drift_max"
    drift = np.array([resp[int(b)][key] for b in bids])
    collapsed = drift > s["drift_threshold"]
    # centroid of each building (all its parts together: one bid may be several records)
    centre = {}
    for bid in np.unique(bids[collapsed]):
        parts = [layer.geometries[i] for i in np.flatnonzero(bids == bid)]
        c = shapely.union_all(parts).centroid
        centre[int(bid)] = (c.x, c.y)
    geoms, height, area = [], np.array(a["height"], float), np.array(a["area"], float)
    f = s["footprint_factor"]
    for i, g in enumerate(layer.geometries):
        if collapsed[i]:
            g = affinity.scale(g, xfact=f, yfact=f, origin=centre[int(bids[i])])
            height[i] *= s["height_factor"]
            area[i] = g.area
        geoms.append(g)
    attrs = dict(a)
    attrs["height"] = height
    attrs["area"] = area
    attrs["drift_max"] = drift
    attrs["collapsed"] = collapsed
    out = BuildingLayer(geoms, attrs, layer.crs, list(layer.history))
    rows = []
    for i in range(len(layer)):
        r = resp[int(bids[i])]
        rows.append({"bid": int(bids[i]), "src_id": str(a["src_id"][i]),
                     "storeys": int(a["storeys"][i]), "height": float(a["height"][i]),
                     "height_after": float(height[i]), "area": float(a["area"][i]),
                     "area_after": float(area[i]), "drift_max": r["drift_max"],
                     "roof_drift_max": r["roof_drift_max"], "drift_max_x": r.get("drift_max_x"),
                     "drift_max_y": r.get("drift_max_y"), "drift_used": float(drift[i]),
                     "threshold": s["drift_threshold"], "measure": s["measure"],
                     "collapsed": bool(collapsed[i]), "T1_x": r.get("T1_x"),
                     "T1_y": r.get("T1_y"), "t_peak": r.get("t_peak")})
    return out, rows


def write_table(path, rows):
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) and math.isfinite(v) else v)
                            for k, v in r.items()})


def run(buildings, response, output_shp, output_csv, settings=None, history=""):
    """Read the intact layer and the response, write the damaged layer and the table."""
    s = damage_settings(settings)
    if str(output_shp).replace(".shp", "") == str(buildings).replace(".shp", ""):
        raise CCDError(output_shp, "the damaged layer would overwrite the intact one",
                       fix="write buildings_damaged.shp")
    layer = read_buildings(buildings)
    try:
        ds = read_response(response)
    except ValueError as exc:
        raise CCDError(response, str(exc).split(": ", 1)[-1]) from None
    resp = response_table(ds, response)
    out, rows = apply_damage(layer, resp, s, source=buildings)
    write_buildings(output_shp, out, history=history)
    write_table(output_csv, rows)
    n_col = int(np.sum(out.attrs["collapsed"]))
    unconv = sum(1 for v in resp.values() if v["failures"])
    if unconv:
        log.warning("%d buildings had record steps that did not converge (see the response's "
                    "`failures`)", unconv)
    log.info("%d of %d buildings collapse (drift > %.4g rad, %s); max drift %.4g rad; wrote %s "
             "and %s", n_col, len(out), s["drift_threshold"], s["measure"],
             float(np.max(out.attrs["drift_max"])), output_shp, output_csv)
    return {"buildings": len(out), "collapsed": n_col}


if "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    try:
        shp = [f for f in smk.output if str(f).endswith(".shp")][0]
        run(smk.input.buildings, smk.input.response, shp, smk.output.summary, smk.params.damage,
            history=snakemake_history(smk))
    except CCDError as exc:
        log.error("%s", exc)
        raise
