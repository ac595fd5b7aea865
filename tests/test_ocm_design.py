"""Arrow (iii) skeleton generator: design check, period, condensation, model file, bad input."""


import netCDF4
import numpy as np
import pytest

from solvers.ocm.condense import condense_building
from solvers.ocm.design import DesignConfig, check_design, design_building
from solvers.ocm.frame import solve_frame
from solvers.ocm.model_file import read_models, write_models
from solvers.ocm.storey import StoreyModel

CFG = DesignConfig()


@pytest.fixture(scope="module")
def mid_rise():
    # a 5-storey RC frame on a 30 m x 18 m footprint (90 % of its rectangle), 17.5 m high
    return design_building(11, 30.0, 18.0, 0.9 * 30 * 18, 17.5, 5, CFG, angle=0.4,
                           centroid=(1000.0, 2000.0))


def test_generated_building_passes_its_design_check(mid_rise):
    sk = mid_rise
    assert sk.design["ok"]
    chk = check_design(sk, CFG)  # recomputed from the stored members, not from the sizing loop
    assert chk["ok"], chk
    # drift angle under C0 = 0.2 with the Ai distribution at most 1/200 in both directions
    assert chk["drift"].max() <= 1 / 200
    # Ai at the base is 1 and grows upwards; the base shear coefficient is C0 Rt (T = 0.35 s < Tc)
    assert sk.storey["Ai"][0] == pytest.approx(1.0)
    assert np.all(np.diff(sk.storey["Ai"]) > 0)
    assert sk.storey["Q"][0] == pytest.approx(0.2 * sk.storey["weight_above"][0])
    # the grid: spans near 6 m (30/5 = 6 m, 18/3 = 6 m) and members as expected
    assert (sk.design["nx_spans"], sk.design["ny_spans"]) == (5, 3)
    m = sk.members
    assert (m["kind"] == 0).sum() == 5 * 6 * 4
    assert (m["kind"] == 1).sum() == 5 * 5 * 4 and (m["kind"] == 2).sum() == 5 * 6 * 3
    # strengths are ordered as the spring model needs: cracking < yield, shear > flexural demand
    assert np.all(m["Mc"] < m["My"]) and np.all(m["Qc"] < m["Qsu"])
    assert np.all((m["alpha_y"] > 0.05) & (m["alpha_y"] < 0.6))
    # total floor mass = floor weight x footprint area / g
    assert sk.storey["mass"].sum() == pytest.approx(5 * 12e3 * 486.0 / 9.80665)


def test_first_period_near_the_code_estimate(mid_rise):
    # Japanese code estimate T = 0.02 H (RC). The code formula is an empirical, deliberately short
    # estimate for real buildings (walls included) and the code accepts analytical periods above
    # it; bare frames of the same strength are more flexible. We require 0.5 <= T1 / (0.02 H)
    # <= 2 (generated buildings of 1-10 storeys give 1.1-1.8, see the report).
    cond = condense_building(mid_rise, CFG)
    T, _ = StoreyModel.from_buildings([cond]).eigen(0)
    ratio = T[:, 0] / (0.02 * mid_rise.height)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    tall = design_building(12, 40.0, 24.0, 900.0, 35.0, 10, CFG)
    T10, _ = StoreyModel.from_buildings([condense_building(tall, CFG)]).eigen(0)
    assert np.all(np.abs(T10[:, 0] / 0.7 - 1) < 0.5), T10[:, 0]


def test_condensed_storey_springs_are_consistent(mid_rise):
    cond = condense_building(mid_rise, CFG)
    for d in range(2):
        dg = cond["diagnostics"][d]
        assert np.all(dg["Qc"] < dg["Qy"]) and np.all(dg["Ky"] < dg["Ke"])
        # designed for flexure: the storey shear strength of the columns exceeds the mechanism's
        assert np.all(dg["qsu"] > dg["Qy"])
        # the storey yield strength exceeds the design shear (C0 = 0.2 with overstrength)
        assert np.all(dg["Qy"] > mid_rise.storey["Q"])


