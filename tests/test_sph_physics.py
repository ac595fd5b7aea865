"""Each named term of solvers/sph/physics.py against a pair computed by hand from its equation."""

import math

import numpy as np
import pytest

from solvers.sph import physics as P

H = 0.013
SIGMA3 = P.kernel_sigma(H, 3)


def test_cubic_spline_values_by_hand():
    # W(q)/sigma = 1 - 1.5 q^2 + 0.75 q^3, then 0.25 (2 - q)^3: 1, 0.25 at q = 1, 1/32 at 1.5, 0 at 2
    assert P.cubic_w(0.0) == 1.0
    assert P.cubic_w(1.0) == pytest.approx(0.25, abs=1e-15)
    assert P.cubic_w(1.5) == pytest.approx(0.03125, abs=1e-15)
    assert P.cubic_w(2.0) == 0.0
    # dW/dq: -3 q + 2.25 q^2 and -0.75 (2 - q)^2 meet at q = 1 (-0.75)
    assert P.cubic_dwdq(1.0 - 1e-12) == pytest.approx(-0.75, abs=1e-9)
    assert P.cubic_dwdq(1.0) == pytest.approx(-0.75, abs=1e-15)
    assert P.cubic_dwdq(0.5) == pytest.approx(-1.5 + 0.5625, abs=1e-15)
    w, dw = P.cubic_w_dwdq_inside(1.5)
    assert (w, dw) == (pytest.approx(0.03125), pytest.approx(-0.1875))
    assert P.kernel_sigma(1.0, 2) == pytest.approx(10 / (7 * math.pi))
    assert P.kernel_sigma(1.0, 3) == pytest.approx(1 / math.pi)


def test_tait_equation_and_its_inverse():
    c0, rho0, gamma = 10.0, 1000.0, 7.0
    b = c0 ** 2 * rho0 / gamma  # 14285.71 Pa
    p = P.tait_pressure(1010.0, 1 / rho0, b, gamma)
    assert p == pytest.approx(b * (1.01 ** 7 - 1.0), rel=1e-14)  # 1030.5 Pa
    assert p == pytest.approx(1030.5, abs=0.1)
    assert P.tait_pressure(1010.0, 1 / rho0, b, 6.5) == pytest.approx(b * (1.01 ** 6.5 - 1))
    assert P.tait_density(p, rho0, b, gamma) == pytest.approx(1010.0, rel=1e-14)
    assert P.tait_pr2(1010.0, 1 / rho0, b, gamma) == pytest.approx(p / 1010.0 ** 2, rel=1e-14)


def _pair():
    """Particle a at the origin, b at (0.01, 0.004, -0.006) m, their states (SI)."""
    xa, xb = np.zeros(3), np.array([0.01, 0.004, -0.006])
    va, vb = np.array([1.0, -0.5, 0.2]), np.array([-0.3, 0.4, 0.1])
    return xa, xb, va, vb, 1005.0, 998.0, 1000.0 * 0.01 ** 3


