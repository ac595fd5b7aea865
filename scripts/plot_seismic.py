"""Pictures of the seismic stage (rule ``plot_seismic``): the study's Figs. 3.2, 3.3 and 3.4.

* :func:`drift_map` -- Fig. 3.4 left: footprints coloured by the maximum drift angle (matplotlib),
  the collapse threshold r0 marked on the colour bar, collapsed buildings outlined.
* :func:`damage_map` -- Fig. 3.4 right: the modified city model: collapsed shapes (height x 1/4,
  footprint x 3/2) in blue over the transparent original footprints (matplotlib, with the damaged
  heights written beside the colour key).
* :func:`deformed_views` -- Figs. 3.2 and 3.3: every building as its footprint extruded floor by floor,
  each floor outline moved by that floor's displacement magnified 20 times, coloured by the real
  displacement (cm), at the instant of peak response (pyvista, off screen) -- an overview and a
  close-up around the most deformed building. The instant is the stored output time at which the
  sum over buildings of the roof displacement is largest (one snapshot of the whole city, as in the
  study); histories are stored every ``output_dt``, so it is that close to the true instant.

(No ``from __future__`` import here: Snakemake prepends its preamble to rule scripts.)
"""

import logging
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

from ccd.atomic import atomic_path  # noqa: E402
from ccd.shape import read_buildings  # noqa: E402
from solvers.ocm.response import read_response  # noqa: E402

log = logging.getLogger("plot_seismic")


def _patches(geoms):
    return [MplPolygon(np.asarray(g.exterior.coords), closed=True) for g in geoms]


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=150, bbox_inches="tight", format="png")
    plt.close(fig)


def _by_bid(values, bids_resp, bids_layer):
    idx = {int(b): i for i, b in enumerate(bids_resp)}
    return np.array([values[idx[int(b)]] for b in bids_layer])


def drift_map(intact, drift, threshold, out_png, title="Maximum drift angle"):
    """Fig. 3.4 left. ``drift`` per record of ``intact`` (rad)."""
    fig, ax = plt.subplots(figsize=(8, 8))
    vmax = max(float(np.max(drift)), 1.25 * threshold)
    pc = PatchCollection(_patches(intact.geometries), cmap="jet", norm=Normalize(0.0, vmax),
                         edgecolor="k", linewidths=0.3)
    pc.set_array(np.asarray(drift))
    ax.add_collection(pc)
    col = np.asarray(drift) > threshold
    if col.any():
        ax.add_collection(PatchCollection(_patches([g for g, c in zip(intact.geometries, col) if c]),
                                          facecolor="none", edgecolor="red", linewidths=1.5))
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    cb = fig.colorbar(pc, ax=ax, shrink=0.8)
    cb.set_label("max drift angle (rad)")
    cb.ax.axhline(threshold, color="red", lw=2)
    cb.ax.text(-0.6, threshold, f"r0 = {threshold:.3g}", color="red", va="center", ha="right",
               transform=cb.ax.get_yaxis_transform())
    ax.set_title(f"{title}: {int(col.sum())} of {len(drift)} above r0 (red outlines)")
    _save(fig, out_png)


def damage_map(intact, damaged, out_png):
    """Fig. 3.4 right: collapsed shapes in blue over the transparent original footprints."""
    fig, ax = plt.subplots(figsize=(8, 8))
    ax.add_collection(PatchCollection(_patches(intact.geometries), facecolor=(0.6, 0.6, 0.6, 0.25),
                                      edgecolor="0.3", linewidths=0.4))
    col = np.asarray(damaged.attrs["collapsed"], bool)
    if col.any():
        ax.add_collection(PatchCollection(_patches([g for g, c in zip(damaged.geometries, col) if c]),
                                          facecolor=(0.1, 0.3, 0.9, 0.75), edgecolor="navy",
                                          linewidths=0.6))
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_title(f"Modified city model: {int(col.sum())} collapsed (blue: height x 1/4, footprint "
                 "x 3/2); transparent: original")
    _save(fig, out_png)


def peak_instant(ds) -> int:
    """Output-time index at which the sum of the buildings' roof displacements is largest."""
    start = ds["floor_start"].values
    count = ds["floor_count"].values
    roof = start + count - 1
    d = ds["disp"].values[roof]  # (nb, 2, nt)
    return int(np.argmax(np.hypot(d[:, 0], d[:, 1]).sum(axis=0)))


