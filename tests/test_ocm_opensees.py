"""Independent cross-check of the OCM integrator and Takeda springs against OpenSeesPy.

The same SDOF (one storey, a Takeda spring) is built in OpenSees as a zeroLength element with the
``Hysteretic`` material on the same trilinear backbone (pinching off, no damage, unloading exponent
beta = gamma = 0.4), Newmark average acceleration with Newton iterations, stiffness-proportional
damping on the initial stiffness, under Chopra's El Centro record. What can be made equal and what
cannot:

* linear response: identical equations, so the histories agree to round-off;
* unloading stiffness: OpenSees degrades ``k0 (d_m / d_c)^-beta`` from the first backbone point,
  Takeda (ours) ``K_y (d_y / d_m)^gamma`` with ``K_y`` the yield-to-opposite-crack slope; the two
  coincide when cracking is at the yield point, so the nonlinear check uses a near-bilinear
  backbone (F_c = 0.99 F_y);
* inner loops: ``Hysteretic`` always reloads toward the side's peak, Takeda first toward the last
  inner reversal point (rule 4 in solvers/ocm/takeda.py). The peak comes before any inner loop
  here; the residual drift differs (about 35 % in this case), so it is not compared.

Needs OpenSeesPy (test extra) and the system BLAS/LAPACK it links (Debian: libblas3 liblapack3);
without them the test is skipped, unless TSUNAMICITY_REQUIRE_OPENSEES=1 (set by .ci/run when it
could install them) makes that a failure.
"""

import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

from solvers.ocm import takeda
from solvers.ocm.ground_motion import read_two_column
from solvers.ocm.storey import SolverOptions, StoreyModel, simulate

DATA = Path(__file__).parent / "data" / "ground_motion"


def _opensees():
    try:
        import openseespy.opensees as ops
    except (ImportError, RuntimeError) as exc:  # RuntimeError: its shared libraries are missing
        if os.environ.get("TSUNAMICITY_REQUIRE_OPENSEES") == "1":
            raise
        pytest.skip(f"OpenSeesPy cannot be imported here ({exc}); pip install openseespy and "
                    "apt-get install libblas3 liblapack3")
    return ops


M, T, ZETA, NSUB = 1.0e5, 0.5, 0.03, 4
K0 = (2 * math.pi / T) ** 2 * M
W = M * 9.80665


def opensees_sdof(ops, dc, fc, dy, fy, k2, gm):
    """Peak |u| over all solver steps and the record-step history of the OpenSees SDOF."""
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ops.node(1, 0.0)
    ops.node(2, 0.0)
    ops.fix(1, 1)
    ops.mass(2, M)
    d3 = 100 * dy  # the backbone's third point far out: beyond it OpenSees extends the last slope
    f3 = fy + k2 * (d3 - dy)
    ops.uniaxialMaterial("Hysteretic", 1, fc, dc, fy, dy, f3, d3, -fc, -dc, -fy, -dy, -f3, -d3,
                         1.0, 1.0, 0.0, 0.0, 0.4)
    ops.element("zeroLength", 1, 1, 2, "-mat", 1, "-dir", 1, "-doRayleigh", 1)
    ops.rayleigh(0.0, 0.0, 2 * ZETA / (2 * math.pi / T), 0.0)
    ops.timeSeries("Path", 1, "-dt", gm.dt, "-values", *gm.acc.tolist())
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.test("NormDispIncr", 1e-12, 50)
    ops.algorithm("Newton")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    hist, peak = [0.0], 0.0
    for _ in range(gm.acc.size - 1):
        for _ in range(NSUB):
            assert ops.analyze(1, gm.dt / NSUB) == 0
            peak = max(peak, abs(ops.nodeDisp(2, 1)))
        hist.append(ops.nodeDisp(2, 1))
    ops.wipe()
    return peak, np.array(hist)


def ours_sdof(p, gm):
    model = StoreyModel.from_buildings([dict(bid=1, mass=[M], height=[3.0], flex=p,
                                             shear=takeda.rigid_params())])
    r = simulate(model, gm.acc, None, gm.dt, SolverOptions(damping_ratio=ZETA, p_delta=False,
                                                           substeps=NSUB, output_dt=gm.dt))
    assert r.counts[0, 0] == 0
    return r.roof_max[0] * 3.0, r.disp[0, 0].astype(float)


@pytest.mark.parametrize("case", ["linear", "near_bilinear"])
def test_sdof_el_centro_matches_opensees(case):
    ops = _opensees()
    gm = read_two_column(DATA / "chopra" / "elcentro_chopra.csv")
    fy = (10.0 if case == "linear" else 0.15) * W
    fc = 0.99 * fy
    dc = fc / K0
    dy = dc + (fy - fc) / (0.9 * K0)
    k2 = 0.01 * K0
    p = takeda.takeda_params(dc, fc, dy, fy, k2, 0.4)
    peak_ours, hist_ours = ours_sdof(p, gm)
    peak_ops, hist_ops = opensees_sdof(ops, dc, fc, dy, fy, k2, gm)
    if case == "linear":
        # same equations: float32 storage of our history is the only difference
        np.testing.assert_allclose(hist_ours, hist_ops, atol=1e-6 * peak_ops)
        assert peak_ours == pytest.approx(peak_ops, rel=1e-9)
    else:
        assert peak_ops > 5 * dy  # well into the nonlinear range
        # unloading stiffnesses differ by (d_c/d_y)^0.4 ~ 0.4 % at this backbone: 1 % on the peak
        assert peak_ours == pytest.approx(peak_ops, rel=0.01)