def test_pair_terms_by_hand():
    xa, xb, va, vb, rho_a, rho_b, m_b = _pair()
    x_ab, v_ab = xa - xb, va - vb
    r = float(np.linalg.norm(x_ab))
    q = r / H
    # grad_a W_ab = x_ab F_ab with F_ab = W'(r) / r = sigma/h dW/dq / r
    dwdq = -0.75 * (2 - q) ** 2 if q >= 1 else -3 * q + 2.25 * q * q
    F = SIGMA3 / H * dwdq / r
    grad = x_ab * F
    eta2 = 0.01 * H * H
    r2e, rsum = r * r + eta2, rho_a + rho_b
    inv_r, inv_r2e_rsum, inv_rsum, inv_rho_b = P.pair_reciprocals(r, r2e, rsum, rho_b)
    assert (inv_r, inv_r2e_rsum, inv_rsum, inv_rho_b) == (
        pytest.approx(1 / r), pytest.approx(1 / (r2e * rsum)), pytest.approx(1 / rsum),
        pytest.approx(1 / rho_b))
    m_f = m_b * F
    c0, rho0, alpha, nu = 20.0, 1000.0, 0.1, 1e-6
    b = c0 ** 2 * rho0 / 7
    pa, pb = (b * ((rho / rho0) ** 7 - 1) for rho in (rho_a, rho_b))
    vdx = float(v_ab @ x_ab)
    assert vdx < 0  # approaching: the artificial viscosity acts
    # Monaghan (1992): Pi = -alpha c0 mu / rho_ab, mu = h v.x / (r^2 + eta^2)
    pi = -alpha * c0 * (H * vdx / r2e) / (0.5 * rsum)
    assert P.monaghan_pi(2 * alpha * c0 * H, vdx, inv_r2e_rsum) == pytest.approx(pi, rel=1e-13)
    assert P.monaghan_pi(2 * alpha * c0 * H, -vdx, inv_r2e_rsum) == 0.0  # receding pair
    # pressure term of eq. 2.3 with Pi: -m_b (p_a/rho_a^2 + p_b/rho_b^2 + Pi) grad_a W
    acc_p = -m_b * (pa / rho_a ** 2 + pb / rho_b ** 2 + pi) * grad
    got = P.momentum_pressure(m_f, pa / rho_a ** 2, pb / rho_b ** 2, pi) * x_ab
    assert np.allclose(got, acc_p, rtol=1e-13, atol=0)
    # Lo & Shao (2002): m_b 4 nu (x_ab . grad W) / ((rho_a + rho_b)(r^2 + eta^2)) v_ab
    acc_v = m_b * 4 * nu * float(x_ab @ grad) / (rsum * r2e) * v_ab
    got = P.lo_shao_viscosity(m_f, 4 * nu, r * r, inv_r2e_rsum) * v_ab
    assert np.allclose(got, acc_v, rtol=1e-13, atol=0)
    # continuity (2.5): m_b v_ab . grad_a W
    assert P.continuity(m_f, vdx) == pytest.approx(m_b * float(v_ab @ grad), rel=1e-13)
    # XSPH: eps m_b / rho_ab (v_b - v_a) W_ab (W here without sigma)
    w = 0.25 * (2 - q) ** 3 if q >= 1 else 1 - 1.5 * q * q + 0.75 * q ** 3
    assert P.xsph_weight(m_b, w, inv_rsum) == pytest.approx(m_b * w / (0.5 * rsum), rel=1e-13)
    # delta-SPH (Fourtakas et al. 2019): (rho_b - rho_a - rho^H_ab) (-F) m_b / rho_b, with
    # rho^H_ab = rho0 g z_ab / c0^2
    g = 9.81
    rho_h = rho0 * g * x_ab[2] / c0 ** 2
    assert P.fourtakas_hydrostatic(rho0 * g / c0 ** 2, x_ab[2]) == pytest.approx(rho_h)
    dd = (rho_b - rho_a - rho_h) * (-F) * m_b / rho_b
    assert P.density_diffusion(rho_a, rho_b, rho_h, m_f, inv_rho_b) == pytest.approx(dd, rel=1e-13)


def test_rate_constants_switch_terms_off():
    c = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.5, 0.0, 0, 0.1, 7.0)
    assert c.ac == 0.0 and c.dd_c == 0.0 and c.dd_hyd == 0.0
    c = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.5, 0.02, 2, 0.1, 7.0)
    assert c.ac == pytest.approx(2 * 0.02 * 20 * H) and c.ac_wall == c.ac
    c0 = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.5, 0.02, 2, 0.1, 7.0,
                          wall_viscosity=0.0)
    assert c0.ac == c.ac and c0.ac_wall == 0.0
    assert c.dd_c == pytest.approx(2 * 0.1 * H * 20)
    assert c.dd_hyd == pytest.approx(1000 * 9.81 / 400)
    assert c.b_coef == pytest.approx(400 * 1000 / 7)


def test_riemann_dissipation_by_hand():
    """Zhang, Hu & Adams (2017): P* - p_bar = beta rho_ab c0 dU / 2, beta = min(3 dU / c0, 1),
    dU = -v_ab . e_ab (compression), in the momentum form 2 (P* - p_bar) / (rho_a rho_b)."""
    xa, xb, va, vb, rho_a, rho_b, _ = _pair()
    x_ab, v_ab = xa - xb, va - vb
    r = float(np.linalg.norm(x_ab))
    vdx = float(v_ab @ x_ab)
    du = -vdx / r  # 1.17 m/s approach speed along the line
    c0, rho_ab = 20.0, 0.5 * (rho_a + rho_b)
    beta = min(3.0 * du / c0, 1.0)  # 0.176: the limiter is active
    pstar_excess = 0.5 * beta * rho_ab * c0 * du
    want = 2.0 * pstar_excess / (rho_a * rho_b)
    assert P.riemann_pi(3.0, c0, vdx, 1.0 / r, rho_a, rho_b) == pytest.approx(want, rel=1e-13)
    # a fast impact saturates the limiter: the full acoustic impedance rho_ab c0 dU
    assert P.riemann_pi(300.0, c0, vdx, 1.0 / r, rho_a, rho_b) == pytest.approx(
        rho_ab * c0 * du / (rho_a * rho_b), rel=1e-13)
    assert P.riemann_pi(3.0, c0, -vdx, 1.0 / r, rho_a, rho_b) == 0.0  # separating pair
    assert P.riemann_pi(0.0, c0, vdx, 1.0 / r, rho_a, rho_b) == 0.0   # off
    c = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.0, 0.02, 2, 0.1, 7.0,
                         riemann=3.0)
    assert c.riemann == 3.0 and c.c0 == 20.0


