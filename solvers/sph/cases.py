"""Particle models of laboratory cases, built on a lattice of spacing dx (problems as data).

Every builder returns ``(arrays, attrs)`` for :func:`solvers.sph.particle_file.write_particle_file`,
with the wall geometry of :mod:`solvers.sph.walls` (``wall_*``, ``area_*``, ``building_id``), so the
files run with every boundary treatment and give loads on every body.

Geometry. A tank is an open-topped box (inner faces ``interior = (lo, hi)``) with ``L =
ceil(2h/dx)`` layers of walls and floor, any number of solid boxes (``obstacles``: columns, blocks,
steps of any height) standing on the floor, a water block ``fluid_box`` and an optional wet bed of
depth ``wet_bed`` over the rest of the floor. The solid is a heightfield on the lattice (columns of
the tank's floor, walls and obstacles, :func:`solvers.sph.walls.boundary_levels`): boundary particles
are the solid lattice points within L steps of the non-solid region (obstacles wider than 2L are
hollow, as the city's buildings are).

Lattice. Particles sit at cell centres ``lo + (i + 1/2) dx``; walls are cell faces, so the first
boundary layer lies dx/2 behind a wall and the first fluid layer dx/2 in front of it. Every length
(tank, water block, obstacles, wet bed) must therefore be a whole number of spacings measured from the
tank's inner corner: one that is not is an error naming the size and the nearest spacings that fit,
unless the builder is told ``snap=True``, which rounds each length to the lattice and records every
change in the attribute ``snapped`` (SPHERIC Test 2 does this: its sizes are not multiples of its
spacings). A wet bed needs at least one particle layer (``wet_bed >= dx``).

State. Fluid starts hydrostatic, rho = rho0 (1 + rho0 g (H - z)/B)^(1/gamma) below the local surface
(the water block's top, or the bed's); boundary particles below a water surface too, rho0 elsewhere;
mass = rho dx^dim, so the initial particle volume is exactly dx^dim. c0 = 10 x the estimated maximum
speed (:func:`~solvers.sph.params.estimate_c0`).

Bodies (``building_id``): obstacle k (0-based) is body ``k + 1``; the tank's floor is
:data:`FLOOR`, its walls :data:`WALLS` (x-, x+, y-, y+; corners go to the x walls), so the load of
the water on any of them is an output of the solver.

Extra attributes (read by the validation scripts): ``interior_min`` / ``interior_max`` (the tank's
inner faces, m), ``obstacle_min`` / ``obstacle_max`` (the first obstacle, NaN when none),
``obstacles`` (every obstacle, 6 values each: lo, hi), ``case``, ``fluid_height`` (initial column
height H, m), ``wet_bed`` (m), ``body_names`` (id: name).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from .params import estimate_c0
from .particle_file import boundary_layers_needed
from .walls import boundary_levels, heightfield_walls

G = 9.81
FLOOR = 100
WALLS = {"x-": 101, "x+": 102, "y-": 103, "y+": 104}
log = logging.getLogger("solvers.sph")


def hydrostatic_rho(z, surface, rho0, c0, gamma=7.0, g=G):
    b = c0 ** 2 * rho0 / gamma
    depth = np.maximum(np.asarray(surface) - np.asarray(z), 0.0)
    return rho0 * (1.0 + rho0 * g * depth / b) ** (1.0 / gamma)


def _inside(x, y, z, lo, hi, dim):
    m = (x > lo[0]) & (x < hi[0]) & (z > lo[2]) & (z < hi[2])
    if dim == 3:
        m &= (y > lo[1]) & (y < hi[1])
    return m


class _Lattice:
    """Lengths on the lattice anchored at the tank's inner corner ``lo``: whole spacings, or an error
    (``snap=False``) / a recorded rounding (``snap=True``)."""

    def __init__(self, lo, dx, dim, snap, case):
        self.lo = np.asarray(lo, float)
        self.dx = dx
        self.dim = dim
        self.snap = snap
        self.case = case
        self.snapped: list[str] = []

    def index(self, v: float, axis: int, what: str) -> int:
        """Cell-face index of coordinate ``v`` (m) along ``axis``."""
        q = (float(v) - self.lo[axis]) / self.dx
        k = round(q)
        if abs(q - k) <= 1e-6 * max(1.0, abs(q)):
            return int(k)
        if not self.snap:
            length = float(v) - self.lo[axis]
            n = max(int(math.floor(q)), 1)
            raise ValueError(
                f"{self.case}: {what} = {length:g} m (from the tank's inner corner) is not a whole "
                f"number of spacings dx = {self.dx:g} m ({q:.4g}) -- fix: a length of {k * self.dx:g} "
                f"m, or a spacing that divides it (e.g. {length / n:.6g} or {length / (n + 1):.6g} "
                "m), or snap=True to round every size to the lattice")
        self.snapped.append(f"{what}: {float(v) - self.lo[axis]:g} -> {k * self.dx:g} m")
        log.warning("%s: %s rounded to the lattice: %g -> %g m", self.case, what,
                    float(v) - self.lo[axis], k * self.dx)
        return int(k)


def tank_case(dim: int, interior: tuple, fluid_box: tuple, dx: float, hdx: float = 1.3,
              rho0: float = 1000.0, obstacle: tuple | None = None, case: str = "tank",
              top_margin: float | None = None, obstacles: list | None = None, wet_bed: float = 0.0,
              snap: bool = False, bed=None, c0: float | None = None):
    """Open-topped rectangular tank with walls and floor of boundary particles (module docstring).

    ``interior = (lo, hi)``: inner faces of the tank (3-vectors, m; y ignored in 2D); ``fluid_box``:
    the initial water block (lo, hi); ``obstacles``: solid boxes ``(lo, hi)`` standing on the floor
    (``obstacle``: one box, the older form); ``wet_bed``: depth (m) of still water over the floor
    outside the block; ``top_margin``: height of the domain box above the tank (default: the
    block's height); ``snap``: round sizes to the lattice instead of refusing them; ``bed``: a
    floor that is not flat, ``bed(x, y) -> height (m) above the floor`` (numpy-vectorised, y = 0 in
    2D), e.g. a beach: each column's top is the lattice face nearest the bed at its centre (a
    terrace, as the city's ground is on its DEM), and its boundary particles mirror their mDBC
    ghosts across the plane of the bed's slope at the column (the ``ground`` rule of
    :mod:`solvers.sph.walls`; the slope by central differences over one spacing).
    ``fluid_box=None``: a dry tank, filled by an inflow (then ``c0``, m/s, must be given: no water
    to estimate it from); ``c0``: the sound speed, default 10 x the largest speed of the water
    (:func:`~solvers.sph.params.estimate_c0`).
    """
    obstacles = list(obstacles or []) + ([obstacle] if obstacle is not None else [])
    if dim not in (2, 3):
        raise ValueError(f"{case}: dim={dim} must be 2 or 3")
    if not dx > 0:
        raise ValueError(f"{case}: dx={dx} must be positive")
    lat = _Lattice(interior[0], dx, dim, snap, case)
    lo = lat.lo.copy()
    axes = (0, 1, 2) if dim == 3 else (0, 2)
    names = "xyz"

    def face(v, axis, what):
        return lat.index(v, axis, f"{what} {names[axis]}")

    n_in = np.zeros(3, np.int64)   # interior size in cells
    for a in axes:
        n_in[a] = face(interior[1][a], a, "tank interior")
        if n_in[a] <= 0:
            raise ValueError(f"{case}: the tank interior is empty along {names[a]}")
    fl = np.zeros(3, np.int64)
    fh = np.zeros(3, np.int64)
    if fluid_box is None and not (c0 and c0 > 0):
        raise ValueError(f"{case}: a dry tank (no water block) needs its sound speed -- fix: give "
                         "c0 (m/s), 10 x the largest speed the inflow's water reaches")
    for a in axes if fluid_box is not None else ():
        fl[a] = face(fluid_box[0][a], a, "water block")
        fh[a] = face(fluid_box[1][a], a, "water block")
        if not 0 <= fl[a] < fh[a] <= n_in[a]:
            raise ValueError(f"{case}: the water block {fluid_box} is empty or outside the tank "
                             f"interior {interior} along {names[a]}")
    if fl[2] != 0:
        raise ValueError(f"{case}: the water block must stand on the floor (its z from "
                         f"{lo[2]:g} m), got {fluid_box[0][2]:g} m")
    obs_idx = []
    for k, (olo, ohi) in enumerate(obstacles):
        a_lo = [face(olo[a], a, f"obstacle {k + 1}") for a in axes]
        a_hi = [face(ohi[a], a, f"obstacle {k + 1}") for a in axes]
        for a_, (u, v) in zip(axes, zip(a_lo, a_hi)):
            if not (u < v and u >= 0 and (a_ == 2 or v <= n_in[a_])):
                raise ValueError(f"{case}: obstacle {k + 1} {olo}..{ohi} is empty or outside the "
                                 f"tank interior along {names[a_]}")
        if a_lo[-1] != 0:
            raise ValueError(f"{case}: obstacle {k + 1} must stand on the floor (z from {lo[2]:g} m)")
        obs_idx.append((a_lo, a_hi))
    n_bed = 0
    if wet_bed:
        if wet_bed < dx * (1 - 1e-6):
            raise ValueError(f"{case}: a wet bed of {wet_bed:g} m is thinner than one particle layer "
                             f"(dx = {dx:g} m), which the particle method cannot represent -- fix: "
                             f"dx <= {wet_bed:g} m, or no bed")
        n_bed = face(lo[2] + wet_bed, 2, "wet bed depth")
    h = hdx * dx
    L = boundary_layers_needed(h, dx)

    # heightfield: columns of the interior plus L wall columns on each side; levels k from the floor
    ktop_wall = n_in[2]
    nx = int(n_in[0]) + 2 * L
    ny = int(n_in[1]) + 2 * L if dim == 3 else 1
    ktop = np.full((ny, nx), ktop_wall, np.int64)
    iy0 = L if dim == 3 else 0
    ktop[iy0:iy0 + (n_in[1] if dim == 3 else 1), L:L + n_in[0]] = 0
    for a_lo, a_hi in obs_idx:
        ix0, ix1 = a_lo[0] + L, a_hi[0] + L
        if dim == 3:
            ktop[a_lo[1] + L:a_hi[1] + L, ix0:ix1] = np.maximum(
                ktop[a_lo[1] + L:a_hi[1] + L, ix0:ix1], a_hi[-1])
        else:
            ktop[0, ix0:ix1] = np.maximum(ktop[0, ix0:ix1], a_hi[-1])
    col_x = lo[0] + (np.arange(nx) - L + 0.5) * dx
    col_y = lo[1] + (np.arange(ny) - L + 0.5) * dx if dim == 3 else np.zeros(1)
    sloped = np.zeros((ny, nx), bool)
    grad = (np.zeros((ny, nx)), np.zeros((ny, nx)))
    if bed is not None:
        ktop, sloped, grad = _bed_columns(bed, ktop, col_x, col_y, L, n_in, dim, dx, case)
    kmin = boundary_levels(ktop, L)
    nb_col = np.maximum(ktop - kmin, 0)
    jj, ii = np.nonzero(nb_col)
    reps = nb_col[jj, ii]
    bj = np.repeat(jj, reps)
    bi = np.repeat(ii, reps)
    start = np.repeat(kmin[jj, ii], reps)
    offs = np.arange(bj.size) - np.repeat(np.cumsum(reps) - reps, reps)
    bk = start + offs
    bx, by = col_x[bi], col_y[bj]
    bz = lo[2] + (bk + 0.5) * dx
    wall, area = heightfield_walls(lo[2] + ktop * dx, col_x[0], col_y[0], dx, bi, bj, bz, dim,
                                   ground=sloped[bj, bi] if bed is not None else None,
                                   gradient=grad if bed is not None else None)
    # bodies: obstacle columns, then the walls (x walls take the corners), then the floor
    body = np.full(bj.size, FLOOR, np.int32)
    in_x = (bi >= L) & (bi < L + n_in[0])
    in_y = (bj >= L) & (bj < L + n_in[1]) if dim == 3 else np.ones(bj.size, bool)
    body[(bi < L)] = WALLS["x-"]
    body[(bi >= L + n_in[0])] = WALLS["x+"]
    if dim == 3:
        body[in_x & (bj < L)] = WALLS["y-"]
        body[in_x & (bj >= L + n_in[1])] = WALLS["y+"]
    for k, (a_lo, a_hi) in enumerate(obs_idx):
        m = (bi >= a_lo[0] + L) & (bi < a_hi[0] + L) & (bk >= 0)
        if dim == 3:
            m &= (bj >= a_lo[1] + L) & (bj < a_hi[1] + L)
        body[m & in_x & in_y] = k + 1

    # fluid: the block, and the bed over the rest of the floor, outside every obstacle
    fi, fj, fk = np.meshgrid(np.arange(n_in[0]), np.arange(n_in[1] if dim == 3 else 1),
                             np.arange(max(int(fh[2]), n_bed)), indexing="ij")
    fi, fj, fk = fi.ravel(), fj.ravel(), fk.ravel()
    in_block = (fi >= fl[0]) & (fi < fh[0]) & (fk < fh[2])
    if dim == 3:
        in_block &= (fj >= fl[1]) & (fj < fh[1])
    keep = (in_block | (fk < n_bed)) & (fk >= ktop[fj + iy0, fi + L])
    fi, fj, fk, in_block = fi[keep], fj[keep], fk[keep], in_block[keep]
    fx = lo[0] + (fi + 0.5) * dx
    fy = lo[1] + (fj + 0.5) * dx if dim == 3 else np.zeros(fi.size)
    fz = lo[2] + (fk + 0.5) * dx
    surface_f = np.where(in_block, lo[2] + fh[2] * dx, lo[2] + n_bed * dx)

    n_f, n_b = fx.size, bx.size
    zeros = np.zeros(n_f + n_b)
    arrays = {
        "x": np.concatenate([fx, bx]), "y": np.concatenate([fy, by]), "z": np.concatenate([fz, bz]),
        "vx": zeros.copy(), "vy": zeros.copy(), "vz": zeros.copy(),
        "kind": np.concatenate([np.zeros(n_f, np.int8), np.ones(n_b, np.int8)]),
        "rho": np.full(n_f + n_b, rho0), "mass": zeros.copy(),
    }
    c0 = float(c0) if c0 else estimate_c0(arrays)
    # boundary particles under a water surface start hydrostatic (their column's water, or none)
    surf_b = np.full(n_b, -np.inf)
    blo = lo + np.asarray([fl[0], fl[1], 0]) * dx
    bhi = lo + np.asarray([fh[0], fh[1], 0]) * dx
    wall_w = L * dx
    near = (bx > blo[0] - wall_w - 1e-9) & (bx < bhi[0] + wall_w + 1e-9)
    if dim == 3:
        near &= (by > blo[1] - wall_w - 1e-9) & (by < bhi[1] + wall_w + 1e-9)
    if fluid_box is not None:
        surf_b[near] = lo[2] + fh[2] * dx
    if n_bed:
        surf_b = np.maximum(surf_b, lo[2] + n_bed * dx)
    rho = np.concatenate([hydrostatic_rho(fz, surface_f, rho0, c0),
                          np.where(np.isfinite(surf_b),
                                   hydrostatic_rho(bz, np.where(np.isfinite(surf_b), surf_b, 0.0),
                                                   rho0, c0), rho0)])
    arrays["rho"] = rho
    arrays["mass"] = rho * dx ** dim
    for k, a in enumerate("xyz"):
        arrays[f"wall_{a}"] = np.concatenate([np.zeros(n_f), wall[:, k]])
        arrays[f"area_{a}"] = np.concatenate([np.zeros(n_f), area[:, k]])
    arrays["building_id"] = np.concatenate([np.full(n_f, -1, np.int32), body])

    hi = lo + n_in * dx
    if dim == 2:
        hi[1] = 0.0
    block_h = float(fh[2] * dx)
    margin = top_margin if top_margin is not None else (block_h or float(n_in[2] * dx))
    dmin = lo - (L + 1) * dx
    dmax = hi + (L + 1) * dx
    dmax[2] = hi[2] + margin
    if dim == 2:
        dmin[1], dmax[1] = -dx, dx
    obs_lo = [lo + np.asarray([a_lo[0], a_lo[1] if dim == 3 else 0, 0]) * dx for a_lo, _ in obs_idx]
    obs_hi = [lo + np.asarray([a_hi[0], a_hi[1] if dim == 3 else 0, a_hi[-1]]) * dx
              for _, a_hi in obs_idx]
    if dim == 2:
        for v in obs_lo + obs_hi:
            v[1] = 0.0
    nan3 = [math.nan] * 3
    names_b = {FLOOR: "floor", WALLS["x-"]: "wall x-", WALLS["x+"]: "wall x+"}
    if dim == 3:
        names_b.update({WALLS["y-"]: "wall y-", WALLS["y+"]: "wall y+"})
    names_b.update({k + 1: f"obstacle {k + 1}" for k in range(len(obs_idx))})
    attrs = {
        "dx": dx, "h": h, "rho0": rho0, "c0": c0, "dim": dim, "boundary_method": "dynamic",
        "boundary_layers": L, "domain_min": dmin.tolist(), "domain_max": dmax.tolist(),
        "gravity": [0.0, 0.0, -G], "case": case,
        "interior_min": lo.tolist() if dim == 3 else [lo[0], 0.0, lo[2]],
        "interior_max": hi.tolist(),
        "obstacle_min": obs_lo[0].tolist() if obs_idx else nan3,
        "obstacle_max": obs_hi[0].tolist() if obs_idx else nan3,
        "obstacles": np.concatenate([np.concatenate([a, b]) for a, b in zip(obs_lo, obs_hi)]).tolist()
        if obs_idx else nan3 * 2,
        "fluid_height": block_h, "wet_bed": float(n_bed * dx),
        "body_names": ", ".join(f"{k}: {v}" for k, v in sorted(names_b.items())),
        "snapped": "; ".join(lat.snapped) or "none",
    }
    return arrays, attrs


def _bed_columns(bed, ktop, col_x, col_y, L, n_in, dim, dx, case):
    """Column tops of the interior raised to the bed (nearest lattice face), the columns whose bed
    slopes, and the bed's gradient (de/dx, de/dy) at every column (central differences over dx)."""
    ny, nx = ktop.shape
    X, Y = np.meshgrid(col_x, col_y)
    e = np.asarray(bed(X, Y), float)
    if e.shape != X.shape or not np.all(np.isfinite(e)):
        raise ValueError(f"{case}: bed(x, y) must give a finite height for every column, got "
                         f"shape {e.shape} for {X.shape}")
    inner = np.zeros((ny, nx), bool)
    iy0 = L if dim == 3 else 0
    inner[iy0:iy0 + (n_in[1] if dim == 3 else 1), L:L + n_in[0]] = True
    k_bed = np.rint(e / dx).astype(np.int64)
    if np.any(k_bed[inner] < 0) or np.any(k_bed[inner] >= n_in[2]):
        raise ValueError(f"{case}: the bed must lie between the floor and the top of the tank "
                         f"(0 to {n_in[2] * dx:g} m); it spans {e[inner].min():g} to "
                         f"{e[inner].max():g} m")
    ktop = np.where(inner, np.maximum(ktop, k_bed), ktop)
    h = 0.5 * dx
    gx = (np.asarray(bed(X + h, Y), float) - np.asarray(bed(X - h, Y), float)) / dx
    gy = ((np.asarray(bed(X, Y + h), float) - np.asarray(bed(X, Y - h), float)) / dx
          if dim == 3 else np.zeros_like(gx))
    gx, gy = np.where(inner, gx, 0.0), np.where(inner, gy, 0.0)
    sloped = inner & ((gx != 0.0) | (gy != 0.0))
    return ktop, sloped, (gx, gy)


