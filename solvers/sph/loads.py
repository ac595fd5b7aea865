"""The load of the water on every building and laboratory body, from the wall pressures.

Each boundary particle with exposed faces carries their area vector ``A`` (out of the solid, m^2; m
per unit width in 2D) and its body (``building_id``) in the particle file (:mod:`solvers.sph.walls`).
At a sample time the wall pressure ``p`` at the particle's wall point ``x_w = x + wall`` (the centre
of its face) is interpolated from the fluid as a wall sensor reads it
(:mod:`solvers.sph.interpolation`, wetted-fraction scaling included), and per body ::

    F = - sum p A                      (N; N/m in 2D)
    M = - sum x_w x (p A)              (N m about the coordinate origin; M about P = M - P x F)

together with the largest face pressure ``p_max`` and the wetted face area (faces with a wetted
fraction above 0.5). Beside it, the momentum-exchange force ``R``: minus the sum, over the body's
boundary particles b and the fluid particles a within 2h of them, of m_a times the pair's share of
dv_a/dt in the rate loop (:func:`solvers.sph.physics.fluid_pair` and, where the scheme has them,
the wall-normal terms of :func:`~solvers.sph.physics.wall_normal_pair`): the reaction of every
fluid-wall term the fluid feels (pressure, artificial viscosity, Riemann dissipation, Lo & Shao),
where ``F`` is what the wall pressure says. Where a scheme stops the water with a dissipative wall
term rather than with pressure, ``R`` and not ``F`` carries that load. The sums are over each rank's own boundary particles, whose fluid lies within
the halo (widened by the wall offsets, :attr:`Simulation.halo_extra`), and are added over ranks.

Output: ``loads.csv`` (long format, one row per sample and wetted body): ``time, body, Fx, Fy, Fz,
Mx, My, Mz, p_max, wetted_area, Rx, Ry, Rz``; the products (``scripts/building_loads.py``) turn it into a CF
timeSeries per case and a CCD SHAPE layer.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import interpolation as I
from . import physics as P
from .boundaries import cell_xyz
from .physics import FLUID

COLUMNS = ("time", "body", "Fx", "Fy", "Fz", "Mx", "My", "Mz", "p_max", "wetted_area",
           "Rx", "Ry", "Rz")
UNITS = {"time": "s", "Fx": "N (N/m in 2D)", "Mx": "N m about the origin (N m/m in 2D)",
         "p_max": "Pa", "wetted_area": "m2 (m in 2D)",
         "Rx": "N (N/m in 2D): the reaction of the fluid-wall pair terms (momentum exchange)"}


@njit(cache=True, parallel=True)
def pair_reaction(rows, nbx, nby, nbz, x, y, z, vx, vy, vz, rho, pr2, mass, kind,
                  order, cell_start, ncx, ncy, ncz, ox, oy, oz, inv_cs, reach, C, patch):
    """Per boundary particle ``rows[k]`` (unit normal ``nb*[k]``), minus the sum over every fluid
    particle a (own or halo) within 2h of m_a times the pair's share of dv_a/dt:
    :func:`~solvers.sph.physics.fluid_pair` plus, when ``C.wall_pass``,
    :func:`~solvers.sph.physics.wall_normal_pair` (the rate loop's terms, the same functions).
    Returns (n_rows, 3) N; the caller sums them per body.

    ``patch`` (a load sensor, :func:`patch_filter`; :data:`NO_PATCH` for a body): each fluid
    particle counts with its share of the patch (:func:`patch_weight`: in front of the sensor's
    wall plane, by the overlap of its cell with the patch), so a sensor takes the force of the
    water in front of it on whatever solid particles it pushes (at a concave corner the corner's
    particles too, which no face column holds)."""
    R = np.zeros((rows.shape[0], 3))
    use_patch = patch.shape[0] > 0
    for k in prange(rows.shape[0]):
        j = rows[k]
        ix, iy, iz = cell_xyz(x[j], y[j], z[j], ox, oy, oz, inv_cs, ncx, ncy, ncz)
        x_lo = max(ix - reach, 0)
        x_hi = min(ix + reach, ncx - 1)
        for kz in range(max(iz - reach, 0), min(iz + reach, ncz - 1) + 1):
            for ky in range(max(iy - reach, 0), min(iy + reach, ncy - 1) + 1):
                base = (kz * ncy + ky) * ncx
                for ii in range(cell_start[base + x_lo], cell_start[base + x_hi + 1]):
                    a = order[ii] if order.shape[0] else ii
                    if kind[a] != FLUID:
                        continue
                    dx = x[a] - x[j]
                    dy = y[a] - y[j]
                    dz = z[a] - z[j]
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 >= C.h4 or r2 == 0.0:
                        continue
                    wa = patch_weight(x[a], y[a], z[a], patch) if use_patch else 1.0
                    if wa == 0.0:
                        continue
                    dvx = vx[a] - vx[j]
                    dvy = vy[a] - vy[j]
                    dvz = vz[a] - vz[j]
                    t = P.fluid_pair(dx, dy, dz, r2, dvx, dvy, dvz, mass[j], rho[a], rho[j],
                                     pr2[a], pr2[j], False, C)
                    ax, ay, az = t[0], t[1], t[2]
                    if C.wall_pass != 0.0:
                        wx, wy, wz = P.wall_normal_pair(dx, dy, dz, r2, dvx, dvy, dvz, mass[j],
                                                        rho[a], rho[j], nbx[k], nby[k], nbz[k], C)
                        ax += wx
                        ay += wy
                        az += wz
                        if C.cf_w != 0.0:
                            wx, wy, wz = P.wall_friction_pair(r2, dvx, dvy, dvz, mass[j], rho[j],
                                                              nbx[k], nby[k], nbz[k], C)
                            ax += wx
                            ay += wy
                            az += wz
                    R[k, 0] -= wa * mass[a] * ax
                    R[k, 1] -= wa * mass[a] * ay
                    R[k, 2] -= wa * mass[a] * az
    return R


NO_PATCH = np.zeros(0)   # pair_reaction's patch for a whole body: every fluid particle


def patch_filter(point, normal, tangents, half, dx) -> np.ndarray:
    """The record :func:`pair_reaction` weighs fluid particles with: a point on a wall, its
    normal into the fluid, one (2D) or two (3D) unit tangents, the patch's half side (m) and the
    particle spacing dx (m)."""
    t = list(tangents) + [np.zeros(3)] * (2 - len(tangents))
    return np.concatenate([point, normal, t[0], t[1], [half, float(len(tangents)), dx]])


@njit(inline="always")
def _overlap(u, half, dx):
    """Fraction of the interval [u - dx/2, u + dx/2] inside [-half, half]."""
    return max(min(half, u + 0.5 * dx) - max(-half, u - 0.5 * dx), 0.0) / dx


@njit(inline="always")
def patch_weight(px, py, pz, f):
    """The share of a fluid particle at (px, py, pz) in a patch (``f`` from
    :func:`patch_filter`): 0 behind the wall plane, else the fraction of its dx-wide cell, projected
    on the plane, that the patch covers (so a patch of side L takes L / dx particle columns of a
    lattice whatever its offset, and a particle crossing its edge enters it continuously)."""
    dx = px - f[0]
    dy = py - f[1]
    dz = pz - f[2]
    if dx * f[3] + dy * f[4] + dz * f[5] <= 0.0:
        return 0.0
    w = _overlap(dx * f[6] + dy * f[7] + dz * f[8], f[12], f[14])
    if f[13] > 1.0:
        w *= _overlap(dx * f[9] + dy * f[10] + dz * f[11], f[12], f[14])
    return w


class Loads:
    """Per-body sums of the wall pressures (module docstring) for one simulation."""

    def __init__(self, sim, interpolation: str = "linear"):
        w = sim.walls
        if w is None:
            raise ValueError(f"{sim.source}: loads need the wall geometry (area_x/y/z, building_id) "
                             "of the particle-file contract")
        if interpolation not in I.INTERPOLATION:
            raise ValueError(f"loads interpolation {interpolation!r}: choose one of "
                             f"{list(I.INTERPOLATION)}")
        self.mode = I.INTERPOLATION[interpolation]
        faces = (np.abs(w.area).sum(axis=1) > 0) & (w.body >= 0)
        self.bodies = np.unique(w.body[faces])
        # slot -> body index (-1: no faces or no body)
        self.body_index = np.full(w.pid.size, -1, np.int64)
        self.body_index[faces] = np.searchsorted(self.bodies, w.body[faces])
        # every boundary particle of a body with faces (inner layers too: the fluid pairs with
        # them) for the momentum-exchange force
        member = (w.body >= 0) & np.isin(w.body, self.bodies)
        self.member_index = np.full(w.pid.size, -1, np.int64)
        self.member_index[member] = np.searchsorted(self.bodies, w.body[member])

    @property
    def empty(self) -> bool:
        return self.bodies.size == 0

    def sample(self, sim) -> list[dict]:
        """One row per wetted body at the current time (collective under MPI)."""
        sim.fresh_halos()    # MPI: the faces' fluid at the end of the step, not the half step
        s, w = sim.state, sim.walls
        nb = self.bodies.size
        sums = np.zeros((nb, 11))    # F (3), M (3), wetted area, any face, R (3)
        pmax = np.full(nb, -np.inf)
        order, start, grid, origin, cs = sim.sample_cells()
        pres = sim.pressure()        # once per sample, for both sums
        # this rank's boundary particles in the wall table: those of a body serve R, the ones
        # with faces also F
        held = np.flatnonzero((s.halo == 0) & (s.kind == 1))
        held_slot = w.slot[s.pid[held]]
        ok = held_slot >= 0
        held, held_slot = held[ok], held_slot[ok]
        mb = self.member_index[held_slot]
        mine, mslot, mb = held[mb >= 0], held_slot[mb >= 0], mb[mb >= 0]
        if mine.size:
            nrm = w.normal[mslot]
            r = pair_reaction(
                mine, nrm[:, 0].copy(), nrm[:, 1].copy(), nrm[:, 2].copy(), s.x, s.y, s.z, s.vx,
                s.vy, s.vz, s.rho, pres / (s.rho * s.rho), s.mass, s.kind, order, start, grid[0],
                grid[1], grid[2], origin[0], origin[1], origin[2], 1.0 / cs, sim.params.reach,
                sim.consts, NO_PATCH)
            for k in range(3):
                sums[:, 8 + k] = np.bincount(mb, r[:, k], nb)
        bi = self.body_index[held_slot]
        own, slot, bi = held[bi >= 0], held_slot[bi >= 0], bi[bi >= 0]
        if own.size:
            q = np.column_stack([s.x[own], s.y[own], s.z[own]]) + w.wall[slot]
            p, wet = I.point_pressures(q[:, 0].copy(), q[:, 1].copy(), q[:, 2].copy(), s.x, s.y,
                                       s.z, s.vx, s.vy, s.vz, s.rho, pres, s.mass, s.kind,
                                       s.halo, order, start, grid[0], grid[1], grid[2], origin[0],
                                       origin[1], origin[2], 1.0 / cs, sim.params.reach,
                                       1.0 / sim.h, sim.sigma, sim.dim == 2, self.mode)
            f = -p[:, None] * w.area[slot]
            m = np.cross(q, f)
            a = np.abs(w.area[slot]).sum(axis=1)     # the faces are axis-aligned voxel faces
            for k in range(3):
                sums[:, k] = np.bincount(bi, f[:, k], nb)
                sums[:, 3 + k] = np.bincount(bi, m[:, k], nb)
            sums[:, 6] = np.bincount(bi, a * (wet > 0.5), nb)
            sums[:, 7] = np.bincount(bi, (wet > 0).astype(float), nb)
            np.maximum.at(pmax, bi, np.where(wet > 0, p, -np.inf))
        sums = sim.domain.allreduce(sums.ravel(), "sum").reshape(nb, 11)
        pmax = sim.domain.allreduce(pmax, "max")
        rows = []
        for k in np.flatnonzero(sums[:, 7] > 0):
            rows.append({"time": sim.t, "body": int(self.bodies[k]), "Fx": sums[k, 0],
                         "Fy": sums[k, 1], "Fz": sums[k, 2], "Mx": sums[k, 3], "My": sums[k, 4],
                         "Mz": sums[k, 5], "p_max": float(pmax[k]), "wetted_area": sums[k, 6],
                         "Rx": sums[k, 8], "Ry": sums[k, 9], "Rz": sums[k, 10]})
        return rows
