"""An animation of the tsunami of one case: the fluid particles coloured by flow speed over the terrain
and buildings (the overview of Fig. 3.6, frame by frame), as an animated GIF (imageio + Pillow).

At most ``max_frames`` frames of the run are shown, evenly spread over its frames, always with the
first and the last; the animation plays at ``fps`` frames per second of animation. The colour limits
stay fixed over the animation: ``speed_max`` (m s-1), or the 99.5th percentile of the particle speeds
in the shown frames of this case (an animation depends on its own case only, so that a change of the
damage settings never redraws the intact case). ``size`` is the image size in pixels; particles per
image are capped at ``max_points`` (random subsample, drawing only).

The scene, camera, point size and renderer are those of :mod:`scripts.plot_flow` (one plotter for
every image; only the particles change).
"""

import logging
from pathlib import Path

import numpy as np
import pyvista as pv

from ccd.atomic import atomic_path
from ccd.errors import CCDError
from ccd.grid import read_grid
from ccd.shape import read_buildings
from scripts.plot_flow import (SPEED_SAMPLE, CityScene, FlowRenderer, camera_for, frame_index,
                               point_size_px, read_fluid, sample_speeds, speed_limit)

log = logging.getLogger("animate_flow")
pv.OFF_SCREEN = True


def pick_frames(n_available: int, max_frames: int) -> list[int]:
    """Indices of at most ``max_frames`` frames evenly spread over ``n_available``, first and last kept."""
    if max_frames < 2:
        raise CCDError("config figures.animation.max_frames", f"{max_frames} < 2",
                       fix="ask for at least 2 frames")
    if n_available <= max_frames:
        return list(range(n_available))
    return sorted(set(np.rint(np.linspace(0, n_available - 1, max_frames)).astype(int).tolist()))


def gif_page(gif_path, out_html, title: str) -> None:
    """A self-contained HTML page showing the GIF (data URI): the Snakemake report shows HTML inline,
    a GIF only as a download."""
    import base64
    import html

    data = base64.b64encode(Path(gif_path).read_bytes()).decode()
    text = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title></head>"
            f"<body style='margin:0;font-family:sans-serif'><p>{html.escape(title)}</p>"
            f"<img alt='{html.escape(title)}' style='max-width:100%' src='data:image/gif;base64,{data}'>"
            "</body></html>\n")
    with atomic_path(out_html) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def animate_flow(frames_dir, elevation_path, buildings_path, out_gif, case: str = "intact",
                 max_frames: int = 60, fps: float = 6.0, size=(640, 440), speed_max=None,
                 max_points: int = 200_000, history: str = "", out_html=None) -> dict:
    """Write the GIF (and, with ``out_html``, a page showing it); returns the frame times shown (s)
    and the colour limits (m s-1)."""
    import imageio.v3 as iio

    ds = read_grid(elevation_path, ["elevation"])
    spec = ds.attrs["grid_spec"]
    layer = read_buildings(buildings_path)
    index = frame_index(frames_dir)
    sel = [index[k] for k in pick_frames(len(index), max_frames)]
    rng = np.random.default_rng(0)
    # two passes over the frames (subsampled speeds for the colour limit, then drawing) so that only
    # one frame is in memory at a time
    vmax = (float(speed_max) if speed_max else
            speed_limit([sample_speeds(read_fluid(p), SPEED_SAMPLE, rng) for _, p in sel]))
    clim = (0.0, vmax)
    # a terrain vertex every ~2 pixels is all an image of this size shows
    scene = CityScene(ds, layer, max_cells=max(50, size[0] // 2))
    camera = camera_for(scene.bounds, margin=0.8)
    dx = read_fluid(sel[0][1])["dx"]
    dx = dx if np.isfinite(dx) else spec.dx
    psize = point_size_px(spec.bounds[2] - spec.bounds[0], dx, size[0])
    bar = {"title": "speed (m/s)", "color": "black", "vertical": True, "position_x": 0.86,
           "position_y": 0.25, "width": 0.07, "height": 0.5, "title_font_size": 12,
           "label_font_size": 10, "n_labels": 5, "fmt": "%.1f"}
    r = FlowRenderer(scene, clim, camera, size, psize, scalar_bar=bar, clock=True)
    images = [r.render(*scene.local_points(read_fluid(p), max_points, rng), text=f"{case}: t = {t:6.2f} s")
              for t, p in sel]
    r.close()
    with atomic_path(out_gif) as tmp:
        kw = {"duration": 1000.0 / fps, "loop": 0}
        if history:
            kw["comment"] = history[:250]
        iio.imwrite(tmp, np.stack(images), extension=".gif", **kw)
    if out_html:
        gif_page(out_gif, out_html, f"Tsunami, {case} city: {len(images)} frames, t = {sel[0][0]:.2f} to "
                 f"{sel[-1][0]:.2f} s, colour: flow speed 0 to {vmax:g} m/s")
    log.info("wrote %s: %d images, t = %g..%g s, speeds 0..%g m/s", out_gif, len(images), sel[0][0],
             sel[-1][0], vmax)
    return {"times": [t for t, _ in sel], "clim": clim}


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_history, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    a = smk.params.animation
    animate_flow(smk.input.frames, smk.input.elevation, smk.input.buildings, smk.output.gif,
                 case=smk.wildcards.case, max_frames=a["max_frames"], fps=a["fps"],
                 size=tuple(a["size"]), speed_max=smk.params.speed_max, max_points=a["max_points"],
                 history=snakemake_history(smk), out_html=smk.output.html)
