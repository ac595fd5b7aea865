"""The WCSPH time stepper: one :class:`Simulation` owns the particles of one rank and advances them.

One step (predictor-corrector, Monaghan 1989/1994, midpoint form, two rate evaluations)::

    domain.migrate                         hook: ownership changes, halos dropped
    domain.exchange_halos(refresh=False)   hook: halo copies appended
    sort by cell                           counting sort; the cells serve both evaluations
    rates at t^n                           EOS (2.6), momentum (2.3), continuity (2.5), XSPH
    dt                                     adaptive, or the fixed dt checked against its limits
    predictor  -> t^n + dt/2               x, v, rho with the rates at t^n
    domain.exchange_halos(refresh=True)    hook: halo copies refreshed to the predicted state
    rates at t^n + dt/2
    corrector  -> t^n + dt                 v^{n+1} = v^n + dt a^{n+1/2}, x^{n+1} = x^n + dt (v + xsph)^{n+1/2}
    open boundaries                        buffers advanced, particles entered / left (counted)
    remove fluid particles outside the domain box (counted), mass balance, sanity checks

Time-step conditions (Monaghan 1992, Morris et al. 1997): dt <= cfl h / (c_max + v_max),
dt <= force_coef sqrt(h / a_max), dt <= visc_coef h^2 / nu, with c_max = c0 (rho_max/rho0)^((gamma-1)/2).
The cells are (2h + skin) / reach wide; the half-step motion must stay within skin/2 (checked), so a
pair closer than 2h at the predicted positions is always found from the sorted ones.

The method lives here; the arrays the kernels work on and the kernels themselves belong to a backend
(:mod:`solvers.sph.backends`, ``SPHParams.backend``), the decomposition to a domain
(:class:`~solvers.sph.domain.Domain`).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from . import kernels as K
from . import physics as P
from .backends import make_backend
from .boundaries import BOUNDARY_METHODS, WallTable
from .domain import Domain, SerialDomain
from .params import DENSITY_DIFFUSION, MDBC_EXTRAPOLATION, SPHParams, estimate_c0
from .particle_file import REBUILD_FIX
from .state import ParticleState

log = logging.getLogger("solvers.sph")
PARALLEL_MIN = 20000  # particles from which threads pay off
_NO_ORDER = np.zeros(0, np.int32)


class SPHError(ValueError):
    """A run that cannot go on (blow-up, violated time-step condition); the message says where."""


class Simulation:
    """Particles, parameters and clock of one rank.

    ``attrs`` are the particle file's attributes (dx, h, rho0, c0, dim, gravity, domain_min/max).
    """

    def __init__(self, state: ParticleState, attrs: dict, params: SPHParams | None = None,
                 domain=None, source: str = "particles", walls: WallTable | None = None,
                 open_boundaries=None):
        self.state = state
        self.walls = walls
        self.attrs = dict(attrs)
        self.params = params or SPHParams()
        self.domain: Domain = domain or SerialDomain()
        if not isinstance(self.domain, Domain):
            raise TypeError(f"{type(self.domain).__name__} does not implement the Domain protocol "
                            "(solvers.sph.domain)")
        self.source = source
        a = self.attrs
        self.dim = int(a["dim"])
        self.dx = float(a["dx"])
        self.h = float(a["h"])
        self.rho0 = float(a["rho0"])
        self.gravity = np.asarray(a.get("gravity", [0.0, 0.0, -9.81]), dtype=np.float64).reshape(3)
        if self.params.c0 is not None:
            self.c0 = float(self.params.c0)
        else:
            self.c0 = float(a["c0"])
        p = self.params
        self.b_coef = self.c0 ** 2 * self.rho0 / p.gamma
        self.sigma = K.kernel_sigma(self.h, self.dim)
        self.cell_size = (2.0 * self.h + p.skin * self.h) / p.reach
        self.max_speed = p.max_speed if p.max_speed is not None else self.c0
        self.dd_mode = DENSITY_DIFFUSION[p.density_diffusion]
        self.rho_floor_b = self.rho0 if p.boundary_rho_floor else 0.0
        self.boundary_mode = BOUNDARY_METHODS[p.boundary]
        if (self.boundary_mode == BOUNDARY_METHODS["mdbc"] and walls is None
                and np.any(state.kind != K.FLUID)):
            raise ValueError(f"{source}: --boundary {p.boundary} needs the wall geometry of every "
                             "boundary particle (variables wall_x/y/z, area_x/y/z, building_id of "
                             f"the particle-file contract), which this file does not have -- fix: "
                             f"{REBUILD_FIX}; or run --boundary dbc")
        if p.riemann_limiter > 0 and walls is None and np.any(state.kind == K.BOUNDARY):
            raise ValueError(f"{source}: --riemann-limiter needs the wall normal of every boundary "
                             "particle (variables wall_x/y/z of the particle-file contract), which "
                             f"this file does not have -- fix: {REBUILD_FIX}; or --riemann-limiter 0")
        if (p.wall_viscosity_direction == "normal" and walls is None
                and np.any(state.kind == K.BOUNDARY)):
            raise ValueError(f"{source}: --wall-viscosity-direction normal needs the wall normal of "
                             "every boundary particle (variables wall_x/y/z of the particle-file "
                             f"contract), which this file does not have -- fix: {REBUILD_FIX}; or "
                             "--wall-viscosity-direction pair")
        if p.wall_friction > 0 and walls is None and np.any(state.kind == K.BOUNDARY):
            raise ValueError(f"{source}: --wall-friction needs the wall normal of every boundary "
                             "particle (variables wall_x/y/z of the particle-file contract), which "
                             f"this file does not have -- fix: {REBUILD_FIX}; or --wall-friction 0")
        self.consts = P.rate_constants(self.h, self.dim, self.c0, self.rho0, self.gravity, p.nu,
                                       p.xsph_eps, p.alpha, self.dd_mode, p.delta, p.gamma,
                                       dbc=self.boundary_mode == BOUNDARY_METHODS["dbc"],
                                       wall_viscosity=p.wall_viscosity,
                                       riemann=p.riemann_limiter, skin=p.skin,
                                       wall_viscosity_direction=p.wall_viscosity_direction,
                                       shifting=p.shifting, shifting_tfs=p.shifting_tfs,
                                       wall_friction=p.wall_friction, dx=self.dx)
        self.backend = make_backend(
            p.backend, consts=self.consts, rho0=self.rho0, b_coef=self.b_coef, gamma=p.gamma,
            reach=p.reach, boundary_mode=self.boundary_mode,
            mdbc_extrapolation=MDBC_EXTRAPOLATION[p.mdbc_extrapolation],
            rho_floor_b=self.rho_floor_b, dim=self.dim, precision=p.precision)
        # MPI: halos wide enough for the ghost points (mdbc) and the wall points of the loads
        self.halo_extra = 0.0
        if walls is not None:
            scale = 2.0 if self.boundary_mode == BOUNDARY_METHODS["mdbc"] else 1.0
            self.halo_extra = scale * walls.max_offset_xy()
        self.mdbc_fallbacks = 0
        if "domain_min" in a and "domain_max" in a:
            self.box_lo = np.asarray(a["domain_min"], dtype=np.float64).reshape(3)
            self.box_hi = np.asarray(a["domain_max"], dtype=np.float64).reshape(3)
        else:
            pad = 10.0 * self.h
            s = state
            self.box_lo = np.array([s.x.min(), s.y.min(), s.z.min()]) - pad
            self.box_hi = np.array([s.x.max(), s.y.max(), s.z.max()]) + pad
            log.warning("%s: no domain_min/domain_max attributes; using the particles' bounding box "
                        "+/- 10 h: %s .. %s", source, self.box_lo.tolist(), self.box_hi.tolist())
        if self.dim == 2:
            self._check_plane()
        self.t = 0.0
        self.step_count = 0
        self.dt_last = float("nan")
        self.removed = 0
        self.removed_mass = 0.0
        self.grid = None
        self.grid_origin = None
        self._cells_valid = False
        self._perm = None  # the last sort's permutation (the MPI halo refresh finds its slots by it)
        self.domain.attach(self)  # the domain takes its share of the (replicated) particles
        # inflow / outflow buffers (solvers.sph.open_boundaries); a restart restores their lattice
        # in restore_clock
        self.open = open_boundaries
        self.open_totals = {}
        if self.open is not None:
            self.open.setup(self, fresh=getattr(self.open, "_restored", None) is None)
        self.backend.from_host(self.state)

    def use_threads(self, threads: int | None = None) -> int:
        """Set the numba threads for this process: ``threads`` (at most ``NUMBA_NUM_THREADS``); when
        not given, all of them, or one below :data:`PARALLEL_MIN` particles (launching a parallel
        region costs more than a small case's whole loop, ten times more on a busy machine).
        Results do not depend on the thread count (every particle's sums run in a fixed order)."""
        import numba

        cap = numba.config.NUMBA_NUM_THREADS
        if threads is None:
            threads = 1 if self.state.n < PARALLEL_MIN else cap
        else:  # asked for: a small (2D laboratory) case uses the threads it is given
            threads = max(1, min(int(threads), cap))
        numba.set_num_threads(threads)
        return threads

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_arrays(cls, arrays: dict, attrs: dict, params: SPHParams | None = None, domain=None,
                    source: str = "particles", open_boundaries=None) -> "Simulation":
        """A simulation of particle arrays as :func:`~solvers.sph.particle_file.read_particle_file`
        returns them (or a case builder of :mod:`solvers.sph.cases`), with their wall geometry when
        they carry it; the arrays are copied."""
        walls = WallTable.from_arrays(arrays, arrays["kind"])
        return cls(ParticleState.from_arrays(arrays), attrs, params, domain=domain, source=source,
                   walls=walls, open_boundaries=open_boundaries)

    @classmethod
    def from_particle_file(cls, path, params: SPHParams | None = None, domain=None,
                           c0_auto: bool = False, open_boundaries=None) -> "Simulation":
        from .particle_file import read_particle_file

        arrays, attrs = read_particle_file(path)
        params = params or SPHParams()
        dry = not np.any(np.asarray(arrays["kind"]) == K.FLUID)
        # a dry domain, filled by an inflow, has no water to estimate c0 from: the file's c0 holds
        est = None if dry else estimate_c0(arrays, attrs.get("gravity", [0.0, 0.0, -9.81]))
        if c0_auto:
            if dry:
                raise ValueError(f"{path}: no fluid particles to estimate c0 from (a dry domain an "
                                 "inflow fills) -- fix: give --c0, or the c0 of the particle file")
            params.c0 = est
        walls = WallTable.from_arrays(arrays, arrays["kind"])
        state = ParticleState.from_arrays(arrays, copy=False)
        del arrays
        sim = cls(state, attrs, params, domain=domain, source=str(path), walls=walls,
                  open_boundaries=open_boundaries)
        log.info("%s: %d particles (%d fluid), dim=%d, dx=%g m, h=%g m, c0=%g m/s "
                 "(file %g, 10 x estimated max speed %s)", path, state.n,
                 int(np.count_nonzero(state.kind == K.FLUID)), sim.dim, sim.dx, sim.h, sim.c0,
                 float(attrs["c0"]), "none: no water yet" if est is None else f"{est:g}")
        if est is not None and sim.c0 < 0.999 * est:
            log.warning("c0=%g m/s is below 10 x the estimated maximum speed (%g m/s): expect density "
                        "errors above 1%%", sim.c0, est)
        return sim

    def _check_plane(self):
        s = self.state
        if np.any(s.y != 0.0) or np.any(s.vy != 0.0) or self.gravity[1] != 0.0:
            raise ValueError(f"{self.source}: dim=2 runs in the x-z plane: every y, vy and gravity[1] "
                             "must be 0 -- fix the particle file")

    # ------------------------------------------------------------------ cells
    def _grid_now(self):
        """(origin, (ncx, ncy, ncz)) of the cell grid over the particles held now."""
        cs = self.cell_size
        lo, hi = self.backend.bounds(self.state)
        # snap the origin to a grid anchored at the domain box so cells do not drift step to step
        origin = self.box_lo + np.floor((lo - self.box_lo) / cs) * cs
        counts = np.floor((hi - origin) / cs).astype(np.int64) + 1
        if self.dim == 2:
            origin[1] = lo[1] - 0.5 * cs
            counts[1] = 1
        ncx, ncy, ncz = (int(c) for c in counts)
        if ncx * ncy * ncz >= 2 ** 31 - 1:
            raise SPHError(f"cell grid of {ncx} x {ncy} x {ncz} cells is too large -- fix: a smaller "
                           "domain box (particles outside it are removed)")
        return origin, (ncx, ncy, ncz)

    def fresh_halos(self) -> None:
        """Halo copies of the current (end-of-step) state, for samplers that read halo particles
        (the loads); the copies held after a step are those of the half step. Collective under
        MPI; nothing to do in a serial run."""
        if self.domain.size == 1:
            return
        s = self.state
        self.backend.to_host(s)
        s.keep(s.halo == 0)
        self.domain.exchange_halos(s, refresh=False)
        self.backend.from_host(s)
        self._cells_valid = False

    def sync_host(self) -> ParticleState:
        """The state with its host arrays current (frames, checkpoints, probes, loads)."""
        self.backend.to_host(self.state)
        return self.state

    def sample_cells(self):
        """Cells in which the probes and loads find particles: ``(order, cell_start, (ncx, ncy,
        ncz), origin, cell_size)``. The step's own cells serve while no particle has left since the
        sort (particles move less than the cell skin in a step); otherwise cells are built for the
        current positions without reordering the state (``order``: the particles in cell order;
        empty when the state itself is in cell order)."""
        if self.grid is not None and self._cells_valid:
            return _NO_ORDER, self.backend.cells(), self.grid, self.grid_origin, self.cell_size
        origin, counts = self._grid_now()
        order, start = self.backend.cell_order(self.state, origin, counts, 1.0 / self.cell_size)
        return order, start, counts, origin, self.cell_size

    def _sort(self) -> None:
        origin, counts = self._grid_now()
        self._perm = self.backend.sort(self.state, origin, counts, 1.0 / self.cell_size,
                                       want_perm=self.domain.size > 1)
        self.grid = counts
        self.grid_origin = origin
        self._cells_valid = True

    def _refresh_halos(self) -> None:
        """The halo copies updated in place to the current state of their owners (collective)."""
        if self.domain.size == 1:
            return
        self.domain.exchange_halos(self.state, refresh=True, order=self._perm, rows=self.backend)

    # ------------------------------------------------------------------ rates
    def _set_boundary(self) -> None:
        """The wall treatment's boundary densities at t^n (mdbc, adami; dbc integrates continuity),
        then the halo copies refreshed so that every rank sees them."""
        if self.boundary_mode == BOUNDARY_METHODS["dbc"]:
            return
        if self.boundary_mode == BOUNDARY_METHODS["mdbc"] and self.walls is None:
            return  # no boundary particles (checked at construction)
        self.mdbc_fallbacks = self.backend.boundary_densities(self.state, self.walls)
        self._refresh_halos()

    def _evaluate(self) -> None:
        self.backend.rates(self.state, self.walls)

    def dt_limits(self) -> dict:
        """The three time-step limits (s) at the current rates (global over ranks)."""
        p = self.params
        v2, a2, rmax = self.backend.step_limits(self.state)
        v2, a2, rmax = self.domain.allreduce([v2, a2, rmax], "max")
        vmax = math.sqrt(v2)
        if self.open is not None:  # the buffers move at the prescribed speed
            vmax = max(vmax, self.open.max_speed)
        amax = math.sqrt(a2)
        cmax = self.c0 * (max(rmax, self.rho0) / self.rho0) ** (0.5 * (p.gamma - 1.0))
        lim = {"cfl": p.cfl * self.h / (cmax + vmax),
               "force": p.force_coef * math.sqrt(self.h / amax) if amax > 0 else math.inf,
               "viscous": p.visc_coef * self.h ** 2 / p.nu if p.nu > 0 else math.inf}
        return lim

    def _choose_dt(self) -> float:
        lim = self.dt_limits()
        dtmin = min(lim.values())
        if self.params.dt is None:
            return dtmin
        dt = self.params.dt
        if dt > dtmin * (1.0 + 1e-12):
            which = min(lim, key=lim.get)
            raise SPHError(f"step {self.step_count}, t={self.t:.6g} s: fixed dt={dt:g} s violates the "
                           f"{which} condition (dt <= {lim[which]:.4g} s; limits {fmt_limits(lim)}) "
                           "-- fix: a smaller --dt, or an adaptive step (omit --dt)")
        return dt

    # ------------------------------------------------------------------ one step
    def step(self) -> float:
        """Advance one time step; returns dt. Raises :class:`SPHError` on a blow-up."""
        s = self.state
        if self.domain.size > 1:  # through the backend: a device backend moves only the rows
            self.domain.migrate(s, rows=self.backend)
            self.domain.exchange_halos(s, refresh=False, rows=self.backend)
        self._sort()
        self._set_boundary()
        self._evaluate()
        dt = self._choose_dt()
        d2 = self.backend.predictor(s, dt)
        d2 = float(self.domain.allreduce([d2], "max")[0])
        if 2.0 * math.sqrt(d2) > self.params.skin * self.h:
            self.backend.to_host(s)
            i = self.backend.largest_half_step_move(s)
            raise SPHError(f"step {self.step_count}, t={self.t:.6g} s: fluid particle "
                           f"{int(s.pid[i])} at {fmt_pos(s, i)} m moved {math.sqrt(d2):.3g} m in half "
                           f"a step, more than half the cell skin ({0.5 * self.params.skin * self.h:.3g}"
                           " m) -- fix: a smaller dt or cfl")
        self._refresh_halos()
        self._evaluate()
        self.backend.corrector(s, dt)
        t0 = self.t
        self.t += dt
        self.step_count += 1
        self.dt_last = dt
        if self.open is not None:
            self.open.step(self, t0, dt)
            self._cells_valid = False
        self._remove_outside()
        if self.open is not None:
            self.open_totals = self.open.check_mass(self)
        self.check()
        return dt

    def _remove_outside(self) -> None:
        s = self.state
        out = self.backend.outside_box(s, self.box_lo, self.box_hi)
        if out is not None:
            self.backend.to_host(s)
            cnt = int(np.count_nonzero(out))
            first = int(np.flatnonzero(out)[0])
            if self.removed == 0:
                log.info("step %d, t=%.6g s: first fluid particle leaves the domain box (pid %d at "
                         "%s); such particles are removed and counted", self.step_count, self.t,
                         int(s.pid[first]), fmt_pos(s, first))
            self.removed += cnt
            self.removed_mass += float(s.mass[out].sum())
            s.keep(~out)
            self.backend.from_host(s)
            self._cells_valid = False

    def check(self) -> None:
        """Stop on NaN, runaway speed or density outside the band (message: step, particle, where)."""
        s = self.state
        lo, hi = self.params.rho_band
        i = self.backend.first_bad(s, self.max_speed ** 2, lo * self.rho0, hi * self.rho0)
        # collective: every rank stops together, all with the message of the first failing rank
        anybad = self.domain.allreduce([1.0 if i >= 0 else 0.0], "max")[0] > 0
        if not anybad:
            return
        msg = None
        if i >= 0:
            self.backend.to_host(s)
            kind = "fluid" if s.kind[i] == K.FLUID else "boundary"
            vals = np.array([s.x[i], s.y[i], s.z[i], s.vx[i], s.vy[i], s.vz[i], s.rho[i]])
            speed = math.sqrt(s.vx[i] ** 2 + s.vy[i] ** 2 + s.vz[i] ** 2)
            if not np.all(np.isfinite(vals)):
                what = "a non-finite position, velocity or density"
            elif not lo * self.rho0 <= s.rho[i] <= hi * self.rho0:
                what = (f"density {s.rho[i]:.6g} kg/m^3 outside the band [{lo * self.rho0:g}, "
                        f"{hi * self.rho0:g}]")
            else:
                what = f"speed {speed:.4g} m/s above the limit {self.max_speed:.4g} m/s"
            msg = (f"step {self.step_count}, t={self.t:.6g} s: {kind} particle {int(s.pid[i])} "
                   f"at {fmt_pos(s, i)} m has {what} -- the run is unstable; fix: a smaller dt "
                   "or cfl, a larger c0, or check the particle file near that point")
        msg = self.domain.first_message(msg)
        raise SPHError(msg or f"step {self.step_count}: another rank stopped the run")

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> dict:
        s = self.state
        ke, v2, m, cnt = self.backend.fluid_sums(s)
        ob = self.open
        ent, ent_m, left, left_m = ((ob.entered, ob.entered_mass, ob.left, ob.left_mass)
                                    if ob is not None else (0, 0.0, 0, 0.0))
        ke, m, cnt, rem, rem_m, ent, ent_m, left, left_m = self.domain.allreduce(
            [ke, m, cnt, self.removed, self.removed_mass, ent, ent_m, left, left_m], "sum")
        v2 = float(self.domain.allreduce([v2], "max")[0])
        return {"time": self.t, "step": self.step_count, "dt": self.dt_last,
                "kinetic_energy": float(ke), "max_speed": math.sqrt(v2), "n_fluid": int(cnt),
                "fluid_mass": float(m), "removed": int(rem), "removed_mass": float(rem_m),
                "entered": int(ent), "entered_mass": float(ent_m), "left": int(left),
                "left_mass": float(left_m)}

    def pressure(self) -> np.ndarray:
        return self.backend.pressure(self.state)

    # ------------------------------------------------------------------ checkpoint state
    def checkpoint_dict(self) -> dict:
        d = {f"state_{k}": v for k, v in self.sync_host().arrays().items()}
        if self.walls is not None:
            d.update(self.walls.checkpoint_dict())
        if self.open is not None:  # collective (the counters' totals)
            d.update(self.open.checkpoint_dict(self.domain))
        rem, rem_m = self.domain.allreduce([self.removed, self.removed_mass], "sum")  # all ranks
        d.update(t=self.t, step=self.step_count, dt_last=self.dt_last, removed=int(rem),
                 removed_mass=float(rem_m), c0=self.c0)
        return d

    def restore_clock(self, d: dict) -> None:
        self.t = float(d["t"])
        self.step_count = int(d["step"])
        self.dt_last = float(d["dt_last"])
        self.removed = int(d["removed"])
        self.removed_mass = float(d["removed_mass"])
        if self.domain.rank != 0:  # MPI: the stored totals count once, on rank 0
            self.removed, self.removed_mass = 0, 0.0
        if self.open is not None and getattr(self.open, "_restored", None) is not None:
            self.open.restore(self)


def fmt_pos(s: ParticleState, i: int) -> str:
    return f"({s.x[i]:.6g}, {s.y[i]:.6g}, {s.z[i]:.6g})"


def fmt_limits(lim: dict) -> str:
    return ", ".join(f"{k} {v:.4g} s" for k, v in lim.items())
