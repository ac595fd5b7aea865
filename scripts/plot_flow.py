"""Figs. 3.6 and 3.7 of the study: snapshots of the tsunami coloured by flow speed, the intact city
(left) beside the damaged city (right) at the same simulated times.

* ``flow_overview.png`` (Fig. 3.6): the whole analysis domain.
* ``flow_closeup.png`` (Fig. 3.7): a square window of the city (by default centred on the collapsed
  buildings of the damaged case, where the two cases differ; else on the buildings' centroid).

Each panel is rendered off screen with pyvista: the CCD terrain (plain, shaded), the case's buildings
extruded from its SHAPE layer (collapsed ones, when the layer says so, in brown) and the fluid
particles of the frame as spheres coloured by their speed ``|v| = sqrt(vx^2 + vy^2 + vz^2)`` (m s-1).
Panels are assembled with matplotlib: one row per time, one column per case, one colour bar with
the same limits for every panel (``speed_max``, or the 99.5th percentile of the particle speeds in the
shown frames of both cases, so that a few splashes do not wash out the scale).

Times: the frames of both runs are matched by their ``time`` (within ``TIME_TOL``); either the
requested times (each must be a frame time of both runs) or ``n_times`` times spread over the common
span, from ``span/n`` after the first common frame to the last one (the initial state is Fig. 3.5).

Meshes are drawn in the grid's local frame (south-west vertex at the origin): VTK renders in float32.
Frames are read one at a time; ``max_points`` caps the particles drawn per panel (random subsample,
drawing only).
"""

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyvista as pv
import shapely

from ccd.atomic import atomic_path
from ccd.errors import CCDError
from ccd.grid import read_grid
from ccd.shape import read_buildings
from scripts.rendering import extrude_footprints, ground_sampler, new_plotter, terrain_mesh

log = logging.getLogger("plot_flow")
pv.OFF_SCREEN = True

CASES = ("intact", "damaged")
CASE_TITLES = {"intact": "intact city (without structural damage)",
               "damaged": "damaged city (with structural damage)"}
TIME_TOL = 1e-3          # s; frames are written at multiples of the frame interval (>= 0.01 s)
SPEED_CMAP = "turbo"
TERRAIN_COLOUR = "#d8d0bd"
BUILDING_COLOUR = "#b0b0b0"
COLLAPSED_COLOUR = "#8b5a2b"
SPEED_UNITS = "m s-1"
SPEED_SAMPLE = 200_000   # speeds per frame for the colour limit's percentile


# ------------------------------------------------------------------------------------------ frames

def frame_index(frames_dir) -> list[tuple[float, Path]]:
    """(time in s, path) of every ``frame_NNNNNN.nc`` in an SPH frames folder, in file order
    (the ``frames`` folder itself or the run's output folder that holds it;
    :func:`scripts.map_inundation.frame_times`, the workflow's one frame reader)."""
    from scripts.map_inundation import frame_times

    return frame_times(frames_dir)


def read_fluid(path) -> dict[str, np.ndarray]:
    """Positions (m) and speed |v| (m s-1) of the fluid particles of one frame (NaN rows dropped),
    read by :func:`scripts.map_inundation.read_frame`."""
    from scripts.map_inundation import read_frame

    fr = read_frame(path)
    ok = np.isfinite(fr.x) & np.isfinite(fr.y) & np.isfinite(fr.z)
    speed = np.sqrt(fr.vx ** 2 + fr.vy ** 2 + fr.vz ** 2)
    return {"x": fr.x[ok], "y": fr.y[ok], "z": fr.z[ok], "speed": speed[ok], "time": fr.time,
            "dx": fr.dx}


def common_times(indexes: list[list[tuple[float, Path]]], tol: float = TIME_TOL) -> list[float]:
    """The frame times (s) present in every index (matched within ``tol``), from the first index."""
    first, *rest = indexes
    out = []
    for t, _ in first:
        if all(any(abs(t - u) <= tol for u, _ in idx) for idx in rest):
            out.append(t)
    return out


