"""Particle models of the validation cases, built on a lattice of spacing dx (problems as data).

Every builder returns ``(arrays, attrs)`` for :func:`solvers.sph.particle_file.write_particle_file`.
Conventions: particles sit at cell centres ``lo + (i + 1/2) dx``; the physical walls are the faces of
the fluid lattice, so the first boundary layer lies dx/2 behind a wall and the first fluid layer dx/2
in front of it; ``boundary_layers = ceil(2h/dx)`` layers of dynamic boundary particles give a fluid
particle at a wall a full kernel support. Fluid starts hydrostatic, rho = rho0 (1 + rho0 g (H - z)/B)^(1/gamma),
boundary particles below the free surface near the fluid too (rho0 elsewhere); mass = rho dx^dim, so
the initial particle volume is exactly dx^dim. c0 = 10 x the estimated maximum speed
(:func:`~solvers.sph.params.estimate_c0`).

Extra attributes (used by the validation scripts to count wall crossings): ``interior_min`` /
``interior_max`` (the tank's inner faces, m) and ``obstacle_min`` / ``obstacle_max`` (a solid box, m,
NaN when none), ``case`` (the case name), ``fluid_height`` (initial column height H, m).
"""

from __future__ import annotations

import math

import numpy as np

from .particle_file import boundary_layers_needed
from .params import estimate_c0

G = 9.81


def _axis(lo: float, hi: float, dx: float) -> np.ndarray:
    n = int(round((hi - lo) / dx))
    return lo + (np.arange(n) + 0.5) * dx


def _lattice(lo, hi, dx, dim):
    xs = _axis(lo[0], hi[0], dx)
    zs = _axis(lo[2], hi[2], dx)
    ys = _axis(lo[1], hi[1], dx) if dim == 3 else np.array([0.0])
    x, y, z = np.meshgrid(xs, ys, zs, indexing="ij")
    return x.ravel(), y.ravel(), z.ravel()


def hydrostatic_rho(z, surface, rho0, c0, gamma=7.0, g=G):
    b = c0 ** 2 * rho0 / gamma
    depth = np.maximum(surface - np.asarray(z), 0.0)
    return rho0 * (1.0 + rho0 * g * depth / b) ** (1.0 / gamma)


def _inside(x, y, z, lo, hi, dim):
    m = (x > lo[0]) & (x < hi[0]) & (z > lo[2]) & (z < hi[2])
    if dim == 3:
        m &= (y > lo[1]) & (y < hi[1])
    return m


def tank_case(dim: int, interior: tuple, fluid_box: tuple, dx: float, hdx: float = 1.3,
              rho0: float = 1000.0, obstacle: tuple | None = None, case: str = "tank",
              top_margin: float | None = None):
    """Open-topped rectangular tank with walls and floor of dynamic boundary particles.

    ``interior = (lo, hi)``: inner faces of the tank (3-vectors, m; y ignored in 2D); ``fluid_box``:
    the initial water block (aligned with the lattice from ``interior[0]``); ``obstacle``: a solid box
    (lo, hi) standing on the floor, filled with boundary particles.
    """
    lo = np.asarray(interior[0], float)
    # every length is snapped to the lattice anchored at the tank's inner corner, so that fluid,
    # walls and floor share one lattice (spacing dx everywhere)
    def snap(v):
        return lo + np.round((np.asarray(v, float) - lo) / dx) * dx

    hi = snap(interior[1])
    flo = snap(fluid_box[0])
    fhi = snap(fluid_box[1])
    if dim == 2:
        hi[1] = flo[1] = fhi[1] = 0.0
    h = hdx * dx
    nl = boundary_layers_needed(h, dx)
    wall = nl * dx
    # fluid lattice aligned with the tank's inner faces
    fx, fy, fz = _lattice(flo, fhi, dx, dim)
    if obstacle is not None:
        olo, ohi = (np.asarray(v, float) for v in obstacle)
        keep = ~_inside(fx, fy, fz, olo - 0.5 * dx, ohi + 0.5 * dx, dim)
        fx, fy, fz = fx[keep], fy[keep], fz[keep]
    # boundary: lattice of the tank including walls, minus the open interior
    blo = lo - wall
    bhi = hi.copy()
    bhi[0] += wall
    bhi[1] += wall
    if dim == 2:
        blo[1], bhi[1] = 0.0, 0.0
    bx, by, bz = _lattice(blo, bhi, dx, dim)
    inner_hi = hi.copy()
    inner_hi[2] = np.inf
    interior_mask = _inside(bx, by, bz, lo, inner_hi, dim)
    if obstacle is not None:
        interior_mask &= ~_inside(bx, by, bz, olo, ohi, dim)
    bx, by, bz = bx[~interior_mask], by[~interior_mask], bz[~interior_mask]
    surface = fhi[2]
    n_f, n_b = fx.size, bx.size
    arrays = {
        "x": np.concatenate([fx, bx]), "y": np.concatenate([fy, by]), "z": np.concatenate([fz, bz]),
        "vx": np.zeros(n_f + n_b), "vy": np.zeros(n_f + n_b), "vz": np.zeros(n_f + n_b),
        "kind": np.concatenate([np.zeros(n_f, np.int8), np.ones(n_b, np.int8)]),
    }
    arrays["rho"] = np.full(n_f + n_b, rho0)
    arrays["mass"] = np.zeros(n_f + n_b)
    c0 = estimate_c0(arrays)
    rho = hydrostatic_rho(arrays["z"], surface, rho0, c0)
    # boundary particles far from the water start at rest density
    near = (arrays["x"] > flo[0] - wall - 1e-9) & (arrays["x"] < fhi[0] + wall + 1e-9)
    if dim == 3:
        near &= (arrays["y"] > flo[1] - wall - 1e-9) & (arrays["y"] < fhi[1] + wall + 1e-9)
    bnd = arrays["kind"] == 1
    rho[bnd & ~near] = rho0
    arrays["rho"] = rho
    arrays["mass"] = rho * dx ** dim
    margin = top_margin if top_margin is not None else (fhi[2] - flo[2])
    dmin = blo - dx
    dmax = bhi + dx
    dmax[2] = hi[2] + margin
    if dim == 2:
        dmin[1], dmax[1] = -dx, dx
    nan3 = [math.nan] * 3
    attrs = {
        "dx": dx, "h": h, "rho0": rho0, "c0": c0, "dim": dim, "boundary_method": "dynamic",
        "boundary_layers": nl, "domain_min": dmin.tolist(), "domain_max": dmax.tolist(),
        "gravity": [0.0, 0.0, -G], "case": case,
        "interior_min": lo.tolist(), "interior_max": hi.tolist(),
        "obstacle_min": list(obstacle[0]) if obstacle is not None else nan3,
        "obstacle_max": list(obstacle[1]) if obstacle is not None else nan3,
        "fluid_height": float(fhi[2] - flo[2]),
    }
    return arrays, attrs


