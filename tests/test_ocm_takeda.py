"""Takeda hysteresis: forces at every branch point of a prescribed history, energy, inner loops."""

import math
from pathlib import Path

import numpy as np
import pytest

from solvers.ocm import takeda
from solvers.ocm.ground_motion import read_two_column
from solvers.ocm.storey import SolverOptions, StoreyModel, simulate

DATA = Path(__file__).parent / "data" / "ground_motion"

# primary curve: k0 = 10 to (1, 10), k1 = 5 to (4, 25), then k2 = 0.5; gamma = 0.4
DC, FC, DY, FY, K2, GAM = 1.0, 10.0, 4.0, 25.0, 0.5, 0.4
P = takeda.takeda_params(DC, FC, DY, FY, K2, GAM)
K0, K1, KY = FC / DC, (FY - FC) / (DY - DC), (FY + FC) / (DY + DC)  # KY: Takeda's yield slope


def forces(path):
    return takeda.history(P, path)


def test_elastic_before_cracking_and_cracking_branch():
    f = forces([0.5, -0.5, 0.0, 0.8, 1.0, 2.0])
    np.testing.assert_allclose(f, [5, -5, 0, 8, 10, 10 + K1 * 1.0], rtol=1e-12)


def test_branch_points_of_a_full_history():
    # Each expected value is computed from the rules in solvers/ocm/takeda.py's docstring.
    # 1) load to d = 6 beyond yield: primary curve
    f6 = FY + K2 * (6 - DY)
    # 2) unload: k_u = K_y (d_y / d_m)^0.4 with d_m = 6; zero force at dz1
    ku_p = KY * (DY / 6.0) ** GAM
    dz1 = 6 - f6 / ku_p
    # 3) reload to the negative side, which has not cracked: aim at (-d_c, -F_c), then primary
    kr1 = FC / (dz1 + DC)
    f_m2 = -(FC + K1 * (2 - DC))  # primary at d = -2 (cracked, not yielded)
    # 4) unload from -2: not yielded on that side: toward the opposite cracking point (1, 10)
    ku_n = (-f_m2 + FC) / (2 + DC)
    dz2 = -2 + (-f_m2) / ku_n
    # 5) reload toward the positive peak (6, f6) from dz2; reverse at d = 3 (inner point I)
    kr2 = f6 / (6 - dz2)
    f3 = kr2 * (3 - dz2)
    # 6) unload from I = (3, f3) with the positive side's k_u, cross zero, reload toward the
    #    negative peak (-2, f_m2), reverse at d = -1, unload, and reload positive: aim at I first
    dz3 = 3 - f3 / ku_p
    kr3 = f_m2 / (-2 - dz3)
    fm1 = kr3 * (-1 - dz3)
    dz4 = -1 - fm1 / ku_n
    kr4 = f3 / (3 - dz4)
    # 7) from I on toward the peak (6, f6), then primary to 7
    f45 = f3 + (f6 - f3) / (6 - 3) * (4.5 - 3)
    f7 = FY + K2 * (7 - DY)
    path = [6.0, dz1, -DC, -2.0, dz2, 3.0, dz3, -1.0, dz4, 2.0, 3.0, 4.5, 6.0, 7.0]
    expected = [f6, 0.0, -FC, f_m2, 0.0, f3, 0.0, fm1, 0.0, kr4 * (2 - dz4), f3, f45, f6, f7]
    np.testing.assert_allclose(forces(path), expected, rtol=1e-10, atol=1e-10)
    # a point inside a branch is on its straight line (check one per branch)
    mid = forces([6.0, 4.0, 0.5 * (dz1 - DC)])
    np.testing.assert_allclose(mid, [f6, f6 - ku_p * 2.0, -kr1 * (dz1 - 0.5 * (dz1 - DC))])
    assert kr2 < ku_p and kr1 < K0  # the unloading/reloading lines are ordered as in Takeda's figure


def test_new_peak_on_the_opposite_side_forgets_the_inner_point():
    # Takeda et al. (1970) / Otani (1981): after the spring has gone beyond its largest excursion
    # on one side, reloading toward the other side aims at that side's peak, not at an inner
    # point left by an older, smaller cycle. History: +5 d_y, an inner reversal at +3 d_y on the
    # way back up, then a new negative peak at -5 d_y, then reload positive.
    f20 = FY + K2 * (20 - DY)
    ku20 = KY * (DY / 20.0) ** GAM
    dz1 = 20 - f20 / ku20
    f_m2 = -(FC + K1 * (2 - DC))
    dz2 = -2 + (-f_m2) / ((-f_m2 + FC) / (2 + DC))
    f12 = f20 / (20 - dz2) * (12 - dz2)  # inner point I = (12, f12) on the reloading line
    dz3 = 12 - f12 / ku20
    fm20 = -f20
    dz4 = -20 + f20 / ku20  # unloading from the new negative peak (-20, -f20)
    kr = f20 / (20 - dz4)   # reloading aims at the positive peak (20, f20), not at I
    path = [20.0, dz1, -2.0, dz2, 12.0, dz3, -20.0, dz4, 12.0, 20.0, 21.0]
    expected = [f20, 0.0, f_m2, 0.0, f12, 0.0, fm20, 0.0, kr * (12 - dz4), f20, f20 + K2]
    np.testing.assert_allclose(forces(path), expected, rtol=1e-10, atol=1e-10)
    assert abs(kr * (12 - dz4) - f12) > 0.05 * f12  # aiming at I would give a different force