def choose_times(common: list[float], n_times: int = 3, requested=None, tol: float = TIME_TOL,
                 source: str = "config figures.snapshot_times") -> list[float]:
    """The snapshot times (s): ``requested`` checked against ``common``, or ``n_times`` spread times."""
    if not common:
        raise CCDError(None, "the two runs have no frame time in common",
                       fix="run both cases with the same sph.frame_interval")
    if requested:
        out = []
        for t in requested:
            near = min(common, key=lambda u: abs(u - t))
            if abs(near - t) > tol:
                raise CCDError(source, f"no frame of both runs at t = {t} s (common frame times: "
                               f"{', '.join(f'{u:g}' for u in common)})",
                               fix="choose frame times or set the key to null")
            out.append(near)
        return sorted(set(out))
    if n_times < 1:
        raise CCDError(source, f"n_times = {n_times}", fix="ask for at least one snapshot")
    t0, t1 = common[0], common[-1]
    if len(common) <= n_times:
        return list(common)
    targets = [t0 + (k + 1) * (t1 - t0) / n_times for k in range(n_times)]
    out = []
    for t in targets:
        near = min((u for u in common if u not in out), key=lambda u: abs(u - t))
        out.append(near)
    return sorted(out)


def frame_at(index: list[tuple[float, Path]], t: float, tol: float = TIME_TOL) -> Path:
    t_near, path = min(index, key=lambda e: abs(e[0] - t))
    if abs(t_near - t) > tol:
        raise CCDError(path.parent, f"no frame at t = {t} s")
    return path


def sample_speeds(fluid: dict, n: int, rng) -> dict:
    """``fluid`` with at most ``n`` randomly chosen speeds (enough for a percentile)."""
    v = fluid["speed"]
    return {"speed": v if v.size <= n else rng.choice(v, n, replace=False)}


def speed_limit(frames: list[dict], percentile: float = 99.5) -> float:
    """Upper colour limit (m s-1): the ``percentile`` of the speeds, rounded up to 2 significant digits."""
    speeds = [f["speed"] for f in frames if f["speed"].size]
    if not speeds:
        return 1.0
    v = float(np.percentile(np.concatenate(speeds), percentile))
    if not v > 0:
        return 1.0
    mag = 10.0 ** (math.floor(math.log10(v)) - 1)
    return round(math.ceil(v / mag - 1e-9) * mag, 12)   # 1e-9: 3.9 / 0.1 is 38.99999999999999


# ------------------------------------------------------------------------------------------ scene