def hydrostatic_tank_2d(width=0.2, depth=0.1, dx=0.005, hdx=1.3, wall_height=None):
    """2D tank of still water (x-z plane): analytic p = rho0 g (H - z); the walls rise to
    ``wall_height`` (default: 1.5 H, up to the next lattice face)."""
    top = wall_height if wall_height is not None else dx * math.ceil(1.5 * depth / dx - 1e-9)
    return tank_case(2, ((0.0, 0.0, 0.0), (width, 0.0, top)),
                     ((0.0, 0.0, 0.0), (width, 0.0, depth)), dx, hdx, case="hydrostatic_tank_2d")


def hydrostatic_tank_3d(length=0.1, width=0.06, depth=0.08, dx=0.01, hdx=1.3):
    """3D tank of still water: analytic p = rho0 g (H - z), force rho0 g H^2 W / 2 on each wall."""
    return tank_case(3, ((0.0, 0.0, 0.0), (length, width, dx * math.ceil(1.5 * depth / dx - 1e-9))),
                     ((0.0, 0.0, 0.0), (length, width, depth)), dx, hdx, case="hydrostatic_tank_3d")


def dam_break_2d(column_width=0.1, dx=0.005, hdx=1.3, tank_length=None, column_height=None,
                 tank_height=None, wet_bed=0.0, obstacles=None, case="dam_break_2d"):
    """2D dam break: a column ``column_width`` (L) wide and ``column_height`` (default 2L) high at the
    left end of a tank ``tank_length`` (default 4L) long and ``tank_height`` (default 1.5 x the
    column) high; Martin & Moyce (1952) n^2 = 2 and Koshizuka & Oka (1996) by default."""
    L = column_width
    H = column_height if column_height is not None else 2.0 * L
    tl = tank_length if tank_length is not None else 4.0 * L
    th = tank_height if tank_height is not None else 1.5 * H
    return tank_case(2, ((0.0, 0.0, 0.0), (tl, 0.0, th)), ((0.0, 0.0, 0.0), (L, 0.0, H)), dx, hdx,
                     case=case, wet_bed=wet_bed, obstacles=obstacles)


