"""Open boundaries of the SPH solver: inflow driven by a water level and a velocity, and outflow
(``--open-boundaries SPEC.json``; the workflow's ``tsunami.input: inflow``).

Method: buffer zones of particles whose state is imposed (Tafuni, Dominguez, Vacondio & Crespo
2018, Comput. Methods Appl. Mech. Engrg. 342, 604-624; DualSPHysics' inlet/outlet zones; PySPH's
inlet and outlet managers). A zone lies along a straight segment ``p0 -> p1`` of the domain edge
(horizontal, the x-z plane's point in 2D) with a horizontal unit ``normal``; ``s`` is the distance
along the normal from the segment, ``l`` the distance along it from ``p0``. The buffer is
``layers`` particle layers deep (default 4: more than the kernel support 2h = 2.6 dx, so a fluid
particle at the line sees a full support).

Inflow (``normal`` points into the domain; the buffer fills ``-layers dx <= s < 0``): a lattice of
columns (spacing about dx along the segment) and levels ``z = bed + (m + 1/2) dx``; a node is wet
(a particle) while ``z < eta(t, l)``. Buffer particles move with the prescribed depth-averaged
velocity ``u(t, l) normal`` and carry the hydrostatic density of the prescribed level, ``rho = rho0
(1 + rho0 g (eta - z) / B)^(1/gamma)`` (Tait, 2.6); they have no rates and act on the fluid as
boundary neighbours do (pressure, viscosity and continuity with their imposed velocity). A buffer
particle that crosses the line (``s >= 0``) becomes a fluid particle (counted, with its mass) and a
new layer is created at the back of the buffer; when ``u < 0`` the front layer is recreated and
fluid that flows back into the buffer is removed (counted as left). ``eta`` and ``u`` come from a
forcing: ``steady``, ``solitary`` (analytic) or ``timeseries`` (a file of
:mod:`solvers.sph.boundary_series`, interpolated in time and along the segment).

Outflow (``normal`` points out of the domain; the buffer is ``0 <= s < layers dx``): a fluid
particle that crosses the line becomes an outflow particle (counted as left, with its mass). Each
step the outflow particles take the zero-gradient extrapolation of the fluid (Tafuni et al.): per
column, the mean horizontal velocity of the fluid within 2h in front of the line and the
hydrostatic density below the water level found there (highest fluid particle + dx/2); they move
with that velocity, are removed at the back of the buffer, and become fluid again (subtracted
from left, which is the net outflow) when the flow at the line turns and carries them back across
it. The water is carried out at the speed it arrives, so the boundary neither holds it back
(reflection) nor pulls it (the suction of a bare cut, where the fluid would lose half its kernel
support). Letting the
extrapolated velocity turn matters: a buffer that only moves outwards rectifies every acoustic or
sloshing oscillation at the line into a net outflow (a 2D flume at d/dx = 20 lost a quarter of a
solitary wave's volume that way before the wave reached the outflow, and the wave lost height in
the drawdown).

Mass: ``initial + entered - left - removed = current`` fluid mass is checked every step (to 1e-9 of
initial + entered; sums of equal masses in another order differ by ~1e-15 per particle).

MPI: every rank converts, moves and removes its own buffer particles; the lattice (phases, wet
levels) evolves identically on every rank (global dt, deterministic forcing), so every rank knows
the particles to create and their ids, and rank 0 creates them; the next step's migration sends
them to their owners. The outflow's column averages are global (two allreduces per outflow zone
and step: the sums and the water level).
Checkpoints carry the lattice, the counters and the specification.

Where the state lives: a step touches only the particles near the zones (inside
:meth:`OpenBoundaries.bands`, a margin of 2 dx + 2h around every buffer and, for an outflow, all of
the domain past the band of fluid in front of its line). The backend finds them
(``rows_in_bands``), their rows are copied to the host, advanced there, and written back, with a
keep for the particles that go and an append for the new ones: on a GPU only those rows cross the
bus, not the state.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .physics import BOUNDARY, FLUID, INLET, OUTLET
from .state import PRIMARY, ParticleState, pack_rows, unpack_rows

log = logging.getLogger("solvers.sph")
DEFAULT_LAYERS = 4
MASS_TOLERANCE = 1e-9
FORCINGS = ("steady", "solitary", "timeseries")
SPEC_FIX = "see solvers/sph/open_boundaries.py for the specification's layout"


@dataclass
class _Rows(ParticleState):
    """Host copy of the rows of the state a step works on; ``row``: each one's index in the state
    (-1: created by this step). Keep and append carry it along."""

    row: np.ndarray = None

    def keep(self, mask: np.ndarray) -> None:
        ParticleState.keep(self, mask)
        self.row = self.row[mask]

    def append(self, new: dict) -> None:
        ParticleState.append(self, new)
        self.row = np.concatenate([self.row, np.full(np.size(new["x"]), -1, np.int64)])


# the fields a step changes on the particles it keeps (mass, z, pid and halo stay)
WRITTEN_FIELDS = ("x", "y", "vx", "vy", "vz", "rho", "kind")


class OpenBoundaryError(ValueError):
    """A specification or a state of the open boundaries that cannot work; the message names it."""


# ----------------------------------------------------------------------------------------------
# forcings: eta(t, l) and u(t, l) at the columns of an inflow zone
# ----------------------------------------------------------------------------------------------

class SteadyForcing:
    """Constant level ``level`` (m, absolute) and normal velocity ``velocity`` (m/s)."""

    def __init__(self, level: float, velocity: float):
        self.level, self.velocity = float(level), float(velocity)

    def __call__(self, t, l_cols, bed):
        n = np.size(l_cols)
        return np.full(n, self.level), np.full(n, self.velocity)

    def peak_level(self, l_cols, bed):
        return np.full(np.size(l_cols), self.level)


class SolitaryForcing:
    """A solitary wave entering through the line (Boussinesq's first-order profile; Synolakis
    1987, eq. 1): ``eta = d0 + H sech^2(k c (t - t_peak))`` with ``k = sqrt(3 H / (4 d^3))``,
    ``c = sqrt(g (d + H))``, ``d = still_level - bed`` the still-water depth, and the depth-averaged
    velocity of a wave of permanent form, ``u = c (eta - d0) / (eta - bed)`` (mass conservation).
    ``t_peak`` (s) defaults to the time at which the wave at the line is 1 % of H at t = 0,
    ``arccosh(10) / (k c)``."""

    def __init__(self, height: float, still_level: float, g: float, t_peak: float | None = None):
        self.H, self.level, self.g = float(height), float(still_level), float(g)
        self.t_peak = None if t_peak is None else float(t_peak)

    def params(self, bed):
        d = self.level - np.asarray(bed, np.float64)
        if np.any(d <= 0):
            raise OpenBoundaryError(f"solitary forcing: still level {self.level} m is not above the "
                                    f"bed ({float(np.max(bed)):.4g} m) -- fix: still_level above the bed")
        k = np.sqrt(3.0 * self.H / (4.0 * d ** 3))
        c = np.sqrt(self.g * (d + self.H))
        return d, k, c

    def peak_time(self, bed) -> float:
        if self.t_peak is not None:
            return self.t_peak
        _, k, c = self.params(bed)
        return float(np.max(math.acosh(10.0) / (k * c)))

    def __call__(self, t, l_cols, bed):
        d, k, c = self.params(bed)
        theta = k * c * (t - self.peak_time(bed))
        rise = self.H / np.cosh(np.clip(theta, -300.0, 300.0)) ** 2
        eta = self.level + rise
        return eta * np.ones(np.size(l_cols)), c * rise / (d + rise) * np.ones(np.size(l_cols))

    def peak_level(self, l_cols, bed):
        return np.full(np.size(l_cols), self.level + self.H)


class SeriesForcing:
    """A :class:`~solvers.sph.boundary_series.BoundarySeries` projected on the zone's segment:
    linear in time, linear along the segment between stations (held beyond the end stations)."""

    def __init__(self, series, zone):
        self.series = series
        sx, sy = series.x - zone.p0[0], series.y - zone.p0[1]
        l_st = sx * zone.tangent[0] + sy * zone.tangent[1]
        off = np.abs(sx * zone.normal[0] + sy * zone.normal[1])
        far = off > max(2.0 * zone.dx, 1e-6 * max(zone.length, 1.0)) + 0.5 * zone.length
        if np.any(far):
            i = int(np.flatnonzero(far)[0])
            raise OpenBoundaryError(
                f"{series.source}: station {i} at ({series.x[i]:g}, {series.y[i]:g}) lies "
                f"{off[i]:.4g} m off the line of inflow {zone.name!r} -- fix: stations along the "
                "segment p0 -> p1")
        self.order = np.argsort(l_st, kind="stable")
        self.l_st = l_st[self.order]

    def __call__(self, t, l_cols, bed):
        eta_s, u_s = self.series.at(t)
        eta_s, u_s = eta_s[self.order], u_s[self.order]
        if self.l_st.size == 1:
            return np.full(np.size(l_cols), eta_s[0]), np.full(np.size(l_cols), u_s[0])
        return np.interp(l_cols, self.l_st, eta_s), np.interp(l_cols, self.l_st, u_s)

    def peak_level(self, l_cols, bed):
        top = self.series.eta.max(axis=1)[self.order]
        if self.l_st.size == 1:
            return np.full(np.size(l_cols), top[0])
        return np.interp(l_cols, self.l_st, top)


# ----------------------------------------------------------------------------------------------
# zones
# ----------------------------------------------------------------------------------------------

class Zone:
    """Geometry of one open-boundary zone (module docstring); ``kind`` is ``"inflow"`` or
    ``"outflow"``."""

    def __init__(self, spec: dict, kind: str, index: int, dx: float, dim: int):
        self.kind, self.index = kind, index
        self.name = str(spec.get("name", f"{kind}{index}"))
        where = f"open boundary {self.name!r} ({kind} {index})"
        self.where = where
        try:
            p0 = np.asarray(spec["p0"], np.float64).ravel()[:2]
            p1 = np.asarray(spec.get("p1", spec["p0"]), np.float64).ravel()[:2]
            normal = np.asarray(spec["normal"], np.float64).ravel()[:2]
        except KeyError as exc:
            raise OpenBoundaryError(f"{where}: no {exc.args[0]!r} -- fix: give p0, p1 ([x, y], m) and "
                                    f"normal ([nx, ny]); {SPEC_FIX}") from None
        if p0.size != 2 or p1.size != 2 or normal.size != 2 or not np.all(np.isfinite(
                np.r_[p0, p1, normal])):
            raise OpenBoundaryError(f"{where}: p0, p1 and normal must be pairs of finite numbers")
        nn = float(np.hypot(*normal))
        if nn == 0:
            raise OpenBoundaryError(f"{where}: normal is zero -- fix: a horizontal direction")
        self.normal = normal / nn
        self.dx, self.dim = float(dx), int(dim)
        if dim == 2:
            if abs(self.normal[1]) > 1e-12 or p0[1] != 0 or p1[1] != 0:
                raise OpenBoundaryError(f"{where}: a 2D model (x-z plane) needs normal [+-1, 0] and "
                                        "y = 0 -- fix the specification")
            p1 = p0.copy()
        self.p0 = p0
        self.length = float(np.hypot(*(p1 - p0)))
        if self.length > 0:
            self.tangent = (p1 - p0) / self.length
            if abs(float(self.tangent @ self.normal)) > 1e-6:
                raise OpenBoundaryError(f"{where}: normal {self.normal.tolist()} is not perpendicular "
                                        f"to the segment p0 -> p1 -- fix the normal")
        elif dim == 3:
            raise OpenBoundaryError(f"{where}: p0 and p1 coincide -- fix: a segment in 3D")
        else:
            self.tangent = np.array([-self.normal[1], self.normal[0]])
        self.layers = int(spec.get("layers", DEFAULT_LAYERS))
        if self.layers < 3:
            raise OpenBoundaryError(f"{where}: layers={self.layers}: at least 3 (the kernel support "
                                    "is 2.6 dx) -- fix: layers 4")
        self.depth = self.layers * self.dx
        self.ncol = 1 if dim == 2 else max(1, int(round(self.length / self.dx)))
        self.dl = self.length / self.ncol if dim == 3 else 1.0
        self.l_cols = (np.arange(self.ncol) + 0.5) * self.dl if dim == 3 else np.zeros(1)

    def coords(self, x, y):
        """(s, l) of points (m): along the normal from the line, along the segment from p0."""
        ox, oy = x - self.p0[0], y - self.p0[1]
        return (ox * self.normal[0] + oy * self.normal[1],
                ox * self.tangent[0] + oy * self.tangent[1])

    def lateral_inside(self, l):
        if self.dim == 2:
            return np.ones(np.shape(l), bool)
        return (l >= 0.0) & (l < self.length)

    def column(self, l):
        if self.dim == 2:
            return np.zeros(np.shape(l), np.int64)
        return np.clip(np.floor(l / self.dl).astype(np.int64), 0, self.ncol - 1)

    def xy(self, s, l):
        return (self.p0[0] + s * self.normal[0] + l * self.tangent[0],
                self.p0[1] + s * self.normal[1] + l * self.tangent[1])

    def to_dict(self) -> dict:
        return {"name": self.name, "p0": self.p0.tolist(),
                "p1": (self.p0 + self.length * self.tangent).tolist(),
                "normal": self.normal.tolist(), "layers": self.layers}


class OpenBoundaries:
    """Inflow and outflow zones of one run, their lattices and counters (module docstring).

    ``spec``: ``{"inflow": [zone, ...], "outflow": [zone, ...]}``; a zone is ``{"name", "p0",
    "p1", "normal", "layers", "bed" (inflow, optional: m, else the top of the boundary particles
    under the buffer), "forcing": {"type": "steady", "level", "velocity"} | {"type": "solitary",
    "height", "still_level", "t_peak" (optional)} | {"type": "timeseries", "file"}}``; lengths in
    m, levels absolute (m, z up), velocities m/s.
    """

    def __init__(self, spec: dict, source: str = "open boundaries"):
        if not isinstance(spec, dict):
            raise OpenBoundaryError(f"{source}: the specification must be a mapping -- {SPEC_FIX}")
        unknown = set(spec) - {"inflow", "outflow"}
        if unknown:
            raise OpenBoundaryError(f"{source}: unknown keys {sorted(unknown)} -- fix: 'inflow' "
                                    "and 'outflow' lists of zones")
        self.spec = json.loads(json.dumps(spec))  # a plain copy (stored in checkpoints)
        self.source = source
        if not (spec.get("inflow") or spec.get("outflow")):
            raise OpenBoundaryError(f"{source}: no inflow or outflow zone -- {SPEC_FIX}")
        self.entered = 0
        self.entered_mass = 0.0
        self.left = 0
        self.left_mass = 0.0
        self.next_pid = -1
        self.mass_initial = math.nan
        self.max_speed = 0.0
        self.ready = False

    @classmethod
    def from_file(cls, path) -> "OpenBoundaries":
        p = Path(path)
        try:
            spec = json.loads(p.read_text())
        except OSError as exc:
            raise OpenBoundaryError(f"{p}: cannot read the open-boundary specification "
                                    f"({exc.strerror or exc})") from None
        except json.JSONDecodeError as exc:
            raise OpenBoundaryError(f"{p}: not JSON (line {exc.lineno}: {exc.msg}) -- fix that line")
        for z in spec.get("inflow", []) if isinstance(spec, dict) else []:
            f = z.get("forcing", {}) if isinstance(z, dict) else {}
            if isinstance(f, dict) and f.get("file"):  # paths relative to the specification
                f["file"] = str((p.parent / f["file"]).resolve())
        return cls(spec, source=str(p))

    # ------------------------------------------------------------------ set-up
    def setup(self, sim, fresh: bool) -> None:
        """Build the zones for ``sim`` (its dx, dim, gravity, EOS); on a fresh run fill the inflow
        buffers, turn the fluid inside the outflow buffers into outflow particles and remove the
        fluid inside the inflow buffers (before the initial mass is taken). Collective."""
        s = sim.state
        self.sim_consts = (sim.rho0, sim.b_coef, sim.params.gamma, float(-sim.gravity[2]), sim.h)
        self.inflows, self.outflows = [], []
        for i, zs in enumerate(self.spec.get("inflow", []) or []):
            self.inflows.append(self._inflow(zs, i, sim))
        for i, zs in enumerate(self.spec.get("outflow", []) or []):
            if not isinstance(zs, dict):
                raise OpenBoundaryError(f"{self.source}: outflow {i} is not a mapping -- {SPEC_FIX}")
            self.outflows.append(Zone(zs, "outflow", i, sim.dx, sim.dim))
        for z in self.inflows + self.outflows:
            lo, hi = sim.box_lo, sim.box_hi
            ends = [z.p0, z.p0 + z.length * z.tangent]
            for e in ends:
                if not (lo[0] <= e[0] <= hi[0] and lo[1] <= e[1] <= hi[1]):
                    raise OpenBoundaryError(f"{z.where}: the line ({e[0]:g}, {e[1]:g}) is outside the "
                                            f"domain box {lo[:2].tolist()} .. {hi[:2].tolist()} -- fix: "
                                            "a line inside the box (fluid outside it is removed)")
        if not fresh:
            self.ready = True
            return
        pid_max = float(np.max(s.pid)) if s.n else -1.0
        self.next_pid = int(sim.domain.allreduce([pid_max], "max")[0]) + 1
        remove = np.zeros(s.n, bool)
        own = s.halo == 0
        for z in self.inflows:
            sp, lp = z.coords(s.x, s.y)
            inside = own & (s.kind == FLUID) & z.lateral_inside(lp) & (sp < 0) & (sp >= -z.depth - 1e-9)
            remove |= inside
        for z in self.outflows:
            sp, lp = z.coords(s.x, s.y)
            inside = own & (s.kind == FLUID) & z.lateral_inside(lp) & (sp >= 0) & (sp < z.depth)
            s.kind[inside] = OUTLET
        n_removed = int(sim.domain.allreduce([float(np.count_nonzero(remove))], "sum")[0])
        if n_removed:
            log.info("%s: %d fluid particles inside the inflow buffers removed at t = 0 (the buffer "
                     "takes their place)", self.source, n_removed)
        s.keep(~remove)
        new = []
        for z in self.inflows:
            eta, u = z.forcing(sim.t, z.l_cols, z.bed)
            z.eta_now = eta
            z.n_wet = self._wet_levels(z, eta)
            for k in range(1, z.layers + 1):
                new.append(self._nodes(z, np.arange(z.ncol), k, 0, z.n_wet))
        self._append(sim, s, new)
        self._impose_inflow(s, sim.t)
        self._outflow_state(sim, s, move_dt=0.0)
        sim.backend.from_host(s)  # the fluid sum below runs where the state lives
        fl = np.asarray(sim.backend.fluid_sums(s)[2])
        self.mass_initial = float(sim.domain.allreduce([float(fl)], "sum")[0])
        self.ready = True
        counts = [int(sim.domain.allreduce([float(np.count_nonzero((s.kind == k) & (s.halo == 0)))],
                                           "sum")[0]) for k in (INLET, OUTLET)]
        log.info("%s: %d inflow and %d outflow zones; %d inflow buffer particles, %d outflow buffer "
                 "particles at t = %g s", self.source, len(self.inflows), len(self.outflows),
                 counts[0], counts[1], sim.t)

    def _inflow(self, zs: dict, i: int, sim) -> Zone:
        if not isinstance(zs, dict):
            raise OpenBoundaryError(f"{self.source}: inflow {i} is not a mapping -- {SPEC_FIX}")
        z = Zone(zs, "inflow", i, sim.dx, sim.dim)
        f = zs.get("forcing")
        if not isinstance(f, dict) or f.get("type") not in FORCINGS:
            raise OpenBoundaryError(f"{z.where}: forcing must be a mapping with type one of "
                                    f"{list(FORCINGS)} -- {SPEC_FIX}")
        try:
            if f["type"] == "steady":
                z.forcing = SteadyForcing(f["level"], f.get("velocity", 0.0))
            elif f["type"] == "solitary":
                z.forcing = SolitaryForcing(f["height"], f["still_level"], float(-sim.gravity[2]),
                                            f.get("t_peak"))
            else:
                from .boundary_series import read  # noqa: PLC0415

                z.forcing = SeriesForcing(read(f["file"]), z)
        except KeyError as exc:
            raise OpenBoundaryError(f"{z.where}: forcing {f['type']!r} needs {exc.args[0]!r} -- "
                                    f"{SPEC_FIX}") from None
        z.bed = self._bed(z, zs.get("bed"), sim)
        z.sigma = np.full(z.ncol, 0.5 * z.dx)  # the buffer's front layer dx/2 behind the line
        return z

    def _bed(self, z: Zone, bed, sim) -> np.ndarray:
        """Bed elevation (m) under every column: given, or the top face of the highest boundary
        particle under the buffer (within half a spacing of the column's line)."""
        if bed is not None:
            return np.full(z.ncol, float(bed))
        s = sim.state
        b = (s.kind == BOUNDARY) & (s.halo == 0)
        sp, lp = z.coords(s.x[b], s.y[b])
        under = (sp >= -z.depth) & (sp < 0.5 * z.dx)
        if z.dim == 3:
            under &= z.lateral_inside(lp)
        col = z.column(lp[under])
        top = np.full(z.ncol, -np.inf)
        np.maximum.at(top, col, s.z[b][under] + 0.5 * z.dx)
        top = sim.domain.allreduce(top, "max")
        missing = ~np.isfinite(top)
        if missing.all():
            x, y = z.xy(-0.5 * z.depth, z.l_cols[0])
            raise OpenBoundaryError(f"{z.where}: no boundary particle (ground) under the buffer near "
                                    f"({x:.4g}, {y:.4g}) -- fix: give 'bed' (m), or move the line so "
                                    "that the buffer lies over the ground")
        if missing.any():  # e.g. ground trimmed above the head level: no water gets there
            log.warning("%s: %d of %d buffer columns have no ground under them and stay dry",
                        z.where, int(missing.sum()), z.ncol)
            top[missing] = np.inf
        return np.asarray(top, np.float64)

    # ------------------------------------------------------------------ lattice helpers
    @staticmethod
    def _wet_levels(z: Zone, eta) -> np.ndarray:
        """Wet levels per column: nodes ``bed + (m + 1/2) dx < eta``."""
        return np.maximum(np.ceil((np.asarray(eta) - z.bed) / z.dx - 0.5), 0).astype(np.int64)

    def _nodes(self, z: Zone, cols, k, m_lo, m_hi) -> dict:
        """Positions of the nodes of layer ``k`` (1 = front) in columns ``cols`` and levels
        ``m_lo[c] <= m < m_hi[c]`` (per column or scalars)."""
        cols = np.asarray(cols, np.int64)
        lo = np.broadcast_to(np.asarray(m_lo, np.int64), (z.ncol,))[cols]
        hi = np.broadcast_to(np.asarray(m_hi, np.int64), (z.ncol,))[cols]
        cnt = np.maximum(hi - lo, 0)
        c = np.repeat(cols, cnt)
        start = np.repeat(np.cumsum(cnt) - cnt, cnt)
        m = np.repeat(lo, cnt) + (np.arange(c.size) - start)
        sc = z.sigma[c] - k * z.dx
        x, y = z.xy(sc, z.l_cols[c])
        return {"x": x, "y": y if z.dim == 3 else np.zeros(c.size), "z": z.bed[c] + (m + 0.5) * z.dx,
                "col": c, "zone": z}

    def _append(self, sim, s, groups) -> None:
        """Create the buffer particles of ``groups`` in ``s`` (rank 0 appends them; every rank
        advances the id counter alike). Density and velocity are imposed right after."""
        n = sum(g["x"].size for g in groups)
        if n == 0:
            return
        pid = self.next_pid + np.arange(n, dtype=np.int64)
        self.next_pid += n
        if sim.domain.rank != 0:
            return
        rho0 = self.sim_consts[0]
        dx, dim = sim.dx, sim.dim
        x = np.concatenate([g["x"] for g in groups])
        y = np.concatenate([g["y"] for g in groups])
        zz = np.concatenate([g["z"] for g in groups])
        vol = np.concatenate([np.full(g["x"].size, dx ** dim if dim == 2 else dx * dx * g["zone"].dl)
                              for g in groups])
        eta = np.concatenate([g["zone"].eta_now[g["col"]] if hasattr(g["zone"], "eta_now")
                              else np.full(g["x"].size, np.inf) for g in groups])
        rho = self._hydrostatic(eta, zz) if np.all(np.isfinite(eta)) else np.full(n, rho0)
        zero = np.zeros(n)
        s.append({"x": x, "y": y, "z": zz, "vx": zero, "vy": zero.copy(), "vz": zero.copy(),
                  "rho": rho, "mass": rho * vol, "kind": np.full(n, INLET, np.int8),
                  "pid": pid, "halo": np.zeros(n, np.int8)})

    def _hydrostatic(self, eta, z):
        """Tait density (2.6) of the hydrostatic pressure rho0 g (eta - z), not below rho0 g 0."""
        rho0, b, gamma, g, _ = self.sim_consts
        p = rho0 * g * np.maximum(np.asarray(eta) - np.asarray(z), 0.0)
        return rho0 * (1.0 + p / b) ** (1.0 / gamma)

    # ------------------------------------------------------------------ per step
    def _impose_inflow(self, s, t) -> None:
        """Velocity and density of every own inflow buffer particle of ``s`` at time ``t``."""
        speed = 0.0
        for z in self.inflows:
            eta, u = z.forcing(t, z.l_cols, z.bed)
            z.eta_now = eta
            idx = self._members(s, z, INLET)
            sp, lp = z.coords(s.x[idx], s.y[idx])
            c = z.column(lp)
            s.vx[idx] = u[c] * z.normal[0]
            s.vy[idx] = u[c] * z.normal[1] if z.dim == 3 else 0.0
            s.vz[idx] = 0.0
            s.rho[idx] = self._hydrostatic(eta[c], s.z[idx])
            speed = max(speed, float(np.max(np.abs(u))) if u.size else 0.0)
        self.max_speed = speed

    @staticmethod
    def _members(s, z: Zone, kind) -> np.ndarray:
        idx = np.flatnonzero((s.kind == kind) & (s.halo == 0))
        if idx.size == 0:
            return idx
        sp, lp = z.coords(s.x[idx], s.y[idx])
        if kind == INLET:
            inz = (sp < 0.5 * z.dx + 1e-9) & (sp > -z.depth - z.dx)
        else:
            inz = (sp > -0.5 * z.dx) & (sp < z.depth + z.dx)
        if z.dim == 3:
            inz &= (lp >= -0.5 * z.dl) & (lp < z.length + 0.5 * z.dl)
        return idx[inz]

    def bands(self, sim) -> np.ndarray:
        """The regions a step works in, as rows of :func:`solvers.sph.state.rows_in_bands`: per
        inflow the buffer and a margin (``-(depth + dx) <= s <= dx/2``), per outflow everything past
        the fluid band in front of its line (``s >= -2h``), each widened by 2 dx + 2h (a superset:
        the step tests its own conditions on the rows it gets)."""
        margin = 2.0 * sim.dx + 2.0 * sim.h
        rows = []
        zones = [(z, True) for z in self.inflows] + [(z, False) for z in self.outflows]
        for z, inflow in zones:
            if inflow:
                s_lo, s_hi = -(z.depth + z.dx) - margin, 0.5 * z.dx + margin
            else:
                s_lo, s_hi = -2.0 * sim.h - margin, np.inf
            l_lo, l_hi = ((-np.inf, np.inf) if z.dim == 2
                          else (-z.dl - margin, z.length + z.dl + margin))
            rows.append([z.p0[0], z.p0[1], z.normal[0], z.normal[1], z.tangent[0], z.tangent[1],
                         s_lo, s_hi, l_lo, l_hi])
        return np.asarray(rows, np.float64).reshape(-1, 10)

    def step(self, sim, t0: float, dt: float) -> None:
        """Advance the buffers over the step ``t0 -> t0 + dt`` that the fluid has just taken
        (collective). The rows inside :meth:`bands` are copied to the host, advanced there and
        written back; the particles that go are dropped and the new ones appended where the state
        lives (the backend's keep and append), in the order a whole-state update gives."""
        s, be = sim.state, sim.backend
        idx = np.asarray(be.rows_in_bands(s, self.bands(sim)), np.int64)
        fields = tuple(PRIMARY)
        rows = _Rows(**unpack_rows(be.pack_rows(s, idx, fields), fields), row=idx.copy())
        self._advance(sim, rows, t0, dt)
        old = rows.row >= 0
        if old.any():
            be.unpack_rows(s, rows.row[old], WRITTEN_FIELDS,
                           pack_rows(rows, np.flatnonzero(old), WRITTEN_FIELDS))
        keep = np.ones(s.n, bool)
        keep[idx] = False
        keep[rows.row[old]] = True
        if not keep.all():
            be.keep(s, keep)
        if not old.all():
            be.append(s, {k: getattr(rows, k)[~old] for k in PRIMARY})

    def _advance(self, sim, s, t0: float, dt: float) -> None:
        """The step of :meth:`step` on the rows ``s`` (a :class:`_Rows`)."""
        t1 = t0 + dt
        remove = np.zeros(s.n, bool)
        new = []
        for z in self.inflows:
            _, u_mid = z.forcing(t0 + 0.5 * dt, z.l_cols, z.bed)
            eta1, _ = z.forcing(t1, z.l_cols, z.bed)
            z.eta_now = eta1
            move = u_mid * dt
            if np.any(np.abs(move) > 0.5 * z.dx):
                raise OpenBoundaryError(f"{z.where}: the inflow moves {float(np.max(np.abs(move))):.3g} m "
                                        f"in one step, more than dx/2 -- fix: a smaller dt or cfl")
            idx = self._members(s, z, INLET)
            sp, lp = z.coords(s.x[idx], s.y[idx])
            c = z.column(lp)
            k = np.rint((z.sigma[c] - sp) / z.dx).astype(np.int64)
            sig = z.sigma + move
            shift = np.where(sig >= z.dx, 1, np.where(sig < 0.0, -1, 0))
            sig = sig - shift * z.dx
            k = k - shift[c]
            s_new = sig[c] - k * z.dx
            x, y = z.xy(s_new, z.l_cols[c] if z.dim == 3 else 0.0)
            s.x[idx] = x
            if z.dim == 3:
                s.y[idx] = y
            enter = k <= 0
            gone = k > z.layers
            wet_old = z.n_wet
            z.n_wet = self._wet_levels(z, eta1)
            level = np.rint((s.z[idx] - z.bed[c]) / z.dx - 0.5).astype(np.int64)
            dry = ~enter & (level >= z.n_wet[c])
            ent = idx[enter]
            s.kind[ent] = FLUID
            self.entered += int(ent.size)
            self.entered_mass += float(s.mass[ent].sum())
            remove[idx[gone | dry]] = True
            # fluid that has flowed back into the buffer leaves the model there (this step's entered
            # particles are at s >= 0)
            fl = np.flatnonzero((s.kind == FLUID) & (s.halo == 0))
            fsp, flp = z.coords(s.x[fl], s.y[fl])
            back = fl[(fsp < 0) & (fsp > -z.depth - z.dx) & z.lateral_inside(flp)]
            self._leave(s, back, remove)
            z.sigma = sig
            cols = np.arange(z.ncol)
            fwd, bwd = cols[shift == 1], cols[shift == -1]
            if fwd.size:
                new.append(self._nodes(z, fwd, z.layers, 0, z.n_wet))
            if bwd.size:
                new.append(self._nodes(z, bwd, 1, 0, z.n_wet))
            # levels that have become wet, in the layers that existed before this step's new one
            rise = np.flatnonzero(z.n_wet > wet_old)
            if rise.size:
                for kk in range(1, z.layers + 1):
                    keep_cols = rise[~(((shift[rise] == 1) & (kk == z.layers))
                                       | ((shift[rise] == -1) & (kk == 1)))]
                    if keep_cols.size:
                        new.append(self._nodes(z, keep_cols, kk, wet_old, z.n_wet))
        if remove.any():
            s.keep(~remove)
        self._append(sim, s, new)
        self._impose_inflow(s, t1)
        self._outflow_state(sim, s, move_dt=dt)

    def _leave(self, s, idx, remove) -> None:
        self.left += int(idx.size)
        self.left_mass += float(s.mass[idx].sum())
        remove[idx] = True

    def _outflow_state(self, sim, s, move_dt: float) -> None:
        """Fluid past an outflow line becomes outflow particles; the outflow particles take the
        column means of the fluid in front of the line and move on; those past the buffer go, those
        carried back in front of the line are fluid again."""
        if not self.outflows:
            return
        h = self.sim_consts[4]
        remove = np.zeros(s.n, bool)
        for z in self.outflows:
            own_f = np.flatnonzero((s.kind == FLUID) & (s.halo == 0))
            sp, lp = z.coords(s.x[own_f], s.y[own_f])
            lat = z.lateral_inside(lp)
            cross = own_f[lat & (sp >= 0.0)]
            band = lat & (sp < 0.0) & (sp >= -2.0 * h)
            c = z.column(lp[band])
            fb = own_f[band]
            sums = np.zeros((3, z.ncol))
            np.add.at(sums[0], c, s.vx[fb])
            np.add.at(sums[1], c, s.vy[fb])
            np.add.at(sums[2], c, 1.0)
            top = np.full(z.ncol, -np.inf)
            np.maximum.at(top, c, s.z[fb])
            sums = sim.domain.allreduce(sums, "sum")
            top = sim.domain.allreduce(top, "max")
            idx = self._members(s, z, OUTLET)  # before this step's crossings: they do not move now
            s.kind[cross] = OUTLET
            self.left += int(cross.size)
            self.left_mass += float(s.mass[cross].sum())
            allx = np.concatenate([idx, cross])
            osp, olp = z.coords(s.x[allx], s.y[allx])
            oc = z.column(olp)
            have = sums[2][oc] > 0
            cnt = np.maximum(sums[2][oc], 1.0)
            vx = np.where(have, sums[0][oc] / cnt, s.vx[allx])
            vy = np.where(have, sums[1][oc] / cnt, s.vy[allx]) if z.dim == 3 else np.zeros(allx.size)
            s.vx[allx], s.vy[allx], s.vz[allx] = vx, vy, 0.0
            eta = top[oc] + 0.5 * sim.dx
            s.rho[allx] = np.where(have, self._hydrostatic(eta, s.z[allx]), s.rho[allx])
            if move_dt > 0 and idx.size:
                s.x[idx] += move_dt * s.vx[idx]
                s.y[idx] += move_dt * s.vy[idx]
            osp, _ = z.coords(s.x[allx], s.y[allx])
            remove[allx[osp >= z.depth]] = True
            back = allx[osp < 0.0]  # the flow at the line turned: fluid again, no longer gone
            s.kind[back] = FLUID
            self.left -= int(back.size)
            self.left_mass -= float(s.mass[back].sum())
        if remove.any():
            s.keep(~remove)

    # ------------------------------------------------------------------ accounting
    def check_mass(self, sim) -> dict:
        """``initial + entered - left - removed = current`` (global; raises when it does not hold);
        returns the global counters."""
        ke, v2, m, cnt = sim.backend.fluid_sums(sim.state)
        m, ent, ent_m, left, left_m, removed_mass_global = sim.domain.allreduce(
            [m, self.entered, self.entered_mass, self.left, self.left_mass, sim.removed_mass], "sum")
        expect = self.mass_initial + ent_m - left_m - removed_mass_global
        # relative to all the fluid the run has held (the initial mass may be 0: a dry city)
        err = abs(float(m) - expect) / max(self.mass_initial + float(ent_m), 1e-300)
        if err > MASS_TOLERANCE:
            from .solver import SPHError  # noqa: PLC0415

            raise SPHError(f"step {sim.step_count}, t={sim.t:.6g} s: the fluid mass {float(m):.9g} kg "
                           f"differs from initial {self.mass_initial:.9g} + entered {float(ent_m):.9g} "
                           f"- left {float(left_m):.9g} - removed {removed_mass_global:.9g} by "
                           f"{err:.3g} (relative) -- a bug in the open boundaries; please report it")
        return {"entered": int(ent), "entered_mass": float(ent_m), "left": int(left),
                "left_mass": float(left_m), "mass_balance_error": err}

    def checkpoint_dict(self, domain) -> dict:
        ent, ent_m, left, left_m = domain.allreduce(
            [self.entered, self.entered_mass, self.left, self.left_mass], "sum")
        d = {"ob_spec_json": np.frombuffer(json.dumps(self.spec).encode(), np.uint8),
             "ob_counters": np.array([ent, ent_m, left, left_m, self.mass_initial], np.float64),
             "ob_next_pid": np.int64(self.next_pid)}
        for i, z in enumerate(self.inflows):
            d[f"ob_sigma_{i}"] = z.sigma.copy()
            d[f"ob_nwet_{i}"] = z.n_wet.copy()
        return d

    @classmethod
    def from_checkpoint(cls, d: dict, source: str) -> "OpenBoundaries | None":
        if "ob_spec_json" not in d:
            return None
        ob = cls(json.loads(bytes(d["ob_spec_json"]).decode()), source=source)
        ob._restored = d
        return ob

    def restore(self, sim) -> None:
        """After :meth:`setup` (not fresh): the lattice and counters of the checkpoint (the totals
        on rank 0, as the removed-particle counters)."""
        d = self._restored
        c = np.asarray(d["ob_counters"], np.float64)
        self.entered, self.entered_mass, self.left, self.left_mass = (int(c[0]), float(c[1]),
                                                                      int(c[2]), float(c[3]))
        self.mass_initial = float(c[4])
        if sim.domain.rank != 0:
            self.entered, self.entered_mass, self.left, self.left_mass = 0, 0.0, 0, 0.0
        self.next_pid = int(d["ob_next_pid"])
        for i, z in enumerate(self.inflows):
            z.sigma = np.asarray(d[f"ob_sigma_{i}"], np.float64).copy()
            z.n_wet = np.asarray(d[f"ob_nwet_{i}"], np.int64).copy()
            z.eta_now, _ = z.forcing(sim.t, z.l_cols, z.bed)
        self._restored = None
        self._impose_inflow(sim.state, sim.t)
        sim.backend.from_host(sim.state)  # the host state was current: the checkpoint's

    def summary(self) -> dict:
        return {"inflow": [dict(z.to_dict(), bed=z.bed.tolist() if z.ncol < 50 else
                                [float(z.bed.min()), float(z.bed.max())]) for z in self.inflows],
                "outflow": [z.to_dict() for z in self.outflows]}
