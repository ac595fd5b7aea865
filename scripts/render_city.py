"""Fig. 3.1 of the study: the city model -- terrain with the extruded buildings -- rendered off screen."""


import logging

import numpy as np

from ccd.grid import read_grid
from ccd.shape import read_buildings
from scripts.rendering import (extrude_footprints, ground_sampler, new_plotter, save_screenshot,
                               terrain_mesh)

log = logging.getLogger("render_city")


def render_city(buildings_path, elevation_path, out_png, z_exaggeration: float = 1.0) -> None:
    ds = read_grid(elevation_path, ["elevation"])
    layer = read_buildings(buildings_path)
    origin = (float(ds["x"][0]), float(ds["y"][0]))
    ground = ground_sampler(ds)
    # Buildings stand on the lowest ground under their footprint corners, so no wall floats.
    base = np.array([ground(*np.asarray(g.exterior.coords).T).min() for g in layer.geometries])
    terrain = terrain_mesh(ds, z_exaggeration)
    blds = extrude_footprints(layer.geometries, layer.attrs["height"], base, origin,
                              scalars=layer.attrs["height"], z_exaggeration=z_exaggeration)
    p = new_plotter()
    p.add_mesh(terrain, scalars="elevation", cmap="gist_earth", show_scalar_bar=True,
               scalar_bar_args={"title": "ground elevation (m)", "color": "black", "vertical": True,
                                "position_x": 0.88, "position_y": 0.25})
    heights = np.asarray(layer.attrs["height"], float)
    if blds.n_points and np.ptp(heights) > 0.1:
        p.add_mesh(blds, scalars="value", cmap="Reds", clim=[0.0, float(heights.max())],
                   scalar_bar_args={"title": "building height (m)", "color": "black",
                                    "position_x": 0.25, "position_y": 0.03, "title_font_size": 14})
    elif blds.n_points:  # one height for all: a colour bar would say nothing
        p.add_mesh(blds, color="firebrick")
    p.add_text(f"City model: {len(layer)} buildings, {ds.attrs['grid_spec'].dx:g} m grid",
               color="black", font_size=12)
    p.camera_position = "iso"
    p.camera.elevation = 10
    p.camera.zoom(1.2)
    save_screenshot(p, out_png)
    log.info("wrote %s (%d buildings)", out_png, len(layer))


if __name__ == "__main__" and "snakemake" in globals():
    from scripts._common import setup_logging, snakemake_log

    smk = snakemake  # noqa: F821 -- injected by Snakemake
    setup_logging(snakemake_log(smk))
    render_city(smk.input.buildings, smk.input.elevation, smk.output[0],
                smk.params.vertical_exaggeration)