def deformed_mesh(intact, ds, it, magnification, origin, base_of):
    """PolyData of all buildings, floor outlines moved by magnified displacements at index ``it``."""
    import pyvista as pv

    geo = {}
    for g, b in zip(intact.geometries, intact.attrs["bid"]):
        geo.setdefault(int(b), []).append(g)
    ox, oy = origin
    pts, faces, vals = [], [], []
    npt = 0
    start, count = ds["floor_start"].values, ds["floor_count"].values
    fz = ds["floor_z"].values
    disp = ds["disp"].values[:, :, it]
    for b, bid in enumerate(ds["bid"].values):
        s0, n = int(start[b]), int(count[b])
        z = np.concatenate([[0.0], fz[s0:s0 + n]])
        u = np.vstack([[0.0, 0.0], disp[s0:s0 + n]])
        mag = np.hypot(u[:, 0], u[:, 1]) * 100.0  # cm, real
        for poly in geo.get(int(bid), []):
            z0 = base_of(poly)
            ring = np.asarray(poly.exterior.coords)[:-1]
            m = len(ring)
            for k in range(n + 1):
                xy = ring + magnification * u[k]
                pts.append(np.column_stack([xy[:, 0] - ox, xy[:, 1] - oy, np.full(m, z0 + z[k])]))
                vals.append(np.full(m, mag[k]))
            for k in range(n):
                a0, a1 = npt + k * m, npt + (k + 1) * m
                for q in range(m):
                    r = (q + 1) % m
                    faces += [4, a0 + q, a0 + r, a1 + r, a1 + q]
            faces += [m] + list(range(npt + n * m, npt + (n + 1) * m))  # roof polygon
            npt += (n + 1) * m
    if not pts:
        return pv.PolyData()
    mesh = pv.PolyData(np.vstack(pts), faces=np.array(faces))
    mesh.point_data["displacement_cm"] = np.concatenate(vals)
    return mesh


def deformed_views(intact, ds, elevation_path, out_overview, out_closeup, magnification=20.0,
                   radius=60.0):
    """Figs. 3.2 and 3.3 (module docstring)."""
    from ccd.grid import read_grid
    from scripts.rendering import ground_sampler, new_plotter, save_screenshot, terrain_mesh

    it = peak_instant(ds)
    t = float(ds["time"].values[it])
    terrain = None
    if elevation_path and os.path.exists(elevation_path):
        grid = read_grid(elevation_path, ["elevation"])
        origin = (float(grid["x"][0]), float(grid["y"][0]))
        ground = ground_sampler(grid)
        terrain = terrain_mesh(grid)

        def base_of(poly):
            return float(ground(*np.asarray(poly.exterior.coords).T).min())
    else:
        b = np.array([g.bounds for g in intact.geometries])
        origin = (float(b[:, 0].min()), float(b[:, 1].min()))

        def base_of(poly):
            return 0.0
    mesh = deformed_mesh(intact, ds, it, magnification, origin, base_of)
    vmax = max(float(np.max(mesh["displacement_cm"])) if mesh.n_points else 1.0, 1e-3)
    drift = ds["drift_max"].values
    worst = int(np.argmax(drift))
    cx = float(ds["centroid_x"].values[worst]) - origin[0]
    cy = float(ds["centroid_y"].values[worst]) - origin[1]
    for path, close in ((out_overview, False), (out_closeup, True)):
        p = new_plotter()
        if terrain is not None:
            p.add_mesh(terrain, color="tan", opacity=1.0)
        if mesh.n_points:
            p.add_mesh(mesh, scalars="displacement_cm", cmap="jet", clim=[0.0, vmax],
                       scalar_bar_args={"title": "displacement (cm)", "color": "black"})
        p.add_text(f"SRA at t = {t:.1f} s, deformation x {magnification:g}"
                   + (f" (close-up, bid {int(ds['bid'].values[worst])})" if close else ""),
                   color="black", font_size=12)
        p.camera_position = "iso"
        if close:
            zc = float(ds["height"].values[worst]) / 2
            if terrain is not None:
                zc += float(np.asarray(terrain.points[:, 2]).mean())
            p.camera.focal_point = (cx, cy, zc)
            p.camera.position = (cx + radius * 1.5, cy - radius * 1.5, zc + radius * 1.2)
        else:
            p.camera.elevation = 10
            p.camera.zoom(1.2)
        save_screenshot(p, path)
    return t


def plot_seismic(intact_path, damaged_path, response_path, elevation_path, outputs, threshold,
                 magnification=20.0, radius=60.0):
    intact = read_buildings(intact_path)
    damaged = read_buildings(damaged_path)
    ds = read_response(response_path)
    drift = np.asarray(damaged.attrs["drift_max"], float)
    drift_map(intact, drift, threshold, outputs["drift_map"])
    damage_map(intact, damaged, outputs["damage_map"])
    t = deformed_views(intact, ds, elevation_path, outputs["deformed"], outputs["deformed_closeup"],
                       magnification, radius)
    log.info("wrote %s (peak instant t = %.2f s)", ", ".join(map(str, outputs.values())), t)


if "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    plot_seismic(smk.input.intact, smk.input.damaged, smk.input.response,
                 smk.input.get("elevation"), dict(smk.output.items()), smk.params.threshold,
                 smk.params.magnification, smk.params.closeup_radius)