def hydrostatic_tank_2d(width=0.2, depth=0.1, dx=0.005, hdx=1.3, wall_height=None):
    """2D tank of still water (x-z plane): analytic p = rho0 g (H - z)."""
    top = wall_height if wall_height is not None else 1.5 * depth
    return tank_case(2, ((0.0, 0.0, 0.0), (width, 0.0, top)),
                     ((0.0, 0.0, 0.0), (width, 0.0, depth)), dx, hdx, case="hydrostatic_tank_2d")


def dam_break_2d(column_width=0.1, dx=0.005, hdx=1.3, tank_length=None):
    """2D dam break of a column L wide and 2L high (Martin & Moyce 1952 n^2 = 2, Koshizuka & Oka 1996)
    at the left end of a tank 4L long (the front reaches the far wall at Z/L = 4)."""
    L = column_width
    tl = tank_length if tank_length is not None else 4.0 * L
    return tank_case(2, ((0.0, 0.0, 0.0), (tl, 0.0, 3.0 * L)),
                     ((0.0, 0.0, 0.0), (L, 0.0, 2.0 * L)), dx, hdx, case="dam_break_2d")


# SPHERIC Test 2 (Kleefsman et al. 2005) in tank coordinates: x along the tank from the wall behind
# the box, y across, z up. AQUAgpusph coordinates (the data README's) are x_aq = x - 1.992, y_aq = y - 0.5.
SPHERIC2 = {
    "tank": (3.22, 1.0, 1.0),
    "column": (1.228, 1.0, 0.55),     # against the end wall at x = 3.22
    "box_centre_x": 3.22 - 1.228 - 1.248,   # 0.744
    "box_size": (0.161, 0.403, 0.161),
    "x_aq_origin": 3.22 - 1.228,      # 1.992: the initial water front
    "gauges_x_aq": {"H1": -1.528, "H2": -1.032, "H3": -0.536, "H4": 0.614},
    "sensors_z": {"P1": 0.021, "P2": 0.061, "P3": 0.101, "P4": 0.141},
}


def spheric_test2(dx=0.05, hdx=1.3):
    """SPHERIC benchmark Test 2: 3D dam break on a box obstacle (Kleefsman et al. 2005)."""
    s = SPHERIC2
    L, W, Ht = s["tank"]
    cl, cw, ch = s["column"]
    bx, by, bz = s["box_size"]
    xc = s["box_centre_x"]
    # lengths are rounded to the lattice (dx = 0.05 m: tank 3.20 m, column 1.25 m long; dx = 0.02 m:
    # column 0.56 m high); the column stands against the end wall, and the box and the gauges keep
    # their distances from the column's front (x_front)
    Ls = round(L / dx) * dx
    x_front = Ls - round(cl / dx) * dx
    xc = x_front + (xc - s["x_aq_origin"])
    obstacle = ((xc - 0.5 * bx, 0.5 * W - 0.5 * by, 0.0), (xc + 0.5 * bx, 0.5 * W + 0.5 * by, bz))
    fluid = ((x_front, 0.0, 0.0), (Ls, W, ch))
    arrays, attrs = tank_case(3, ((0.0, 0.0, 0.0), (Ls, W, Ht)), fluid, dx, hdx,
                              obstacle=obstacle, case="spheric_test2", top_margin=0.5)
    attrs["x_front"] = x_front
    return arrays, attrs


def count_wall_crossings(x, y, z, attrs) -> int:
    """Fluid particles beyond the first boundary layer of a wall, the floor or the obstacle."""
    dx = float(attrs["dx"])
    dim = int(attrs["dim"])
    lo = np.asarray(attrs["interior_min"], float) - 0.5 * dx
    hi = np.asarray(attrs["interior_max"], float) + 0.5 * dx
    x, y, z = (np.asarray(a) for a in (x, y, z))
    ok = np.isfinite(x)
    x, y, z = x[ok], y[ok], z[ok]
    out = (x < lo[0]) | (x > hi[0]) | (z < lo[2])
    if dim == 3:
        out |= (y < lo[1]) | (y > hi[1])
    olo = np.asarray(attrs.get("obstacle_min", [math.nan] * 3), float)
    if np.all(np.isfinite(olo)):
        ohi = np.asarray(attrs["obstacle_max"], float)
        out |= _inside(x, y, z, olo + 0.5 * dx, ohi - 0.5 * dx, dim)
    return int(np.count_nonzero(out))