@dataclass(frozen=True)
class Window:
    """A rectangle in world coordinates of the scenario CRS (m)."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin


def closeup_window(spec, layers: list, centre=None, half_width=None, fluid=None, dx=None) -> Window:
    """The close-up: a square of side ``2 half_width`` (m; default a fifth of the shorter domain side,
    at least 10 m) around ``centre`` (x, y in m), shifted to lie inside the grid.

    Default centre: where the water meets the buildings that matter. The candidates are the collapsed
    buildings of any layer (where the cases differ), else every building of the first layer. With
    ``fluid`` (the particle arrays of the last snapshot of both cases), the centre is the centroid of
    the candidates that the water reaches (a footprint vertex within ``3 dx`` of a particle), else of
    the candidate nearest to the water; without, the centroid of all candidates; without buildings, the
    domain centre."""
    x0, y0, x1, y1 = spec.bounds
    if half_width is None:
        half_width = max(10.0, 0.2 * min(x1 - x0, y1 - y0))
    half_width = min(float(half_width), (x1 - x0) / 2, (y1 - y0) / 2)
    if centre is None:
        collapsed = [g for layer in layers if "collapsed" in layer.attrs
                     for g, c in zip(layer.geometries, layer.attrs["collapsed"]) if c]
        pick = collapsed or [g for layer in layers[:1] for g in layer.geometries]
        if pick and fluid is not None and any(f["x"].size for f in fluid):
            from scipy.spatial import cKDTree

            xy = np.vstack([np.column_stack([f["x"], f["y"]]) for f in fluid])
            tree = cKDTree(xy)
            dist = np.array([tree.query(np.asarray(g.exterior.coords))[0].min() for g in pick])
            reach = 3.0 * (dx if dx and np.isfinite(dx) else spec.dx)
            pick = [g for g, d in zip(pick, dist) if d <= reach] or [pick[int(np.argmin(dist))]]
        if pick:
            c = shapely.MultiPolygon(pick).centroid if len(pick) > 1 else pick[0].centroid
            centre = (c.x, c.y)
        else:
            centre = ((x0 + x1) / 2, (y0 + y1) / 2)
    cx = float(np.clip(centre[0], x0 + half_width, x1 - half_width))
    cy = float(np.clip(centre[1], y0 + half_width, y1 - half_width))
    return Window(cx - half_width, cy - half_width, cx + half_width, cy + half_width)


def _crop_grid(ds, window: Window | None):
    if window is None:
        return ds
    return ds.sel(x=slice(window.xmin, window.xmax), y=slice(window.ymin, window.ymax))


class CityScene:
    """Terrain and buildings of one case, in the local frame of the grid (optionally cropped)."""

    def __init__(self, ds, layer, window: Window | None = None, max_cells: int = 1200):
        self.origin = (float(ds["x"][0]), float(ds["y"][0]))
        sub = _crop_grid(ds, window)
        if sub.sizes["x"] < 2 or sub.sizes["y"] < 2:
            raise CCDError(None, f"the window {window} holds fewer than 2 x 2 grid vertices",
                           fix="enlarge figures.closeup.half_width")
        stride = max(1, int(math.ceil(max(sub.sizes["x"], sub.sizes["y"]) / max_cells)))
        self.terrain = terrain_mesh(sub, stride=stride)
        # terrain_mesh puts the crop's first vertex at 0: move it into the full grid's local frame
        self.terrain.translate((float(sub["x"][0]) - self.origin[0],
                                float(sub["y"][0]) - self.origin[1], 0.0), inplace=True)
        self.window = window
        ground = ground_sampler(ds)
        polys, heights, collapsed = [], [], []
        flags = layer.attrs.get("collapsed", np.zeros(len(layer), bool))
        clip = None if window is None else shapely.box(window.xmin, window.ymin, window.xmax, window.ymax)
        for g, h, c in zip(layer.geometries, layer.attrs["height"], flags):
            parts = [g]
            if clip is not None:
                if not g.intersects(clip):
                    continue
                cut = g.intersection(clip)
                parts = [p for p in getattr(cut, "geoms", [cut]) if p.geom_type == "Polygon" and p.area > 0]
            for p in parts:
                polys.append(p)
                heights.append(float(h))
                collapsed.append(bool(c))
        # Buildings stand on the lowest ground under their corners, so no wall floats (as Fig. 3.1).
        base = [float(ground(*np.asarray(p.exterior.coords).T).min()) for p in polys]
        self.buildings = extrude_footprints(polys, heights, base, self.origin,
                                            scalars=np.asarray(collapsed, float))
        self.n_buildings = len(polys)
        self.n_collapsed = int(np.sum(collapsed))
        b = self.terrain.bounds
        zmax = max(b[5], float(np.max(np.asarray(base) + np.asarray(heights)))) if polys else b[5]
        self.bounds = (b[0], b[1], b[2], b[3], b[4], zmax)

    def local_points(self, fluid: dict, max_points: int, rng) -> tuple[np.ndarray, np.ndarray]:
        """Particles of a frame inside the scene (window) in the local frame, subsampled for drawing."""
        x, y = fluid["x"], fluid["y"]
        keep = np.ones(x.size, bool)
        if self.window is not None:
            w = self.window
            keep = (x >= w.xmin) & (x <= w.xmax) & (y >= w.ymin) & (y <= w.ymax)
        idx = np.flatnonzero(keep)
        if idx.size > max_points:
            idx = np.sort(rng.choice(idx, max_points, replace=False))
        pts = np.column_stack([x[idx] - self.origin[0], y[idx] - self.origin[1], fluid["z"][idx]])
        return pts, fluid["speed"][idx]


def camera_for(bounds, azimuth: float = -1.1, elevation: float = 0.85, view_angle: float = 30.0,
               margin: float = 1.1):
    """A camera position (position, focal point, view up) that frames ``bounds`` (xmin..zmax, m).

    ``azimuth`` (rad, counter-clockwise from east) is the direction from the focal point to the
    camera seen from above: -1.1 rad puts the camera south-south-east of the city, looking north-north-
    west, which in the default scenario faces the incoming wave; ``elevation`` (rad) above the horizon.
    ``view_angle`` is VTK's vertical view angle in degrees."""
    x0, x1, y0, y1, z0, z1 = bounds
    focal = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
    radius = 0.5 * math.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2 + (z1 - z0) ** 2)
    dist = margin * radius / math.sin(math.radians(view_angle) / 2)
    d = np.array([math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth),
                  math.sin(elevation)])
    return [tuple(focal + dist * d), tuple(focal), (0.0, 0.0, 1.0)]