def flume_2d(length=4.0, depth=0.5, dx=0.025, hdx=1.3, layers=4, wall_height=None, c0=None,
             case="flume_2d"):
    """2D flume of still water ``depth`` deep and ``length`` long (x-z plane) for open boundaries:
    the inflow line is ``layers`` spacings from the left wall (attribute ``inflow_x``), the outflow
    line as far from the right wall (``outflow_x``); :func:`flume_open_boundaries` gives the
    specification. The walls rise to ``wall_height`` (default 2 x depth); ``c0`` (m/s) replaces the
    still water's estimate (10 sqrt(2 g H)) where the forcing is faster."""
    top = wall_height if wall_height is not None else dx * math.ceil(2.0 * depth / dx - 1e-9)
    arrays, attrs = tank_case(2, ((0.0, 0.0, 0.0), (length, 0.0, top)),
                              ((0.0, 0.0, 0.0), (length, 0.0, depth)), dx, hdx, case=case)
    attrs["inflow_x"] = layers * dx
    attrs["outflow_x"] = length - layers * dx
    attrs["flume_layers"] = layers
    attrs["still_level"] = depth
    if c0 is not None:
        attrs["c0"] = float(c0)
    return arrays, attrs


def beach_flume_2d(depth=0.2, dx=0.01, slope_cot=19.85, toe=None, rise=0.5, hdx=1.3, layers=4,
                   c0=None, terraced=False, case="beach_flume_2d"):
    """2D flume of still water ``depth`` (d) deep ending in a plane beach of slope 1:``slope_cot``
    (Synolakis 1987: 1:19.85): an inflow line ``layers`` spacings from the left wall (attribute
    ``inflow_x``), a flat bed for ``toe`` (default 2 d) after it, then the beach up to ``rise`` x d
    above the still water, where the right wall stands.

    The beach is a plane of boundary particles: ``L`` layers parallel to it, at (m + 1/2) dx below
    it, dx apart along it, from the toe up (wall vector: (m + 1/2) dx along its normal; area: dx
    along the normal on the first layer), with the lattice floor ending at the toe; fluid particles
    of the lattice stand at least dx/2 above the plane. A run-up of a few spacings is resolved so.
    With ``terraced=True`` the beach is instead the terraced heightfield a DEM gives (``bed`` of
    :func:`tank_case`, as the city's ground is): its steps of dx every ``slope_cot`` spacings are
    what a thin run-up climbs there.

    Attributes: ``beach_toe_x`` (m), ``beach_slope_cot``, ``shoreline_x`` (the still-water
    shoreline of the plane, toe + d cot(beta)), ``beach`` (``plane`` | ``terraced``), with those of
    :func:`flume_2d` but no outflow (``outflow_x`` NaN)."""
    d = float(depth)
    if not (d > 0 and dx > 0 and slope_cot > 0 and rise > 0):
        raise ValueError(f"{case}: depth {depth}, dx {dx}, slope_cot {slope_cot} and rise {rise} "
                         "must be positive")
    # a depth off the lattice is refused by tank_case (the water block's top), naming the fix
    x_in = layers * dx
    x_toe = x_in + (2.0 * d if toe is None else float(toe))
    top_bed = (1.0 + rise) * d
    length = dx * math.ceil((x_toe + slope_cot * top_bed) / dx - 1e-9)
    wall = dx * math.ceil((top_bed + 0.5 * d) / dx - 1e-9)

    def bed(x, y=None):
        return np.clip((np.asarray(x, float) - x_toe) / slope_cot, 0.0, top_bed)

    interior = ((0.0, 0.0, 0.0), (length, 0.0, wall))
    water = ((0.0, 0.0, 0.0), (length, 0.0, d))
    if terraced:
        arrays, attrs = tank_case(2, interior, water, dx, hdx, case=case, bed=bed)
    else:
        arrays, attrs = tank_case(2, interior, water, dx, hdx, case=case)
        arrays = _plane_beach(arrays, attrs, x_toe, slope_cot, top_bed, length, d)
        attrs["c0"] = estimate_c0(arrays)
    attrs.update({"inflow_x": x_in, "outflow_x": math.nan, "flume_layers": layers,
                  "still_level": d, "beach_toe_x": x_toe, "beach_slope_cot": float(slope_cot),
                  "shoreline_x": x_toe + slope_cot * d,
                  "beach": "terraced" if terraced else "plane"})
    if c0 is not None:
        attrs["c0"] = float(c0)
    return arrays, attrs


