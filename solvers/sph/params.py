"""Numerical and physical options of the SPH solver, with their defaults and meaning.

The method is the study's (Fujita et al., Section 2.1.1): cubic spline, Lo & Shao viscosity with
nu = 1e-6 m^2/s, Tait EOS with gamma = 7, predictor-corrector with XSPH (eps = 0.5), dynamic boundary
particles. The defaults differ where the validation against experiments says so (the study's scheme
exactly: ``--boundary dbc --xsph-eps 0.5 --density-diffusion none --alpha 0``, the validation
variant ``study-dbc``; figures in solvers/sph/README.md):

``boundary``           "mdbc" (default: modified dynamic boundary, English et al. 2022,
                       :mod:`solvers.sph.boundaries`), "adami" (Adami, Hu & Adams 2012) or "dbc"
                       (the study's dynamic boundary particles). DBC's wall pressure is that of
                       fluid compressed against the wall: in a dam break onto a wall (Lobovsky et
                       al. 2014, Buchner 2002; H/dx = 40) it holds the plateau after the impact
                       50-80 % low; mDBC extrapolates the fluid's own density to the wall and reads
                       the plateau within 5-24 %. Adami reads the same plateaus (-1 to +13 % at
                       Lobovsky, -18 % at Buchner), cuts the impact spikes by 20-30 % (Lobovsky
                       P1 20.7 -> 14.8 rho g H; SPHERIC Test 2 at dx 0.05 m P1 52.9 -> 37.2 kPa)
                       and the RMS of 9 of 11 wall-pressure signals, but doubles the SPHERIC H1
                       water-height error (7 -> 14 % of its peak) and is not yet validated at
                       dx 0.025 m: mdbc stays the default until it is.
``xsph_eps``           XSPH (Monaghan 1989) coefficient, default 0 (off; the study: 0.5). XSPH moves
                       the particles with a smoothed velocity that the continuity equation does not
                       see, so the particle volumes drift from the space they fill: in the same dam
                       breaks with mDBC the plateau pressure is 50 % low with eps = 0.5 and 20 %
                       with eps = 0 (at 160 mm, Buchner), and the SPHERIC water heights improve.
``density_diffusion``  "fourtakas" (default: Fourtakas et al. 2019, delta-SPH with the hydrostatic
                       correction), "molteni" (Molteni & Colagrossi 2009) or "none" (the study);
                       coefficient ``delta`` (default 0.1, the usual value). Without it the pressure
                       is noise (SPHERIC Test 2 P1..P4 errors of 8-14 kPa) and a still tank's
                       pressure is off by up to 60 %; 0.2 does not reduce the impact spikes.
``alpha``              Monaghan (1992) artificial viscosity (default 0.02; 0 = the study's laminar term
                       only). Without velocity dissipation a still tank never settles (the square
                       lattice rearranges and the energy stays as noise of ~4 % of sqrt(gH)); 0.1
                       halves the SPHERIC impact spike but slows the surge (H1 RMS 24 % instead of
                       7 % of its peak).

``wall_viscosity``     factor on ``alpha`` for fluid-wall pairs (default 1, as DualSPHysics'
                       ViscoBoundFactor). The artificial viscosity is a numerical friction at the
                       wall (nu_art = alpha c0 h / 8 in 2D, 600x water's at Lobovsky H/dx = 40). With
                       0 the Lobovsky front reaches the wall on time (P1's first peak at t sqrt(g/H)
                       = 2.47, experiment 2.45, instead of 2.56) and the impact peak drops
                       20.7 -> 11.9 rho g H, but the plateaus overshoot (+55 / +35 / -31 % at
                       P1 / P3 / P4 instead of +8 / -4 / -23 %; with adami +64 / +41 / -30 %) and
                       P3's raw/2 ms ratio is 1.68: not the default.
``wall_viscosity_direction`` "pair" (default: along each pair's line, DualSPHysics' way) or
                       "normal": the fluid-wall artificial viscosity on the wall-normal relative
                       velocity only (:func:`solvers.sph.physics.monaghan_wall_normal_pi`, the
                       free-slip mirror's jump): impacts are damped as before, flow along a wall is
                       not braked. The numerical friction is what damps long waves: a solitary wave
                       H/d = 0.2 at d/dx = 10 keeps 0.879 H after 20 depths (pair: 0.776 H; wall
                       factor 0: 0.893 H), at -2.45 % of sqrt(g (d + H)) (pair: -2.4 %); at d/dx
                       = 20 0.949 H (pair: 0.90 H) but -3.28 % in speed. But in
                       the Lobovsky dam break (H/40) the plateaus after the impact overshoot as with
                       factor 0 (+63 / +40 / -30 % at P1 / P3 / P4; with ``riemann_limiter`` 3
                       +58 / +34 / -31 %) while the front reaches the wall on time (t sqrt(g/H) =
                       2.52 at P1, pair 2.56, experiment 2.45): the pair-line friction stands in
                       for the experiments' own (a turbulent boundary layer that 2D SPH at this
                       resolution does not have) and vanishes as h -> 0 (nu_art ~ h). Not the
                       default until a wall-friction law carries that physics.

``wall_friction``      C_f of a quadratic bed-shear law, tau = rho C_f |u_t| u_t on the fluid at every
                       wall (:func:`solvers.sph.physics.wall_friction_pair`: each wall particle's
                       share spread over the fluid near it with the kernel, normalised by the
                       kernel's first moment about a plane on the lattice, so that over a plane
                       wall the force per unit area is the law's within 1 %: tested in 2D and 3D);
                       the drag law of shallow-water tsunami models, Manning's n giving C_f = g n^2
                       / d^(1/3) at depth d (n = 0.01, the Seaside far field's, is C_f = 0.003 at
                       d = 0.035 m). Default 0: off. It is the physics the numerical friction of
                       the wall pairs' artificial viscosity stands in for, but that viscosity cannot
                       yet go: in the nested Seaside town at dx 0.05 m every run with less of it
                       stopped when the bore struck the buildings (a splash particle at 500 kg/m^3
                       or moving over half the cell skin in half a step): --wall-viscosity-direction
                       normal with C_f 0.003 at 3.29 s, --wall-viscosity 0.1 with it at 3.13 s and
                       without it at 3.47 s, 0.5 with it at 3.70 s, the Riemann wall term with the
                       normal viscosity and C_f at 1.63 s; the defaults run the 8.2 s.

``riemann_limiter``    the dissipation of a linearised Riemann solver with the low-dissipation limiter
                       of Zhang, Hu & Adams (2017) (:func:`solvers.sph.physics.riemann_pi`; 3 in the
                       paper; default 0: off). Between fluid particles it acts along the pair's line;
                       at walls along the wall's normal (the mirrored wall state,
                       ``riemann_wall_pi``), because along each pair's line it also brakes fluid
                       sliding over the wall. SPHERIC Test 2, dx 0.05 m, 0-2 s, limiter 3: P1-P4 RMS
                       35/67/76/61 -> 18/25/45/54 % of the measured peaks, P1's first peak 52.9 ->
                       13.0 kPa (11.2 measured), water heights unchanged (H1-H4 7/8/16/2 -> 8/7/17/2
                       % of their peaks); with the pair line at walls the surge slowed (H 20/10/29/4
                       %). Dam breaks on a wall (H/40, to t sqrt(g/H) = 8, stable): the first impact
                       peaks come down to the measured ones (Lobovsky P1 20.7 -> 10.9, P4 1.30 ->
                       0.49 rho g H against 2.84 and 0.52; Buchner P1 1.66 -> 0.73 against 0.69),
                       wall-pressure RMS lower on 5 of 6 signals, raw/2 ms peaks 1.02-1.18 (1.23-1.47
                       without), the wall force's peak 1.27 -> 0.95 rho g H^2 (Lobovsky); but the
                       plateaus after the impact drop by 4-10 % of their values (Lobovsky P1 +8 ->
                       +12 %, P3 -4 -> 0 %, P4 -24 -> -28 %; Buchner P1 -19 -> -29 %). At dx
                       0.025 m (SPHERIC, 0-0.75 s) it helps less: P1's first peak 59.7 -> 42.9 kPa,
                       P1-P4 RMS 51/36/57/104 -> 38/42/56/92 % of the peaks, water heights equal
                       (RMS 1.3-2.3 cm). And at walls the term, not the pressure, stops the
                       water: on the SPHERIC box (dx 0.025 m, 0.38-0.5 s) the pressure force's
                       impulse drops 16.5 -> 11.4 N s but the momentum exchanged with the box
                       (``loads.csv`` R) rises 13.8 -> 15.2 N s (its peak 754 -> 592 N): the
                       lower wall pressures understate the load. Not the default for these
                       reasons.
``shifting``           the Fickian particle shift of Skillen et al. (2013) / Mokos et al. (2017), as
                       DualSPHysics has it (:func:`solvers.sph.physics.shifting_velocity`: each
                       fluid particle moved by -A h |v| dt grad C down the gradient of the particle
                       concentration, none at a free surface, where div r < ``shifting_tfs``,
                       ramped to full at div r = dim); A = 2 is DualSPHysics' ShiftCoef; default 0:
                       off. With A = 2 on the default scheme: SPHERIC Test 2 at dx 0.05 m, 0-2 s,
                       P1's first peak 53.3 -> 32.5 kPa (11.2 measured), P1-P4 RMS 36/67/76/61 ->
                       27/55/71/68 % of the measured peaks, but H1's RMS 7.3 -> 13.0 % of its
                       peak; at dx 0.025 m (0-0.5 s) P1's first peak rises, 60.9 -> 74.8 kPa. The
                       Lobovsky dam break (H/40): first peaks P1 20.7 -> 11.7 but P3 6.5 -> 11.1 and
                       P4 1.3 -> 3.6 rho g H (measured 2.8 / 1.5 / 0.5), plateaus +8 / -4 / -23 ->
                       +33 / +21 / +3 %. Stable in both; 13-15 % more time per step. Not the
                       default: it trades one sensor's error for another's.
``boundary_rho_floor`` (default True) is part of the boundary method rather than of the study's
equations: boundary densities are not allowed below rho0, as in DualSPHysics' dynamic boundaries,
because a wall the water leaves would otherwise suck fluid particles in with negative pressure.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

DENSITY_DIFFUSION = {"none": 0, "molteni": 1, "fourtakas": 2}
BOUNDARY_METHODS = {"dbc": 0, "mdbc": 1, "adami": 2}                 # solvers.sph.boundaries
MDBC_EXTRAPOLATION = {"gradient": 0, "hydrostatic": 1}
WALL_VISCOSITY_DIRECTIONS = ("pair", "normal")                     # physics.monaghan_wall_normal_pi


@dataclass
class SPHParams:
    """Solver options (SI units). ``c0 = None`` means: take the particle file's ``c0`` attribute."""

    gamma: float = 7.0                # Tait exponent (2.6)
    nu: float = 1.0e-6                # kinematic viscosity (m^2 s-1), Lo & Shao term of (2.3)
    xsph_eps: float = 0.0             # XSPH coefficient epsilon (Monaghan 1989); the study: 0.5
    c0: float | None = None           # reference speed of sound (m s-1); None: file attribute
    alpha: float = 0.02               # artificial viscosity (Monaghan 1992); 0 = off (the study)
    wall_viscosity: float = 1.0       # factor on alpha for fluid-wall pairs (0: no numerical wall friction)
    wall_viscosity_direction: str = "pair"  # "pair": along each pair's line | "normal": wall-normal only
    riemann_limiter: float = 0.0      # Riemann dissipation (Zhang, Hu & Adams 2017; 3 = theirs); 0 = off
    wall_friction: float = 0.0        # C_f of the bed shear rho C_f |u|^2 at walls (physics.wall_friction_pair); 0 = off
    shifting: float = 0.0             # particle shifting coefficient A (Skillen et al. 2013; 2 = DualSPHysics'); 0 = off
    shifting_tfs: float | None = None  # div r below which no shift (free surface); None: 1.5 (2D), 2.75 (3D)
    density_diffusion: str = "fourtakas"  # "none" (the study) | "molteni" | "fourtakas"
    delta: float = 0.1                # density diffusion coefficient
    boundary_rho_floor: bool = True   # boundary densities kept >= rho0 (no suction)
    boundary: str = "mdbc"            # wall treatment: "mdbc" (boundaries.py) | "dbc" (the study)
    mdbc_extrapolation: str = "gradient"  # mDBC ghost -> particle: "gradient" | "hydrostatic"
    dt: float | None = None           # fixed time step (s); None: adaptive
    cfl: float = 0.25                 # C in dt <= C h / (c_max + v_max)
    force_coef: float = 0.25          # C in dt <= C sqrt(h / a_max)
    visc_coef: float = 0.125          # C in dt <= C h^2 / nu
    reach: int = 2                    # cells per kernel support 2h (cell size (2h + skin) / reach)
    skin: float = 0.1                 # cell skin as a fraction of h (covers the half-step motion)
    rho_band: tuple = (0.5, 1.5)      # allowed density band as multiples of rho0 (stop outside)
    max_speed: float | None = None    # stop when a fluid speed exceeds this (m s-1); None: c0
    backend: str = "cpu"              # where the kernels run: a key of solvers.sph.backends.BACKENDS
    precision: str = "double"         # the particle state's floats: "double" | "single" (cuda)

    def __post_init__(self):
        if self.density_diffusion not in DENSITY_DIFFUSION:
            raise ValueError(f"density_diffusion={self.density_diffusion!r}: choose one of "
                             f"{sorted(DENSITY_DIFFUSION)}")
        if self.boundary not in BOUNDARY_METHODS:
            raise ValueError(f"boundary={self.boundary!r}: choose one of {list(BOUNDARY_METHODS)}")
        from .backends import BACKENDS, PRECISIONS  # noqa: PLC0415  (they import this module)

        if self.backend not in BACKENDS:
            raise ValueError(f"backend={self.backend!r}: choose one of {list(BACKENDS)}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision={self.precision!r}: choose one of {list(PRECISIONS)}")
        if self.wall_viscosity_direction not in WALL_VISCOSITY_DIRECTIONS:
            raise ValueError(f"wall_viscosity_direction={self.wall_viscosity_direction!r}: choose "
                             f"one of {list(WALL_VISCOSITY_DIRECTIONS)}")
        if self.mdbc_extrapolation not in MDBC_EXTRAPOLATION:
            raise ValueError(f"mdbc_extrapolation={self.mdbc_extrapolation!r}: choose one of "
                             f"{list(MDBC_EXTRAPOLATION)}")
        checks = {"gamma": (self.gamma > 0, "> 0"), "nu": (self.nu >= 0, ">= 0"),
                  "xsph_eps": (0 <= self.xsph_eps <= 1, "in [0, 1]"),
                  "alpha": (self.alpha >= 0, ">= 0"),
                  "wall_viscosity": (self.wall_viscosity >= 0, ">= 0"),
                  "riemann_limiter": (self.riemann_limiter >= 0, ">= 0"),
                  "wall_friction": (0 <= self.wall_friction <= 0.1, "in [0, 0.1] (C_f; Manning's "
                                    "n = 0.012 at 0.1 m depth is 0.003)"),
                  "shifting": (0 <= self.shifting <= 10, "in [0, 10]"),
                  "shifting_tfs": (self.shifting_tfs is None or 0 <= self.shifting_tfs < 3,
                                   "in [0, 3) (and below the dimension)"),
                  "delta": (self.delta >= 0, ">= 0"), "cfl": (0 < self.cfl <= 1, "in (0, 1]"),
                  "force_coef": (0 < self.force_coef <= 1, "in (0, 1]"),
                  "visc_coef": (0 < self.visc_coef <= 1, "in (0, 1]"),
                  "reach": (self.reach in (1, 2, 3), "1, 2 or 3"),
                  "skin": (0 < self.skin <= 1, "in (0, 1]")}
        for k, (ok, allowed) in checks.items():
            if not ok:
                raise ValueError(f"SPH option {k}={getattr(self, k)!r} is out of range: it must "
                                 f"be {allowed}")
        if self.dt is not None and not self.dt > 0:
            raise ValueError(f"SPH option dt={self.dt!r} must be positive")
        if self.c0 is not None and not self.c0 > 0:
            raise ValueError(f"SPH option c0={self.c0!r} must be positive")
        lo, hi = self.rho_band
        if not 0 < lo < 1 < hi:
            raise ValueError(f"SPH option rho_band={self.rho_band!r} must satisfy 0 < lo < 1 < hi")
        self.rho_band = (float(lo), float(hi))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["rho_band"] = list(self.rho_band)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "SPHParams":
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown SPH options {sorted(unknown)}; known: {sorted(names)}")
        d = dict(d)
        if "rho_band" in d:
            d["rho_band"] = tuple(d["rho_band"])
        return cls(**d)


