"""Particle state held by one rank: structure-of-arrays, own particles and halo copies together.

Layout (every array of length ``n``, the particles this rank holds): the persistent fields
(:data:`PRIMARY`) describe the physical state and are what checkpoints, migration and halo exchange
move around; the scratch arrays of :class:`Workspace` (state at t^n, rates, cell lists) are rebuilt
every step and never saved. ``halo == 1`` marks a ghost copy of another rank's particle (issue 7):
it is a source in the neighbour sums but has no rates, is not integrated and is never written.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kernels as K

PRIMARY = {
    "x": np.float64, "y": np.float64, "z": np.float64,
    "vx": np.float64, "vy": np.float64, "vz": np.float64,
    "rho": np.float64, "mass": np.float64,
    "kind": np.int8, "pid": np.int64, "halo": np.int8,
}


@dataclass
class ParticleState:
    """Persistent per-particle arrays (SI units); ``pid`` is the particle's index in the input file."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    vz: np.ndarray
    rho: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    pid: np.ndarray
    halo: np.ndarray

    @classmethod
    def from_arrays(cls, arrays: dict, pid=None, copy: bool = True) -> "ParticleState":
        """State from per-particle arrays. ``copy=False`` takes ownership of arrays that already
        have the right dtype (they become the solver's buffers and are overwritten)."""
        n = len(arrays["x"])
        fields = {}
        for k, dt in PRIMARY.items():
            if k == "pid":
                v = np.arange(n, dtype=np.int64) if pid is None else pid
            elif k == "halo":
                v = arrays.get("halo", np.zeros(n, np.int8))
            else:
                v = arrays[k]
            fields[k] = np.array(v, dtype=dt, copy=True) if copy else np.ascontiguousarray(v, dtype=dt)
        return cls(**fields)

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in PRIMARY}

    def permute(self, perm: np.ndarray, buf: np.ndarray) -> np.ndarray:
        """Reorder every array by ``perm`` in parallel; ``buf`` is a float64 scratch array of length n
        (swapped in and returned, so no allocation happens for the float fields)."""
        for k, dt in PRIMARY.items():
            a = getattr(self, k)
            if dt is np.float64:
                K.gather_f8(a, perm, buf)
                setattr(self, k, buf)
                buf = a
            else:
                setattr(self, k, a[perm])
        return buf

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the particles where ``mask`` is true (removal, migration)."""
        for k in PRIMARY:
            setattr(self, k, np.ascontiguousarray(getattr(self, k)[mask]))

    def append(self, new: dict) -> None:
        """Append particles (``new``: an array of every PRIMARY field) at the end (MPI)."""
        for k in PRIMARY:
            setattr(self, k, np.ascontiguousarray(np.concatenate([getattr(self, k), new[k]])))


def pack_rows(state, idx: np.ndarray, fields) -> np.ndarray:
    """The rows that MPI sends: ``(len(idx), len(fields))`` float64, one column per field;
    integer fields carried bit for bit (pid as its int64 bit pattern). :func:`unpack_rows` and the
    device backends' ``pack_rows`` / ``unpack_rows`` keep this format."""
    buf = np.empty((idx.size, len(fields)), np.float64)
    for j, k in enumerate(fields):
        a = getattr(state, k)[idx]
        if k == "pid":
            buf[:, j] = a.astype(np.int64).view(np.float64)
        else:
            buf[:, j] = a
    return buf


def unpack_rows(buf: np.ndarray, fields) -> dict:
    """The columns of rows of :func:`pack_rows` as arrays of each field's dtype."""
    out = {}
    for j, k in enumerate(fields):
        col = np.ascontiguousarray(buf[:, j])
        if k == "pid":
            out[k] = col.view(np.int64).copy()
        else:
            out[k] = col.astype(PRIMARY[k])
    return out


def rows_in_bands(state, bands: np.ndarray) -> np.ndarray:
    """Indices (ascending) of the own particles (``halo == 0``) inside any band of ``bands``: rows
    ``(p0x, p0y, nx, ny, tx, ty, s_lo, s_hi, l_lo, l_hi)`` (m; unit normal n and tangent t in the
    horizontal plane), a particle being inside when ``s = (p - p0) . n`` lies in ``[s_lo, s_hi]`` and
    ``l = (p - p0) . t`` in ``[l_lo, l_hi]``. The host form of the backends' ``rows_in_bands`` (the
    open boundaries' zones, :meth:`solvers.sph.open_boundaries.OpenBoundaries.bands`)."""
    inside = np.zeros(state.n, bool)
    for p0x, p0y, nx, ny, tx, ty, s_lo, s_hi, l_lo, l_hi in np.asarray(bands, np.float64):
        ox, oy = state.x - p0x, state.y - p0y
        sp, lp = ox * nx + oy * ny, ox * tx + oy * ty
        inside |= (sp >= s_lo) & (sp <= s_hi) & (lp >= l_lo) & (lp <= l_hi)
    return np.flatnonzero(inside & (state.halo == 0)).astype(np.int64)


@dataclass
class Workspace:
    """Scratch arrays of the step; grown (never shrunk below need) as the particle count changes."""

    n: int = 0
    arrays: dict = field(default_factory=dict)

    NAMES_F8 = ("x0", "y0", "z0", "vx0", "vy0", "vz0", "rho0", "ax", "ay", "az", "drho",
                "xsx", "xsy", "xsz", "pr2", "buf")

    def ensure(self, n: int) -> None:
        if n == self.n and self.arrays:
            return
        self.n = n
        self.arrays = {k: np.zeros(n) for k in self.NAMES_F8}
        self.arrays["cell"] = np.zeros(n, dtype=np.int32)
        self.arrays["perm"] = np.zeros(n, dtype=np.int32)

    def __getattr__(self, name):
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None