def _plane_beach(arrays, attrs, x_toe, slope_cot, top_bed, length, still):
    """Replace the lattice floor beyond the toe of a 2D tank by a plane beach of boundary particles
    (:func:`beach_flume_2d`) and drop the fluid within dx/2 of it or below it."""
    dx, L, rho0 = float(attrs["dx"]), int(attrs["boundary_layers"]), float(attrs["rho0"])
    c0 = float(attrs["c0"])
    x, z, kind = arrays["x"], arrays["z"], arrays["kind"]
    tan_b = 1.0 / slope_cot
    cos_b = slope_cot / math.hypot(1.0, slope_cot)
    sin_b = tan_b * cos_b
    n = np.array([-sin_b, cos_b])              # the plane's normal, into the fluid
    bed = np.clip((x - x_toe) * tan_b, 0.0, top_bed)
    above = (z - bed) * cos_b                  # distance above the plane (beyond the toe)
    beyond = (x > x_toe) & (x < length)
    drop_f = (kind == 0) & beyond & (above < 0.5 * dx * (1 - 1e-9))
    drop_b = (kind == 1) & beyond & (arrays["building_id"] == FLOOR)
    keep = ~(drop_f | drop_b)
    # the plane's layers, from the toe to where it meets the right wall's top
    s_len = (top_bed * slope_cot) / cos_b
    s = (np.arange(int(math.floor(s_len / dx))) + 0.5) * dx
    m = np.arange(L) + 0.5
    S, M = np.meshgrid(s, m)
    S, M = S.ravel(), M.ravel()
    bx = x_toe + S * cos_b - M * dx * n[0]
    bz = S * sin_b - M * dx * n[1]
    ok = bx < length                              # the right wall's columns take over beyond
    bx, bz, M = bx[ok], bz[ok], M[ok]
    nb = bx.size
    first = M < 1.0
    rho_b = hydrostatic_rho(bz, still, rho0, c0)
    new = {"x": bx, "y": np.zeros(nb), "z": bz, "vx": np.zeros(nb), "vy": np.zeros(nb),
           "vz": np.zeros(nb), "kind": np.ones(nb, np.int8), "rho": rho_b, "mass": rho_b * dx ** 2,
           "wall_x": M * dx * n[0], "wall_y": np.zeros(nb), "wall_z": M * dx * n[1],
           "area_x": np.where(first, dx * n[0], 0.0), "area_y": np.zeros(nb),
           "area_z": np.where(first, dx * n[1], 0.0),
           "building_id": np.full(nb, FLOOR, np.int32)}
    return {k: np.concatenate([v[keep], new[k].astype(v.dtype)]) for k, v in arrays.items()}