def test_member_level_shear_building_condenses_to_its_periods():
    # The member path end to end: a 3-storey skeleton (4 columns) made into a shear building --
    # beams 1e6 times stiffer, no axial or shear deformation, no rigid zones, columns with
    # 4 x 12 EI / h^3 = 1e8 N/m per storey, floors 1e5 kg -- must give the analytic periods
    # 0.44646, 0.15934, 0.11027 s (half a unit of the 5th decimal; beam flexibility 1e-6).
    sk = design_building(3, 6.0, 6.0, 36.0, 9.0, 3, CFG)
    m = sk.members
    col = m["kind"] == 0
    h = 3.0
    m["I"][col] = 1e8 / 4 * h ** 3 / (12 * m["E"][col])
    m["I"][~col] *= 1e6
    m["ka"][col] *= 1e6
    m["ks"] *= 1e6
    m["ra"][:] = 0.0
    m["rb"][:] = 0.0
    sk.storey["mass"] = np.full(3, 1e5)
    T, _ = StoreyModel.from_buildings([condense_building(sk, CFG)]).eigen(0)
    for d in range(2):
        np.testing.assert_allclose(T[d], [0.44646, 0.15934, 0.11027], rtol=0, atol=5e-6)


def test_frame_portal_analytic():
    # fixed-base portal, two columns EI, h = 3 m: rigid beam k = 24 EI / h^3; with rigid zones of
    # 0.5 m at both column ends the flexible length is 2 m: k = 24 EI / 2^3; face moments V L_f / 2
    EI, h = 1e8, 3.0
    for ra, rb, lf in ((0.0, 0.0, 3.0), (0.5, 0.5, 2.0)):
        col = dict(EI=np.full((1, 2), EI), EA=np.full((1, 2), 1e16),
                   ra=np.full((1, 2), ra), rb=np.full((1, 2), rb))
        beam = dict(EI=np.full((1, 1), 1e18))
        r = solve_frame([0.0, 6.0], [0.0, h], col, beam, np.array([1e5]))
        assert 1e5 / r.u[0, 0] == pytest.approx(24 * EI / lf ** 3, rel=1e-6)
        np.testing.assert_allclose(r.col_m[0, :, :, 0], 5e4 * lf / 2, rtol=1e-6)
    # gravity on a beam between rigid columns with 0.5 m rigid zones: fixed-end face moments
    # q L_f^2 / 12 with L_f = 5 m
    col = dict(EI=np.full((1, 2), 1e16), EA=np.full((1, 2), 1e16))
    beam = dict(EI=np.full((1, 1), 1e8), ra=np.full((1, 1), 0.5), rb=np.full((1, 1), 0.5),
                q=np.full((1, 1), 1e4))
    r = solve_frame([0.0, 6.0], [0.0, h], col, beam, np.array([0.0]))
    np.testing.assert_allclose(r.beam_m[0, 0, :, 0], [1e4 * 25 / 12, -1e4 * 25 / 12], rtol=1e-6)
    np.testing.assert_allclose(r.col_n[0, :, 0], 3e4, rtol=1e-9)  # each column carries q L / 2


def test_model_file_roundtrip_and_zero_mass(tmp_path, mid_rise):
    small = design_building(5, 10.0, 8.0, 70.0, 6.0, 2, CFG)
    path = write_models(tmp_path / "models.nc", [mid_rise, small], CFG, history="test")
    sks, cfg, attrs = read_models(path)
    assert [s.bid for s in sks] == [11, 5] and cfg == CFG
    np.testing.assert_array_equal(sks[0].members["My"], mid_rise.members["My"])
    assert sks[0].angle == pytest.approx(0.4) and sks[0].centroid == (1000.0, 2000.0)
    with netCDF4.Dataset(path, "a") as ds:
        start = int(ds["storey_start"][1])
        ds["storey_mass"][start + 1] = 0.0
    with pytest.raises(ValueError, match=r"models\.nc, building bid=5: floor mass .* not > 0"):
        read_models(path)