def point_size_px(scene_width_m: float, dx: float, image_width_px: int) -> float:
    """On-screen sphere diameter (px) of a particle of spacing dx, clamped to [2, 24]."""
    if not (dx > 0 and scene_width_m > 0):
        return 3.0
    return float(np.clip(0.75 * image_width_px * dx / scene_width_m, 2.0, 24.0))


def window_outline(ds, window: Window, origin, lift: float = 1.0, n: int = 50) -> pv.PolyData:
    """The close-up window as a closed line draped ``lift`` m above the ground (local frame)."""
    ground = ground_sampler(ds)
    s = np.linspace(0.0, 1.0, n)
    w = window
    xs = np.concatenate([w.xmin + s * w.width, np.full(n, w.xmax), w.xmax - s * w.width, np.full(n, w.xmin)])
    ys = np.concatenate([np.full(n, w.ymin), w.ymin + s * w.height, np.full(n, w.ymax), w.ymax - s * w.height])
    pts = np.column_stack([xs - origin[0], ys - origin[1], ground(xs, ys) + lift])
    return pv.lines_from_points(np.vstack([pts, pts[:1]]))


class FlowRenderer:
    """Renders the particles of successive frames over one scene with one plotter: the terrain and
    buildings are added once and only the particle mesh changes (a new plotter, or adding and
    removing actors, costs a render each)."""

    def __init__(self, scene: CityScene, clim, camera, size=(900, 620), point_size: float = 4.0,
                 outline=None, scalar_bar: dict | None = None, clock: bool = False):
        self.plotter = p = new_plotter(size)
        if outline is not None:
            p.add_mesh(outline, color="red", line_width=3)
        p.add_mesh(scene.terrain, color=TERRAIN_COLOUR, smooth_shading=True)
        if scene.buildings.n_points:
            p.add_mesh(scene.buildings, scalars="value", cmap=[BUILDING_COLOUR, COLLAPSED_COLOUR],
                       clim=[0.0, 1.0], show_scalar_bar=False)
        self.cloud = pv.PolyData(np.full((1, 3), np.nan))
        self.cloud["speed"] = np.zeros(1)
        p.add_mesh(self.cloud, scalars="speed", cmap=SPEED_CMAP, clim=list(clim), point_size=point_size,
                   render_points_as_spheres=True, show_scalar_bar=scalar_bar is not None,
                   scalar_bar_args=scalar_bar or {})
        self.clock = p.add_text("", color="black", font_size=11, position="upper_left") if clock else None
        p.camera_position = camera
        self.camera = camera

    def render(self, points: np.ndarray, speed: np.ndarray, text: str | None = None) -> np.ndarray:
        """One image (height, width, 3) of these particles (local frame) coloured by ``speed``."""
        if points.shape[0] == 0:   # no particle in view: draw none (a NaN point is not drawn)
            points, speed = np.full((1, 3), np.nan), np.zeros(1)
        new = pv.PolyData(points)
        new["speed"] = speed
        self.cloud.copy_from(new)
        self.cloud.set_active_scalars("speed")
        if self.clock is not None and text is not None:
            self.clock.SetText(2, text)   # corner 2: upper left
        self.plotter.camera_position = self.camera
        self.plotter.render()   # screenshot() alone returns the last rendered image
        return np.asarray(self.plotter.screenshot(return_img=True))[..., :3].copy()

    def close(self) -> None:
        self.plotter.close()