def flume_open_boundaries(attrs, forcing: dict, outflow: bool = True) -> dict:
    """The open-boundary specification (:mod:`solvers.sph.open_boundaries`) of a :func:`flume_2d`:
    an inflow at ``inflow_x`` driven by ``forcing`` and, with ``outflow``, an outflow at
    ``outflow_x``."""
    layers = int(attrs["flume_layers"])
    spec = {"inflow": [{"name": "left", "p0": [float(attrs["inflow_x"]), 0.0],
                        "normal": [1.0, 0.0], "layers": layers, "bed": 0.0, "forcing": forcing}]}
    if outflow:
        spec["outflow"] = [{"name": "right", "p0": [float(attrs["outflow_x"]), 0.0],
                            "normal": [1.0, 0.0], "layers": layers}]
    return spec


# 2D dam breaks against a wall with measured wall pressures: a column 2H wide and H high at one end of
# a tank 5.366 H long. Sensors on the far wall: name -> height of the sensor's centre above the floor
# (m), with the sensor's size (m). Buchner (2002) / Zhou et al. (1999) / Marrone et al. (2011): H =
# 0.6 m, 9 mm sensors with tops at 160 and 584 mm (positions of TrixiParticles.jl's validation of
# this case); Lobovsky et al. (2014): H = 0.3 m, sensors at 3, 30 and 80 mm (H/100, H/10, 8H/30, as
# PySPH's dam_break_3d_lobovsky has them), read as points.
WALL_DAM_BREAKS = {
    "buchner": {"H": 0.6, "tank_length": 3.22, "sensor_size": 0.009,
                "sensors": {"P1": 0.160 - 0.0045, "P2": 0.584 - 0.0045},
                "data": {"P1": "buchner2002_dambreak_p1.csv", "P2": "buchner2002_dambreak_p2.csv"},
                "source": "Buchner (2002)"},
    "lobovsky": {"H": 0.3, "tank_length": 1.61, "sensor_size": 0.0,
                 "sensors": {"P1": 0.003, "P3": 0.030, "P4": 0.080},
                 "data": {"P1": "lobovsky2014_h300_p1.csv", "P3": "lobovsky2014_h300_p3.csv",
                          "P4": "lobovsky2014_h300_p4.csv"},
                 "source": "Lobovsky et al. (2014), H = 300 mm"},
}
BUCHNER = WALL_DAM_BREAKS["buchner"]


