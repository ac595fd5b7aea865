"""Maps of the CCD products of the tsunami (matplotlib, Agg) and the gauge time series.

* ``inundation_maps.png``: maximum inundation depth (m), maximum flow speed (m s-1) and arrival time
  (s) of each case (one row per case, one column per quantity; the colour limits of a column are the
  same for both cases, so that the rows compare directly). Never-wet cells are left blank (depth and
  speed 0, arrival NaN: scripts/map_inundation.py) over a grey hill shade of the ground elevation.
* ``inundation_difference.png``: damaged minus intact (scripts/compare_cases.py) of the three
  quantities, diverging colours centred on 0 with symmetric limits (the 99th percentile of |difference|
  over the cells where it is non-zero), and ``wet_change`` (cells wet only in one case).
* ``gauges.png``: depth (m) and speed (m s-1) against time (s) at every gauge of the config, both
  cases in one axis (intact solid, damaged dashed).

Axes are eastings and northings (m) of the scenario CRS, named in the axis labels. Building outlines
come from the case's SHAPE layer; a layer with ``collapsed`` (the damaged case) fills the collapsed
buildings in brown. Cells of the grid are drawn as squares centred on the grid vertices.
"""

import logging
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402
from matplotlib.colors import LightSource, ListedColormap, TwoSlopeNorm, Normalize  # noqa: E402
from matplotlib.path import Path as MplPath  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ccd.atomic import atomic_path  # noqa: E402
from ccd.errors import CCDError  # noqa: E402
from ccd.grid import read_grid  # noqa: E402
from ccd.shape import read_buildings  # noqa: E402
from scripts._common import read_csv_rows  # noqa: E402

log = logging.getLogger("plot_inundation")

CASES = ("intact", "damaged")
QUANTITIES = {  # layer -> (title, units, colour map, colour bar label)
    "max_depth": ("maximum inundation depth", "m", "Blues", "depth"),
    "max_speed": ("maximum flow speed", "m s-1", "viridis", "speed"),
    "arrival_time": ("arrival time", "s", "plasma_r", "arrival time"),
    "max_momentum_flux": ("maximum momentum flux", "m3 s-2", "magma_r", "depth x speed^2"),
}
DIFFERENCES = {
    "max_depth_difference": ("maximum depth, damaged - intact", "m"),
    "max_speed_difference": ("maximum speed, damaged - intact", "m s-1"),
    "arrival_time_difference": ("arrival time, damaged - intact", "s"),
}
COLLAPSED_COLOUR = "#8b5a2b"
GAUGE_COLUMNS = ("gauge", "x_m", "y_m", "time_s", "depth_m", "speed_m_s")
CASE_STYLE = {"intact": {"color": "tab:blue", "ls": "-"}, "damaged": {"color": "tab:orange", "ls": "--"}}


# ------------------------------------------------------------------------------------------ helpers

def _extent(ds):
    """imshow extent (m): cells of side dx centred on the vertices."""
    x, y = ds["x"].values, ds["y"].values
    d = float(ds.attrs["grid_spec"].dx)
    return (x[0] - d / 2, x[-1] + d / 2, y[0] - d / 2, y[-1] + d / 2)


def _crs_name(ds) -> str:
    crs = ds.attrs["crs"]
    epsg = crs.to_epsg()
    return f"EPSG:{epsg}" if epsg else crs.name


