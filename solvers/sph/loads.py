"""The load of the water on every building and laboratory body, from the wall pressures.

Each boundary particle with exposed faces carries their area vector ``A`` (out of the solid, m^2; m
per unit width in 2D) and its body (``building_id``) in the particle file (:mod:`solvers.sph.walls`).
At a sample time the wall pressure ``p`` at the particle's wall point ``x_w = x + wall`` (the centre
of its face) is interpolated from the fluid as a wall sensor reads it
(:mod:`solvers.sph.interpolation`, wetted-fraction scaling included), and per body ::

    F = - sum p A                      (N; N/m in 2D)
    M = - sum x_w x (p A)              (N m about the coordinate origin; M about P = M - P x F)

together with the largest face pressure ``p_max`` and the wetted face area (faces with a wetted
fraction above 0.5). The sums are over each rank's own boundary particles, whose fluid lies within
the halo (widened by the wall offsets, :attr:`Simulation.halo_extra`), and are added over ranks.

Output: ``loads.csv`` (long format, one row per sample and wetted body): ``time, body, Fx, Fy, Fz,
Mx, My, Mz, p_max, wetted_area``; the products (``scripts/building_loads.py``) turn it into a CF
timeSeries per case and a CCD SHAPE layer.
"""

from __future__ import annotations

import numpy as np

from . import interpolation as I

COLUMNS = ("time", "body", "Fx", "Fy", "Fz", "Mx", "My", "Mz", "p_max", "wetted_area")
UNITS = {"time": "s", "Fx": "N (N/m in 2D)", "Mx": "N m about the origin (N m/m in 2D)",
         "p_max": "Pa", "wetted_area": "m2 (m in 2D)"}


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

    @property
    def empty(self) -> bool:
        return self.bodies.size == 0

    def sample(self, sim) -> list[dict]:
        """One row per wetted body at the current time (collective under MPI)."""
        sim.fresh_halos()    # MPI: the faces' fluid at the end of the step, not the half step
        s, w = sim.state, sim.walls
        nb = self.bodies.size
        sums = np.zeros((nb, 8))     # F (3), M (3), wetted area, any face
        pmax = np.full(nb, -np.inf)
        own = np.flatnonzero((s.halo == 0) & (s.kind == 1))
        slot = w.slot[s.pid[own]]
        ok = slot >= 0
        own, slot = own[ok], slot[ok]
        bi = self.body_index[slot]
        own, slot, bi = own[bi >= 0], slot[bi >= 0], bi[bi >= 0]
        if own.size:
            q = np.column_stack([s.x[own], s.y[own], s.z[own]]) + w.wall[slot]
            order, start, grid, origin, cs = sim.sample_cells()
            p, wet = I.point_pressures(q[:, 0].copy(), q[:, 1].copy(), q[:, 2].copy(), s.x, s.y,
                                       s.z, s.vx, s.vy, s.vz, s.rho, sim.pressure(), s.mass, s.kind,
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
        sums = sim.domain.allreduce(sums.ravel(), "sum").reshape(nb, 8)
        pmax = sim.domain.allreduce(pmax, "max")
        rows = []
        for k in np.flatnonzero(sums[:, 7] > 0):
            rows.append({"time": sim.t, "body": int(self.bodies[k]), "Fx": sums[k, 0],
                         "Fy": sums[k, 1], "Fz": sums[k, 2], "Mx": sums[k, 3], "My": sums[k, 4],
                         "Mz": sums[k, 5], "p_max": float(pmax[k]), "wetted_area": sums[k, 6]})
        return rows
