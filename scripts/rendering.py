"""Off-screen 3D rendering helpers shared by the figure scripts (pyvista, VTK's EGL/OSMesa).

Meshes are built in a local frame (the grid's south-west vertex at the origin) because VTK renders in
float32: UTM northings of ~6e6 m would lose centimetres.
"""

from __future__ import annotations

import os

import numpy as np
import pyvista as pv
import shapely
from scipy.interpolate import RegularGridInterpolator

from ccd.atomic import atomic_path

pv.OFF_SCREEN = True


def terrain_mesh(ds, z_exaggeration: float = 1.0, stride: int = 1) -> pv.StructuredGrid:
    """The ``elevation`` layer of a CCD GRID as a surface in the local frame."""
    x = ds["x"].values[::stride] - float(ds["x"][0])
    y = ds["y"].values[::stride] - float(ds["y"][0])
    z = ds["elevation"].values[::stride, ::stride].astype(float)
    xx, yy = np.meshgrid(x, y)
    grid = pv.StructuredGrid(xx, yy, z * z_exaggeration)
    grid["elevation"] = z.ravel(order="F")
    return grid


def ground_sampler(ds):
    """Bilinear ground elevation at world (x, y) from a CCD GRID."""
    f = RegularGridInterpolator((ds["y"].values, ds["x"].values),
                                ds["elevation"].values.astype(float), bounds_error=False,
                                fill_value=None)
    return lambda x, y: f(np.column_stack([np.atleast_1d(y), np.atleast_1d(x)]))


def extrude_footprints(polygons, heights, base, origin, scalars=None,
                       z_exaggeration: float = 1.0) -> pv.PolyData:
    """Prisms of the footprints from ``base`` (m, per building) up ``heights`` (m).

    Roofs are constrained Delaunay triangulations (holes respected); walls are quads along every ring.
    ``scalars`` (per building) becomes the cell array ``value``.
    """
    pts, faces, values = [], [], []
    n = 0
    ox, oy = origin
    for k, (poly, h, z0) in enumerate(zip(polygons, heights, base)):
        z0 *= z_exaggeration
        z1 = z0 + h * z_exaggeration
        v = np.nan if scalars is None else scalars[k]
        tris = shapely.constrained_delaunay_triangles(poly)
        for tri in tris.geoms:
            c = np.asarray(tri.exterior.coords)[:3]
            pts.append(np.column_stack([c[:, 0] - ox, c[:, 1] - oy, np.full(3, z1)]))
            faces += [3, n, n + 1, n + 2]
            n += 3
            values.append(v)
        for ring in [poly.exterior, *poly.interiors]:
            c = np.asarray(ring.coords)
            for (xa, ya), (xb, yb) in zip(c[:-1], c[1:]):
                pts.append(np.array([[xa - ox, ya - oy, z0], [xb - ox, yb - oy, z0],
                                     [xb - ox, yb - oy, z1], [xa - ox, ya - oy, z1]]))
                faces += [4, n, n + 1, n + 2, n + 3]
                n += 4
                values.append(v)
    if not pts:
        return pv.PolyData()
    mesh = pv.PolyData(np.vstack(pts), faces=np.array(faces))
    mesh.cell_data["value"] = np.array(values, dtype=float)
    return mesh


def save_screenshot(plotter: pv.Plotter, path) -> None:
    """Render ``plotter`` to a PNG atomically and close it."""
    with atomic_path(path) as tmp:
        plotter.screenshot(str(tmp.with_suffix(".png")) if tmp.suffix != ".png" else str(tmp))
    plotter.close()


def new_plotter(size=(1600, 1100)) -> pv.Plotter:
    os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
    p = pv.Plotter(off_screen=True, window_size=list(size))
    p.set_background("white")
    return p