def _colorbar(fig, im, ax, label, **kw):
    """A colour bar exactly as tall as the map beside it."""
    cax = ax.inset_axes([1.03, 0.0, 0.05, 1.0])
    cb = fig.colorbar(im, cax=cax, **kw)
    cb.set_label(label, fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return cb


def _axes_labels(ax, crs_name, xlabel=True, ylabel=True):
    if xlabel:
        ax.set_xlabel(f"easting x (m, {crs_name})", fontsize=8)
    if ylabel:
        ax.set_ylabel(f"northing y (m, {crs_name})", fontsize=8)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.tick_params(labelsize=7)
    for lab in ax.get_xticklabels():
        lab.set_rotation(30)


def _hillshade(ax, elevation_ds, extent):
    if elevation_ds is None:
        return
    z = elevation_ds["elevation"].values.astype(float)
    d = float(elevation_ds.attrs["grid_spec"].dx)
    z = np.nan_to_num(z, nan=float(np.nanmean(z)))
    # rows run south to north (origin="lower"): flip into the image convention (row 0 north) of
    # LightSource, so that the light comes from the north-west, and back
    shade = LightSource(azdeg=315, altdeg=45).hillshade(z[::-1], dx=d, dy=d)[::-1]
    ax.imshow(shade, origin="lower", extent=extent, cmap="gray", vmin=-0.3, vmax=1.3, alpha=0.6,
              interpolation="nearest")


def _building_paths(layer):
    paths = []
    for g in layer.geometries:
        rings = [np.asarray(g.exterior.coords)] + [np.asarray(r.coords) for r in g.interiors]
        verts = np.vstack(rings)
        codes = np.concatenate([[MplPath.MOVETO] + [MplPath.LINETO] * (len(r) - 2) + [MplPath.CLOSEPOLY]
                                for r in rings])
        paths.append(MplPath(verts, codes))
    return paths


def draw_buildings(ax, layer, edge="black", lw=0.5):
    """Outlines of a building layer; collapsed buildings (if the layer says) filled brown."""
    if layer is None or not len(layer):
        return
    paths = _building_paths(layer)
    collapsed = np.asarray(layer.attrs.get("collapsed", np.zeros(len(layer), bool)), bool)
    faces = [COLLAPSED_COLOUR if c else "none" for c in collapsed]
    ax.add_collection(PathCollection(paths, facecolors=faces, edgecolors=edge, linewidths=lw, zorder=3))


def _save(fig, out_png, history: str) -> Path:
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=120, metadata={"Description": history} if history else None)
    plt.close(fig)
    return Path(out_png)


def _robust_max(values, percentile=None) -> float:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 1.0
    m = float(np.percentile(v, percentile)) if percentile else float(v.max())
    return m if m > 0 else 1.0


# ------------------------------------------------------------------------------------------ maps