def test_riemann_wall_dissipation_acts_on_the_normal_speed_only():
    """Zhang, Hu & Adams (2017) at a wall: the mirrored state doubles the fluid's normal speed into
    the wall, dU = 2 max(-v_ab . n, 0); sliding along the wall (v . n = 0) costs nothing."""
    rho_a, rho_b, c0 = 1005.0, 1000.0, 20.0
    rho_ab = 0.5 * (rho_a + rho_b)
    n = np.array([0.0, 0.0, 1.0])                  # floor normal, out of the solid
    v_into = np.array([0.4, 0.0, -0.5])            # 0.5 m/s down into the floor, 0.4 along it
    du = 2 * 0.5
    want = rho_ab * min(3.0 * du * du, c0 * du) / (rho_a * rho_b)
    assert P.riemann_wall_pi(3.0, c0, float(v_into @ n), rho_a, rho_b) == pytest.approx(want, rel=1e-13)
    assert P.riemann_wall_pi(3.0, c0, float(np.array([2.0, 1.0, 0.0]) @ n), rho_a, rho_b) == 0.0
    assert P.riemann_wall_pi(3.0, c0, 0.3, rho_a, rho_b) == 0.0   # leaving the wall
    # through the wall pair function: a fluid particle sliding over a wall particle ahead of it
    # and below (an approaching pair) gets no Riemann term; one moving into the wall is pushed out
    C = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, 0.0, 0, 0.1, 7.0, riemann=3.0)
    x_ab = np.array([-0.008, 0.0, 0.006])          # b ahead (+x) and below
    r2 = float(x_ab @ x_ab)
    assert P.wall_normal_pair(*x_ab, r2, 2.0, 0.0, 0.0, 1.0, rho_a, rho_b, *n, C) == (0.0, 0.0, 0.0)
    got = np.array(P.wall_normal_pair(*x_ab, r2, 0.0, 0.0, -0.5, 1.0, rho_a, rho_b, *n, C))
    r = math.sqrt(r2)
    q = r / H
    F = SIGMA3 / H * (-0.75 * (2 - q) ** 2 if q >= 1 else -3 * q + 2.25 * q * q) / r
    pi = rho_ab * min(3.0 * 1.0 ** 2, c0 * 1.0) / (rho_a * rho_b)   # dU = 2 x 0.5 m/s
    assert np.allclose(got, -1.0 * pi * F * x_ab, rtol=1e-13, atol=0)  # -m_b Pi grad_a W
    assert got[2] > 0  # up, out of the floor
    # the fluid pair function leaves wall pairs to it: no Riemann term there
    C0 = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, 0.0, 0, 0.1, 7.0)
    args = (*x_ab, r2, 0.0, 0.0, -0.5, 1.0, rho_a, rho_b, 1e-3, 1e-3, False)
    assert P.fluid_pair(*args, C) == P.fluid_pair(*args, C0)


