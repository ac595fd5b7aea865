"""Pictures of arrows (v) and (vi), rendered off screen with pyvista.

* ``tsunami_domain_{case}.png`` -- the study's Fig. 3.5: the analysis domain (terrain, the rasterised
  buildings of the GRID as blocks of one cell each) with the input tsunami in blue (its fluid
  particles).
* ``particle_model_{case}.png`` -- the particle model: a close-up where the input block meets the
  city, seen from the city: ground particles coloured by height, building particles red, fluid blue.

Everything is drawn in the grid's local frame (south-west vertex at the origin): VTK renders in
float32. Large particle sets are subsampled for drawing (``max_points``), never for counting.
"""

import logging

import numpy as np
import pyvista as pv
import shapely
import shapely.ops
import shapely.wkt

from ccd.grid import read_grid
from scripts.rendering import new_plotter, save_screenshot, terrain_mesh
from solvers.sph.particle_file import read_particle_file

log = logging.getLogger("render_tsunami_setup")
pv.OFF_SCREEN = True


def building_blocks(ds_b, ds_e, origin, stride=1) -> pv.PolyData:
    """One box per building cell (dx square, from the ground at its vertex up to the roof)."""
    bh = ds_b["building_height"].values[::stride, ::stride].astype(float)
    e = ds_e["elevation"].values[::stride, ::stride].astype(float)
    x = ds_b["x"].values[::stride] - origin[0]
    y = ds_b["y"].values[::stride] - origin[1]
    d = float(ds_b.attrs["grid_spec"].dx) * stride
    j, i = np.nonzero(bh > 0)
    if j.size == 0:
        return pv.PolyData()
    cx, cy, z0, z1 = x[i], y[j], e[j, i], e[j, i] + bh[j, i]
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
    pts = np.empty((j.size, 8, 3))
    pts[:, :, 0] = cx[:, None] + corners[None, :, 0] * d / 2
    pts[:, :, 1] = cy[:, None] + corners[None, :, 1] * d / 2
    pts[:, :, 2] = np.where(corners[None, :, 2] > 0, z1[:, None], z0[:, None])
    cells = np.hstack([np.full((j.size, 1), 8), np.arange(8 * j.size).reshape(-1, 8)]).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(j.size, pv.CellType.HEXAHEDRON, np.uint8),
                               pts.reshape(-1, 3))
    grid.cell_data["building height"] = bh[j, i]
    return grid.extract_surface(algorithm="dataset_surface")


def _subsample(idx, max_points, rng):
    return idx if idx.size <= max_points else np.sort(rng.choice(idx, max_points, replace=False))


def render_domain(ds_e, ds_b, arrays, attrs, out_png, case, max_points=400_000):
    """Fig. 3.5: the analysis domain with the input tsunami in blue."""
    origin = (float(ds_e["x"][0]), float(ds_e["y"][0]))
    rng = np.random.default_rng(0)
    spec = ds_e.attrs["grid_spec"]
    stride = max(1, int(np.ceil(max(spec.nx, spec.ny) / 1200)))   # keep meshes drawable
    p = new_plotter()
    p.add_mesh(terrain_mesh(ds_e, stride=stride), scalars="elevation", cmap="gist_earth",
               scalar_bar_args={"title": "ground elevation (m)", "color": "black", "vertical": True,
                                "position_x": 0.88, "position_y": 0.25})
    blocks = building_blocks(ds_b, ds_e, origin, stride)
    if blocks.n_points:
        p.add_mesh(blocks, color="lightgrey", show_edges=False)
    fluid = np.flatnonzero(arrays["kind"] == 0)
    sel = _subsample(fluid, max_points, rng)
    pts = np.column_stack([arrays["x"][sel] - origin[0], arrays["y"][sel] - origin[1], arrays["z"][sel]])
    p.add_mesh(pv.PolyData(pts), color="royalblue", point_size=3, opacity=0.6)
    region = shapely.wkt.loads(attrs["input_region_wkt"])
    ring = np.asarray(region.exterior.coords)
    ztop = float(attrs["water_surface_max"])
    line = np.column_stack([ring[:, 0] - origin[0], ring[:, 1] - origin[1], np.full(len(ring), ztop)])
    p.add_mesh(pv.lines_from_points(line), color="navy", line_width=3)
    v = np.asarray(attrs["initial_velocity"], float)
    p.add_text(f"Analysis domain ({case}): {spec.nx - 1:g} x {spec.ny - 1:g} cells of {spec.dx:g} m; "
               f"input tsunami (blue): {int(attrs['n_fluid']):,} fluid particles, "
               f"water up to {ztop:.1f} m, v0 = ({v[0]:g}, {v[1]:g}, {v[2]:g}) m/s",
               color="black", font_size=11)
    p.camera_position = "iso"
    p.camera.elevation = 15
    p.camera.zoom(1.0)
    save_screenshot(p, out_png)