def test_small_reversal_reloads_along_the_unloading_line_then_resumes_primary():
    # unload from the peak (6, f6) to d = 5 (force still > 0), then load again: back along the same
    # line to the peak and on along the primary curve.
    f6 = FY + K2 * 2
    ku = KY * (DY / 6.0) ** GAM
    f = forces([6.0, 5.0, 5.5, 6.0, 6.5])
    np.testing.assert_allclose(f, [f6, f6 - ku, f6 - 0.5 * ku, f6, f6 + 0.5 * K2], rtol=1e-12)


def test_energy_dissipated_per_cycle():
    # closed cycles d: 0 -> +A -> -A -> 0; the loop integral of F dd is the dissipated energy:
    # zero below cracking (elastic), positive once cracked, and growing with amplitude.
    def cycle_energy(amp, repeats=2):
        d = np.concatenate([np.linspace(0, amp, 200), np.linspace(amp, -amp, 400),
                            np.linspace(-amp, 0, 200)])
        d = np.tile(d, repeats)
        f = forces(d)
        e = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(d))
        return e / repeats

    assert cycle_energy(0.9) == pytest.approx(0.0, abs=1e-9)
    energies = [cycle_energy(a) for a in (2.0, 4.0, 6.0, 8.0)]
    assert all(e > 0 for e in energies)
    assert all(b > a for a, b in zip(energies, energies[1:]))
    # no cycle can dissipate more than the elastic-perfectly-plastic bound 4 F_max A
    for a, e in zip((2.0, 4.0, 6.0, 8.0), energies):
        assert e < 4 * forces([a])[0] * a


def test_walk_is_path_independent_within_a_branch():
    # Newton iterations move the trial state from the committed one in one call: one big step must
    # equal many small steps along a monotone path (here across 3 branch changes).
    s1 = takeda.init_state(P, np.zeros(takeda.NSTATE))
    takeda.walk(P, s1, 6.0)
    s2 = s1.copy()
    f_big = takeda.walk(P, s1, -3.0)
    for d in np.linspace(6.0, -3.0, 97)[1:]:
        f_small = takeda.walk(P, s2, d)
    assert f_big == pytest.approx(f_small, rel=1e-12)
    np.testing.assert_allclose(s1, s2, rtol=1e-12, atol=1e-12)


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="d_c < d_y"):
        takeda.takeda_params(2.0, 10.0, 1.0, 25.0, 0.5)
    with pytest.raises(ValueError, match="k0 > k1"):
        takeda.takeda_params(1.0, 10.0, 2.0, 30.0, 0.5)


def newmark_reference(m, c, p, ag, dt, nsub):
    """Independent pure-Python Newmark-Newton SDOF with a Takeda spring (Chopra Table 5.7.2)."""
    s = takeda.init_state(p, np.zeros(takeda.NSTATE))
    u = v = 0.0
    a = -ag[0]
    out = [0.0]
    h = dt / nsub
    for k in range(len(ag) - 1):
        for j in range(nsub):
            g = ag[k] + (j + 1) / nsub * (ag[k + 1] - ag[k])
            ut = u + h * v
            for _ in range(50):
                sc = s.copy()
                f = takeda.walk(p, sc, ut)
                kt = sc[takeda.KT]
                at = 4 / h**2 * (ut - u) - 4 / h * v - a
                vt = 2 / h * (ut - u) - v
                r = -m * g - m * at - c * vt - f
                if abs(r) < 1e-9 * m * 9.80665:
                    break
                ut += r / (kt + 2 / h * c + 4 / h**2 * m)
            takeda.walk(p, s, ut)
            a, v, u = at, vt, ut
        out.append(u)
    return np.array(out)


def test_nonlinear_sdof_kernel_matches_independent_reference():
    gm = read_two_column(DATA / "chopra" / "elcentro_chopra.csv")
    m = 1.0e5
    T = 0.5
    k0 = (2 * math.pi / T) ** 2 * m
    w = m * 9.80665
    # cracking at 0.05 W, yield at 0.15 W with secant 0.4 k0, post-yield 1 % k0
    dc = 0.05 * w / k0
    dy = 0.15 * w / (0.4 * k0)
    p = takeda.takeda_params(dc, 0.05 * w, dy, 0.15 * w, 0.01 * k0)
    model = StoreyModel.from_buildings([dict(bid=1, mass=[m], height=[3.0], flex=p,
                                             shear=takeda.rigid_params())])
    zeta = 0.03
    c = 2 * zeta / (2 * math.pi / T) * k0
    r = simulate(model, gm.acc, None, gm.dt, SolverOptions(damping_ratio=zeta, p_delta=False,
                                                           substeps=2, output_dt=gm.dt))
    ref = newmark_reference(m, c, p, gm.acc, gm.dt, 2)
    u = r.disp[0, 0].astype(float)
    assert np.max(np.abs(ref)) > 2 * dy  # really nonlinear
    # float32 storage of the history: 1e-6 relative
    np.testing.assert_allclose(u, ref, atol=1e-6 * np.max(np.abs(ref)))
    assert r.counts[0, 0] == 0
