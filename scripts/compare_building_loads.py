"""The tsunami loads on each building, damaged minus intact (``building_loads_difference.csv``).

Per building id (``bid``, the same in both cases: arrow iv keeps ids) from the two CCD SHAPE layers
``building_loads_intact`` and ``building_loads_damaged`` (:mod:`scripts.building_loads`): the
maximum horizontal force ``f_h_max`` (N) and the largest wall pressure ``p_max`` (Pa) of each case,
their differences damaged - intact, and ``collapsed`` of the damaged layer (a collapsed building is
a lower, wider block, so its load changes with its shape; its neighbours' with the changed flow).
Buildings that are in only one layer get empty cells for the other.
"""


import csv
import logging
import math

import numpy as np

from ccd.atomic import atomic_path
from ccd.shape import read_buildings

log = logging.getLogger("compare_building_loads")
COLUMNS = ("bid", "collapsed", "f_h_max_intact_N", "f_h_max_damaged_N", "f_h_max_difference_N",
           "p_max_intact_Pa", "p_max_damaged_Pa", "p_max_difference_Pa")


def _per_building(layer, name) -> dict[int, float]:
    out: dict[int, float] = {}
    for b, v in zip(layer.attrs["bid"], layer.attrs[name]):
        out[int(b)] = max(out.get(int(b), -math.inf), float(v))
    return out


def compare_building_loads(intact_shp, damaged_shp, out_csv) -> dict:
    a = read_buildings(intact_shp, required=("bid", "f_h_max", "p_max"))
    b = read_buildings(damaged_shp, required=("bid", "f_h_max", "p_max"))
    fa, fb = _per_building(a, "f_h_max"), _per_building(b, "f_h_max")
    pa, pb = _per_building(a, "p_max"), _per_building(b, "p_max")
    collapsed = {int(k): bool(v) for k, v in zip(b.attrs["bid"], b.attrs.get(
        "collapsed", np.zeros(len(b), bool)))}
    rows = []
    for bid in sorted(set(fa) | set(fb)):
        def diff(x, y):
            return y - x if (x is not None and y is not None) else None
        rows.append([bid, int(collapsed.get(bid, False)), fa.get(bid), fb.get(bid),
                     diff(fa.get(bid), fb.get(bid)), pa.get(bid), pb.get(bid),
                     diff(pa.get(bid), pb.get(bid))])
    with atomic_path(out_csv) as tmp:
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(COLUMNS)
            for r in rows:
                w.writerow(["" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)
                            for v in r])
    d = [r[4] for r in rows if r[4] is not None]
    summary = {"buildings": len(rows), "max_abs_force_difference_N": max(map(abs, d), default=0.0)}
    log.info("damaged - intact: %d buildings, largest |change of the maximum horizontal force| "
             "%.4g N", summary["buildings"], summary["max_abs_force_difference_N"])
    return summary


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    compare_building_loads(smk.input.intact, smk.input.damaged, smk.output[0])
