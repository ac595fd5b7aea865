"""Wall geometry of a solid that is a heightfield on the particle lattice.

Both particle builders (the laboratory tanks of :mod:`solvers.sph.cases` and the city of arrow vi,
``scripts/build_particles.py``) describe the solid the same way: columns of the lattice, column
``(j, i)`` centred at ``(x0 + i s, y0 + j s)`` (2D: one row, the x-z plane), solid below its top
height ``top[j, i]`` (m); beyond the lattice the solid continues with the edge columns' tops. For
every boundary particle (a lattice point inside the solid) this module gives what the wall
treatments and the load integration need (the particle-file contract of
:mod:`solvers.sph.particle_file`):

``wall`` (m)  the vector from the particle to the nearest point of the wall surface. The modified
              dynamic boundary condition (mDBC, English et al. 2022) mirrors the particle across
              the wall to its ghost point ``x + 2 wall`` in the fluid. It is the closest point of
              the non-solid region, the union over columns of the boxes ``cell(c) x [top_c, inf)``,
              exact for the staircase of voxels: on a flat wall the ghost is the mirror image
              across the face; at a concave corner (a floor meeting a wall) the nearest point is
              the corner edge and the ghost is mirrored through it (English et al. 2022, Fig. 2);
              at a convex edge the nearer face wins, a tie going to the particle's own column top.
              Particles flagged ``ground`` with a DEM gradient given use instead the plane through
              their column's top with the normal ``n = (-de/dx, -de/dy, 1) / |.|`` of the DEM, so
              that a terraced slope mirrors its ghosts across the slope the DEM describes.
``area`` (m2) the area vector of the particle's voxel faces exposed to the non-solid side (out of
              the solid, into the fluid): the top face of a column's top voxel, and the part of a
              side face above the 4-neighbour column's top; ``s^2`` per face in 3D, ``s`` (per unit
              width) in 2D. The force of the fluid on a body is ``-sum p_wall area`` over its
              particles (:mod:`solvers.sph.loads`).

Boundary particles of a heightfield (:func:`boundary_levels`): a solid lattice point is a boundary
particle when a non-solid point lies within ``L`` lattice steps of it in every axis (the Chebyshev
ball of radius L, which contains the kernel support 2h <= L s): per column one interval of levels.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from scipy.ndimage import minimum_filter


def boundary_levels(ktop: np.ndarray, layers: int) -> np.ndarray:
    """Lowest boundary level of each column: ``min(ktop over the (2L+1)^2 columns around) - L``.

    ``ktop`` (int, [ny, nx]): levels ``k < ktop`` of a column are solid; the column's boundary
    particles are the levels ``kmin <= k < ktop`` (the edge columns are replicated beyond the
    lattice, so the solid continues outside)."""
    size = (1, 2 * layers + 1) if ktop.shape[0] == 1 else 2 * layers + 1
    return minimum_filter(np.asarray(ktop, np.int64), size=size, mode="nearest") - layers


@njit(cache=True, parallel=True)
def _heightfield_walls(top, x0, y0, s, ci, cj, z, is2d, ground, grad_x, grad_y, use_plane,
                       wall, area):
    ny, nx = top.shape
    face = s if is2d else s * s
    side = 1.0 if is2d else s          # a side face's width (m), 1 per unit width in 2D
    tol = 1e-9 * s
    for p in prange(z.shape[0]):
        i = ci[p]
        j = cj[p]
        zp = z[p]
        tc = top[j, i]
        # --- exposed faces
        ax = 0.0
        ay = 0.0
        az = 0.0
        if zp < tc:
            if tc <= zp + 0.5 * s + tol:
                az = face
            upper = min(zp + 0.5 * s, tc)
            for k in range(4):
                if is2d and k >= 2:
                    break
                di = -1 if k == 0 else (1 if k == 1 else 0)
                dj = -1 if k == 2 else (1 if k == 3 else 0)
                ii = i + di
                jj = j + dj
                if ii < 0 or ii >= nx or jj < 0 or jj >= ny:
                    continue
                e = upper - max(top[jj, ii], zp - 0.5 * s)
                if e > tol:
                    e = min(e, s)
                    ax += di * e * side
                    ay += dj * e * side
        area[p, 0] = ax
        area[p, 1] = ay
        area[p, 2] = az
        # --- nearest wall point
        if zp >= tc:
            wall[p, 0] = 0.0
            wall[p, 1] = 0.0
            wall[p, 2] = 0.0
            continue
        if use_plane and ground[p]:
            gx = grad_x[j, i]
            gy = 0.0 if is2d else grad_y[j, i]
            inv = 1.0 / math.sqrt(1.0 + gx * gx + gy * gy)
            d = (tc - zp) * inv             # distance to the plane through the column top
            wall[p, 0] = -gx * inv * d
            wall[p, 1] = -gy * inv * d
            wall[p, 2] = inv * d
            continue
        bx = 0.0
        by = 0.0
        bz = tc - zp
        best = bz * bz
        rad = int(math.ceil(bz / s + 0.5))
        rj = 0 if is2d else rad
        for dj in range(-rj, rj + 1):
            jj = min(max(j + dj, 0), ny - 1)
            qy = 0.0 if dj == 0 else (dj - 0.5 * (1 if dj > 0 else -1)) * s
            for di in range(-rad, rad + 1):
                if di == 0 and dj == 0:
                    continue
                ii = min(max(i + di, 0), nx - 1)
                qx = 0.0 if di == 0 else (di - 0.5 * (1 if di > 0 else -1)) * s
                qz = max(top[jj, ii], zp) - zp
                d2 = qx * qx + qy * qy + qz * qz
                if d2 < best - 1e-6 * s * s:   # a tie (to round-off) keeps the column's top
                    best = d2
                    bx = qx
                    by = qy
                    bz = qz
        wall[p, 0] = bx
        wall[p, 1] = by
        wall[p, 2] = bz


def heightfield_walls(top, x0: float, y0: float, s: float, col_i, col_j, z, dim: int,
                      ground=None, gradient=None) -> tuple[np.ndarray, np.ndarray]:
    """``(wall, area)`` (each ``[n, 3]``, m and m^2) of boundary particles in columns
    ``(col_j, col_i)`` at heights ``z`` of the heightfield ``top`` ([ny, nx], m; see the module
    docstring). ``ground`` (bool per particle) and ``gradient`` (``(de/dx, de/dy)``, two [ny, nx]
    arrays) switch those particles to the DEM plane rule."""
    top = np.ascontiguousarray(top, np.float64)
    if top.ndim != 2 or (dim == 2 and top.shape[0] != 1):
        raise ValueError(f"heightfield top has shape {top.shape}: [ny, nx] (ny = 1 in 2D)")
    n = len(z)
    wall = np.zeros((n, 3))
    area = np.zeros((n, 3))
    use_plane = ground is not None and gradient is not None
    g = np.zeros(n, np.bool_) if ground is None else np.asarray(ground, np.bool_)
    if use_plane:
        gx, gy = (np.ascontiguousarray(a, np.float64) for a in gradient)
    else:
        gx = gy = np.zeros((1, 1))
    _heightfield_walls(top, float(x0), float(y0), float(s), np.asarray(col_i, np.int64),
                       np.asarray(col_j, np.int64), np.asarray(z, np.float64), dim == 2, g, gx, gy,
                       use_plane, wall, area)
    return wall, area