def test_bad_buildings_are_clear_errors():
    with pytest.raises(ValueError, match=r"layer\.shp, building bid=7: height 0\.0 m is not > 0"):
        design_building(7, 10.0, 8.0, 80.0, 0.0, 1, CFG, source="layer.shp")
    with pytest.raises(ValueError, match=r"bid=8: storeys = 0"):
        design_building(8, 10.0, 8.0, 80.0, 3.0, 0, CFG)
    with pytest.raises(ValueError, match=r"bid=9: degenerate footprint"):
        design_building(9, 10.0, 0.0, 0.0, 3.0, 1, CFG)
    with pytest.raises(ValueError, match="unknown design parameters"):
        DesignConfig.from_dict({"floor_wieght": 1.0})


def test_design_config_overrides_defaults():
    heavy = DesignConfig.from_dict({"floor_weight": 14e3, "C0": 0.3})
    a = design_building(1, 30.0, 18.0, 486.0, 17.5, 5, CFG)
    b = design_building(1, 30.0, 18.0, 486.0, 17.5, 5, heavy)
    assert b.storey["Q"][0] == pytest.approx(a.storey["Q"][0] * 14 / 12 * 1.5)
    assert b.storey["mass"][0] == pytest.approx(a.storey["mass"][0] * 14 / 12)
    assert check_design(b, heavy)["ok"]


def test_stiffness_factor_Fs():
    # Notification 1792: R_s = r_s / mean(r_s), F_s = 1 if R_s >= 0.6 else 2 - R_s / 0.6
    from solvers.ocm.design import stiffness_factor_Fs

    fs = stiffness_factor_Fs([0.004, 0.004, 0.004, 0.012])  # a soft top storey: r_s 1/3 of others
    rs = np.array([1, 1, 1, 1 / 3])
    Rs = rs / rs.mean()
    np.testing.assert_allclose(fs, [1.0, 1.0, 1.0, 2.0 - Rs[3] / 0.6])
    assert fs[3] == pytest.approx(1.3333333333)


def _joint_ratios(sk):
    """Column-to-beam yield moment ratios at the interior joints, recomputed from the members."""
    m = sk.members
    out = []
    for f in range(1, sk.n):
        for i in range(1, sk.xs.size - 1):
            for j in range(1, sk.ys.size - 1):
                col = m["My"][(m["kind"] == 0) & ((m["level"] == f) | (m["level"] == f + 1))
                              & (m["ix"] == i) & (m["iy"] == j)].sum()
                bx = m["My"][(m["kind"] == 1) & (m["level"] == f) & (m["iy"] == j)
                             & ((m["ix"] == i) | (m["ix"] == i - 1))].sum()
                out.append(col / bx)
    return np.array(out)


def test_strong_column_weak_beam_and_ultimate_capacity(mid_rise):
    # the default design: every interior joint has sum My,col >= sum My,beam ...
    r = _joint_ratios(mid_rise)
    assert r.size == 4 * 4 * 2 and r.min() >= 1.0 - 1e-6
    chk = check_design(mid_rise, CFG)
    assert chk["column_beam_ratio"] >= 1.0 - 1e-6 and chk["Qu_ratio"] >= 1.0 - 1e-6
    assert mid_rise.design["column_beam_ratio"] == pytest.approx(chk["column_beam_ratio"], rel=1e-6)
    # ... which the bending design alone does not give: without the check, weak columns
    weak = design_building(11, 30.0, 18.0, 0.9 * 30 * 18, 17.5, 5,
                           DesignConfig(column_beam_strength_ratio=0.0))
    assert _joint_ratios(weak).min() < 0.9
    assert not check_design(weak, CFG)["ok"]  # judged by the default rules, it fails
    # a larger D_s (rank FD members, 0.45) demands more capacity: more bars, still passing
    cfg_fd = DesignConfig(Ds=0.45)
    fd = design_building(11, 30.0, 18.0, 0.9 * 30 * 18, 17.5, 5, cfg_fd)
    chk_fd = check_design(fd, cfg_fd)
    assert chk_fd["ok"] and chk_fd["Qu_ratio"] >= 1.0 - 1e-6
    assert fd.members["at"].sum() > mid_rise.members["at"].sum()