def test_wall_normal_artificial_viscosity_by_hand():
    """Monaghan (1992) on the wall-normal relative velocity only (free-slip mirror of the fluid):
    mu = h (v_ab . n)(x_ab . n) / (r^2 + eta^2), Pi = -alpha c0 mu / rho_ab. Head-on, it is the
    pair-line term; a particle sliding over a wall particle ahead of it is not braked (the pair-line
    term brakes it); the fluid pair function then leaves wall pairs to it."""
    rho_a, rho_b, c0, alpha = 1005.0, 1000.0, 20.0, 0.02
    rho_ab = 0.5 * (rho_a + rho_b)
    n = np.array([0.0, 0.0, 1.0])
    x_ab = np.array([-0.008, 0.0, 0.006])          # wall particle b ahead (+x) and below
    r2 = float(x_ab @ x_ab)
    eta2 = 0.01 * H * H
    mk = dict(wall_viscosity=1.0, wall_viscosity_direction="normal")
    C = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, alpha, 0, 0.1, 7.0, **mk)
    Cp = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, alpha, 0, 0.1, 7.0)
    assert C.ac_wall == 0.0 and C.ac_wall_n == pytest.approx(2 * alpha * c0 * H) and C.wall_pass == 1.0
    assert Cp.ac_wall_n == 0.0 and Cp.wall_pass == 0.0
    with pytest.raises(ValueError, match="pair or normal"):
        P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, alpha, 0, 0.1, 7.0,
                         wall_viscosity_direction="tangent")
    v_down = np.array([0.4, 0.0, -0.5])
    mu = H * float(v_down @ n) * float(x_ab @ n) / (r2 + eta2)
    want = -alpha * c0 * mu / rho_ab
    got = P.monaghan_wall_normal_pi(C.ac_wall_n, float(v_down @ n), float(x_ab @ n),
                                    1.0 / ((r2 + eta2) * (rho_a + rho_b)))
    assert got == pytest.approx(want, rel=1e-13) and got > 0
    r = math.sqrt(r2)
    q = r / H
    F = SIGMA3 / H * (-0.75 * (2 - q) ** 2 if q >= 1 else -3 * q + 2.25 * q * q) / r
    acc = np.array(P.wall_normal_pair(*x_ab, r2, *v_down, 1.0, rho_a, rho_b, *n, C))
    assert np.allclose(acc, -1.0 * want * F * x_ab, rtol=1e-13, atol=0) and acc[2] > 0
    # sliding along the wall: no normal term; the pair-line term (Cp) brakes the particle
    slide = (*x_ab, r2, 2.0, 0.0, 0.0, 1.0, rho_a, rho_b)
    assert P.wall_normal_pair(*slide, *n, C) == (0.0, 0.0, 0.0)
    pair_p = P.fluid_pair(*slide, 0.0, 0.0, False, Cp)
    pair_n = P.fluid_pair(*slide, 0.0, 0.0, False, C)
    assert pair_p[0] < 0.0 and pair_n[0] == 0.0   # with zero pressures: the viscosity only
    # head-on (velocity along the pair's line and the normal): the same as the pair-line term
    xh = np.array([0.0, 0.0, 0.009])
    r2h = float(xh @ xh)
    head = (*xh, r2h, 0.0, 0.0, -0.5, 1.0, rho_a, rho_b)
    assert np.allclose(P.wall_normal_pair(*head, *n, C), P.fluid_pair(*head, 0.0, 0.0, False, Cp)[:3],
                       rtol=1e-13, atol=0)


def test_particle_shifting_by_hand():
    """shifting_pair and shifting_velocity (Skillen et al. 2013; DualSPHysics' Fickian shift) on one
    pair, from grad C = sum V_b F_ab x_ab, div r = -sum V_b F_ab r^2 and
    delta r / dt = -A h |v| grad C min(max(div r - tfs, 0) / (3 - tfs), 1)."""
    xa, xb, va, _, _, rho_b, m_b = _pair()
    x_ab = xa - xb
    r = float(np.linalg.norm(x_ab))
    q = r / H
    F = SIGMA3 / H * (-0.75 * (2 - q) ** 2 if q >= 1 else -3 * q + 2.25 * q * q) / r
    C = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.0, 0.02, 2, 0.1, 7.0,
                         shifting=2.0)
    assert (C.shift_ah, C.shift_tfs, C.shift_ramp) == (2.0 * H, 2.75, pytest.approx(4.0))
    gx, gy, gz, dr = P.shifting_pair(*x_ab, r * r, m_b, rho_b, C)
    vol = m_b / rho_b
    assert (gx, gy, gz) == tuple(pytest.approx(v, rel=1e-13) for v in vol * F * x_ab)
    assert dr == pytest.approx(-vol * F * r * r, rel=1e-13)
    assert dr > 0 and gx > 0  # b lies at +x of a: the concentration grows towards b
    speed = float(np.linalg.norm(va))
    for div_r, ramp in ((3.0, 1.0), (2.9, 0.6), (2.75, 0.0), (1.0, 0.0), (3.4, 1.0)):
        u = P.shifting_velocity(gx, gy, gz, div_r, speed, C)
        want = -2.0 * H * speed * ramp * np.array([gx, gy, gz])
        assert u == tuple(pytest.approx(v, rel=1e-12, abs=1e-300) for v in want), div_r
    # away from the neighbour (down the gradient): u . x_ab > 0 where the ramp is on
    assert np.dot(P.shifting_velocity(gx, gy, gz, 3.0, speed, C), x_ab) > 0
    off = P.rate_constants(H, 3, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.0, 0.02, 2, 0.1, 7.0)
    assert off.shift_ah == 0.0 and P.shifting_velocity(gx, gy, gz, 3.0, speed, off) == (0, 0, 0)
    with pytest.raises(ValueError, match="shifting_tfs"):
        P.rate_constants(H, 2, 20.0, 1000.0, (0, 0, -9.81), 1e-6, 0.0, 0.02, 2, 0.1, 7.0,
                         shifting=2.0, shifting_tfs=2.0)


