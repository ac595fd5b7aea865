"""Arrow (iii) engineering: an RC moment-frame skeleton for a building known only by its footprint,
height and number of storeys, designed to the Japanese seismic code, with OCM spring properties.

Units: SI (m, N, Pa, kg) at the interface. The empirical RC formulas below are written, as in their
sources, with ``Fc``, ``sigma`` in N/mm^2 and lengths in mm; the code converts.

Layout
------
* Footprint -> its minimum rotated rectangle ``L_x >= L_y`` (building x axis along the long side,
  ``angle`` from east, counter-clockwise). Column grid: ``n_x = max(1, round(L_x / s))`` spans of
  ``L_x / n_x`` (target span ``s`` = 6 m by default), likewise in y; columns at every grid point,
  beams along both grid directions at every floor.
* ``n`` storeys of equal height ``h = H / n``; floor ``i`` at ``z = i h``; fixed base.
* Floor weight ``w`` (N/m^2, default 12 kN/m^2, covering slab, finishes, members and the seismic
  share of live load) times the *footprint* area at every floor including the roof. The footprint
  may be smaller than its rectangle (ratio ``rho = A / (L_x L_y)``): tributary loads are scaled
  by ``rho`` so that the members carry exactly the building's weight.
* Gravity: half of a panel's load goes to the beams of each direction (two-way slab, even split):
  a beam carries ``q = rho w t / 2`` (``t`` its tributary width). Column axial force ``N`` = ``rho w``
  x tributary area x floors above (long-term).

Seismic design (Building Standard Law of Japan, Enforcement Order Art. 88 and MLIT Notification
No. 1793 (1980))
--------------------------------------------------------------------------------------------------
* Design period ``T = 0.02 H`` (RC: ``T = H (0.02 + 0.01 alpha)`` with ``alpha = 0``).
* ``R_t = 1`` for ``T < T_c``; ``1 - 0.2 (T / T_c - 1)^2`` for ``T_c <= T < 2 T_c``;
  ``1.6 T_c / T`` beyond (``T_c`` = 0.4 / 0.6 / 0.8 s for soil class I / II / III; default 0.6).
* ``A_i = 1 + (1 / sqrt(alpha_i) - alpha_i) 2 T / (1 + 3 T)``, ``alpha_i = W_i / W_1`` the weight
  above storey ``i`` over the total.
* Storey shear ``Q_i = Z R_t A_i C_0 W_i`` with ``C_0 = 0.2`` (primary design), ``Z = 1``.
* Checks (primary design, allowable stresses for short-term loading): (1) storey drift angle under
  ``Q_i`` at most 1/200 (Order Art. 82-2); (2) members: tension steel from ``M_L + M_E`` (beams) or
  ``M_E`` (columns), shear reinforcement from the short-term allowable shear; (3) the ultimate shear
  strength exceeds 1.1 times the shear at flexural yielding of the member (the code's condition that
  members fail in flexure, not shear, for a ductile frame: MLIT Notification No. 594 (2007));
  (4) strong column / weak beam: at every joint below the roof the columns' yield moments sum to
  at least ``column_beam_strength_ratio`` (1.0) times the beams' (AIJ 1990 ultimate strength design
  guidelines; the BSL itself sets no ratio for RC); (5) secondary design, ultimate lateral capacity
  ``Q_u >= D_s F_es Q_ud`` per storey and direction (Enforcement Order Art. 82-3; MLIT
  Notification No. 1792 (1980)): ``Q_ud`` the storey shear at ``C_0 = 1.0``, ``D_s = 0.30`` (RC
  frame of rank FA members), ``F_es = F_e F_s`` (``F_e = 1`` for the doubly symmetric plan,
  ``F_s`` from the storey stiffness ratios), ``Q_u`` by the nodal moment distribution method.
  Checks (4) and (5) add bars (:func:`capacity_design`) before the shear reinforcement is chosen,
  so that check (3) holds for the final bars.
* Analysis for the checks: per direction, the parallel frames lumped into one planar frame (rigid
  diaphragm; :mod:`solvers.ocm.frame` with rigid joint zones, shear and axial deformation, gross
  sections, slab factor on beams); the lumped member forces are shared by the parallel members in
  proportion to their flexural rigidity (seismic) or tributary load (gravity). A column is checked
  for the larger of its two directions' seismic moments (no biaxial interaction) with its long-term
  axial force; gravity moments of columns are neglected.
* Sizing (defaults; all configurable): columns square, ``D_c >= 0.55`` m and long-term axial ratio
  ``N / (b D F_c) <= 1/3``; beams ``D_b >= max(0.55 m, 0.11 x longest span)``, ``b_b = D_b / 2``
  (>= 0.35 m, <= ``D_c``) -- Japanese practice for RC frames; all columns alike and all beams
  alike in a building. When a check fails both grow by 50 mm. Reinforcement is chosen per
  storey (columns) and per floor and direction (beams), at least the code minimum.

Member properties (AIJ: "Standard for Structural Calculation of Reinforced Concrete Structures",
AIJ 2010 (first ed. 1988); "Guidelines for Performance Evaluation of Earthquake Resistant RC
Buildings", AIJ 2004; BCJ "Technical Standards for Structural Specifications of Buildings", 2015)
--------------------------------------------------------------------------------------------------
* Concrete Young's modulus ``E_c = 3.35e4 (gamma / 24)^2 (F_c / 60)^(1/3)`` (N/mm^2, gamma in kN/m^3;
  AIJ 2010), ``G = E_c / (2 (1 + nu))``, ``nu = 0.2``; shear area ``A / kappa``, ``kappa = 1.2``.
* Beam stiffness with the slab: ``I = phi b D^3 / 12``, ``phi = 2.0`` (slab both sides) or 1.5
  (edge beams) -- the usual Japanese practice.
* Flexural cracking: beams ``M_c = 0.56 sqrt(F_c) Z``; columns ``M_c = 0.56 sqrt(F_c) Z + N D / 6``
  (``Z = b D^2 / 6``; BCJ 2015 / AIJ).
* Flexural yield: beams ``M_y = 0.9 a_t sigma_y d``; columns (AIJ/BCJ; ``N_b = 0.4 b D F_c``,
  ``N_max = b D F_c + a_g sigma_y``, ``N_min = -a_g sigma_y``):
  ``M_y = 0.8 a_t sigma_y D + 0.5 N D (1 - N / (b D F_c))`` for ``0 <= N <= N_b``;
  ``(0.8 a_t sigma_y D + 0.12 b D^2 F_c) (N_max - N) / (N_max - N_b)`` for ``N > N_b``;
  ``0.8 a_t sigma_y D + 0.4 N D`` for ``N < 0``; ``a_g = 3 a_t`` (bars on four faces).
  ``sigma_y`` here is 1.1 x the nominal yield strength (BCJ: expected strength of SD bars).
* Yield stiffness reduction (Sugano 1970, as in AIJ 2004): secant stiffness at yield
  ``K_y = alpha_y K_e`` with ``alpha_y = (0.043 + 1.64 n p_t + 0.043 a / D + 0.33 eta_0) (d / D)^2``,
  ``n = E_s / E_c``, ``p_t = a_t / (b d)``, ``a / D`` the shear-span ratio (clamped to the formula's
  range 2-5), ``eta_0 = N / (b D F_c)`` (0 for beams).
* Shear cracking (BCJ 2015, Arakawa-type cracking formula, mean coefficient 0.085; the design
  lower bound is 0.065): ``Q_c = 0.085 k_c (F_c + 49) / (M / (Q d) + 1.7) b j`` with
  ``k_c = 0.72`` (size factor for d >= 400 mm, used for all sections: slightly low for shallower
  ones), ``1 <= M / (Q d) <= 3``; the favourable effect of column axial compression is neglected.
  ``Q_c`` is kept below 0.9 ``Q_su`` so that the shear spring stays trilinear.
* Ultimate shear (Arakawa's formula, AIJ/BCJ SI form; mean coefficient 0.068, 0.053 is the lower
  bound used in design -- configurable): ``Q_su = {0.068 p_t^0.23 (F_c + 18) / (M / (Q d) + 0.12)
  + 0.85 sqrt(p_w sigma_wy) + 0.1 s_0} b j`` with ``p_t`` in %, ``1 <= M / (Q d) <= 3``,
  ``p_w <= 1.2 %``, ``s_0 <= 8`` N/mm^2, ``j = 7 d / 8``.
* Short-term allowable shear (AIJ 2010): ``Q_A = b j (alpha f_s + 0.5 f_wt (p_w - 0.002))``,
  ``f_s = 1.5 min(F_c / 30, 0.49 + F_c / 100)``, ``alpha = 4 / (M / (Q d) + 1)`` in [1, 2],
  ``f_wt = sigma_wy``. Short-term allowable bending: beams ``a_t f_t j`` with ``f_t = sigma_y``
  (nominal); columns the yield formula above with nominal ``sigma_y`` (an approximation of AIJ's
  allowable-stress interaction for columns).
* Minimum reinforcement (AIJ 2010): beams ``p_t >= 0.4 %``; columns ``p_g >= 0.8 %`` (tension side
  taken as ``p_g / 3``); shear ``p_w >= 0.2 %``. Maxima (ours): ``p_t <= 2.5 %``, ``p_w <= 1.2 %``.

OCM springs (Giberson 1967)
---------------------------
Each member is an elastic element (``EI``, ``EA``, ``GA / kappa``) of flexible length ``L_f`` with a
rotational spring at each end, between rigid joint zones ``r_a, r_b`` (beams ``D_c / 2 - D_b / 4``,
columns ``D_b / 2 - D_c / 4`` at floors, 0 at the base: the member face less a quarter of the depth
of the member framing in, the usual Japanese modelling of beam-column joints). Under antisymmetric
bending (contraflexure at mid-length) the member end stiffness is ``6 EI / L_f``; the springs are
rigid up to ``M_c`` (the elastic element carries the initial stiffness) and reach ``M_y`` at the
spring rotation ``theta_y = M_y L_f / (6 EI) (1 / alpha_y - 1)`` so that the member's secant at
yield is ``alpha_y`` times its elastic stiffness; beyond yield the spring stiffness is
``post_yield_ratio x 6 EI / L_f``. Shear springs: elastic ``GA / (kappa L_f)``,
cracking at ``Q_c``, ultimate ``Q_su`` at shear strain ``gamma_u`` (default 0.004). Columns also have
an axial spring ``EA / L``. The solver condenses these members to storey springs
(:mod:`solvers.ocm.condense`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from solvers.ocm.frame import solve_frame

G = 9.80665
MPA = 1.0e6


@dataclass
class DesignConfig:
    """Design and material parameters (SI). Every field is a config key of ``seismic.model``."""

    floor_weight: float = 12.0e3        # N/m^2
    span: float = 6.0                   # m, target column spacing
    concrete_strength: float = 24.0e6   # Pa, F_c
    concrete_unit_weight: float = 24.0e3  # N/m^3, for E_c
    steel_yield: float = 345.0e6        # Pa, main bars (SD345), nominal
    stirrup_yield: float = 295.0e6      # Pa, hoops and stirrups (SD295), nominal
    steel_strength_factor: float = 1.1  # expected / nominal yield strength for ultimate strengths
    steel_modulus: float = 2.05e11      # Pa
    poisson: float = 0.2
    C0: float = 0.2
    Z: float = 1.0
    Tc: float = 0.6                     # s, soil class II
    drift_limit: float = 1.0 / 200.0
    column_min: float = 0.55            # m
    beam_depth_min: float = 0.55        # m
    beam_width_min: float = 0.35        # m
    beam_depth_span: float = 0.11
    size_step: float = 0.05             # m
    max_size: float = 2.0               # m, largest column before the design is declared failed
    axial_ratio_max: float = 1.0 / 3.0  # long-term N / (b D F_c)
    cover: float = 0.06                 # m, concrete face to the centroid of the tension bars
    slab_factor_interior: float = 2.0
    slab_factor_edge: float = 1.5
    pt_min_beam: float = 0.004
    pg_min_column: float = 0.008
    pt_max: float = 0.025
    pw_min: float = 0.002
    pw_max: float = 0.012
    shear_margin: float = 1.1
    shear_design_factor: float = 1.5    # Q_D = Q_L + n Q_E
    arakawa_coefficient: float = 0.068
    kappa: float = 1.2                  # shear shape factor (stiffness)
    post_yield_ratio: float = 0.01      # flexural post-yield / elastic stiffness
    shear_ultimate_strain: float = 0.004  # rad, shear strain at Q_su
    shear_post_ratio: float = 0.001     # shear spring stiffness after Q_su / elastic
    unloading_exponent: float = 0.4     # Takeda gamma
    column_beam_strength_ratio: float = 1.0  # sum M_y,col / sum M_y,beam at joints (SCWB)
    Ds: float = 0.30                    # structural characteristic factor (RC frame, rank FA)
    ultimate_C0: float = 1.0            # standard shear coefficient of the ultimate check

    @classmethod
    def from_dict(cls, d: dict | None) -> "DesignConfig":
        d = dict(d or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown design parameters {unknown}; allowed: {sorted(names)}")
        return cls(**d)

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def Ec(self) -> float:
        fc = self.concrete_strength / MPA
        g = self.concrete_unit_weight / 1e3
        return 3.35e4 * (g / 24.0) ** 2 * (fc / 60.0) ** (1.0 / 3.0) * MPA


# ----------------------------------------------------------------------------------- seismic loads
def rt_factor(T, Tc):
    if T < Tc:
        return 1.0
    if T < 2 * Tc:
        return 1.0 - 0.2 * (T / Tc - 1.0) ** 2
    return 1.6 * Tc / T


def ai_distribution(weights_above, T):
    """``A_i`` for storeys 1..n given the weight above each storey (incl. its floor)."""
    w = np.asarray(weights_above, float)
    alpha = w / w[0]
    return 1.0 + (1.0 / np.sqrt(alpha) - alpha) * 2.0 * T / (1.0 + 3.0 * T)


def design_storey_shears(floor_weights, height, cfg: DesignConfig):
    """(T, Rt, Ai, W_i, Q_i) of the primary design (module docstring)."""
    fw = np.asarray(floor_weights, float)
    W = np.cumsum(fw[::-1])[::-1]
    T = 0.02 * height
    Rt = rt_factor(T, cfg.Tc)
    Ai = ai_distribution(W, T)
    Q = cfg.Z * Rt * Ai * cfg.C0 * W
    return T, Rt, Ai, W, Q


# ------------------------------------------------------------------------------ member formulas
def cracking_moment(b, D, N, fc):
    """M_c (N m) for a column with axial force N (N, compression > 0); N = 0 for beams."""
    Z = b * D * D / 6.0
    return 0.56 * math.sqrt(fc / MPA) * MPA * Z + N * D / 6.0


def beam_yield_moment(at, sy, d):
    return 0.9 * at * sy * d


def column_yield_moment(at, b, D, N, sy, fc):
    """Column yield moment (N m); works on scalars and numpy arrays alike."""
    ag = 3.0 * at
    Nb = 0.4 * b * D * fc
    Nmax = b * D * fc + ag * sy
    high = (0.8 * at * sy * D + 0.12 * b * D * D * fc) * np.maximum(Nmax - N, 0.0) / (Nmax - Nb)
    mid = 0.8 * at * sy * D + 0.5 * N * D * (1.0 - N / (b * D * fc))
    low = np.maximum(0.8 * at * sy * D + 0.4 * N * D, 0.0)
    out = np.where(N > Nb, high, np.where(N >= 0, mid, low))
    return float(out) if np.ndim(out) == 0 else out


def column_at_for_moment(M, b, D, N, sy, fc):
    """Tension steel area for the column yield formula to reach M (inverse of the formula)."""
    Nb = 0.4 * b * D * fc
    if 0 <= N <= Nb:
        return max(M - 0.5 * N * D * (1.0 - N / (b * D * fc)), 0.0) / (0.8 * sy * D)
    lo, hi = 0.0, 0.2 * b * D
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if column_yield_moment(mid, b, D, N, sy, fc) < M:
            lo = mid
        else:
            hi = mid
    return hi


def sugano_alpha_y(n_ratio, pt, a_over_D, eta0, d_over_D):
    aD = np.clip(a_over_D, 2.0, 5.0)
    return (0.043 + 1.64 * n_ratio * pt + 0.043 * aD + 0.33 * np.maximum(eta0, 0.0)) * d_over_D ** 2


def shear_cracking(b, d, fc, M_Qd, kc=0.72, coef=0.085):
    j = 7.0 / 8.0 * d
    r = np.clip(M_Qd, 1.0, 3.0)
    return coef * kc * (fc / MPA + 49.0) / (r + 1.7) * MPA * b * j


def arakawa_shear(b, d, pt, pw, fc, swy, M_Qd, N=0.0, D=None, coef=0.068):
    j = 7.0 / 8.0 * d
    r = min(max(M_Qd, 1.0), 3.0) if np.ndim(M_Qd) == 0 else np.clip(M_Qd, 1.0, 3.0)
    s0 = 0.0 if D is None else np.minimum(np.maximum(N / (b * D), 0.0) / MPA, 8.0)
    fcn = fc / MPA
    q = (coef * (100.0 * pt) ** 0.23 * (fcn + 18.0) / (r + 0.12)
         + 0.85 * np.sqrt(np.minimum(pw, 0.012) * swy / MPA) + 0.1 * s0)
    return q * MPA * b * j


def allowable_shear(b, d, pw, fc, swy, M_Qd):
    j = 7.0 / 8.0 * d
    fcn = fc / MPA
    fs = 1.5 * min(fcn / 30.0, 0.49 + fcn / 100.0)
    alpha = min(max(4.0 / (M_Qd + 1.0), 1.0), 2.0)
    return b * j * (alpha * fs + 0.5 * swy / MPA * (min(pw, 0.012) - 0.002)) * MPA


def _pw_for(target, fn, cfg):
    """Smallest p_w in [pw_min, pw_max] with fn(p_w) >= target, or None."""
    if fn(cfg.pw_min) >= target:
        return cfg.pw_min
    if fn(cfg.pw_max) < target:
        return None
    lo, hi = cfg.pw_min, cfg.pw_max
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if fn(mid) >= target:
            hi = mid
        else:
            lo = mid
    return hi


def _ceil_step(x, step):
    return step * math.ceil(x / step - 1e-9)


# ------------------------------------------------------------------------------- capacity design
def stiffness_factor_Fs(drift):
    """``F_s`` per storey from the design drift angles (n,) of one direction.

    MLIT Notification No. 1792 (1980): storey stiffness ``r_s = 1 / drift angle`` under the design
    loads, ratio ``R_s = r_s / mean(r_s)``; ``F_s = 1`` for ``R_s >= 0.6``, else ``2 - R_s / 0.6``.
    """
    rs = 1.0 / np.maximum(np.asarray(drift, float), 1e-30)
    Rs = rs / rs.mean()
    return np.where(Rs >= 0.6, 1.0, 2.0 - Rs / 0.6)


def joint_column_beam_ratios(at_col, at_beam, Ncol, Dc, bb, d_b, sy, fc):
    """Column-to-beam flexural strength ratio at every joint below the roof: (n-1, 2, mx, my).

    At the joint of floor ``f`` (between storeys ``f-1`` and ``f``, 0-based) in direction ``d``:
    ``(M_y,col below + M_y,col above) / sum M_y,beam`` of the beams of that direction framing into
    it (one at an edge line, two inside), expected strengths, long-term axial forces, slab bars
    not counted. The roof joints are exempt (a top-storey column hinge is no storey mechanism).
    """
    n, mx, my = Ncol.shape
    out = np.full((max(n - 1, 0), 2, mx, my), np.inf)
    for f in range(1, n):
        out[f - 1] = _joint_ratios_at_floor(f, at_col[f - 1], at_col[f], at_beam, Ncol, Dc, d_b,
                                            sy, fc)
    return out


def _joint_ratios_at_floor(f, at_below, at_above, at_beam, Ncol, Dc, d_b, sy, fc):
    """(2, mx, my) column-to-beam strength ratios at the joints of floor ``f`` (see above)."""
    _, mx, my = Ncol.shape
    nbx = (np.arange(mx) > 0).astype(float) + (np.arange(mx) < mx - 1)
    nby = (np.arange(my) > 0).astype(float) + (np.arange(my) < my - 1)
    col = (column_yield_moment(at_below, Dc, Dc, Ncol[f - 1], sy, fc)
           + column_yield_moment(at_above, Dc, Dc, Ncol[f], sy, fc))
    out = np.empty((2, mx, my))
    for d, nb in ((0, nbx[:, None]), (1, nby[None, :])):
        beam = nb * beam_yield_moment(at_beam[f - 1, d], sy, d_b)
        out[d] = np.where(beam > 0, col / np.where(beam > 0, beam, 1.0), np.inf)
    return out


def ultimate_storey_shears(at_col, at_beam, Ncol, res, Dc, d_b, h, rz, sy, fc):
    """Ultimate lateral capacity ``Q_u`` (n, 2) of every storey by the nodal moment distribution
    (:func:`solvers.ocm.condense.nodal_distribution`, the code's 節点振り分け法) on the lumped
    planar frames of the design analysis ``res``; flexural mechanism (the shear design that
    follows makes every member's ultimate shear exceed its flexural-yield shear)."""
    from solvers.ocm.condense import nodal_distribution

    n, mx, my = Ncol.shape
    lf = np.full(n, h - 2 * rz)
    lf[0] = h - rz
    qu = np.zeros((n, 2))
    for d in range(2):
        r, _, par, _ = res[d]
        m = mx if d == 0 else my
        col_my = np.zeros((n, m))
        for i in range(n):
            N = Ncol[i] if d == 0 else Ncol[i].T  # (m lines, par columns per line)
            col_my[i] = column_yield_moment(at_col[i], Dc, Dc, N, sy, fc).sum(axis=1)
        beam_my = np.repeat((par * beam_yield_moment(at_beam[:, d], sy, d_b))[:, None], m - 1, 1)
        qu[:, d] = nodal_distribution(r.col_m[..., 0], col_my, beam_my, np.full((n, m), np.inf),
                                      np.repeat(lf[:, None], m, 1))
    return qu


def capacity_design(at_col, at_beam, Ncol, xs, ys, Dc, bb, d_b, h, rz, rz_b, Q, drift, res, cfg,
                    max_rounds=40):
    """Raise the bars (``at_col`` (n,), ``at_beam`` (n, 2), in place) until both checks pass:

    1. **Strong column / weak beam**: at every joint below the roof the column-to-beam strength
       ratio (:func:`joint_column_beam_ratios`) is at least ``column_beam_strength_ratio``
       (default 1.0: a beam-sway mechanism, AIJ 1990 "Design Guidelines for Earthquake Resistant
       RC Buildings Based on Ultimate Strength Concept"; ACI 318-19 18.7.3.2 asks 6/5). The
       columns above and below a failing joint get the same extra steel, found by bisection.
    2. **Ultimate lateral capacity** (secondary design, Building Standard Law Enforcement Order
       Art. 82-3, MLIT Notifications No. 1792 (1980) and 594 (2007)): ``Q_u >= Q_un = D_s F_es
       Q_ud`` in every storey and direction, with ``Q_ud = Z R_t A_i C_0' W_i`` at
       ``C_0' = ultimate_C0`` (1.0), ``D_s`` (default 0.30: a moment frame of rank FA members,
       which the shear margin of the design provides), ``F_es = F_e F_s`` with ``F_e = 1`` (a
       doubly symmetric plan has no eccentricity) and ``F_s`` from :func:`stiffness_factor_Fs`.
       A storey short of capacity gets its columns' and its floor beams' bars scaled by
       ``Q_un / Q_u`` (and then the columns again checked by rule 1).

    Returns dict(column_beam_ratio, Qu_ratio (min Q_u / Q_un), Fs (max), Qu, Qun) or None when
    the rounds run out (the caller then enlarges the sections).
    """
    sy = cfg.steel_yield * cfg.steel_strength_factor
    fc = cfg.concrete_strength
    n = at_col.size
    Qud = np.asarray(Q, float) / cfg.C0 * cfg.ultimate_C0
    Fs = np.stack([stiffness_factor_Fs(drift[:, d]) for d in range(2)], axis=1)
    Qun = cfg.Ds * Fs * Qud[:, None]
    need = cfg.column_beam_strength_ratio
    for _ in range(max_rounds):
        for f in range(1, n):  # extra column steel only ever raises the ratio at other joints
            def worst(extra, f=f):
                return _joint_ratios_at_floor(f, at_col[f - 1] + extra, at_col[f] + extra, at_beam,
                                              Ncol, Dc, d_b, sy, fc).min()
            if worst(0.0) >= need:
                continue
            lo, hi = 0.0, 1e-3 * Dc * Dc
            while worst(hi) < need:
                hi *= 2.0
                if hi > 0.2 * Dc * Dc:
                    return None
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if worst(mid) < need else (lo, mid)
            at_col[f - 1] += hi
            at_col[f] += hi
        qu = ultimate_storey_shears(at_col, at_beam, Ncol, res, Dc, d_b, h, rz, sy, fc)
        short = qu < Qun * (1.0 - 1e-9)
        if not short.any():
            jr = joint_column_beam_ratios(at_col, at_beam, Ncol, Dc, bb, d_b, sy, fc)
            return dict(column_beam_ratio=float(jr.min()) if jr.size else float("inf"),
                        Qu_ratio=float((qu / Qun).min()), Fs=float(Fs.max()), Qu=qu, Qun=Qun)
        for i in range(n):
            if short[i].any():
                f = 1.02 * float((Qun[i] / qu[i]).max())
                at_col[i] *= f
                for d in range(2):
                    if short[i, d]:
                        at_beam[i, d] *= f
    return None


# ---------------------------------------------------------------------------------- the skeleton
@dataclass
class Skeleton:
    """Member-level OCM model of one building (arrays in building axes; see :mod:`model_file`)."""

    bid: int
    angle: float          # rad, building x axis from east (ccw)
    centroid: tuple       # (x, y) of the footprint rectangle in the CRS, m
    lx: float
    ly: float
    area: float           # m^2 footprint
    height: float         # m
    n: int                # storeys
    xs: np.ndarray        # (mx,) grid line coordinates along x, from the rectangle centre, m
    ys: np.ndarray        # (my,)
    storey: dict          # per storey arrays (n,): h, mass, weight_above, Ai, Q, drift_x, drift_y
    members: dict         # per member arrays
    design: dict          # scalars: T_code, Rt, C0, Dc, Db, bb, ok, max ratios, iterations


def member_table(xs, ys, n, h):
    """Index arrays of all nodes and members of the grid: nodes (level, ix, iy); members kind
    0 = column (bottom node level i-1, top level i), 1 = beam along x, 2 = beam along y."""
    mx, my = len(xs), len(ys)
    lv, ix, iy = np.meshgrid(np.arange(n + 1), np.arange(mx), np.arange(my), indexing="ij")
    node = lambda l, i, j: (l * mx + i) * my + j  # noqa: E731
    kinds, na, nb, lev, lix, liy = [], [], [], [], [], []
    for lvl in range(1, n + 1):
        for i in range(mx):
            for j in range(my):
                kinds.append(0); na.append(node(lvl - 1, i, j)); nb.append(node(lvl, i, j))
                lev.append(lvl); lix.append(i); liy.append(j)
        for i in range(mx - 1):
            for j in range(my):
                kinds.append(1); na.append(node(lvl, i, j)); nb.append(node(lvl, i + 1, j))
                lev.append(lvl); lix.append(i); liy.append(j)
        for i in range(mx):
            for j in range(my - 1):
                kinds.append(2); na.append(node(lvl, i, j)); nb.append(node(lvl, i, j + 1))
                lev.append(lvl); lix.append(i); liy.append(j)
    nodes = dict(level=lv.ravel(), ix=ix.ravel(), iy=iy.ravel(),
                 x=np.asarray(xs)[ix.ravel()], y=np.asarray(ys)[iy.ravel()], z=lv.ravel() * h)
    mem = dict(kind=np.array(kinds, np.int8), node_a=np.array(na, np.int32),
               node_b=np.array(nb, np.int32), level=np.array(lev, np.int16),
               ix=np.array(lix, np.int16), iy=np.array(liy, np.int16))
    return nodes, mem


def _tributary(coords):
    """Tributary length of each grid line (half spans on both sides)."""
    c = np.asarray(coords, float)
    t = np.zeros_like(c)
    t[:-1] += 0.5 * np.diff(c)
    t[1:] += 0.5 * np.diff(c)
    return t


class DesignError(ValueError):
    pass


def design_building(bid, lx, ly, area, height, storeys, cfg: DesignConfig, angle=0.0,
                    centroid=(0.0, 0.0), source="<building>") -> Skeleton:
    """Generate and design the skeleton of one building (module docstring)."""
    where = f"{source}, building bid={bid}"
    if not (height > 0 and math.isfinite(height)):
        raise ValueError(f"{where}: height {height} m is not > 0 -- fix: give the building a "
                         "positive height (or let arrow (i) estimate it)")
    if int(storeys) < 1:
        raise ValueError(f"{where}: storeys = {storeys} -- fix: every building needs >= 1 storey")
    if not (lx > 0 and ly > 0 and area > 0):
        raise ValueError(f"{where}: degenerate footprint ({lx:.3g} x {ly:.3g} m, area {area} m^2)"
                         " -- fix: clean the footprint geometry")
    n = int(storeys)
    h = height / n
    if lx < ly:
        lx, ly = ly, lx
    nxs = max(1, int(round(lx / cfg.span)))
    nys = max(1, int(round(ly / cfg.span)))
    xs = np.linspace(-lx / 2, lx / 2, nxs + 1)
    ys = np.linspace(-ly / 2, ly / 2, nys + 1)
    mx, my = xs.size, ys.size
    rho = min(area / (lx * ly), 1.0)
    w = cfg.floor_weight
    floor_w = np.full(n, w * area)
    T, Rt, Ai, Wabove, Q = design_storey_shears(floor_w, height, cfg)
    lat = np.append(Q[:-1] - Q[1:], Q[-1])  # floor forces
    tx, ty = _tributary(xs), _tributary(ys)
    trib = rho * np.outer(tx, ty)  # (mx, my) m^2 per column
    floors_above = n - np.arange(n)  # storey i (0-based) carries n - i floors
    Ncol = w * trib[None] * floors_above[:, None, None]  # (n, mx, my) N
    fc, E = cfg.concrete_strength, cfg.Ec
    Gm = E / (2 * (1 + cfg.poisson))
    sy_nom, sy = cfg.steel_yield, cfg.steel_yield * cfg.steel_strength_factor
    swy = cfg.stirrup_yield
    span_max = max(np.diff(xs).max(), np.diff(ys).max())
    Dc = _ceil_step(max(cfg.column_min, math.sqrt(Ncol.max() / (cfg.axial_ratio_max * fc))),
                    cfg.size_step)
    Db = _ceil_step(max(cfg.beam_depth_min, cfg.beam_depth_span * span_max), cfg.size_step)
    # slab factor per parallel frame line (edge lines 1.5, interior 2.0)
    phi_y = np.where((np.arange(my) == 0) | (np.arange(my) == my - 1), cfg.slab_factor_edge,
                     cfg.slab_factor_interior)  # x-beams on line iy
    phi_x = np.where((np.arange(mx) == 0) | (np.arange(mx) == mx - 1), cfg.slab_factor_edge,
                     cfg.slab_factor_interior)  # y-beams on line ix
    if my == 1:
        phi_y[:] = cfg.slab_factor_edge
    zs = np.arange(n + 1) * h
    iterations = 0
    while True:
        iterations += 1
        if Dc > cfg.max_size + 1e-9:
            raise DesignError(f"{where}: no section up to {cfg.max_size} m satisfies the design "
                              f"check ({n} storeys, {lx:.1f} x {ly:.1f} m footprint, H = {height}"
                              " m) -- fix: check the building's height/storeys, or raise "
                              "seismic.model.max_size")
        bb = min(max(cfg.beam_width_min, _ceil_step(0.5 * Db, cfg.size_step)), Dc)
        d_b, d_c = Db - cfg.cover, Dc - cfg.cover
        Ic, Ac = Dc ** 4 / 12.0, Dc * Dc
        Ib, Ab = bb * Db ** 3 / 12.0, bb * Db
        # rigid joint zones: member face less a quarter of the depth of the member framing in
        rz_b = max(0.0, Dc / 2 - Db / 4)            # beams, both ends
        rz = max(0.0, Db / 2 - Dc / 4)              # columns, at floors (not at the base)
        rz_cb = np.full((n, 1), rz) * 1.0
        rz_cb[0] = 0.0
        rz_ct = np.full((n, 1), rz)
        res = {}
        ok = True
        drift = np.zeros((n, 2))
        for dirn, (lines, par, phi, tperp) in enumerate(((xs, my, phi_y, ty), (ys, mx, phi_x, tx))):
            m = lines.size
            col = dict(EI=np.full((n, m), par * E * Ic), EA=np.full((n, m), par * E * Ac),
                       GAs=np.full((n, m), par * Gm * Ac / cfg.kappa),
                       ra=np.broadcast_to(rz_cb, (n, m)).copy(),
                       rb=np.broadcast_to(rz_ct, (n, m)).copy())
            beam_q = 0.5 * rho * w * tperp  # per parallel line, N/m
            beam = dict(EI=np.full((n, m - 1), E * Ib * phi.sum()),
                        GAs=np.full((n, m - 1), par * Gm * Ab / cfg.kappa),
                        ra=np.full((n, m - 1), rz_b), rb=np.full((n, m - 1), rz_b),
                        q=np.stack([np.zeros((n, m - 1)),
                                    np.full((n, m - 1), beam_q.sum())], axis=-1))
            r = solve_frame(lines, zs, col, beam, np.stack([lat, np.zeros(n)], axis=1))
            du = np.diff(np.concatenate([[0.0], r.u[:, 0]]))
            drift[:, dirn] = np.abs(du) / h
            res[dirn] = (r, phi, par, beam_q)
        if drift.max() > cfg.drift_limit:
            Dc += cfg.size_step
            Db += cfg.size_step
            continue
        # ---- reinforcement (a): bending, from the design moments
        at_beam = np.zeros((n, 2))
        pw_beam = np.zeros((n, 2))
        pw_col = np.zeros(n)
        ratio = dict(beam_moment=0.0, beam_shear=0.0, column_moment=0.0, column_shear=0.0)
        MEc = np.zeros((n, mx, my))  # column seismic moment demand per actual column (max of dirs)
        QEc = np.zeros((n, mx, my))
        beam_demand = {}
        for dirn in range(2):
            r, phi, par, beam_q = res[dirn]
            lines = xs if dirn == 0 else ys
            spans = np.diff(lines)
            share = phi.max() / phi.sum()  # the stiffest parallel beam takes this share
            ME = np.abs(r.beam_m[..., 0]) * share          # (n, m-1, 2) seismic
            MG = np.abs(r.beam_m[..., 1]) * beam_q.max() / beam_q.sum()  # gravity share
            Md = (ME + MG).max(axis=(1, 2))                 # per floor
            jb = 7.0 / 8.0 * d_b
            at_beam[:, dirn] = np.maximum(Md / (sy_nom * jb), cfg.pt_min_beam * bb * d_b)
            # the grid is uniform, so the largest seismic shear of a floor governs its beams
            L0 = float(spans.min() - Dc)        # clear span (shear span ratio)
            Lf = float(spans.min() - 2 * rz_b)  # flexible length (moments at its ends)
            QE = ((np.abs(r.beam_m[..., 0, 0] + r.beam_m[..., 1, 0]) / Lf) * share).max(axis=1)
            QL = beam_q.max() * spans.max() / 2.0
            beam_demand[dirn] = (Md, jb, QE, QL, (L0 / 2.0) / d_b, Lf)
            # column seismic moments, per actual column (the lumped line has `par` columns)
            cm = np.abs(r.col_m[..., 0]).max(axis=2) / par   # (n, m)
            cv = np.abs(r.col_v[..., 0]) / par
            if dirn == 0:
                MEc = np.maximum(MEc, cm[:, :, None])
                QEc = np.maximum(QEc, cv[:, :, None])
            else:
                MEc = np.maximum(MEc, cm[:, None, :])
                QEc = np.maximum(QEc, cv[:, None, :])
        at_col = np.zeros(n)
        groups = []
        for i in range(n):
            # columns of a storey differ only by their axial force (tributary area): one group each
            Ns, inv = np.unique(np.round(Ncol[i].ravel(), 3), return_inverse=True)
            ME_g = np.zeros(Ns.size)
            QE_g = np.zeros(Ns.size)
            np.maximum.at(ME_g, inv, MEc[i].ravel())
            np.maximum.at(QE_g, inv, QEc[i].ravel())
            groups.append((Ns, ME_g, QE_g))
            need = max(column_at_for_moment(ME_g[g], Dc, Dc, Ns[g], sy_nom, fc)
                       for g in range(Ns.size))
            at_col[i] = max(need, cfg.pg_min_column / 3.0 * Dc * Dc)
        # ---- reinforcement (b): capacity design -- strong columns, ultimate lateral capacity
        cap = capacity_design(at_col, at_beam, Ncol, xs, ys, Dc, bb, d_b, h, rz, rz_b,
                              Q, drift, res, cfg)
        if cap is None or max(at_beam.max() / (bb * d_b), at_col.max() / (Dc * d_c)) > cfg.pt_max:
            Dc += cfg.size_step
            Db += cfg.size_step
            continue
        # ---- reinforcement (c): shear, from the final bars -- primary (allowable) and ductility
        # (ultimate >= margin x the shear at flexural yielding of both ends)
        for dirn in range(2):
            Md, jb, QE, QL, MQd, Lf = beam_demand[dirn]
            for i in range(n):
                My = beam_yield_moment(at_beam[i, dirn], sy, d_b)
                pt = at_beam[i, dirn] / (bb * d_b)
                p1 = _pw_for(QL + cfg.shear_design_factor * QE[i],
                             lambda p: allowable_shear(bb, d_b, p, fc, swy, MQd), cfg)
                p2 = _pw_for(cfg.shear_margin * (QL + 2.0 * My / Lf),
                             lambda p: arakawa_shear(bb, d_b, pt, p, fc, swy, MQd,
                                                     coef=cfg.arakawa_coefficient), cfg)
                if p1 is None or p2 is None:
                    ok = False
                    break
                pw_beam[i, dirn] = max(cfg.pw_min, p1, p2)
                ratio["beam_moment"] = max(ratio["beam_moment"],
                                           Md[i] / (at_beam[i, dirn] * sy_nom * jb))
        h0 = h - Db                 # clear height (shear span ratio)
        hf = h - 2 * rz             # flexible length above the first storey (moments at its ends)
        MQd_c = (h0 / 2.0) / d_c
        for i in range(n if ok else 0):
            Ns, ME_g, QE_g = groups[i]
            pt = at_col[i] / (Dc * d_c)
            pw_i = cfg.pw_min
            for g in range(Ns.size):
                N = Ns[g]
                My = column_yield_moment(at_col[i], Dc, Dc, N, sy, fc)
                p1 = _pw_for(cfg.shear_design_factor * QE_g[g],
                             lambda p: allowable_shear(Dc, d_c, p, fc, swy, MQd_c), cfg)
                p2 = _pw_for(cfg.shear_margin * 2.0 * My / (hf if i > 0 else h - rz),
                             lambda p: arakawa_shear(Dc, d_c, pt, p, fc, swy, MQd_c, N, Dc,
                                                     cfg.arakawa_coefficient), cfg)
                if p1 is None or p2 is None:
                    ok = False
                    break
                pw_i = max(pw_i, p1, p2)
                Ma = column_yield_moment(at_col[i], Dc, Dc, N, sy_nom, fc)
                ratio["column_moment"] = max(ratio["column_moment"], ME_g[g] / Ma)
            if not ok:
                break
            pw_col[i] = pw_i
        if not ok:
            Dc += cfg.size_step
            Db += cfg.size_step
            continue
        break
    nodes, mem = member_table(xs, ys, n, h)
    props = _member_properties(mem, n, xs, ys, h, Dc, Db, bb, at_col, pw_col, at_beam, pw_beam,
                               Ncol, phi_x, phi_y, cfg)
    mem.update(props)
    mass = floor_w / G
    storey = dict(h=np.full(n, h), mass=mass, weight_above=Wabove, Ai=Ai, Q=Q,
                  drift_x=drift[:, 0], drift_y=drift[:, 1])
    design = dict(T_code=T, Rt=Rt, C0=cfg.C0, Z=cfg.Z, Dc=Dc, Db=Db, bb=bb,
                  drift_ratio=float(drift.max() / cfg.drift_limit),
                  beam_moment_ratio=ratio["beam_moment"], column_moment_ratio=ratio["column_moment"],
                  column_beam_ratio=cap["column_beam_ratio"], Qu_ratio=cap["Qu_ratio"],
                  Fs=cap["Fs"], Ds=cfg.Ds, iterations=iterations, ok=True, nx_spans=nxs, ny_spans=nys, rho=rho)
    sk = Skeleton(int(bid), float(angle), tuple(map(float, centroid)), float(lx), float(ly),
                  float(area), float(height), n, xs, ys, storey, mem, design)
    sk.nodes = nodes
    return sk


def _member_properties(mem, n, xs, ys, h, Dc, Db, bb, at_col, pw_col, at_beam, pw_beam, Ncol,
                       phi_x, phi_y, cfg):
    """Section, strength and spring properties of every member (module docstring), vectorised."""
    fc, E = cfg.concrete_strength, cfg.Ec
    Gm = E / (2 * (1 + cfg.poisson))
    sy, swy = cfg.steel_yield * cfg.steel_strength_factor, cfg.stirrup_yield
    nratio = cfg.steel_modulus / E
    rz_b = max(0.0, Dc / 2 - Db / 4)
    rz_c = max(0.0, Db / 2 - Dc / 4)
    kind = mem["kind"].astype(int)
    lvl = mem["level"].astype(int)
    s = lvl - 1
    i = mem["ix"].astype(int)
    j = mem["iy"].astype(int)
    col = kind == 0
    bx, by = kind == 1, kind == 2
    xs, ys = np.asarray(xs), np.asarray(ys)
    b = np.where(col, Dc, bb)
    D = np.where(col, Dc, Db)
    L = np.where(col, h, 0.0)
    L[bx] = xs[i[bx] + 1] - xs[i[bx]]
    L[by] = ys[j[by] + 1] - ys[j[by]]
    N = np.where(col, Ncol[s, np.minimum(i, xs.size - 1), np.minimum(j, ys.size - 1)], 0.0)
    at = np.where(col, at_col[s], 0.0)
    pw = np.where(col, pw_col[s], 0.0)
    at[bx], pw[bx] = at_beam[s[bx], 0], pw_beam[s[bx], 0]
    at[by], pw[by] = at_beam[s[by], 1], pw_beam[s[by], 1]
    phi = np.ones(kind.size)
    phi[bx] = phi_y[j[bx]]
    phi[by] = phi_x[i[by]]
    L0 = np.where(col, h - Db, L - Dc)  # clear length: shear span 2a
    ra = np.where(col, np.where(lvl == 1, 0.0, rz_c), rz_b)
    rb = np.where(col, rz_c, rz_b)
    d = D - cfg.cover
    I = phi * b * D ** 3 / 12.0
    A = b * D
    pt = at / (b * d)
    aD = (L0 / 2.0) / D
    MQd = (L0 / 2.0) / d
    Mc = cracking_moment(b, D, N, fc)
    My = np.where(col, column_yield_moment(at, b, D, N, sy, fc), beam_yield_moment(at, sy, d))
    eta = np.where(col, N / (b * D * fc), 0.0)
    Qsu = arakawa_shear(b, d, pt, pw, fc, swy, MQd, np.where(col, N, 0.0), D,
                        cfg.arakawa_coefficient)
    ay = sugano_alpha_y(nratio, pt, aD, eta, d / D)
    Mc = np.where(Mc >= My, 0.9 * My, Mc)  # very light reinforcement: keep a trilinear
    Qc = np.minimum(shear_cracking(b, d, fc, MQd), 0.9 * Qsu)
    Lf = L - ra - rb  # flexible length: the elastic element between the springs
    return dict(b=b, D=D, L=L, ra=ra, rb=rb, E=np.full(kind.size, E), G=np.full(kind.size, Gm),
                I=I, A=A, N=N, at=at, pt=pt, pw=pw, Mc=Mc, My=My, alpha_y=ay,
                theta_y=My * Lf / (6 * E * I) * (1.0 / ay - 1.0),
                k_post=cfg.post_yield_ratio * 6 * E * I / Lf, Qc=Qc, Qsu=Qsu,
                ks=Gm * A / (cfg.kappa * Lf), gamma_u=np.full(kind.size, cfg.shear_ultimate_strain),
                ka=np.where(col, E * A / L, 0.0), a_over_D=aD)


def check_design(sk: Skeleton, cfg: DesignConfig) -> dict:
    """Re-check a skeleton against the design rules from its *stored* member properties.

    Independent of the sizing loop: the design loads are recomputed from the stored floor masses
    and height, the frames are rebuilt from the members (:func:`solvers.ocm.condense.lumped_frame`,
    with the columns' shear deformation), and every member's demand is compared with the capacity
    implied by its stored reinforcement. Returns the ratios (<= 1 passes) and ``ok``.
    """
    from solvers.ocm.condense import condense_building, lumped_frame

    n, mem = sk.n, sk.members
    h = float(sk.storey["h"][0])
    floor_w = np.asarray(sk.storey["mass"]) * G
    T, Rt, Ai, W, Q = design_storey_shears(floor_w, sk.height, cfg)
    lat = np.append(Q[:-1] - Q[1:], Q[-1])
    zs = np.arange(n + 1) * h
    fc = cfg.concrete_strength
    rho = sk.area / (sk.lx * sk.ly)
    drift = np.zeros((n, 2))
    beam_ratio = col_ratio = shear_ratio = 0.0
    for d in range(2):
        lines = sk.xs if d == 0 else sk.ys
        perp = sk.ys if d == 0 else sk.xs
        col, beam, cprop, bprop = lumped_frame(mem, n, sk.xs, sk.ys, h, d, "rigid",
                                               column_shear=True)
        qline = 0.5 * rho * cfg.floor_weight * _tributary(perp)
        beam["q"] = np.stack([np.zeros_like(beam["EI"]), np.full_like(beam["EI"], qline.sum())], -1)
        r = solve_frame(lines, zs, col, beam, np.stack([lat, np.zeros(n)], axis=1))
        drift[:, d] = np.abs(np.diff(np.concatenate([[0.0], r.u[:, 0]]))) / h
        kind = 1 + d  # the member kind of the beams along direction d
        key = mem["ix"] if d == 0 else mem["iy"]
        pkey = mem["iy"] if d == 0 else mem["ix"]
        for e in np.flatnonzero(mem["kind"] == kind):
            lv, j, p = int(mem["level"][e]) - 1, int(key[e]), int(pkey[e])
            EI = mem["E"][e] * mem["I"][e]
            share_e = EI / bprop["EI"][lv, j]
            share_g = qline[p] / qline.sum()
            MD = np.abs(r.beam_m[lv, j, :, 0]) * share_e + np.abs(r.beam_m[lv, j, :, 1]) * share_g
            dd = mem["D"][e] - cfg.cover
            Ma = mem["at"][e] * cfg.steel_yield * 7.0 / 8.0 * dd
            beam_ratio = max(beam_ratio, MD.max() / Ma)
            Lf = mem["L"][e] - mem["ra"][e] - mem["rb"][e]
            Qmu = qline[p] * mem["L"][e] / 2 + 2 * mem["My"][e] / Lf
            shear_ratio = max(shear_ratio, cfg.shear_margin * Qmu / mem["Qsu"][e])
        count = (sk.ys if d == 0 else sk.xs).size
        for e in np.flatnonzero(mem["kind"] == 0):
            lv, j = int(mem["level"][e]) - 1, int(key[e])
            ME = np.abs(r.col_m[lv, j, :, 0]).max() / count
            Ma = column_yield_moment(mem["at"][e], mem["b"][e], mem["D"][e], mem["N"][e],
                                     cfg.steel_yield, fc)
            col_ratio = max(col_ratio, ME / Ma)
            Lf = mem["L"][e] - mem["ra"][e] - mem["rb"][e]
            shear_ratio = max(shear_ratio, cfg.shear_margin * 2 * mem["My"][e] / Lf / mem["Qsu"][e])
    c = mem["kind"] == 0
    axial = float(np.max(mem["N"][c] / (mem["b"][c] * mem["D"][c] * fc)))
    # strong column / weak beam at every joint below the roof, from the stored yield moments
    mx, my = len(sk.xs), len(sk.ys)
    col_my = np.zeros((n + 1, mx, my))   # sum of column yield moments meeting at each joint
    beam_my = np.zeros((n + 1, 2, mx, my))
    lv, ix, iy, My = (mem["level"].astype(int), mem["ix"].astype(int), mem["iy"].astype(int),
                      mem["My"])
    for lvl_off in (-1, 0):  # a column of storey s reaches the joints of floors s-1 and s
        np.add.at(col_my, (lv[c] + lvl_off, ix[c], iy[c]), My[c])
    for kind, d, di, dj in ((1, 0, 1, 0), (2, 1, 0, 1)):
        e = mem["kind"] == kind
        np.add.at(beam_my, (lv[e], d, ix[e], iy[e]), My[e])
        np.add.at(beam_my, (lv[e], d, ix[e] + di, iy[e] + dj), My[e])
    inner = beam_my[1:n] > 0
    scwb = (col_my[1:n, None] / np.where(inner, beam_my[1:n], 1.0))[inner]
    # ultimate lateral capacity: the condensed storeys' yield shears (nodal distribution on the
    # stored members, each column line capped at its Q_su) against D_s F_es Q_ud
    cond = condense_building(sk, cfg)
    Qud = Q / cfg.C0 * cfg.ultimate_C0
    qu_ratio = min(float(np.min(cond["diagnostics"][d]["Qy"]
                                / (cfg.Ds * stiffness_factor_Fs(drift[:, d]) * Qud)))
                   for d in range(2))
    out = dict(T=T, Q=Q, drift=drift, drift_ratio=float(drift.max() / cfg.drift_limit),
               beam_moment_ratio=beam_ratio, column_moment_ratio=col_ratio,
               shear_ratio=shear_ratio, axial_ratio=axial / cfg.axial_ratio_max,
               column_beam_ratio=float(scwb.min()) if scwb.size else float("inf"),
               Qu_ratio=qu_ratio)
    tol = 1.0 + 1e-6
    out["ok"] = (all(out[k] <= tol for k in ("drift_ratio", "beam_moment_ratio",
                                             "column_moment_ratio", "shear_ratio", "axial_ratio"))
                 and out["column_beam_ratio"] * tol >= cfg.column_beam_strength_ratio
                 and out["Qu_ratio"] * tol >= 1.0)
    return out
