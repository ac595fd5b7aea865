"""Wall treatments of the SPH solver (``--boundary``, ``sph.boundary``).

``dbc``   dynamic boundary particles (Crespo et al. 2007), the study's: boundary particles obey
          continuity (2.5) and the equation of state and stay fixed; their pressure is that of a
          particle compressed against the wall, and they hold the fluid about a spacing away.
``mdbc``  modified dynamic boundary condition (English, Dominguez, Vacondio, Crespo, Stansby, Lind,
          Chiapolino, Gomez-Gesteira 2022, Comp. Part. Mech. 9, 1-15; DualSPHysics 5): the density
          of each boundary particle is extrapolated from the fluid at its ghost point, its mirror
          image across the wall ``x_g = x_b + 2 wall`` (:mod:`solvers.sph.walls`), with the
          first-order corrected SPH interpolation (Liu & Liu 2006): with ``dr_j = x_j - x_g``,
          ``V_j = m_j / rho_j`` and ``grad W`` taken at the ghost, the system ::

              [ sum V W        sum V W dr^T        ] [ rho_g      ]   [ sum m W      ]
              [ sum V grad W   sum V grad W dr^T   ] [ grad rho_g ] = [ sum m grad W ]

          (4 x 4 in 3D, 3 x 3 in the x-z plane) gives the density and its gradient at the ghost;
          the boundary particle takes ``rho_b = rho_g + grad rho_g . (x_b - x_g)``
          (``mdbc_extrapolation: gradient``, English et al. eq. 8) or the pressure cloned with
          the hydrostatic gradient, ``p_b = p(rho_g) + rho0 g . (x_b - x_g)`` (``hydrostatic``,
          DualSPHysics' mDBC2 and Adami et al. 2012). A ghost that few fluid particles reach
          (kernel sum ``sum V W < 0.1``, spray), whose matrix is near singular, or whose
          first-order density leaves the range of its fluid neighbours' densities widened by that
          range on each side, takes the Shepard value ``sum m W / sum V W``, not below rho0; a
          gradient extrapolation that leaves the same bracket, widened again by the hydrostatic
          change over the mirror distance, gives way to the hydrostatic one. Why: at the tip of
          a film on a beach four neighbours (944-1113 kg/m^3) gave a solve that passed the
          determinant test, 798 kg/m^3 at the ghost and 1539 extrapolated to a second-layer
          particle; a splash particle at 704 kg/m^3 above a film gave a gradient that carried 890
          at the ghost to 1564; either threw the film off the beach. A bracket of half the range
          caught them too but also moved the 2D dam breaks' wall-pressure plateaus (Lobovsky P4
          -23 -> -29 %, Buchner P1 -19 -> -29 %); the full range leaves them within 3 points.
          A ghost with no fluid within 2h,
          or a boundary particle with none within (2 + skin/2) h of itself (whose density no
          fluid particle can read before the next update), gives rho0. Boundary velocities stay
          zero; the boundary density is set once per step (at t^n, as DualSPHysics does by
          default) and is not integrated.

``adami`` the generalised wall boundary condition of Adami, Hu & Adams (2012, J. Comput. Phys. 231,
          7057-7075; PySPH's and SPHinXsys' wall): every boundary particle takes the Shepard
          average of the pressure of the fluid within 2h of *itself* plus the hydrostatic head
          between each of them and it (eq. 27, walls at rest), and the density of that pressure
          by the inverse Tait equation (:func:`adami_densities`). It needs no ghost point and no
          wall geometry, and it answers at once to a fluid particle that arrives alone: the wall
          particle next to it takes its pressure, where mDBC's ghost (kernel sum < 0.1) would
          give rho0 and let it come closer. Boundary velocities stay zero (as for mdbc).

All three keep ``boundary_rho_floor`` (boundary densities >= rho0, no suction) as an option.

The wall geometry of every boundary particle (and its face area and body, for the loads) is kept in
a :class:`WallTable` indexed through the particle id: boundary particles never move or leave, so the
table is built once from the particle file and rides along in checkpoints.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import physics as P
from .params import BOUNDARY_METHODS, MDBC_EXTRAPOLATION  # noqa: F401 (the options)
from .physics import BOUNDARY, FASTMATH, FLUID

# kernel sum below which a ghost point counts as barely wetted (DualSPHysics' mDBC2: 0.1)
MDBC_MIN_KERNEL_SUM = 0.1
# determinant of the (h-scaled) correction matrix below which the first-order solve is not trusted
MDBC_MIN_DETERMINANT = 1e-3
# a ghost's first-order density outside the range of its fluid neighbours' densities widened by
# this share of that range on either side is not trusted (Shepard instead); the same bracket,
# widened by the hydrostatic change over the mirror distance, bounds the gradient extrapolation
MDBC_RANGE_PAD = 1.0
BLOCK = 64


class WallTable:
    """Per boundary particle: ``wall`` (m, [nb, 3]: to the nearest wall point), ``area`` (m^2,
    [nb, 3]: exposed-face area vector) and ``body`` (int32, -1 none), found through ``slot[pid]``
    (-1 for fluid particles)."""

    def __init__(self, pid, wall, area, body):
        self.pid = np.ascontiguousarray(pid, np.int64)
        self.wall = np.ascontiguousarray(wall, np.float64).reshape(-1, 3)
        self.area = np.ascontiguousarray(area, np.float64).reshape(-1, 3)
        self.body = np.ascontiguousarray(body, np.int32)
        n = int(self.pid.max()) + 1 if self.pid.size else 0
        self.slot = np.full(n, -1, np.int32)
        self.slot[self.pid] = np.arange(self.pid.size, dtype=np.int32)
        self._normal = None

    @property
    def normal(self) -> np.ndarray:
        """[nb, 3] unit normal of the wall out of the solid (the direction of ``wall``; a boundary
        particle lies at least dx/2 inside, so |wall| > 0), made on first use: only the wall
        Riemann term reads it, and 24 bytes per boundary particle are not spent without it."""
        if self._normal is None:
            length = np.sqrt((self.wall ** 2).sum(axis=1))
            self._normal = np.divide(self.wall, length[:, None], out=np.zeros_like(self.wall),
                                     where=length[:, None] > 0)
        return self._normal

    @classmethod
    def from_arrays(cls, arrays: dict, kind, pid=None) -> "WallTable | None":
        """The table of the boundary particles of particle-file arrays (None without geometry)."""
        from .particle_file import has_wall_geometry

        if not has_wall_geometry(arrays):
            return None
        b = np.flatnonzero(np.asarray(kind) == BOUNDARY)
        pid = np.arange(len(kind)) if pid is None else np.asarray(pid)
        wall = np.column_stack([np.asarray(arrays[f"wall_{a}"])[b] for a in "xyz"])
        area = np.column_stack([np.asarray(arrays[f"area_{a}"])[b] for a in "xyz"])
        return cls(pid[b], wall, area, np.asarray(arrays["building_id"])[b])

    def checkpoint_dict(self) -> dict:
        return {"walls_pid": self.pid, "walls_wall": self.wall, "walls_area": self.area,
                "walls_body": self.body}

    @classmethod
    def from_checkpoint(cls, d: dict) -> "WallTable | None":
        if "walls_pid" not in d:
            return None
        return cls(d["walls_pid"], d["walls_wall"], d["walls_area"], d["walls_body"])

    def max_offset_xy(self) -> float:
        """The largest horizontal distance from a boundary particle to its wall point (m)."""
        if not self.wall.size:
            return 0.0
        return float(np.sqrt(self.wall[:, 0] ** 2 + self.wall[:, 1] ** 2).max())


@njit(inline="always")
def cell_xyz(px, py, pz, ox, oy, oz, inv_cs, ncx, ncy, ncz):
    """Cell indices (ix, iy, iz) of the point (px, py, pz) in the sort's grid, clamped to it
    (scalars only, so the CUDA simulator's Python kernels can call it too)."""
    return (min(max(int(math.floor((px - ox) * inv_cs)), 0), ncx - 1),
            min(max(int(math.floor((py - oy) * inv_cs)), 0), ncy - 1),
            min(max(int(math.floor((pz - oz) * inv_cs)), 0), ncz - 1))


@njit(inline="always")
def mdbc_target(i, x, y, z, rho, mass, kind, pid, slot, wall, cell_start, fluid_before, near_fluid,
                ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, is2d, extrapolation, rho_min, A):
    """The mDBC density of boundary particle ``i`` (module docstring): ``(changed, rho_b,
    fallback)``; ``changed`` is False for a particle without a wall point (its density is left),
    ``fallback`` 1 when the ghost took the Shepard value or the hydrostatic extrapolation stood in
    for the gradient. ``A``: a 4 x 5 scratch matrix (the CPU
    loop's per block, a GPU thread's local array). Shared by both backends' loops."""
    s = slot[pid[i]]
    if s < 0:
        return False, 0.0, 0
    wx = wall[s, 0]
    wy = wall[s, 1]
    wz = wall[s, 2]
    if wx == 0.0 and wy == 0.0 and wz == 0.0:
        return False, 0.0, 0
    inv_h = C.inv_h
    # A boundary particle no fluid particle can see (the inner layers of wet ground and walls):
    # its density enters no rate before the next update, so the ghost's sums are not worth making
    # (about half of a city's boundary particles with a ghost in the water); rho0, as for a ghost
    # with no fluid near it. "Can see": a fluid particle within (2 + skin / 2) h now
    # (C.seen2), since the half-step motion stays below skin h / 2 (checked by the step) and the
    # cells scanned cover 2h + skin h. Written out here, not called: the CUDA simulator runs this
    # function as Python and could not pass its arrays to a compiled helper.
    xi = x[i]
    yi = y[i]
    zi = z[i]
    ix, iy, iz = cell_xyz(xi, yi, zi, ox, oy, oz, inv_cs, ncx, ncy, ncz)
    seen = near_fluid[(iz * ncy + iy) * ncx + ix] != 0
    if seen:
        seen = False
        x_lo = max(ix - reach, 0)
        x_hi = min(ix + reach, ncx - 1)
        for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
            for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
                base = (kz * ncy + ky) * ncx
                if seen or fluid_before[base + x_hi + 1] == fluid_before[base + x_lo]:
                    continue
                for j in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                    if kind[j] == FLUID:
                        ex = (xi - x[j]) * inv_h
                        ey = (yi - y[j]) * inv_h
                        ez = (zi - z[j]) * inv_h
                        if ex * ex + ey * ey + ez * ez < C.seen2:
                            seen = True
                            break
    if not seen:
        return True, max(C.rho0, rho_min), 0
    nd = 3 if is2d else 4
    gx = xi + 2.0 * wx
    gy = yi + 2.0 * wy
    gz = zi + 2.0 * wz
    ix, iy, iz = cell_xyz(gx, gy, gz, ox, oy, oz, inv_cs, ncx, ncy, ncz)
    if near_fluid[(iz * ncy + iy) * ncx + ix] == 0:
        return True, max(C.rho0, rho_min), 0
    for r in range(4):
        for k in range(5):
            A[r, k] = 0.0
    rho_lo = 1e300     # the range of the fluid densities the ghost sees
    rho_hi = -1e300
    x_lo = max(ix - reach, 0)
    x_hi = min(ix + reach, ncx - 1)
    for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
        for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
            base = (kz * ncy + ky) * ncx
            if fluid_before[base + x_hi + 1] == fluid_before[base + x_lo]:
                continue
            for j in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                if kind[j] != FLUID:
                    continue
                # dr = (x_j - x_g) / h; grad W at the ghost, times h: -F dr h^2
                drx = (x[j] - gx) * inv_h
                dry = (y[j] - gy) * inv_h
                drz = (z[j] - gz) * inv_h
                q2 = drx * drx + dry * dry + drz * drz
                if q2 >= 4.0:
                    continue
                q = math.sqrt(q2)
                w = C.sigma * P.cubic_w(q)
                fq = C.sigma * P.cubic_dwdq(q) / q if q > 0.0 else 0.0
                mj = mass[j]
                rj = rho[j]
                rho_lo = min(rho_lo, rj)
                rho_hi = max(rho_hi, rj)
                vj = mj / rj
                vw = vj * w
                # h grad_g W = -(dW/dq / q) dr  (dr points from the ghost to j)
                gwx = -fq * drx
                gwy = -fq * dry
                gwz = -fq * drz
                A[0, 0] += vw
                A[0, 1] += vw * drx
                A[0, nd] += mj * w
                A[1, 0] += vj * gwx
                A[1, 1] += vj * gwx * drx
                A[1, nd] += mj * gwx
                if is2d:
                    A[0, 2] += vw * drz
                    A[1, 2] += vj * gwx * drz
                    A[2, 0] += vj * gwz
                    A[2, 1] += vj * gwz * drx
                    A[2, 2] += vj * gwz * drz
                    A[2, nd] += mj * gwz
                else:
                    A[0, 2] += vw * dry
                    A[0, 3] += vw * drz
                    A[1, 2] += vj * gwx * dry
                    A[1, 3] += vj * gwx * drz
                    A[2, 0] += vj * gwy
                    A[2, 1] += vj * gwy * drx
                    A[2, 2] += vj * gwy * dry
                    A[2, 3] += vj * gwy * drz
                    A[2, nd] += mj * gwy
                    A[3, 0] += vj * gwz
                    A[3, 1] += vj * gwz * drx
                    A[3, 2] += vj * gwz * dry
                    A[3, 3] += vj * gwz * drz
                    A[3, nd] += mj * gwz
    phi = A[0, 0]
    if phi <= 0.0:
        return True, max(C.rho0, rho_min), 0
    shepard = A[0, nd] / phi
    ok = False
    # a first-order value far outside the densities it interpolates is the noise of a barely
    # determined system (a thin film: four neighbours in 2D), not the field
    pad = MDBC_RANGE_PAD * (rho_hi - rho_lo) + 1e-9 * C.rho0
    if phi >= MDBC_MIN_KERNEL_SUM:
        det = P.gauss_solve(A, nd)
        ok = det >= MDBC_MIN_DETERMINANT and rho_lo - pad <= A[0, nd] <= rho_hi + pad
    if not ok:
        return True, max(shepard, C.rho0, rho_min), 1
    rho_g = A[0, nd]
    # the solution's gradient rows are h grad rho; x_b - x_g = -2 wall
    if is2d:
        dgrad = -2.0 * (A[1, nd] * wx + A[2, nd] * wz) * inv_h
    else:
        dgrad = -2.0 * (A[1, nd] * wx + A[2, nd] * wy + A[3, nd] * wz) * inv_h
    # the hydrostatic head from the ghost to the particle, x_b - x_g = -2 wall
    head = -2.0 * C.rho0 * (C.gx * wx + C.gy * wy + C.gz * wz)
    if extrapolation == 0:
        rb = rho_g + dgrad
        # a gradient that carries the density beyond the ghost's neighbours' range (widened as
        # above and by the hydrostatic change over the mirror distance, dp / c0^2) is the noise of
        # a thin film's one-sided sums: the hydrostatic extrapolation takes over
        pad_b = pad + abs(head) * C.rho0 / (C.gamma * C.b_coef)
        if rho_lo - pad_b <= rb <= rho_hi + pad_b:
            return True, max(rb, rho_min), 0
    pb = P.tait_pressure(rho_g, C.inv_rho0, C.b_coef, C.gamma) + head
    rb = P.tait_density(pb, C.rho0, C.b_coef, C.gamma)
    return True, max(rb, rho_min), 1 if extrapolation == 0 else 0


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def mdbc_densities(x, y, z, rho, mass, kind, halo, pid, slot, wall, cell_start, fluid_before,
                   near_fluid, ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, is2d, extrapolation,
                   rho_min):
    """Set the density of every own boundary particle from its ghost point (module docstring,
    :func:`mdbc_target`).

    Cells: the grid of the last sort (origin ``o*``, 1/cell size ``inv_cs``), sums over the fluid
    particles in the cells within ``reach`` of the ghost's. Returns the number of ghosts that fell
    back to the Shepard value (diagnostics)."""
    n = x.shape[0]
    nblocks = (n + BLOCK - 1) // BLOCK
    fallback = np.zeros(nblocks, np.int64)
    for b in prange(nblocks):
        A = np.empty((4, 5))
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if halo[i] != 0 or kind[i] != BOUNDARY:
                continue
            changed, rb, fb = mdbc_target(
                i, x, y, z, rho, mass, kind, pid, slot, wall, cell_start, fluid_before, near_fluid,
                ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, is2d, extrapolation, rho_min, A)
            if changed:
                rho[i] = rb
            fallback[b] += fb
    return int(fallback.sum())


@njit(inline="always")
def adami_target(i, x, y, z, rho, mass, kind, cell_start, fluid_before, near_fluid, ncx, ncy, ncz,
                 ox, oy, oz, inv_cs, reach, C, rho_min):
    """The density of boundary particle ``i`` by Adami et al.'s condition (:func:`adami_densities`):
    ``(rho_b, empty)``, ``empty`` 1 when no fluid is within 2h. Shared by both backends' loops."""
    inv_h = C.inv_h
    xi = x[i]
    yi = y[i]
    zi = z[i]
    ix, iy, iz = cell_xyz(xi, yi, zi, ox, oy, oz, inv_cs, ncx, ncy, ncz)
    if near_fluid[(iz * ncy + iy) * ncx + ix] == 0:
        return max(C.rho0, rho_min), 0
    sw = 0.0
    spw = 0.0
    x_lo = max(ix - reach, 0)
    x_hi = min(ix + reach, ncx - 1)
    for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
        for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
            base = (kz * ncy + ky) * ncx
            if fluid_before[base + x_hi + 1] == fluid_before[base + x_lo]:
                continue
            for j in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                if kind[j] != FLUID:
                    continue
                dx = xi - x[j]
                dy = yi - y[j]
                dz = zi - z[j]
                q2 = (dx * dx + dy * dy + dz * dz) * inv_h * inv_h
                if q2 >= 4.0:
                    continue
                w = P.cubic_w(math.sqrt(q2))
                pj = P.tait_pressure(rho[j], C.inv_rho0, C.b_coef, C.gamma)
                sw += w
                spw += (pj + rho[j] * (C.gx * dx + C.gy * dy + C.gz * dz)) * w
    if sw <= 0.0:
        return max(C.rho0, rho_min), 1
    return max(P.tait_density(spw / sw, C.rho0, C.b_coef, C.gamma), rho_min), 0


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def adami_densities(x, y, z, rho, mass, kind, halo, cell_start, fluid_before,
                    near_fluid, ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, rho_min):
    """Set the density of every own boundary particle from the generalised wall condition of
    Adami, Hu & Adams (2012, J. Comput. Phys. 231, 7057-7075, eq. 27) for a wall at rest::

        p_w = (sum_f p_f W_wf + rho_f g . (x_w - x_f) W_wf) / sum_f W_wf

    (the Shepard average of the fluid pressure around the boundary particle itself, plus the
    hydrostatic head between each fluid neighbour and the wall particle), then ``rho_w`` from the
    inverse Tait equation, not below ``rho_min``. A boundary particle with no fluid within 2h gets
    ``max(rho0, rho_min)``. Returns the number of boundary particles that had no fluid neighbour
    (diagnostics, like :func:`mdbc_densities`' fall-backs). Per particle: :func:`adami_target`."""
    n = x.shape[0]
    nblocks = (n + BLOCK - 1) // BLOCK
    empty = np.zeros(nblocks, np.int64)
    for b in prange(nblocks):
        for i in range(b * BLOCK, min(n, (b + 1) * BLOCK)):
            if halo[i] != 0 or kind[i] != BOUNDARY:
                continue
            rb, e = adami_target(i, x, y, z, rho, mass, kind, cell_start, fluid_before, near_fluid,
                                 ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, rho_min)
            rho[i] = rb
            empty[b] += e
    return int(empty.sum())