def close_up_window(attrs, ds_e, ds_b):
    """Where the input block meets the city: the point of the input region's edge nearest to the
    centroid of the building cells (the domain centre without buildings); returns the centre, the
    unit vector from there towards the city (local frame) and the half-width of the window (m)."""
    spec = ds_e.attrs["grid_spec"]
    x0, y0, x1, y1 = spec.bounds
    region = shapely.wkt.loads(attrs["input_region_wkt"])
    jj, ii = np.nonzero(ds_b["building_height"].values > 0)
    if ii.size:
        target = shapely.Point(float(ds_b["x"].values[ii].mean()), float(ds_b["y"].values[jj].mean()))
    else:
        target = shapely.Point((x0 + x1) / 2, (y0 + y1) / 2)
    c = shapely.ops.nearest_points(region.boundary, target)[0]
    u = np.array([target.x - c.x, target.y - c.y])
    if np.hypot(*u) < 1e-6:                      # the city is on the region's edge: look inwards
        u = np.array([(x0 + x1) / 2 - c.x, (y0 + y1) / 2 - c.y]) + 1e-3
    u = u / np.hypot(*u)
    half = min(16 * float(attrs["dx"]), (x1 - x0) / 2, (y1 - y0) / 2)
    # shift into the city by half a window: the block's front and the first streets both show
    return (c.x - x0 + 0.5 * half * u[0], c.y - y0 + 0.5 * half * u[1]), u, half


def render_particles(ds_e, ds_b, arrays, attrs, out_png, case, max_points=600_000):
    """The particle model close up where the block meets the city: ground particles brown by height,
    building particles (walls and roofs) red, fluid blue."""
    origin = (float(ds_e["x"][0]), float(ds_e["y"][0]))
    (cx, cy), u, half = close_up_window(attrs, ds_e, ds_b)
    x = arrays["x"] - origin[0]
    y = arrays["y"] - origin[1]
    z = arrays["z"]
    inside = (np.abs(x - cx) <= half) & (np.abs(y - cy) <= half)
    # Building particles: above the ground at a vertex with a building (display only; the counts by
    # part are in particle_counts.csv).
    spec = ds_e.attrs["grid_spec"]
    i = np.clip(np.rint(x / spec.dx).astype(np.int64), 0, spec.nx - 1)
    j = np.clip(np.rint(y / spec.dx).astype(np.int64), 0, spec.ny - 1)
    ground = ds_e["elevation"].values[j, i]
    on_bld = (ds_b["building_height"].values[j, i] > 0) & (z > ground + 0.5 * float(attrs["dx"]))
    rng = np.random.default_rng(1)
    p = new_plotter()
    size = float(np.clip(0.25 * 1600 / (2 * half / float(attrs["dx"])), 3, 14))
    groups = ((inside & (arrays["kind"] == 1) & ~on_bld, {"scalars": "z", "cmap": "copper"}),
              (inside & (arrays["kind"] == 1) & on_bld, {"color": "firebrick"}),
              (inside & (arrays["kind"] == 0), {"color": "royalblue"}))
    for mask, style in groups:
        idx = _subsample(np.flatnonzero(mask), max_points // 3, rng)
        if idx.size == 0:
            continue
        cloud = pv.PolyData(np.column_stack([x[idx], y[idx], z[idx]]))
        cloud["z"] = z[idx]
        kw = dict(style)
        if "scalars" in kw:
            kw["scalar_bar_args"] = {"title": "ground particle z (m)", "color": "black", "vertical": True,
                                     "position_x": 0.88, "position_y": 0.25}
        p.add_mesh(cloud, point_size=size, render_points_as_spheres=True, **kw)
    nb, nf = int(attrs["n_boundary"]), int(attrs["n_fluid"])
    p.add_text(f"Particle model ({case}), close-up {2 * half:.0f} m x {2 * half:.0f} m where the input "
               f"tsunami (blue) meets the buildings (red): dx = {float(attrs['dx']):g} m, "
               f"h = {float(attrs['h']):g} m, {int(attrs['boundary_layers'])} boundary layers\n"
               f"whole model: {nb:,} boundary + {nf:,} fluid particles", color="black", font_size=11)
    zc = float(np.median(z[inside])) if inside.any() else 0.0
    focal = np.array([cx, cy, zc])
    # From the city side, 35 degrees above the horizon, looking at the block's front.
    view = np.array([u[0] * np.cos(np.radians(35)), u[1] * np.cos(np.radians(35)), np.sin(np.radians(35))])
    p.camera_position = [tuple(focal + 4.0 * half * view), tuple(focal), (0.0, 0.0, 1.0)]
    save_screenshot(p, out_png)


def render_tsunami_setup(elevation_path, buildings_grid, particles_path, domain_png, particles_png,
                         case="intact", max_points=400_000):
    ds_e = read_grid(elevation_path, ["elevation"])
    ds_b = read_grid(buildings_grid, ["building_height"])
    arrays, attrs = read_particle_file(particles_path)
    render_domain(ds_e, ds_b, arrays, attrs, domain_png, case, max_points)
    log.info("wrote %s", domain_png)
    render_particles(ds_e, ds_b, arrays, attrs, particles_png, case, max_points)
    log.info("wrote %s", particles_png)


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    render_tsunami_setup(smk.input.elevation, smk.input.buildings, smk.input.particles,
                         smk.output.domain, smk.output.particles, case=smk.wildcards.case,
                         max_points=smk.params.max_points)
