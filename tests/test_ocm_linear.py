"""Linear verification of the OCM time integrator and eigen analysis (analytic / textbook values)."""

import math
from pathlib import Path

import numpy as np
import pytest

from solvers.ocm.ground_motion import read_two_column
from solvers.ocm.storey import SolverOptions, StoreyModel, simulate
from solvers.ocm.takeda import linear_params, rigid_params

DATA = Path(__file__).parent / "data" / "ground_motion"


def sdof(k, m=1.0, h=3.0):
    return StoreyModel.from_buildings([dict(bid=1, mass=[m], height=[h], flex=linear_params(k),
                                            shear=rigid_params())])


def test_linear_sdof_el_centro_matches_chopra():
    # Chopra, Dynamics of Structures, Fig. 6.4.1 / Example 6.4: Tn = 0.5 s, zeta = 2 %,
    # El Centro 1940 NS (the book's own digitisation): D = 2.67 in = 6.78 cm. Chopra integrates the
    # piecewise-linear excitation exactly; 4 Newmark sub-steps per 0.02 s record step (dt = T/100)
    # leave a period error of (w dt)^2/12 = 0.03 %, so 1 % is a fair bound for the digitisation and
    # the book's 3-digit value.
    gm = read_two_column(DATA / "chopra" / "elcentro_chopra.csv")
    assert gm.dt == pytest.approx(0.02) and gm.meta["file_units"] == "g"
    m, tn = 1.0, 0.5
    k = (2 * math.pi / tn) ** 2 * m
    opt = SolverOptions(damping_ratio=0.02, p_delta=False, substeps=4, output_dt=gm.dt)
    r = simulate(sdof(k, m), gm.acc, None, gm.dt, opt)
    peak = float(np.max(np.abs(r.disp[0, 0])))
    assert peak == pytest.approx(0.0678, rel=0.01)
    assert r.counts[0, 0] == 0
    # the kernel takes its peaks at every solver step: never below the record-step history, and
    # converged in the sub-steps (Newmark with dt -> 0 gives 6.825 cm; the record-step samples
    # of this run peak at 6.793 cm, 0.5 % low)
    kernel_peak = r.roof_max[0] * 3.0
    assert kernel_peak >= peak
    fine = simulate(sdof(k, m), gm.acc, None, gm.dt,
                    SolverOptions(damping_ratio=0.02, p_delta=False, substeps=32, output_dt=gm.dt))
    assert fine.roof_max[0] * 3.0 == pytest.approx(0.06825, rel=2e-4)
    assert kernel_peak == pytest.approx(fine.roof_max[0] * 3.0, rel=1e-3)
    assert fine.t_peak[0] == pytest.approx(2.3525, abs=0.02 / 32)


def test_newmark_average_acceleration_period_elongation():
    # Free vibration after a one-sample acceleration pulse. The average-acceleration scheme is
    # undamped and its discrete period is T' = T (w dt / 2) / arctan(w dt / 2) (e.g. Chopra
    # Sec. 5.5 / Hughes Ch. 9). With w dt = 0.5 the elongation is 2.05 %; measuring the mean period
    # over 20 cycles from linearly interpolated zero crossings is accurate to ~1e-4, so a 0.1 %
    # tolerance separates the scheme's period from the exact one.
    T = 1.0
    w = 2 * math.pi / T
    dt = 0.5 / w
    k = w * w
    nt = int(25 * T / dt)
    ag = np.zeros(nt + 1)
    ag[1] = 1.0
    opt = SolverOptions(damping_ratio=0.0, p_delta=False, substeps=1, output_dt=dt)
    r = simulate(sdof(k), ag, None, dt, opt)
    u = r.disp[0, 0].astype(float)
    t = r.time
    i = np.flatnonzero((u[2:-1] > 0) & (u[3:] <= 0)) + 2  # downward zero crossings after the pulse
    tz = t[i] + dt * u[i] / (u[i] - u[i + 1])
    n_cycles = len(tz) - 1
    assert n_cycles >= 20
    t_num = (tz[-1] - tz[0]) / n_cycles
    expected = T * (w * dt / 2) / math.atan(w * dt / 2)
    assert t_num == pytest.approx(expected, rel=1e-3)
    assert abs(t_num - T) / T > 0.015  # the elongation is really there
    # amplitude is conserved (no numerical damping): peaks of the last cycles equal the first
    amp = np.abs(u[2:]).max()
    assert np.abs(u[-int(2 * T / dt):]).max() == pytest.approx(amp, rel=5e-3)


def test_uniform_three_storey_shear_building_periods():
    # m = 1e5 kg per floor, k = 1e8 N/m per storey: w^2 = (k/m) * eig([[2,-1,0],[-1,2,-1],[0,-1,1]])
    # = 1000 * (0.19806, 1.55496, 3.24698): T = 0.44646, 0.15934, 0.11027 s (quoted to 5 decimals: half a unit, 5e-6 s, is the tolerance).
    m, k = 1e5, 1e8
    model = StoreyModel.from_buildings([dict(bid=7, mass=[m] * 3, height=[3.0] * 3,
                                             flex=linear_params(k), shear=rigid_params())])
    T, modes = model.eigen(0)
    for d in range(2):
        np.testing.assert_allclose(T[d], [0.44646, 0.15934, 0.11027], rtol=0, atol=5e-6)
        # mass-normalised: phi^T M phi = I
        np.testing.assert_allclose(modes[d].T @ np.diag([m] * 3) @ modes[d], np.eye(3), atol=1e-9)
    # same building with a flexural and a shear spring in series, each of stiffness 2k
    model2 = StoreyModel.from_buildings([dict(bid=8, mass=[m] * 3, height=[3.0] * 3,
                                              flex=linear_params(2 * k), shear=linear_params(2 * k))])
    np.testing.assert_allclose(model2.eigen(0)[0][0], [0.44646, 0.15934, 0.11027], rtol=0, atol=5e-6)


def test_free_vibration_of_three_storey_building_is_first_mode_period():
    # Released from the first mode shape (built by a slow static push is awkward), we instead check
    # that the dominant period of the roof response to a short pulse equals one of the modal periods.
    m, k = 1e5, 1e8
    model = StoreyModel.from_buildings([dict(bid=7, mass=[m] * 3, height=[3.0] * 3,
                                             flex=linear_params(k), shear=rigid_params())])
    dt = 0.002
    ag = np.zeros(int(20 / dt) + 1)
    ag[1:6] = 1.0
    r = simulate(model, ag, None, dt, SolverOptions(damping_ratio=0.0, p_delta=False,
                                                    output_dt=dt))
    u = r.disp[2, 0].astype(float)
    spec = np.abs(np.fft.rfft(u * np.hanning(u.size)))
    f = np.fft.rfftfreq(u.size, dt)
    f1 = f[np.argmax(spec)]
    # frequency resolution 0.05 Hz on 20 s: the first-mode frequency 2.2398 Hz within 0.05 Hz
    assert abs(f1 - 1 / 0.44646) < 0.05


def test_zero_mass_is_a_clear_error():
    with pytest.raises(ValueError, match=r"bid=3.*floor mass.*not > 0"):
        StoreyModel.from_buildings([dict(bid=3, mass=[1e5, 0.0], height=[3.0, 3.0],
                                         flex=linear_params(1e8), shear=rigid_params())])
