"""Condensed storey models of many buildings and their time-history analysis.

A :class:`StoreyModel` holds, for every building, its floors (mass ``mass`` kg, storey height
``height`` m, gravity load carried by the storey ``weight_above`` N) and, per storey and per building
axis (x: along the long side of the footprint rectangle, y: across), the Takeda parameters of the
flexural spring and of the shear spring in series (see :mod:`solvers.ocm.takeda` and
:mod:`solvers.ocm.kernel`). It is built from a member-level OCM model by
:func:`solvers.ocm.condense.condense_building`, or by hand (tests, users) with
:meth:`StoreyModel.from_buildings`.

:func:`simulate` runs the kernel over a ground motion given as east and north accelerations in the
CRS axes; each building's ``angle`` (rad, counter-clockwise from east to its x axis) rotates them into
building axes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.linalg import eigh_tridiagonal

from solvers.ocm import kernel
from solvers.ocm.takeda import NPARAM, NSTATE, init_state

G = 9.80665


@dataclass
class StoreyModel:
    """Packed condensed models; storey ``j`` of building ``b`` is ``s_off[b] <= j < s_off[b+1]``."""

    bid: np.ndarray          # (nb,) int64 building ids
    s_off: np.ndarray        # (nb+1,) int64 offsets
    angle: np.ndarray        # (nb,) rad, building x axis from east, counter-clockwise
    mass: np.ndarray         # (nj,) kg, mass of the floor on top of storey j
    height: np.ndarray       # (nj,) m, storey height
    weight_above: np.ndarray  # (nj,) N, gravity load carried by storey j (P-Delta)
    flex: np.ndarray         # (nj, 2, NPARAM) flexural spring per direction
    shear: np.ndarray        # (nj, 2, NPARAM) shear spring per direction (d_c = 0: rigid)
    extra: dict = field(default_factory=dict)  # per-building diagnostics from the condensation

    def __post_init__(self):
        self.validate()

    @property
    def nb(self) -> int:
        return self.bid.size

    def storeys(self, b) -> slice:
        return slice(int(self.s_off[b]), int(self.s_off[b + 1]))

    def n_storeys(self) -> np.ndarray:
        return np.diff(self.s_off)

    def validate(self, source="<storey model>"):
        nj = int(self.s_off[-1])
        for name in ("mass", "height", "weight_above"):
            if getattr(self, name).shape != (nj,):
                raise ValueError(f"{source}: {name} has shape {getattr(self, name).shape}, need ({nj},)")
        for name in ("flex", "shear"):
            if getattr(self, name).shape != (nj, 2, NPARAM):
                raise ValueError(f"{source}: {name} has shape {getattr(self, name).shape}")
        for b in range(self.nb):
            sl = self.storeys(b)
            if sl.stop <= sl.start:
                raise ValueError(f"{source}, building bid={self.bid[b]}: it has no storeys -- fix: "
                                 "every building needs at least one storey")
            if not np.all(self.mass[sl] > 0):
                raise ValueError(f"{source}, building bid={self.bid[b]}: floor mass "
                                 f"{self.mass[sl].tolist()} kg is not > 0 -- fix: give every floor "
                                 "a positive mass (floor weight per m^2 and footprint area)")
            if not np.all(self.height[sl] > 0):
                raise ValueError(f"{source}, building bid={self.bid[b]}: storey height "
                                 f"{self.height[sl].tolist()} m is not > 0 -- fix: check the "
                                 "building's height and storeys")
            for d in range(2):
                for j in range(sl.start, sl.stop):
                    if self.flex[j, d, 0] <= 0 and self.shear[j, d, 0] <= 0:
                        raise ValueError(f"{source}, building bid={self.bid[b]}: storey "
                                         f"{j - sl.start + 1} has no spring in direction {'xy'[d]}")

    @classmethod
    def from_buildings(cls, buildings: list[dict]) -> "StoreyModel":
        """Pack buildings given as dicts with keys ``bid``, ``angle`` (optional, rad), ``mass``,
        ``height``, ``weight_above`` (optional: computed from ``mass``), ``flex`` and ``shear``
        (arrays (n, 2, 6) or (n, 6) for both directions alike)."""
        off = [0]
        parts = {k: [] for k in ("mass", "height", "weight_above", "flex", "shear")}
        for bd in buildings:
            mass = np.asarray(bd["mass"], float)
            n = mass.size
            parts["mass"].append(mass)
            parts["height"].append(np.broadcast_to(np.asarray(bd["height"], float), (n,)))
            wa = bd.get("weight_above")
            if wa is None:
                wa = np.cumsum(mass[::-1])[::-1] * G
            parts["weight_above"].append(np.asarray(wa, float))
            for k in ("flex", "shear"):
                arr = np.asarray(bd[k], float)
                if arr.ndim == 1:
                    arr = np.broadcast_to(arr, (n, 2, NPARAM))
                elif arr.ndim == 2:
                    arr = np.broadcast_to(arr[:, None, :], (n, 2, NPARAM))
                parts[k].append(np.array(arr))
            off.append(off[-1] + n)
        return cls(np.array([bd["bid"] for bd in buildings], dtype=np.int64),
                   np.array(off, dtype=np.int64),
                   np.array([bd.get("angle", 0.0) for bd in buildings], dtype=np.float64),
                   *(np.ascontiguousarray(np.concatenate(parts[k])) for k in
                     ("mass", "height", "weight_above", "flex", "shear")))

    # ------------------------------------------------------------------------------ linear analysis
    def initial_storey_stiffness(self) -> np.ndarray:
        """(nj, 2) elastic stiffness of each composite storey (series of the two springs), N/m."""
        kb = np.where(self.flex[..., 0] > 0, self.flex[..., 1] / np.where(self.flex[..., 0] > 0,
                                                                          self.flex[..., 0], 1), np.inf)
        ks = np.where(self.shear[..., 0] > 0, self.shear[..., 1] / np.where(self.shear[..., 0] > 0,
                                                                            self.shear[..., 0], 1), np.inf)
        return 1.0 / (1.0 / kb + 1.0 / ks)

    def eigen(self, b, p_delta=False):
        """Natural periods (s) and mass-normalised mode shapes of building ``b`` per direction.

        Returns ``periods`` (2, n) ascending per direction and ``modes`` (2, n, n) (columns).
        """
        sl = self.storeys(b)
        k = self.initial_storey_stiffness()[sl]
        if p_delta:
            k = k - (self.weight_above[sl] / self.height[sl])[:, None]
        m = self.mass[sl]
        n = m.size
        periods = np.empty((2, n))
        modes = np.empty((2, n, n))
        for d in range(2):
            kd = k[:, d]
            kup = np.append(kd[1:], 0.0)
            diag = (kd + kup) / m
            off = -kd[1:] / np.sqrt(m[1:] * m[:-1])
            w2, phi = eigh_tridiagonal(diag, off)
            if np.any(w2 <= 0):
                raise ValueError(f"building bid={self.bid[b]}: the storey stiffness matrix is not "
                                 "positive definite in direction " + "xy"[d])
            periods[d] = 2 * np.pi / np.sqrt(w2)
            modes[d] = phi / np.sqrt(m)[:, None]
        return periods, modes


@dataclass
class SolverOptions:
    """Time integration settings (see :mod:`solvers.ocm.kernel`)."""

    damping_ratio: float = 0.03
    damping: str = "stiffness"   # "stiffness" (initial-stiffness proportional) or "rayleigh"
    p_delta: bool = True
    substeps: int = 1            # solver steps per record step
    max_level: int = 6           # up to 2**max_level times more sub-steps when Newton fails
    tol: float = 1e-6            # residual tolerance relative to the building weight
    max_iter: int = 20
    output_dt: float = 0.1       # s, interval of the stored floor displacement histories
    window_s: float = 10.0       # s of record per kernel call (progress reports in between)
    model: str = "members"       # "members" (solvers.ocm.members) or "storey_chain" (condensed)

    def validate(self):
        if not 0 <= self.damping_ratio < 1:
            raise ValueError(f"damping ratio {self.damping_ratio} must be in [0, 1)")
        if self.damping not in ("stiffness", "rayleigh"):
            raise ValueError(f"damping {self.damping!r} must be 'stiffness' or 'rayleigh'")
        if self.substeps < 1 or self.max_level < 0 or self.max_iter < 1 or self.tol <= 0:
            raise ValueError("substeps >= 1, max_level >= 0, max_iter >= 1 and tol > 0 required")
        if self.output_dt <= 0:
            raise ValueError("output_dt must be > 0 (s)")
        if self.model not in ("members", "storey_chain"):
            raise ValueError(f"model {self.model!r} must be 'members' or 'storey_chain'")


def damping_coefficients(model: StoreyModel, opt: SolverOptions):
    """Rayleigh coefficients per building and direction: ``cm`` (nj, 2) = a0 m, ``ck`` (nj, 2) = a1 k0.

    ``stiffness``: a0 = 0, a1 = 2 zeta / w1. ``rayleigh``: zeta at modes 1 and 2 (mode 1 only and
    stiffness-proportional for a one-storey building). Also returns the periods (nb, 2, 3)
    (first three per direction, NaN where a building has fewer storeys).
    """
    k0 = model.initial_storey_stiffness()
    cm = np.zeros((model.mass.size, 2))
    ck = np.zeros((model.mass.size, 2))
    periods = np.full((model.nb, 2, 3), np.nan)
    z = opt.damping_ratio
    for b in range(model.nb):
        sl = model.storeys(b)
        T, _ = model.eigen(b)
        periods[b, :, :min(3, T.shape[1])] = T[:, :3]
        for d in range(2):
            w1 = 2 * np.pi / T[d, 0]
            if opt.damping == "rayleigh" and T.shape[1] > 1:
                w2 = 2 * np.pi / T[d, 1]
                a0 = 2 * z * w1 * w2 / (w1 + w2)
                a1 = 2 * z / (w1 + w2)
            else:
                a0, a1 = 0.0, 2 * z / w1
            cm[sl, d] = a0 * model.mass[sl]
            ck[sl, d] = a1 * k0[sl, d]
    return cm, ck, periods


@dataclass
class Response:
    """Result of :func:`simulate` (arrays per storey ``j`` as in the model, CRS axes east/north)."""

    time: np.ndarray          # (nout,) s, times of the stored histories
    disp: np.ndarray          # (nj, 2, nout) float32 floor displacement relative to the ground, m
    drift_max: np.ndarray     # (nj,) max vector inter-storey drift angle, rad
    drift_dir_max: np.ndarray  # (nj, 2) per building axis x, y
    roof_max: np.ndarray      # (nb,) max vector roof drift angle (roof displacement / height)
    roof_dir_max: np.ndarray  # (nb, 2)
    t_peak: np.ndarray        # (nb,) time of roof_max, s
    u_peak: np.ndarray        # (nj, 2) floor displacements at t_peak (CRS axes), m
    residual: np.ndarray      # (nj, 2) floor displacements at the end (building axes), m
    counts: np.ndarray        # (nb, 3) failed record steps, solver steps, max halving level
    periods: np.ndarray       # (nb, 2, 3) elastic periods, s
    wall_s: float = 0.0


def prepare_run(ag_east, ag_north, dt, opt):
    """Validated options and ground motion of a run (shared by both SRA models): returns
    ``(opt, ag_east, ag_north, record steps, history decimation, history length)``."""
    opt = opt or SolverOptions()
    opt.validate()
    ag_e = np.ascontiguousarray(ag_east, dtype=np.float64)
    ag_n = np.ascontiguousarray(np.zeros_like(ag_e) if ag_north is None else ag_north, np.float64)
    if ag_e.shape != ag_n.shape or ag_e.ndim != 1 or ag_e.size < 2:
        raise ValueError("ground motion: east and north components need the same length >= 2")
    nt = ag_e.size - 1
    dec = max(1, int(round(opt.output_dt / dt)))
    return opt, ag_e, ag_n, nt, dec, nt // dec + 1


def simulate(model: StoreyModel, ag_east, ag_north, dt, opt: SolverOptions | None = None,
             progress=None) -> Response:
    """Time history of every building of ``model`` under the ground motion (m/s^2, step ``dt``).

    ``progress(t_done, t_total, wall_s)`` is called after each window of ``opt.window_s``.
    """
    opt, ag_e, ag_n, nt, dec, nout = prepare_run(ag_east, ag_north, dt, opt)
    nj = model.mass.size
    nb = model.nb
    cm, ck, periods = damping_coefficients(model, opt)
    geo = (model.weight_above / model.height) if opt.p_delta else np.zeros(nj)
    fscale = np.array([model.mass[model.storeys(b)].sum() * G for b in range(nb)])
    spb = np.ascontiguousarray(model.flex)
    sps = np.ascontiguousarray(model.shear)
    stb = np.zeros((nj, 2, NSTATE))
    sts = np.zeros((nj, 2, NSTATE))
    for j in range(nj):
        for d in range(2):
            init_state(spb[j, d], stb[j, d])
            init_state(sps[j, d], sts[j, d])
    tsb = stb.copy()
    tss = sts.copy()
    xb = np.zeros((nj, 2))
    dl = np.zeros((nj, 2))
    # series split ratio k_s / (k_b + k_s) and committed storey shear / tangent at rest
    kb0 = np.where(spb[..., 0] > 0, spb[..., 1] / np.where(spb[..., 0] > 0, spb[..., 0], 1.0), 0.0)
    ks0 = np.where(sps[..., 0] > 0, sps[..., 1] / np.where(sps[..., 0] > 0, sps[..., 0], 1.0), 0.0)
    rs = np.where((kb0 > 0) & (ks0 > 0), ks0 / np.where(kb0 + ks0 > 0, kb0 + ks0, 1.0), 1.0)
    qcm = np.zeros((nj, 2))
    kcm = model.initial_storey_stiffness() - geo[:, None]
    u = np.zeros((nj, 2))
    v = np.zeros((nj, 2))
    a = np.zeros((nj, 2))
    ct, st = np.cos(model.angle), np.sin(model.angle)
    for b in range(nb):  # at rest at t = 0: relative acceleration balances the ground's
        sl = model.storeys(b)
        a[sl, 0] = -(ct[b] * ag_e[0] + st[b] * ag_n[0])
        a[sl, 1] = -(-st[b] * ag_e[0] + ct[b] * ag_n[0])
    hist = np.zeros((nj, 2, nout), dtype=np.float32)
    drift_max = np.zeros(nj)
    drift_dir = np.zeros((nj, 2))
    roof_max = np.zeros(nb)
    roof_dir = np.zeros((nb, 2))
    t_peak = np.zeros(nb)
    u_peak = np.zeros((nj, 2))
    counts = np.zeros((nb, kernel.NCOUNT), dtype=np.int64)
    win = max(1, int(round(opt.window_s / dt)))
    numba.set_parallel_chunksize(1)  # buildings differ in cost: hand them out one at a time
    t0 = time.perf_counter()
    for k0 in range(0, nt, win):
        k1 = min(nt, k0 + win)
        kernel.run_window(k0, k1, ag_e, ag_n, float(dt), int(opt.substeps), int(opt.max_level),
                          float(opt.tol), int(opt.max_iter), dec, model.s_off, ct, st, model.mass,
                          model.height, geo, cm, ck, fscale, spb, sps, stb, sts, tsb, tss, xb,
                          dl, rs, qcm, kcm, u, v, a, hist, drift_max, drift_dir, roof_max,
                          roof_dir, t_peak, u_peak,
                          counts)
        if progress is not None:
            progress(k1 * dt, nt * dt, time.perf_counter() - t0)
    return Response(np.arange(nout) * dec * dt, hist, drift_max, drift_dir, roof_max, roof_dir,
                    t_peak, u_peak, u.copy(), counts, periods, time.perf_counter() - t0)