# ------------------------------------------------------------------ member-level frames
def _frames(case):
    from solvers.ocm.design import DesignConfig, design_building

    cfg = DesignConfig()
    if case == "portal":  # one bay, one storey (6 m x 6 m, 3.5 m high)
        return design_building(1, 6.0, 6.0, 36.0, 3.5, 1, cfg), cfg
    # three bays (18 m / 6 m) by two, five storeys of 3.5 m
    return design_building(2, 18.0, 12.0, 216.0, 17.5, 5, cfg), cfg


def _linear_springs(model):
    """The model with every spring linear at its initial stiffness (elastic verification)."""
    for e in range(model.springs.shape[0]):
        for c in range(3):
            p = model.springs[e, c]
            if p[0] > 0.0:
                k0 = p[1] / p[0]
                model.springs[e, c] = takeda.linear_params(k0, d_ref=1.0)
    return model


def _near_bilinear(model):
    """Flexural springs that crack at 0.99 of their yield moment with the yield secant as the
    initial stiffness (where Hysteretic's and Takeda's unloading stiffnesses differ by
    (d_c / d_y)^0.4 ~ 0.4 %); shear springs linear."""
    for e in range(model.springs.shape[0]):
        for c in range(2):
            dc, fc, dy, fy, k2, gam = model.springs[e, c]
            k0 = fy / dy  # the yield secant; then half of it over the last 1 % to the yield
            model.springs[e, c] = takeda.takeda_params(0.99 * dy, 0.99 * fy, 1.01 * dy, fy,
                                                       min(k2, 0.05 * k0), gam)
        p = model.springs[e, 2]
        model.springs[e, 2] = takeda.linear_params(p[1] / p[0], d_ref=1.0)
    return model


def _compare_frame(ops, sk, cfg, model, pga, duration, nsub=2):
    from solvers.ocm import members as mm
    from solvers.ocm.opensees_frame import OpenSeesFrame
    from solvers.ocm.run import load_motion

    knet = DATA / "knet"
    ae, _, dt, _ = load_motion([knet / "AOM0051801241951.EW"], scale_pga=pga, duration=duration)
    ae = np.append(ae, 0.0)  # OpenSees' Path series is 0 at its very last instant
    opt = SolverOptions(p_delta=False, substeps=nsub, output_dt=dt)
    ours = mm.simulate_members(model, ae, None, dt, opt)
    assert ours.counts[0, 0] == 0
    frame = OpenSeesFrame(ops, model, 0, sk.xs)
    frame.gravity()
    T = frame.periods(3)
    ct = math.cos(sk.angle)
    w1 = 2 * math.pi / ours.periods[0, 0, 0]
    t0 = time.perf_counter()
    hist, peak = frame.transient(ct * ae, dt, nsub, 0.0, 2 * 0.03 / w1)
    _compare_frame.opensees_transient_s = time.perf_counter() - t0  # for the benchmark script
    ops.wipe()
    ux = (ct * ours.disp[:, 0] + math.sin(sk.angle) * ours.disp[:, 1]).astype(float)
    roof_ours = ours.roof_dir_max[0, 0] * sk.height
    return ours, T, hist, peak, ux, roof_ours


@pytest.mark.parametrize("case", ["portal", "five_storey"])
def test_member_frame_periods_match_opensees(case):
    # the designed frame after gravity: lateral periods of the member model (static condensation
    # of the joint DOFs) against OpenSees' eigen analysis of the same frame
    ops = _opensees()
    from solvers.ocm import members as mm
    from solvers.ocm.opensees_frame import OpenSeesFrame

    sk, cfg = _frames(case)
    model = mm.build_member_model([sk], cfg)
    _, _, _, _, _, lat_k, gres = mm.frame_initial_state(model, p_delta=False)
    assert gres.max() < 1e-9  # gravity in equilibrium
    ms = model.mass[:sk.n]
    w2 = np.sort(np.linalg.eigvalsh(lat_k[0] / np.sqrt(np.outer(ms, ms))))
    frame = OpenSeesFrame(ops, model, 0, sk.xs)
    frame.gravity()
    T = frame.periods(3)
    ops.wipe()
    np.testing.assert_allclose(2 * np.pi / np.sqrt(w2[:T.size]), T, rtol=1e-4)


def test_portal_linear_history_matches_opensees():
    ops = _opensees()
    from solvers.ocm import members as mm

    sk, cfg = _frames("portal")
    model = _linear_springs(mm.build_member_model([sk], cfg))
    ours, T, hist, peak, ux, roof = _compare_frame(ops, sk, cfg, model, 1.0, 5.0)
    np.testing.assert_allclose(ours.periods[0, 0, :1], T, rtol=1e-4)
    # float32 storage of our history; rigid zones and ties 1e6 times stiffer in OpenSees
    np.testing.assert_allclose(ux[-1], hist[-1], atol=1e-4 * peak[-1])
    assert roof == pytest.approx(peak[-1], rel=1e-4)


def test_portal_nonlinear_peak_matches_opensees():
    # near-bilinear end springs: both hinges form; peaks within 5 % (measured -0.2 %; the
    # three-bay five-storey frame: +1.6 % at the roof, benchmarks/verify_members_opensees.py)
    ops = _opensees()
    from solvers.ocm import members as mm

    sk, cfg = _frames("portal")
    model = _near_bilinear(mm.build_member_model([sk], cfg))
    ours, T, hist, peak, ux, roof = _compare_frame(ops, sk, cfg, model, 8.0, 5.0)
    assert (ours.first_yield[:, :2] >= 0).sum() >= 4  # hinges at both ends of both columns
    assert peak[-1] / sk.height > 0.005  # beyond the design drift limit
    assert roof == pytest.approx(peak[-1], rel=0.05)
