"""Maps of the tsunami loads on the buildings (matplotlib, Agg): ``building_loads.png``.

One row per case: (1) the buildings filled by their maximum horizontal force ``f_h_max`` (kN; the
same colour limits for both cases; outlined only where the water never touched), with an arrow for
the direction of the force at its maximum; (2) the largest wall pressure ``p_max`` (kPa); (3) the
SPH force against the design-code drag estimate ``f_design = 0.5 rho Cd B (h u^2)max`` per building,
log-log, with the 1:1 line (scripts/building_loads.py). Over a hill shade of the ground.
"""

import logging

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from ccd.grid import read_grid  # noqa: E402
from ccd.shape import read_buildings  # noqa: E402
from scripts.plot_inundation import (CASES, _axes_labels, _building_paths, _colorbar, _crs_name,  # noqa: E402
                                     _extent, _hillshade, _robust_max, _save)

log = logging.getLogger("plot_building_loads")


def plot_building_loads(load_layers: dict, elevation_path, out_png, history: str = ""):
    cases = [c for c in CASES if c in load_layers]
    layers = {c: read_buildings(load_layers[c], required=("bid", "f_h_max", "p_max")) for c in cases}
    elev = read_grid(elevation_path, ["elevation"])
    extent = _extent(elev)
    crs_name = _crs_name(elev)
    fmax = _robust_max(np.concatenate([layers[c].attrs["f_h_max"] for c in cases])) / 1e3
    pmax = _robust_max(np.concatenate([layers[c].attrs["p_max"] for c in cases])) / 1e3
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    pw = 4.2
    ph = max(pw * height / width, 3.0) + 0.5
    fig, axes = plt.subplots(len(cases), 3, figsize=(3 * pw + 1.2, len(cases) * ph + 0.6),
                             squeeze=False)
    for r, c in enumerate(cases):
        lay = layers[c]
        wet = np.asarray(lay.attrs["wetted"], bool)
        paths = _building_paths(lay)
        for k, (name, vmax, cmap, label) in enumerate(
                (("f_h_max", fmax, "inferno_r", "max horizontal force (kN)"),
                 ("p_max", pmax, "viridis", "max wall pressure (kPa)"))):
            ax = axes[r][k]
            _hillshade(ax, elev, extent)
            v = np.asarray(lay.attrs[name], float) / 1e3
            coll = PathCollection(paths, cmap=cmap, norm=Normalize(0, vmax), edgecolors="black",
                                  linewidths=0.4, zorder=3)
            coll.set_array(np.where(wet, v, np.nan))
            coll.cmap.set_bad("none")
            ax.add_collection(coll)
            if name == "f_h_max" and wet.any():
                cx = np.array([g.centroid.x for g in lay.geometries])[wet]
                cy = np.array([g.centroid.y for g in lay.geometries])[wet]
                fx = np.asarray(lay.attrs["fx_at_max"], float)[wet]
                fy = np.asarray(lay.attrs["fy_at_max"], float)[wet]
                n = np.hypot(fx, fy)
                ok = n > 0
                ax.quiver(cx[ok], cy[ok], (fx / n)[ok], (fy / n)[ok], color="tab:cyan", scale=30,
                          width=0.004, zorder=4)
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
            ax.set_title(f"{c}: {label}", fontsize=9)
            _colorbar(fig, coll, ax, label)
            _axes_labels(ax, crs_name, xlabel=r == len(cases) - 1, ylabel=k == 0)
        ax = axes[r][2]
        f = np.asarray(lay.attrs["f_h_max"], float)
        d = np.asarray(lay.attrs["f_design"], float)
        ok = wet & np.isfinite(d) & (d > 0) & (f > 0)
        if ok.any():
            ax.loglog(d[ok] / 1e3, f[ok] / 1e3, "o", ms=4, color="tab:red", label="buildings")
            lo = min(d[ok].min(), f[ok].min()) / 1e3
            hi = max(d[ok].max(), f[ok].max()) / 1e3
            ax.loglog([lo, hi], [lo, hi], "k--", lw=0.8, label="1:1")
            ratio = f[ok] / d[ok]
            ax.set_title(f"{c}: SPH vs 0.5 rho Cd B (h u^2)max; median ratio {np.median(ratio):.2f}",
                         fontsize=9)
            ax.legend(fontsize=8)
        else:
            ax.set_title(f"{c}: no wetted building with a design estimate", fontsize=9)
        ax.set_xlabel("design-code drag estimate (kN)", fontsize=8)
        ax.set_ylabel("SPH maximum horizontal force (kN)", fontsize=8)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Tsunami loads on the buildings: " + " vs ".join(cases), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, out_png, history)


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    plot_building_loads({"intact": smk.input.intact, "damaged": smk.input.damaged},
                        smk.input.elevation, smk.output[0], history=snakemake_history(smk))