def c0_for(speed2: float, fall: float, g: float = 9.81, factor: float = 10.0) -> float:
    """``factor`` x the largest speed water can reach (m s-1): starting at ``sqrt(speed2)`` and
    falling ``fall`` m under gravity ``g`` (energy conservation), sqrt(speed2 + 2 g fall)."""
    return factor * math.sqrt(float(speed2) + 2.0 * g * max(float(fall), 0.0))


def estimate_c0(arrays: dict, gravity=(0.0, 0.0, -9.81), factor: float = 10.0) -> float:
    """c0 = factor x the largest speed the input can reach: sqrt(max|v0|^2 + 2 g H), H the height of
    the highest fluid particle above the lowest particle (the largest fall, energy conservation)."""
    import numpy as np

    fluid = np.asarray(arrays["kind"]) == 0
    if not fluid.any():
        raise ValueError("estimate_c0: no fluid particles")
    v2 = (np.asarray(arrays["vx"]) ** 2 + np.asarray(arrays["vy"]) ** 2
          + np.asarray(arrays["vz"]) ** 2)[fluid].max()
    g = math.sqrt(sum(float(c) ** 2 for c in gravity))
    fall = float(np.max(np.asarray(arrays["z"])[fluid]) - np.min(arrays["z"]))
    return c0_for(v2, fall, g, factor)
