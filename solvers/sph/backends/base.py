"""The protocol every SPH backend implements (the seam between the method and the machine).

Conventions: SI units, z up. ``state`` is the rank's :class:`~solvers.sph.state.ParticleState` (own
particles then halo copies, ``halo == 1``). A backend may keep the arrays elsewhere (a device) between
calls; ``state``'s host arrays are current only after :meth:`Backend.to_host`, and host-side changes
(halo exchange, removal, restart) are announced with :meth:`Backend.from_host`. Rates are computed
for own particles only; halo copies are read, never integrated.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Backend(Protocol):
    name: str
    precision: str   # "double" | "single": the floating-point type of the particle state

    def from_host(self, state) -> None:
        """The host arrays of ``state`` changed (start, halos appended or refreshed, removal)."""

    def to_host(self, state) -> None:
        """Make the host arrays of ``state`` current (frames, checkpoints, probes, loads, halos)."""

    def bounds(self, state) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners (m) of the box of every particle held, for the cell grid."""

    def sort(self, state, origin: np.ndarray, counts: tuple, inv_cell: float,
             want_perm: bool = True) -> np.ndarray | None:
        """Reorder ``state`` by cell (cells of size 1/inv_cell from ``origin``, ``counts`` cells per
        axis; stable: within a cell the previous order) and keep the cells for both evaluations of
        the step; return the permutation (``new[i] = old[perm[i]]``) on the host, which the MPI
        domain uses to find its halo slots again (a device backend may return None when
        ``want_perm`` is False)."""

    def cells(self) -> np.ndarray:
        """``cell_start`` of the last sort (particles of cell c: ``cell_start[c]:cell_start[c+1]``)."""

    def cell_order(self, state, origin, counts, inv_cell) -> tuple[np.ndarray, np.ndarray]:
        """``(order, cell_start)`` of the current positions without reordering ``state``."""

    def boundary_densities(self, state, walls) -> int:
        """The wall treatment's boundary densities at the current state (mdbc, adami); the count of
        boundary particles that fell back to rho0 (no fluid within reach)."""

    def rates(self, state, walls=None) -> None:
        """Accelerations, density rates and XSPH velocities of the own particles; ``walls``: the
        :class:`~solvers.sph.boundaries.WallTable` (its normals serve the wall Riemann term)."""

    def step_limits(self, state) -> tuple[float, float, float]:
        """(max v^2, max |a|^2, max fluid density) over own particles, for the time-step limits."""

    def predictor(self, state, dt: float) -> float:
        """Half step from t^n with the rates at t^n (state saved); the largest squared motion."""

    def largest_half_step_move(self, state) -> int:
        """Index of the own fluid particle that moved most in the last predictor."""

    def corrector(self, state, dt: float) -> None:
        """Full step from the saved t^n state with the rates at t^n + dt/2."""

    def outside_box(self, state, lo: np.ndarray, hi: np.ndarray) -> np.ndarray | None:
        """Mask of own fluid particles outside the box [lo, hi]; None when there are none."""

    def first_bad(self, state, vmax2: float, rho_lo: float, rho_hi: float) -> int:
        """Index of the first own particle with a non-finite value, a speed^2 above ``vmax2`` or a
        density outside [rho_lo, rho_hi]; -1 when none."""

    def fluid_sums(self, state) -> tuple[float, float, float, float]:
        """(kinetic energy, max v^2, mass, count) of the own fluid particles."""

    def pack_rows(self, state, idx: np.ndarray, fields) -> np.ndarray:
        """Rows of the particles at ``idx`` (current positions, after the last sort): float64,
        one column per field, the format of :func:`solvers.sph.state.pack_rows` (MPI halos)."""

    def unpack_rows(self, state, idx: np.ndarray, fields, rows: np.ndarray) -> None:
        """Write rows of :meth:`pack_rows`' format into the particles at ``idx``."""

    def rows_in_bands(self, state, bands: np.ndarray) -> np.ndarray:
        """Host indices (ascending) of the own particles inside any band (the rows of
        :func:`solvers.sph.state.rows_in_bands`); only those indices cross to the host."""

    def fetch(self, state, fields) -> None:
        """Make the host arrays of ``fields`` current (the others may stay stale)."""

    def keep(self, state, mask: np.ndarray) -> None:
        """Keep only the particles where ``mask`` (host, current order) is true (MPI migration)."""

    def append(self, state, new: dict) -> None:
        """Append particles (``new``: host arrays of every PRIMARY field) at the end."""

    def pressure(self, state) -> np.ndarray:
        """Tait pressure (Pa) of every particle held, on the host."""
