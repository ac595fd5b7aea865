"""The formulas of the weakly compressible SPH method, one small scalar function each.

Every function here is compiled inline (``@njit(inline="always")``) into the loops of the backend
(:mod:`solvers.sph.kernels`, :mod:`solvers.sph.boundaries`), so a term is written once and the CPU
loops (and a GPU backend) compose the same arithmetic. Each function is a pure function of scalars;
the pair functions take the quantities the loop has already formed (distances, reciprocals), so that
composing them costs nothing over a hand-fused loop. DualSPHysics' ``FunSphKernel.h`` (one header of
formulas for its CPU and GPU code) and PySPH's equations (``pysph/sph/wc/basic.py``) are the models.

Conventions: SI units, z up. For a pair of particles a (the target) and b (the source)
``x_ab = x_a - x_b``, ``r = |x_ab|``, ``v_ab = v_a - v_b``, ``q = r / h`` and ``F_ab = W'(r) / r``
(<= 0), so that ``grad_a W_ab = x_ab F_ab``. ``eta^2 = 0.01 h^2`` keeps 1/r^2 terms finite.

Adding a term: write its function here (with its equation and reference), call it from the rate loop
under its scheme option, add its coefficient to :class:`RateConstants` and its option to
:class:`~solvers.sph.params.SPHParams` (the command line and the workflow follow from there).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

FLUID, BOUNDARY = 0, 1
# the particles of open boundaries (solvers.sph.open_boundaries): their state is imposed, they have
# no rates and act on the fluid as boundary neighbours do
INLET, OUTLET = 2, 3
# "fastmath where safe": reassociation, contraction, reciprocal and fast functions, but never the
# no-NaN/no-Inf assumptions, so a NaN produced in a step reaches the checks instead of being
# optimised away.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


# ----------------------------------------------------------------------------------------------
# smoothing function
# ----------------------------------------------------------------------------------------------

def kernel_sigma(h: float, dim: int) -> float:
    """Normalisation of the cubic spline (m^-dim): 10 / (7 pi h^2) in 2D, 1 / (pi h^3) in 3D."""
    if dim == 2:
        return 10.0 / (7.0 * math.pi * h * h)
    return 1.0 / (math.pi * h ** 3)


@njit(inline="always")
def cubic_w(q):
    """Cubic spline of Monaghan & Lattanzio (1985), W(q) / sigma, support q < 2::

        W = sigma (1 - 1.5 q^2 + 0.75 q^3)   (0 <= q < 1),   sigma 0.25 (2 - q)^3   (1 <= q < 2)
    """
    if q < 1.0:
        return 1.0 - 1.5 * q * q + 0.75 * q * q * q
    if q < 2.0:
        t = 2.0 - q
        return 0.25 * t * t * t
    return 0.0


@njit(inline="always")
def cubic_dwdq(q):
    """dW/dq / sigma of the cubic spline: -3 q + 2.25 q^2 (q < 1), -0.75 (2 - q)^2 (1 <= q < 2)."""
    if q < 1.0:
        return -3.0 * q + 2.25 * q * q
    if q < 2.0:
        t = 2.0 - q
        return -0.75 * t * t
    return 0.0


@njit(inline="always")
def cubic_w_dwdq_inside(q):
    """(W, dW/dq) / sigma for a pair known to lie inside the support (0 < q < 2), branch-free."""
    tq = 2.0 - q
    near = q < 1.0
    dw = (-3.0 * q + 2.25 * q * q) if near else (-0.75 * tq * tq)
    w = (1.0 - 1.5 * q * q + 0.75 * q * q * q) if near else (0.25 * tq * tq * tq)
    return w, dw


# ----------------------------------------------------------------------------------------------
# equation of state
# ----------------------------------------------------------------------------------------------

@njit(inline="always")
def tait_pressure(rho, inv_rho0, b_coef, gamma):
    """Tait's equation (Fujita et al. eq. 2.6; Monaghan & Kos 1999): p = B ((rho/rho0)^gamma - 1),
    B = c0^2 rho0 / gamma (Pa); gamma = 7 without a pow."""
    r = rho * inv_rho0
    if gamma == 7.0:
        r2 = r * r
        return b_coef * (r2 * r2 * r2 * r - 1.0)
    return b_coef * (r ** gamma - 1.0)


@njit(inline="always")
def tait_density(p, rho0, b_coef, gamma):
    """The inverse of :func:`tait_pressure`: rho = rho0 (1 + p / B)^(1/gamma) (kg m-3); p is held
    above -B (the density stays positive)."""
    return rho0 * max(1.0 + p / b_coef, 1e-12) ** (1.0 / gamma)


@njit(inline="always")
def tait_pr2(rho, inv_rho0, b_coef, gamma):
    """p / rho^2 (m^2 s^-2 kg^-1 m^3), the form the momentum equation uses."""
    return tait_pressure(rho, inv_rho0, b_coef, gamma) / (rho * rho)


# ----------------------------------------------------------------------------------------------
# pair terms (target a, source b); the loop forms r, r2e = r^2 + eta^2, rsum = rho_a + rho_b
# ----------------------------------------------------------------------------------------------

@njit(inline="always")
def pair_reciprocals(r, r2e, rsum, rho_b):
    """1/r, 1/(r2e rsum), 1/rsum and 1/rho_b from one division (the pair loop's costliest op)."""
    a1 = r * r2e
    a2 = rsum * rho_b
    inv = 1.0 / (a1 * a2)
    return inv * r2e * a2, inv * r * rho_b, inv * a1 * rho_b, inv * a1 * rsum


@njit(inline="always")
def momentum_pressure(m_f, pr2_a, pr2_b, pi_ab):
    """Coefficient of x_ab in dv_a/dt from the symmetric pressure term of eq. 2.3 (Monaghan 1994),
    with the artificial viscosity Pi_ab inside: -m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi_ab) F_ab, where
    ``m_f`` = m_b F_ab."""
    return -m_f * (pr2_a + pr2_b + pi_ab)


@njit(inline="always")
def monaghan_pi(alpha_c0_2h, vdx, inv_r2e_rsum):
    """Artificial viscosity of Monaghan (1992) for approaching pairs (v_ab . x_ab < 0)::

        Pi_ab = -alpha c0 mu_ab / rho_ab,  mu_ab = h v_ab.x_ab / (r^2 + eta^2),  rho_ab = (rho_a + rho_b)/2

    ``alpha_c0_2h`` = 2 alpha c0 h (so Pi_ab = -alpha_c0_2h min(v.x, 0) / (r2e rsum)); 0 is off."""
    return -alpha_c0_2h * min(vdx, 0.0) * inv_r2e_rsum


@njit(inline="always")
def riemann_pi(limiter, c0, vdx, inv_r, rho_a, rho_b):
    """Dissipation of the linearised Riemann solver with the low-dissipation limiter of Zhang, Hu &
    Adams (2017, J. Comput. Phys. 335, eqs. 13-19), in the slot of Pi_ab. Along the pair's line the
    interface pressure is ``P* = (p_a + p_b)/2 + beta rho_ab c0 (U_L - U_R)/2`` with the compression
    ``U_L - U_R = -v_ab . x_ab / r`` and ``beta = min(limiter max(U_L - U_R, 0) / c0, 1)``
    (``limiter`` = 3 in the paper). Its dissipative part, in the momentum form 2 P* / (rho_a rho_b)::

        Pi_ab = rho_ab min(limiter dU^2, c0 dU) / (rho_a rho_b),  dU = max(-v_ab.x_ab / r, 0)

    quadratic in the approach speed (a von Neumann-Richtmyer viscosity) where the flow is smooth,
    the full acoustic impedance rho c0 dU at an impact; 0 for separating pairs. ``limiter`` 0: off."""
    du = max(-vdx * inv_r, 0.0)
    return 0.5 * (rho_a + rho_b) * min(limiter * du * du, c0 * du) / (rho_a * rho_b)


@njit(inline="always")
def riemann_wall_pi(limiter, c0, vn, rho_a, rho_b):
    """:func:`riemann_pi` of a fluid particle a and a wall particle b, along the wall's normal
    (Zhang, Hu & Adams 2017, Sec. 3.3: the wall's state is the fluid's mirrored, so the jump is
    twice the fluid's normal speed into the wall): ``dU = 2 max(-v_ab . n_b, 0)`` with ``n_b`` the
    wall's unit normal out of the solid (``vn`` = v_ab . n_b). It depends on the normal speed only:
    fluid sliding along a wall is not slowed, as it would be by a dissipation along each pair's
    line (the pairs ahead of a sliding particle approach it)."""
    du = 2.0 * max(-vn, 0.0)
    return 0.5 * (rho_a + rho_b) * min(limiter * du * du, c0 * du) / (rho_a * rho_b)


@njit(inline="always")
def monaghan_wall_normal_pi(ac_wall_n, vn, xn, inv_r2e_rsum):
    """:func:`monaghan_pi` of a fluid particle a and a wall particle b on the wall-normal part of
    their relative velocity only: ``mu_ab = h (v_ab . n_b)(x_ab . n_b) / (r^2 + eta^2)``, ``vn`` =
    v_ab . n_b, ``xn`` = x_ab . n_b (> 0: the fluid is on the normal's side). The wall's state is
    the fluid's mirrored with free slip, whose velocity jump is normal to the wall (as in
    :func:`riemann_wall_pi`): a head-on impact is damped exactly as by :func:`monaghan_pi`, fluid
    sliding along the wall not at all (the pairs ahead of a sliding particle approach it, so along
    each pair's line the term is a numerical wall friction, nu_art = alpha c0 h / 8 in 2D; the
    physical friction is Lo & Shao's term, which stays no-slip). ``ac_wall_n`` = 2 alpha c0 h
    times the wall factor; 0 is off."""
    return -ac_wall_n * min(vn * xn, 0.0) * inv_r2e_rsum


@njit(inline="always")
def lo_shao_viscosity(m_f, nu4, r2, inv_r2e_rsum):
    """Coefficient of v_ab in dv_a/dt of the laminar viscosity of Lo & Shao (2002), the last term of
    eq. 2.3 (written there with x_ab . grad W, as Lo & Shao have it)::

        sum_b m_b 4 nu (x_ab . grad_a W_ab) / ((rho_a + rho_b)(r^2 + eta^2)) v_ab

    ``nu4`` = 4 nu, ``m_f`` = m_b F_ab (x_ab . grad_a W_ab = r^2 F_ab)."""
    return m_f * nu4 * r2 * inv_r2e_rsum


@njit(inline="always")
def continuity(m_f, vdx):
    """drho_a/dt of eq. 2.5: m_b v_ab . grad_a W_ab = m_b F_ab (v_ab . x_ab)."""
    return m_f * vdx


@njit(inline="always")
def xsph_weight(m_b, w, inv_rsum):
    """XSPH (Monaghan 1989): dx_a/dt = v_a + eps sum_b (m_b / rho_ab) (v_b - v_a) W_ab; this is
    m_b W_ab / rho_ab = 2 m_b W_ab / (rho_a + rho_b) (W without sigma; the loop multiplies)."""
    return 2.0 * m_b * w * inv_rsum


@njit(inline="always")
def fourtakas_hydrostatic(rho0_g_over_c02, dz_ab):
    """rho^H_ab of Fourtakas et al. (2019), linearised: rho0 g z_ab / c0^2 (exact to
    (rho0 g 2h / B)/gamma < 1e-3 relative); 0 gives Molteni & Colagrossi (2009)."""
    return rho0_g_over_c02 * dz_ab


@njit(inline="always")
def density_diffusion(rho_a, rho_b, rho_h_ab, m_f, inv_rho_b):
    """The delta-SPH density diffusion sum term (Molteni & Colagrossi 2009, Fourtakas et al. 2019)::

        drho_a/dt += 2 delta h c0 sum_b (rho_b - rho_a - rho^H_ab) (-F_ab) m_b / rho_b

    returns -(rho_b - rho_a - rho^H_ab) m_b F_ab / rho_b; the loop multiplies by 2 delta h c0."""
    return -(rho_b - rho_a - rho_h_ab) * m_f * inv_rho_b


@njit(inline="always")
def fluid_pair(dx, dy, dz, r2, vxab, vyab, vzab, m_b, rho_a, rho_b, pr2_a, pr2_b, b_is_fluid, C):
    """Every pair term of a fluid target a and a source b inside the support (0 < r < 2h): returns
    ``(dv_x, dv_y, dv_z, drho, diff, xs_x, xs_y, xs_z)``, the pair's share of the acceleration
    (pressure with Monaghan's Pi_ab, eq. 2.3, plus the Riemann dissipation of
    :func:`riemann_pi` between fluid particles when ``C.riemann`` > 0 (its wall pairs:
    :func:`wall_normal_pair`), and Lo & Shao's viscosity), of continuity (2.5), of the
    density-diffusion sum (times 2 delta h c0 in :func:`fluid_rates`) and of the XSPH sum (without
    eps sigma); ``(dx, dy, dz) = x_ab``, ``r2 = |x_ab|^2``, ``v*ab = v_a - v_b``, ``C`` the
    :class:`RateConstants`. Fluid-boundary pairs take ``ac_wall`` and no XSPH or diffusion. Both
    backends' rate loops sum this function, so their physics cannot drift apart."""
    r = math.sqrt(r2)
    w, dw = cubic_w_dwdq_inside(r * C.inv_h)
    inv_r, inv_r2e_rsum, inv_rsum, inv_rho_b = pair_reciprocals(r, r2 + C.eta2, rho_a + rho_b, rho_b)
    vdx = vxab * dx + vyab * dy + vzab * dz
    m_f = m_b * (C.sdw * dw * inv_r)
    isf = 1.0 if b_is_fluid else 0.0
    ac = C.ac if b_is_fluid else C.ac_wall
    pi_ab = monaghan_pi(ac, vdx, inv_r2e_rsum)
    if C.riemann != 0.0 and b_is_fluid:
        pi_ab += riemann_pi(C.riemann, C.c0, vdx, inv_r, rho_a, rho_b)
    cp = momentum_pressure(m_f, pr2_a, pr2_b, pi_ab)
    cv = lo_shao_viscosity(m_f, C.nu4, r2, inv_r2e_rsum)
    cw = isf * xsph_weight(m_b, w, inv_rsum)
    diff = isf * density_diffusion(rho_a, rho_b, fourtakas_hydrostatic(C.dd_hyd, dz), m_f, inv_rho_b)
    return (cp * dx + cv * vxab, cp * dy + cv * vyab, cp * dz + cv * vzab, continuity(m_f, vdx),
            diff, -cw * vxab, -cw * vyab, -cw * vzab)


@njit(inline="always")
def wall_normal_pair(dx, dy, dz, r2, vxab, vyab, vzab, m_b, rho_a, rho_b, nbx, nby, nbz, C):
    """The acceleration of fluid particle a from the wall terms along wall particle b's unit normal
    ``n*b``: :func:`riemann_wall_pi` (``C.riemann`` > 0) and :func:`monaghan_wall_normal_pi`
    (``C.ac_wall_n`` > 0), in the slot of Pi_ab of :func:`momentum_pressure`:
    ``-m_b Pi_ab grad_a W_ab`` (the bed shear, ``C.cf_w`` > 0, is :func:`wall_friction_pair`).
    Kept out of :func:`fluid_pair` (whose sum it adds to) so that the
    rate loops read the wall normals in a pass over the wall neighbours only, and the scheme
    without these terms runs the pair loop it had."""
    r = math.sqrt(r2)
    dw = cubic_dwdq(r * C.inv_h)
    m_f = m_b * (C.sdw * dw / r)
    vn = vxab * nbx + vyab * nby + vzab * nbz
    pi_ab = 0.0
    if C.riemann != 0.0:
        pi_ab += riemann_wall_pi(C.riemann, C.c0, vn, rho_a, rho_b)
    if C.ac_wall_n != 0.0:
        pi_ab += monaghan_wall_normal_pi(C.ac_wall_n, vn, dx * nbx + dy * nby + dz * nbz,
                                         1.0 / ((r2 + C.eta2) * (rho_a + rho_b)))
    c = momentum_pressure(m_f, 0.0, 0.0, pi_ab)
    return c * dx, c * dy, c * dz


@njit(inline="always")
def wall_friction_pair(r2, vxab, vyab, vzab, m_b, rho_b, nbx, nby, nbz, C):
    """Wall particle b's share of the bed shear on fluid particle a, a quadratic friction law
    ``tau = rho C_f |u_t| u_t`` (the drag law of shallow-water tsunami models; Manning's n is
    ``C_f = g n^2 / d^(1/3)`` at depth d) spread over the fluid near the wall with the kernel::

        dv_a/dt += -C_f |v_t| v_t sum_b (m_b / rho_b) W_ab / delta

    ``v_t`` the part of v_ab tangential to the wall (``n*b`` its unit normal), ``C.cf_w`` =
    C_f sigma / delta, ``delta`` of :func:`wall_friction_thickness`: over a plane wall the fluid's
    force per unit area is then ``rho C_f |u|^2`` whatever the spacing. The fluid's momentum goes
    into the wall, which the building loads see as shear. A term of its own beside
    :func:`wall_normal_pair` (same pass, ``C.wall_pass``), so that the schemes without it run
    the code they had. Returns ``(a_x, a_y, a_z)`` (m s-2)."""
    vol_w = m_b / rho_b * cubic_w(math.sqrt(r2) * C.inv_h)
    vn = vxab * nbx + vyab * nby + vzab * nbz
    vtx = vxab - vn * nbx
    vty = vyab - vn * nby
    vtz = vzab - vn * nbz
    # |n|^2: 1 for a wall particle with a normal, 0 for one without (no wall face: no shear)
    f = -C.cf_w * vol_w * (nbx * nbx + nby * nby + nbz * nbz) * math.sqrt(
        vtx * vtx + vty * vty + vtz * vtz)
    return f * vtx, f * vty, f * vtz


def wall_friction_thickness(h: float, dx: float, dim: int) -> float:
    """The kernel's first moment about a plane wall on the particle lattice (m): ``delta =
    dx sum_k sum_b V_b W(x_k - x_b)``, fluid particles at heights (k + 1/2) dx above the wall's
    face, wall particles at (l + 1/2) dx below it on the same square lattice (spacing ``dx``,
    smoothing length ``h``). Over a plane wall the sum over a column of fluid of V_a / A sum_b
    V_b W_ab is delta, so :func:`wall_friction_pair` puts rho C_f |u|^2 on each unit of wall area.
    The continuum's moment (fluid and wall filling half-spaces), ``pi int_0^2h W r^3 dr = 31/140
    h`` in 3D and ``2 int_0^2h W r^2 dr = 5/(7 pi) h`` in 2D, is about 20 % larger at h = 1.3 dx:
    the lattice has no pairs closer than dx across the face, where the kernel weighs most."""
    sigma = kernel_sigma(h, dim)
    n = int(math.ceil(2.0 * h / dx)) + 1
    k = np.arange(-n, n + 1) * dx
    layers = (np.arange(n) + 0.5) * dx
    lat = np.meshgrid(k, k, indexing="ij") if dim == 3 else (k, np.zeros_like(k))
    d2 = (lat[0] ** 2 + lat[1] ** 2).ravel()
    total = 0.0
    for za in layers:                       # a fluid layer above the face
        for zb in layers:                   # a wall layer below it
            q = np.sqrt(d2 + (za + zb) ** 2) / h
            t = np.clip(2.0 - q, 0.0, None)
            w = np.where(q < 1.0, 1.0 - 1.5 * q * q + 0.75 * q ** 3, 0.25 * t ** 3)
            total += float(w.sum())
    return dx * dx ** dim * sigma * total


@njit(inline="always")
def shifting_pair(dx, dy, dz, r2, m_b, rho_b, C):
    """A source b's share of the concentration gradient and of the divergence of position at
    target a (Lind et al. 2012, J. Comput. Phys. 231; Skillen et al. 2013, CMAME 265)::

        grad C_a = sum_b V_b grad_a W_ab = sum_b (m_b / rho_b) F_ab x_ab
        div r_a  = -sum_b V_b x_ab . grad_a W_ab = -sum_b (m_b / rho_b) F_ab r^2

    returns ``(gC_x, gC_y, gC_z, div_r)`` for the pair (0 < r < 2h). Every neighbour counts,
    boundary particles too (DualSPHysics' "full" mode), so a wall looks like more fluid, not like a
    free surface; div r is ``dim`` inside the fluid and drops towards half that at a free surface."""
    r = math.sqrt(r2)
    v_f = m_b / rho_b * (C.sdw * cubic_dwdq(r * C.inv_h) / r)
    return v_f * dx, v_f * dy, v_f * dz, -v_f * r2


@njit(inline="always")
def shifting_velocity(gcx, gcy, gcz, div_r, speed, C):
    """The Fickian particle shift of Skillen et al. (2013) and Mokos et al. (2017) as a velocity
    added to the particle's transport (the corrector multiplies it by dt)::

        delta r_a = -A h |v_a| dt grad C_a   x  min(max(div r_a - tfs, 0) / (dim - tfs), 1)

    ``A`` (``C.shift_ah`` = A h; A = 2, DualSPHysics' ShiftCoef -2) moves each particle down the
    concentration gradient, towards where particles are fewer, which evens out the clumps and voids
    a disordered particle distribution grows (the tensile instability); the ramp on div r
    (DualSPHysics' ShiftTFS; ``C.shift_tfs``, ``C.shift_ramp`` = 1 / (dim - tfs)) stops the shift
    at a free surface, where grad C points into the fluid and the shift would spray particles out.
    Returns ``(u_x, u_y, u_z)`` (m s-1)."""
    ramp = min(max(div_r - C.shift_tfs, 0.0) * C.shift_ramp, 1.0)
    f = -C.shift_ah * speed * ramp
    return f * gcx, f * gcy, f * gcz


@njit(inline="always")
def fluid_rates(sax, say, saz, sd, sdd, sxx, sxy, sxz, C):
    """A fluid target's rates from the sums of :func:`fluid_pair` over its neighbours:
    ``(a_x, a_y, a_z, drho/dt, xs_x, xs_y, xs_z)`` with gravity, the diffusion coefficient
    2 delta h c0 and XSPH's eps sigma applied."""
    es = C.eps_xsph * C.sigma
    return sax + C.gx, say + C.gy, saz + C.gz, sd + C.dd_c * sdd, es * sxx, es * sxy, es * sxz


@njit(inline="always")
def boundary_pair_continuity(dx, dy, dz, vx_b, vy_b, vz_b, m_b, C):
    """Continuity (2.5) of a dynamic boundary target a (v_a = 0) and a source b inside the support,
    without the factor sigma / h (:func:`boundary_rate`): m_b (dW/dq / r) (v_ab . x_ab)."""
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    dw = cubic_dwdq(r * C.inv_h)
    return continuity(m_b * (dw / r), -(vx_b * dx + vy_b * dy + vz_b * dz))


@njit(inline="always")
def boundary_rate(sum_continuity, C):
    """A dynamic boundary target's density rate from its sum of :func:`boundary_pair_continuity`."""
    return C.sdw * sum_continuity


# ----------------------------------------------------------------------------------------------
# the constants of one scheme, built once per run
# ----------------------------------------------------------------------------------------------

class RateConstants(NamedTuple):
    """Scalars of the rate loop, derived once from the options (:class:`SPHParams`) and the particle
    file (h, dim, c0, rho0, gravity); one record instead of a row of positional arguments."""

    h: float            # smoothing length (m)
    inv_h: float
    h4: float           # (2h)^2, the squared support radius (m^2)
    sigma: float        # kernel normalisation (m^-dim)
    sdw: float          # sigma / h: dW/dr = sdw dW/dq
    eta2: float         # 0.01 h^2 (m^2)
    nu4: float          # 4 nu (m^2 s-1), Lo & Shao
    eps_xsph: float     # XSPH epsilon
    ac: float           # 2 alpha c0 h, Monaghan artificial viscosity (0: off), fluid-fluid pairs
    ac_wall: float      # the same for fluid-boundary pairs along the pair's line (wall_viscosity x ac)
    ac_wall_n: float    # the same on the wall-normal velocity only (monaghan_wall_normal_pi; 0: off)
    wall_pass: float    # 1: the rate loops make the pass of wall_normal_pair (riemann or ac_wall_n)
    dd_c: float         # 2 delta h c0, density diffusion (0: off)
    dd_hyd: float       # rho0 g / c0^2, Fourtakas' hydrostatic correction (0: Molteni or off)
    rho0: float         # reference density (kg m-3)
    inv_rho0: float
    b_coef: float       # Tait B = c0^2 rho0 / gamma (Pa)
    gamma: float
    gx: float           # gravity (m s-2)
    gy: float
    gz: float
    dbc: float          # 1: boundary particles integrate continuity (dbc); 0: their density is set
    riemann: float      # limiter of the Riemann dissipation (Zhang et al. 2017; 0: off)
    c0: float           # reference speed of sound (m s-1)
    seen2: float        # (2 + skin / 2)^2: a boundary particle with no fluid within sqrt(seen2) h
    #                     sees none within 2h before the next boundary update (half-step motion
    #                     below skin h / 2); mDBC skips its ghost (boundaries.mdbc_target)
    shift_ah: float = 0.0    # A h (m), particle shifting (shifting_velocity; 0: off)
    shift_tfs: float = 0.0   # div r below which a particle is not shifted (free surface)
    shift_ramp: float = 0.0  # 1 / (dim - shift_tfs)
    cf_w: float = 0.0        # C_f sigma / delta (m^-dim-1), the wall friction (wall_friction_pair; 0: off)


@njit(inline="always")
def gauss_solve(A, n):
    """Solve the n x n system in A[:n, :n] with right-hand side A[:n, n] in place, the solution
    left in A[:n, n] (Gaussian elimination, partial pivoting); returns the absolute determinant
    (0 when singular). The first-order (gradient) corrections of the mDBC ghost points and of the
    wall sensors solve their 3x3 (2D) or 4x4 (3D) moment systems with it."""
    det = 1.0
    for c in range(n):
        p = c
        best = abs(A[c, c])
        for r in range(c + 1, n):
            if abs(A[r, c]) > best:
                best = abs(A[r, c])
                p = r
        if best == 0.0:
            return 0.0
        if p != c:
            for k in range(n + 1):
                t = A[c, k]
                A[c, k] = A[p, k]
                A[p, k] = t
        det *= best
        inv = 1.0 / A[c, c]
        for r in range(c + 1, n):
            f = A[r, c] * inv
            if f != 0.0:
                for k in range(c, n + 1):
                    A[r, k] -= f * A[c, k]
    for c in range(n - 1, -1, -1):
        s = A[c, n]
        for k in range(c + 1, n):
            s -= A[c, k] * A[k, n]
        A[c, n] = s / A[c, c]
    return det


# div r below which the shift stops (a free surface): DualSPHysics' recommended ShiftTFS
SHIFT_TFS = {2: 1.5, 3: 2.75}


def rate_constants(h: float, dim: int, c0: float, rho0: float, gravity, nu: float, xsph_eps: float,
                   alpha: float, dd_mode: int, delta: float, gamma: float,
                   dbc: bool = True, wall_viscosity: float = 1.0,
                   riemann: float = 0.0, skin: float = 1.0,
                   wall_viscosity_direction: str = "pair", shifting: float = 0.0,
                   shifting_tfs: float | None = None, wall_friction: float = 0.0,
                   dx: float | None = None) -> RateConstants:
    """The record of :class:`RateConstants` for one run (``dd_mode``: 0 none, 1 Molteni, 2 Fourtakas;
    ``dbc``: boundary densities from continuity, False when a wall treatment sets them;
    ``wall_viscosity``: the factor on alpha for fluid-boundary pairs, DualSPHysics' ViscoBoundFactor,
    applied along each pair's line (``wall_viscosity_direction`` "pair") or on the wall-normal
    velocity only ("normal": :func:`monaghan_wall_normal_pi`);
    ``riemann``: the limiter of :func:`riemann_pi`, 0 off; ``skin``: the run's cell skin
    (fraction of h; without it the largest allowed, 1, the widest margin); ``shifting``: A of
    :func:`shifting_velocity`, 0 off, with its free-surface threshold ``shifting_tfs`` on div r
    (None: :data:`SHIFT_TFS` of the dimension); ``wall_friction``: C_f of
    :func:`wall_friction_pair`, 0 off, on the particle lattice of spacing ``dx``, needed then)."""
    if wall_friction != 0.0 and dx is None:
        raise ValueError("wall_friction needs the particle spacing dx (wall_friction_thickness)")
    tfs = SHIFT_TFS[dim] if shifting_tfs is None else float(shifting_tfs)
    if shifting != 0.0 and not 0.0 <= tfs < dim:
        raise ValueError(f"shifting_tfs={tfs!r}: must lie in [0, {dim}) (div r is {dim} inside "
                         f"the fluid in {dim}D)")
    if wall_viscosity_direction not in ("pair", "normal"):
        raise ValueError(f"wall_viscosity_direction={wall_viscosity_direction!r}: choose pair or normal")
    normal = wall_viscosity_direction == "normal"
    ac_wall = wall_viscosity * alpha * c0 * h * 2.0
    sigma = kernel_sigma(h, dim)
    gx, gy, gz = (float(v) for v in gravity)
    g = math.sqrt(gx * gx + gy * gy + gz * gz)
    return RateConstants(
        h=h, inv_h=1.0 / h, h4=4.0 * h * h, sigma=sigma, sdw=sigma / h, eta2=0.01 * h * h,
        nu4=4.0 * nu, eps_xsph=xsph_eps, ac=alpha * c0 * h * 2.0,
        ac_wall=0.0 if normal else ac_wall,
        ac_wall_n=ac_wall if normal else 0.0,
        wall_pass=1.0 if (riemann != 0.0 or (normal and ac_wall != 0.0)
                          or wall_friction != 0.0) else 0.0,
        dd_c=2.0 * delta * h * c0 if dd_mode != 0 else 0.0,
        dd_hyd=rho0 * g / (c0 * c0) if dd_mode == 2 else 0.0,
        rho0=rho0, inv_rho0=1.0 / rho0, b_coef=c0 * c0 * rho0 / gamma, gamma=gamma,
        gx=gx, gy=gy, gz=gz, dbc=1.0 if dbc else 0.0, riemann=float(riemann), c0=float(c0),
        seen2=(2.0 + 0.5 * float(skin)) ** 2,
        shift_ah=float(shifting) * h, shift_tfs=tfs if shifting != 0.0 else 0.0,
        shift_ramp=1.0 / (dim - tfs) if shifting != 0.0 else 0.0,
        cf_w=(float(wall_friction) * sigma / wall_friction_thickness(h, dx, dim)
              if wall_friction != 0.0 else 0.0))