def test_wall_friction_by_hand():
    """The bed shear of wall_friction_pair on one pair: -C_f sigma / delta (m_b / rho_b) W/sigma
    |v_t| v_t, v_t the relative velocity less its part along the wall's normal; nothing from a
    wall particle without a normal. delta, the kernel's first moment about a plane on the lattice,
    tends to the continuum's (31/140 h in 3D, 5/(7 pi) h in 2D, here by quadrature of its
    definition int_0^2h s Wbar(s) ds) as dx -> 0, and is some 20 % below it at h = 1.3 dx."""
    cf, c0 = 0.003, 20.0
    C = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, 0.0, 0, 0.1, 7.0,
                         wall_friction=cf, dx=H / 1.3)
    C0 = P.rate_constants(H, 3, c0, 1000.0, (0, 0, -9.81), 0.0, 0.0, 0.0, 0, 0.1, 7.0)
    assert C.wall_pass == 1.0 and C0.wall_pass == 0.0 and C0.cf_w == 0.0
    for dim, want in ((3, 31 / 140), (2, 5 / (7 * math.pi))):
        # Wbar(s) = the kernel integrated over a plane at distance s (3D: 2 pi int_s^2h W r dr;
        # 2D: the line integral 2 int_0^.. W(sqrt(s^2 + t^2)) dt), then int_0^2h s Wbar(s) ds
        sig = P.kernel_sigma(1.0, dim)
        s = np.linspace(0.0, 2.0, 4001)
        t = np.linspace(0.0, 2.0, 4001)
        w = np.vectorize(P.cubic_w)
        if dim == 3:
            wbar = [2 * np.pi * np.trapezoid(sig * w(t[t >= si]) * t[t >= si], t[t >= si])
                    if si < 2 else 0.0 for si in s]
        else:
            wbar = [2 * np.trapezoid(sig * w(np.sqrt(si * si + t * t)), t) for si in s]
        assert np.trapezoid(s * np.array(wbar), s) == pytest.approx(want, rel=2e-3)
        # the lattice's sum tends to the continuum's as dx -> 0 at fixed h
        assert P.wall_friction_thickness(1.0, 1.0 / 8, dim) == pytest.approx(want, rel=0.01)
        assert P.wall_friction_thickness(1.0, 1.0 / 1.3, dim) < 0.85 * want
    delta = P.wall_friction_thickness(H, H / 1.3, 3)
    assert C.cf_w == pytest.approx(cf * SIGMA3 / delta, rel=1e-14)
    # a fluid particle 0.6 h above and 0.5 h behind a floor particle, sliding at 2 m/s, sinking
    n = np.array([0.0, 0.0, 1.0])
    x_ab = np.array([-0.5 * H, 0.0, 0.6 * H])
    r2 = float(x_ab @ x_ab)
    v = np.array([2.0, 0.5, -0.1])
    m_b, rho_a, rho_b = 2.2e-6, 1002.0, 1001.0
    vt = v - (v @ n) * n
    want = -cf * SIGMA3 / delta * (m_b / rho_b) * P.cubic_w(math.sqrt(r2) / H) \
        * np.linalg.norm(vt) * vt
    got = np.array(P.wall_friction_pair(r2, *v, m_b, rho_b, *n, C))
    assert np.allclose(got, want, rtol=1e-13, atol=0) and got[0] < 0 and got[2] == 0.0
    assert P.wall_friction_pair(r2, *v, m_b, rho_b, 0.0, 0.0, 0.0, C) == (0.0, 0.0, 0.0)
    # the wall-normal terms are off here (alpha 0, no Riemann term): friction alone
    assert P.wall_normal_pair(*x_ab, r2, *v, m_b, rho_a, rho_b, *n, C) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="wall_friction"):
        from solvers.sph.params import SPHParams
        SPHParams(wall_friction=-0.01)