def plot_maps(inundation_paths: dict, buildings_paths: dict, out_png, elevation_path=None,
              history: str = "") -> Path:
    """Max depth, max speed, arrival time and max momentum flux of each case (rows) with building
    outlines."""
    cases = [c for c in CASES if c in inundation_paths] + [c for c in inundation_paths if c not in CASES]
    grids = {c: read_grid(inundation_paths[c], list(QUANTITIES)) for c in cases}
    specs = {c: g.attrs["grid_spec"] for c, g in grids.items()}
    ref = specs[cases[0]]
    for c in cases[1:]:
        if specs[c] != ref:
            raise CCDError(inundation_paths[c], f"grid {specs[c]} differs from the {cases[0]} case's {ref}",
                           fix="map both cases onto the same CCD grid")
    layers = {c: read_buildings(buildings_paths[c]) if c in buildings_paths else None for c in cases}
    elev = read_grid(elevation_path, ["elevation"]) if elevation_path else None
    ds0 = grids[cases[0]]
    extent = _extent(ds0)
    crs_name = _crs_name(ds0)
    limits = {}
    for q in QUANTITIES:
        vals = np.concatenate([grids[c][q].values.ravel() for c in cases])
        if q == "arrival_time":
            fin = vals[np.isfinite(vals)]
            limits[q] = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
            if limits[q][1] <= limits[q][0]:
                limits[q] = (limits[q][0], limits[q][0] + 1.0)
        else:
            limits[q] = (0.0, _robust_max(vals))
    width = extent[1] - extent[0]
    height = extent[3] - extent[2]
    panel_w = 4.0
    panel_h = panel_w * height / width + 0.5
    ncol = len(QUANTITIES)
    fig, axes = plt.subplots(len(cases), ncol, figsize=(ncol * panel_w + 0.6, len(cases) * panel_h + 0.6),
                             squeeze=False, sharex=True, sharey=True)
    for r, c in enumerate(cases):
        g = grids[c]
        for k, (q, (title, units, cmap, short)) in enumerate(QUANTITIES.items()):
            ax = axes[r][k]
            _hillshade(ax, elev, extent)
            a = g[q].values.astype(float)
            if q != "arrival_time":
                a = np.where(a > 0, a, np.nan)   # never-wet cells blank
            im = ax.imshow(a, origin="lower", extent=extent, cmap=cmap, interpolation="nearest",
                           norm=Normalize(*limits[q]))
            draw_buildings(ax, layers[c])
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
            ax.set_title(f"{c}: {title}", fontsize=9)
            _colorbar(fig, im, ax, f"{short} ({units})")
            _axes_labels(ax, crs_name, xlabel=r == len(cases) - 1, ylabel=k == 0)
    if any(lay is not None and "collapsed" in lay.attrs and lay.attrs["collapsed"].any()
           for lay in layers.values()):
        fig.legend(handles=[Patch(facecolor=COLLAPSED_COLOUR, edgecolor="black", label="collapsed building"),
                            Patch(facecolor="none", edgecolor="black", label="building")],
                   loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle("Tsunami inundation: " + " vs ".join(cases) + " (blank: never wet)", fontsize=11)
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    out = _save(fig, out_png, history)
    log.info("wrote %s", out_png)
    return out


def plot_difference(difference_path, out_png, buildings_paths: dict | None = None, elevation_path=None,
                    history: str = "") -> Path:
    """Damaged minus intact of the three quantities, and where only one case is wet."""
    ds = read_grid(difference_path, list(DIFFERENCES) + ["wet_change"])
    elev = read_grid(elevation_path, ["elevation"]) if elevation_path else None
    buildings_paths = buildings_paths or {}
    intact = read_buildings(buildings_paths["intact"]) if "intact" in buildings_paths else None
    damaged = read_buildings(buildings_paths["damaged"]) if "damaged" in buildings_paths else None
    extent = _extent(ds)
    crs_name = _crs_name(ds)
    width, height = extent[1] - extent[0], extent[3] - extent[2]
    panel_w = 4.4
    panel_h = panel_w * height / width + 0.5
    fig, axes = plt.subplots(2, 2, figsize=(2 * panel_w + 0.6, 2 * panel_h + 0.6), sharex=True,
                             sharey=True)
    panels = list(DIFFERENCES.items()) + [("wet_change", ("wet in one case only", "1"))]
    for k, (ax, (name, (title, units))) in enumerate(zip(axes.ravel(), panels)):
        _hillshade(ax, elev, extent)
        a = ds[name].values.astype(float)
        if name == "wet_change":
            a = np.where(a != 0, a, np.nan)
            cmap = ListedColormap(["tab:blue", "white", "tab:red"])
            im = ax.imshow(a, origin="lower", extent=extent, cmap=cmap, vmin=-1.5, vmax=1.5,
                           interpolation="nearest")
            cb = _colorbar(fig, im, ax, "", ticks=[-1, 0, 1])
            cb.ax.set_yticklabels(["wet only\nintact", "same", "wet only\ndamaged"], fontsize=7)
            n_plus, n_minus = int(np.sum(a == 1)), int(np.sum(a == -1))
            ax.set_title(f"{title}: +{n_plus} / -{n_minus} cells", fontsize=9)
        else:
            nz = a[np.isfinite(a) & (a != 0)]
            lim = _robust_max(np.abs(nz), 99.0) if nz.size else 1.0
            plot = np.where(a != 0, a, np.nan)
            im = ax.imshow(plot, origin="lower", extent=extent, cmap="RdBu_r", interpolation="nearest",
                           norm=TwoSlopeNorm(0.0, -lim, lim))
            _colorbar(fig, im, ax, f"difference ({units})", extend="both")
            ax.set_title(title, fontsize=9)
        draw_buildings(ax, intact, edge="0.35", lw=0.4)
        if damaged is not None and "collapsed" in damaged.attrs:
            draw_buildings(ax, damaged.subset(damaged.attrs["collapsed"]), lw=0.5)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        _axes_labels(ax, crs_name, xlabel=k >= 2, ylabel=k % 2 == 0)
    fig.suptitle("Effect of the earthquake damage on the tsunami (damaged - intact; blank: no change; "
                 "brown: collapsed buildings)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    out = _save(fig, out_png, history)
    log.info("wrote %s", out_png)
    return out


# ------------------------------------------------------------------------------------------ gauges

def read_gauges_csv(path) -> dict[str, dict[str, np.ndarray]]:
    """{gauge: {"x", "y", "time", "depth", "speed"}} from a gauges CSV of scripts/extract_gauges.py."""
    path = Path(path)
    rows = read_csv_rows(path, GAUGE_COLUMNS, "the rule extract_gauges (scripts/extract_gauges.py)")
    out: dict[str, dict[str, list]] = {}
    for i, r in enumerate(rows):
        try:
            g = out.setdefault(r["gauge"], {"x": float(r["x_m"]), "y": float(r["y_m"]), "time": [],
                                            "depth": [], "speed": []})
            g["time"].append(float(r["time_s"]))
            g["depth"].append(float(r["depth_m"]))
            g["speed"].append(float(r["speed_m_s"]))
        except ValueError as exc:
            raise CCDError(path, f"not a number ({exc})", record=f"row {i + 2}") from exc
    return {k: {kk: np.asarray(vv, float) if isinstance(vv, list) else vv for kk, vv in v.items()}
            for k, v in out.items()}


def plot_gauges(gauge_paths: dict, out_png, history: str = "") -> Path:
    """Depth and speed time series at every gauge, both cases in the same axes."""
    cases = [c for c in CASES if c in gauge_paths] + [c for c in gauge_paths if c not in CASES]
    data = {c: read_gauges_csv(gauge_paths[c]) for c in cases}
    names = list(data[cases[0]])
    for c in cases[1:]:
        if set(data[c]) != set(names):
            raise CCDError(gauge_paths[c], f"gauges {sorted(data[c])} differ from the {cases[0]} case's "
                           f"{sorted(names)}", fix="extract both cases with the same config products.gauges")
    if not names:
        raise CCDError(gauge_paths[cases[0]], "no gauge rows", fix="add gauges to config products.gauges")
    fig, axes = plt.subplots(len(names), 2, figsize=(10, 1.9 * len(names) + 1.0), sharex=True,
                             squeeze=False)
    for r, name in enumerate(names):
        for c in cases:
            g = data[c][name]
            st = CASE_STYLE.get(c, {})
            axes[r][0].plot(g["time"], g["depth"], label=c, **st)
            axes[r][1].plot(g["time"], g["speed"], label=c, **st)
        g = data[cases[0]][name]
        axes[r][0].set_ylabel(f"{name}\ndepth (m)", fontsize=8)
        axes[r][1].set_ylabel("speed (m s-1)", fontsize=8)
        axes[r][0].set_title(f"gauge {name} at ({g['x']:.1f}, {g['y']:.1f}) m", fontsize=8, loc="left")
        for ax in axes[r]:
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
            ax.set_ylim(bottom=0)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][1].legend(fontsize=8, loc="upper right")
    fig.suptitle("Flow depth and speed at the gauges (" + ", ".join(cases) + ")", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    out = _save(fig, out_png, history)
    log.info("wrote %s (%d gauges)", out_png, len(names))
    return out


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    hist = snakemake_history(smk)
    what = smk.params.what
    if what == "maps":
        plot_maps({"intact": smk.input.intact, "damaged": smk.input.damaged},
                  {"intact": smk.input.buildings_intact, "damaged": smk.input.buildings_damaged},
                  smk.output[0], elevation_path=smk.input.elevation, history=hist)
    elif what == "difference":
        plot_difference(smk.input.difference, smk.output[0],
                        {"intact": smk.input.buildings_intact, "damaged": smk.input.buildings_damaged},
                        elevation_path=smk.input.elevation, history=hist)
    elif what == "gauges":
        plot_gauges({"intact": smk.input.intact, "damaged": smk.input.damaged}, smk.output[0], history=hist)
    else:
        raise ValueError(f"plot_inundation: unknown params.what {what!r}")