def dam_break_wall_2d(dx=0.015, hdx=1.3, H=BUCHNER["H"], tank_length=BUCHNER["tank_length"]):
    """2D dam break against a wall with wall-pressure measurements (:data:`WALL_DAM_BREAKS`):
    column 2H x H at one end of a tank 5.366 H long and 3 H high. The tank length is rounded to the
    lattice (3.22 m is 214.7 spacings at H/40; TrixiParticles.jl rounds the same way) and recorded in
    ``tank_length``; the column must fit (H a multiple of dx)."""
    tl = round(tank_length / dx) * dx
    arrays, attrs = dam_break_2d(column_width=2.0 * H, column_height=H, tank_length=tl,
                                 tank_height=3.0 * H, dx=dx, hdx=hdx, case="dam_break_wall_2d")
    attrs["tank_length"] = tl
    return arrays, attrs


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
    """SPHERIC benchmark Test 2: 3D dam break on a box obstacle (Kleefsman et al. 2005).

    The benchmark's sizes are not multiples of the usual spacings, so they are rounded to the
    lattice (``snap=True``, every change listed in the attribute ``snapped``): at dx = 0.05 m the
    tank is 3.20 m and the column 1.25 m long; the column stands against the end wall, and the box
    and the gauges keep their distances from the column's front (attribute ``x_front``)."""
    s = SPHERIC2
    L, W, Ht = s["tank"]
    cl, cw, ch = s["column"]
    bx, by, bz = s["box_size"]
    Ls = round(L / dx) * dx
    x_front = Ls - round(cl / dx) * dx
    xc = x_front + (s["box_centre_x"] - s["x_aq_origin"])
    y0 = 0.5 * W - 0.5 * by
    obstacle = ((xc - 0.5 * bx, y0, 0.0), (xc + 0.5 * bx, y0 + by, bz))
    fluid = ((x_front, 0.0, 0.0), (Ls, W, ch))
    arrays, attrs = tank_case(3, ((0.0, 0.0, 0.0), (Ls, W, Ht)), fluid, dx, hdx,
                              obstacles=[obstacle], case="spheric_test2", top_margin=0.5, snap=True)
    attrs["x_front"] = x_front
    return arrays, attrs


def count_wall_crossings(x, y, z, attrs) -> int:
    """Fluid particles beyond the first boundary layer of a wall, the floor or an obstacle."""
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
    obs = np.asarray(attrs.get("obstacles", attrs.get("obstacle_min", [math.nan] * 3)), float)
    if obs.size % 6 == 0 and np.all(np.isfinite(obs)):
        for o in obs.reshape(-1, 6):
            olo, ohi = o[:3].copy(), o[3:].copy()
            if dim == 2:
                olo[1], ohi[1] = -1.0, 1.0
            out |= _inside(x, y, z, olo + 0.5 * dx, ohi - 0.5 * dx, dim)
    elif np.all(np.isfinite(np.asarray(attrs.get("obstacle_min", [math.nan] * 3), float))):
        olo = np.asarray(attrs["obstacle_min"], float)
        ohi = np.asarray(attrs["obstacle_max"], float)
        out |= _inside(x, y, z, olo + 0.5 * dx, ohi - 0.5 * dx, dim)
    return int(np.count_nonzero(out))