# ------------------------------------------------------------------------------------------ figure

def crop_to_content(images, background=(255, 255, 255), pad: int = 6):
    """The same crop of every panel: the union of the boxes holding non-background pixels (+ pad)."""
    flat = [im for row in images for im in row]
    mask = np.zeros(flat[0].shape[:2], bool)
    for im in flat:
        mask |= np.any(im != np.asarray(background, im.dtype), axis=-1)
    if not mask.any():
        return images
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, mask.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, mask.shape[1])
    return [[im[r0:r1, c0:c1] for im in row] for row in images]


def compose_panels(images, row_labels, col_labels, clim, title, out_png, history="",
                   colour_label=f"flow speed |v| ({SPEED_UNITS})", legend_collapsed=False) -> Path:
    """Grid of rendered panels (rows x cols) with labels and one shared speed colour bar, as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch

    images = crop_to_content(images)
    nr, nc = len(images), len(images[0])
    h, w = images[0][0].shape[:2]
    fig_w = 5.2 * nc
    fig_h = 0.93 * fig_w / nc * h / w * nr + 1.85
    fig, axes = plt.subplots(nr, nc, figsize=(fig_w, fig_h), squeeze=False)
    for r in range(nr):
        for c in range(nc):
            ax = axes[r][c]
            ax.imshow(images[r][c])
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                ax.set_title(col_labels[c], fontsize=10)
            if c == 0:
                ax.set_ylabel(row_labels[r], fontsize=10)
    fig.suptitle(title, fontsize=11, y=1 - 0.12 / fig_h, va="top")
    fig.subplots_adjust(left=0.05, right=0.98, top=1 - 0.8 / fig_h, bottom=1.05 / fig_h,
                        wspace=0.03, hspace=0.04)
    cax = fig.add_axes([0.3, 0.55 / fig_h, 0.4, 0.16 / fig_h])
    sm = ScalarMappable(Normalize(*clim), plt.get_cmap(SPEED_CMAP))
    fig.colorbar(sm, cax=cax, orientation="horizontal", label=colour_label, extend="max")
    handles = [Patch(color=BUILDING_COLOUR, label="building")]
    if legend_collapsed:
        handles.append(Patch(color=COLLAPSED_COLOUR, label="collapsed building"))
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(0.02, 0.45 / fig_h), fontsize=8,
               frameon=False)
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=110, metadata={"Description": history} if history else None)
    plt.close(fig)
    return Path(out_png)


def plot_flow(frames_dirs: dict, elevation_path, buildings_paths: dict, overview_png, closeup_png,
              n_times: int = 3, times=None, speed_max=None, closeup=None, panel_size=(900, 620),
              max_points: int = 300_000, history: str = "") -> dict:
    """Write Figs. 3.6 (overview) and 3.7 (close-up). ``frames_dirs`` and ``buildings_paths`` map each
    case (``intact``, ``damaged``) to its SPH frames folder and building SHAPE layer; ``closeup`` is
    ``{"x", "y", "half_width"}`` (m, each may be None). Returns the chosen times and colour limits."""
    cases = [c for c in CASES if c in frames_dirs] + [c for c in frames_dirs if c not in CASES]
    if set(cases) != set(buildings_paths):
        raise CCDError(None, f"cases of the frames {sorted(frames_dirs)} and of the buildings "
                       f"{sorted(buildings_paths)} differ")
    ds = read_grid(elevation_path, ["elevation"])
    spec = ds.attrs["grid_spec"]
    layers = {c: read_buildings(buildings_paths[c]) for c in cases}
    indexes = {c: frame_index(frames_dirs[c]) for c in cases}
    chosen = choose_times(common_times([indexes[c] for c in cases]), n_times, times)
    log.info("snapshot times: %s s", ", ".join(f"{t:g}" for t in chosen))
    paths = {(c, t): frame_at(indexes[c], t) for c in cases for t in chosen}
    # Frames are read when drawn (a full-resolution frame is ~10^7 numbers); the colour limit comes
    # from a first pass over subsampled speeds.
    rng = np.random.default_rng(0)
    vmax = (float(speed_max) if speed_max else
            speed_limit([sample_speeds(read_fluid(p), SPEED_SAMPLE, rng) for p in paths.values()]))
    last = [read_fluid(paths[(c, chosen[-1])]) for c in cases]
    clim = (0.0, vmax)
    dx = next((f["dx"] for f in last if np.isfinite(f["dx"])), spec.dx)
    cc = closeup or {}
    centre = None if cc.get("x") is None or cc.get("y") is None else (cc["x"], cc["y"])
    window = closeup_window(spec, [layers[c] for c in reversed(cases)], centre, cc.get("half_width"),
                            fluid=last, dx=dx)
    del last
    info = {"times": chosen, "clim": clim, "window": window}
    any_collapsed = any("collapsed" in layers[c].attrs and np.any(layers[c].attrs["collapsed"])
                        for c in cases)
    for out_png, win, what in ((overview_png, None, "Overview"), (closeup_png, window, "Close-up")):
        scenes = {c: CityScene(ds, layers[c], win, max_cells=max(50, panel_size[0] // 2)) for c in cases}
        camera = camera_for(scenes[cases[0]].bounds)
        width_m = spec.bounds[2] - spec.bounds[0] if win is None else win.width
        psize = point_size_px(width_m, dx, panel_size[0])
        outline = window_outline(ds, window, scenes[cases[0]].origin) if win is None else None
        images = [[None] * len(cases) for _ in chosen]
        for k, c in enumerate(cases):
            r = FlowRenderer(scenes[c], clim, camera, panel_size, psize, outline)
            for i, t in enumerate(chosen):
                images[i][k] = r.render(*scenes[c].local_points(read_fluid(paths[(c, t)]), max_points, rng))
            r.close()
        where = ("whole domain, red: the close-up" if win is None else
                 f"{win.width:.0f} m x {win.height:.0f} m around ({(win.xmin + win.xmax) / 2:.0f}, "
                 f"{(win.ymin + win.ymax) / 2:.0f}) m")
        compose_panels(images, [f"t = {t:.2f} s" for t in chosen], [CASE_TITLES.get(c, c) for c in cases],
                       clim, f"{what} of the tsunami ({where}); colour: flow speed", out_png, history,
                       legend_collapsed=any_collapsed)
        log.info("wrote %s", out_png)
    return info


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    prm = smk.params.figures
    plot_flow({"intact": smk.input.frames_intact, "damaged": smk.input.frames_damaged},
              smk.input.elevation,
              {"intact": smk.input.buildings_intact, "damaged": smk.input.buildings_damaged},
              smk.output.overview, smk.output.closeup, n_times=prm["n_snapshots"],
              times=prm["snapshot_times"], speed_max=prm["speed_max"], closeup=prm["closeup"],
              panel_size=tuple(prm["panel_size"]), max_points=prm["max_points"],
              history=snakemake_history(smk))
