"""Ground-motion readers on real records (tests/data/ground_motion, see its README) and bad input."""

from pathlib import Path

import numpy as np
import pytest

from solvers.ocm import ground_motion as gmod

DATA = Path(__file__).parent / "data" / "ground_motion"
KNET = DATA / "knet"
PEER = DATA / "peer"


@pytest.mark.parametrize("name, comp, pga_gal", [
    ("AOM0051801241951.NS", "NS", 28.821), ("AOM0051801241951.EW", "EW", 29.07),
    ("AOM0051801241951.UD", "UD", 11.817), ("CHB0031412312349.NS", "NS", 8.131),
])
def test_knet_reader_matches_header_peak(name, comp, pga_gal):
    gm = gmod.read_knet(KNET / name)
    # header: 100 Hz; after count * num/den and removing the mean, max|a| is the stated Max. Acc.
    assert gm.dt == pytest.approx(0.01)
    assert gm.meta["component"] == comp
    assert gm.pga == pytest.approx(pga_gal * 0.01, abs=0.0006 * 0.01 + 1e-6)  # 3 decimals in gal
    assert abs(gm.acc.mean()) < 1e-12
    dur = 95 if name.startswith("AOM") else 60
    assert gm.npts == dur * 100  # Duration Time(s) x Sampling Freq


def test_knet_set_and_auto_format():
    s = gmod.read_knet_set(KNET / "AOM0051801241951")
    assert set(s) == {"NS", "EW", "UD"}
    assert s["NS"].meta["station"] == "AOM005"
    gm = gmod.read_motion(KNET / "AOM0051801241951.EW")
    assert gm.meta["format"] == "knet"


def test_at2_reader_el_centro():
    gm = gmod.read_at2(PEER / "RSN6_IMPVALL.I_I-ELC180-hor1.AT2")
    # header NPTS= 5372, DT= .0100; PGA 0.281 g is the published value for El Centro 180
    assert gm.npts == 5372 and gm.dt == pytest.approx(0.01)
    assert gm.pga / gmod.G == pytest.approx(0.281, abs=0.0005)
    gm2 = gmod.read_motion(PEER / "RSN763_LOMAP_GIL067.AT2")
    assert gm2.npts == 7999 and gm2.dt == pytest.approx(0.005)


def test_two_column_reader_chopra():
    gm = gmod.read_two_column(DATA / "chopra" / "elcentro_chopra.csv")
    # Chopra's digitisation: 1560 rows every 0.02 s, PGA 0.319 g (App. 6 of Dynamics of Structures)
    assert gm.npts == 1560 and gm.dt == 0.02
    assert gm.pga / gmod.G == pytest.approx(0.3188, abs=1e-4)


def test_broken_knet_header_names_file_and_line(tmp_path):
    lines = (KNET / "CHB0031412312349.NS").read_text().splitlines()
    lines[13] = "Scale Factor      3920/6182761"
    bad = tmp_path / "BAD0001.NS"
    bad.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"BAD0001\.NS, line 14: Scale Factor"):
        gmod.read_knet(bad)
    lines = (KNET / "CHB0031412312349.NS").read_text().splitlines()
    del lines[4]  # a header line missing: the labels shift
    bad.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"line 5: header line .* should start with 'Mag.'"):
        gmod.read_knet(bad)


def test_corrupt_knet_data_is_detected_by_the_stated_peak(tmp_path):
    text = (KNET / "CHB0031412312349.NS").read_text().splitlines()
    text[100] = text[100].replace(text[100].split()[0], str(int(text[100].split()[0]) + 900000), 1)
    bad = tmp_path / "CHB0031412312349.NS"
    bad.write_text("\n".join(text))
    with pytest.raises(ValueError, match="states 8.131 gal"):
        gmod.read_knet(bad)


def test_truncated_at2_and_bad_two_column(tmp_path):
    lines = (PEER / "RSN6_IMPVALL.I_I-ELC180-hor1.AT2").read_text().splitlines()[:100]
    bad = tmp_path / "short.AT2"
    bad.write_text("\n".join(lines))
    with pytest.raises(ValueError, match="NPTS=5372 but only"):
        gmod.read_at2(bad)
    bad2 = tmp_path / "uneven.txt"
    bad2.write_text("time acc(g)\n0 0\n0.01 0.1\n0.03 0.2\n0.04 0.0\n")
    with pytest.raises(ValueError, match="not uniform"):
        gmod.read_two_column(bad2)
    bad3 = tmp_path / "nounits.txt"
    bad3.write_text("0 0\n0.01 0.1\n0.02 0.2\n")
    with pytest.raises(ValueError, match="units"):
        gmod.read_two_column(bad3)
    assert gmod.read_two_column(bad3, units="gal").pga == pytest.approx(0.002)


def test_scaling_and_baseline_correction():
    ns = gmod.read_knet(KNET / "AOM0051801241951.NS")
    ew = gmod.read_knet(KNET / "AOM0051801241951.EW")
    sns, sew = gmod.scale_to_pga([ns, ew], 3.0)
    assert max(sns.pga, sew.pga) == pytest.approx(3.0)
    assert sns.pga / sew.pga == pytest.approx(ns.pga / ew.pga)  # one factor for both
    # baseline: a record with an added constant offset (a classic instrument shift) has a velocity
    # that drifts linearly; after order-1 correction the end velocity is ~0 and the correction
    # changed the record by no more than the offset.
    off = gmod.GroundMotion(ns.acc + 0.01, ns.dt, dict(ns.meta))
    v_raw = np.cumsum(off.acc) * off.dt
    c = gmod.baseline_correct(off, order=1)
    v = np.concatenate([[0], np.cumsum(0.5 * (c.acc[1:] + c.acc[:-1]) * c.dt)])
    assert abs(v_raw[-1]) > 0.9
    assert abs(v[-1]) < 0.01 * abs(v_raw[-1])
    with pytest.raises(ValueError):
        gmod.baseline_correct(off, order=5)


def test_horizontal_pair_different_dt():
    a = gmod.GroundMotion(np.sin(np.arange(101) * 0.1), 0.02, {})
    b = gmod.GroundMotion(np.ones(301), 0.01, {})
    e, n, dt = gmod.horizontal_pair(a, b)
    assert dt == 0.01 and e.size == n.size == 301
    assert e[2] == pytest.approx(np.sin(0.1))


def test_arias_window_holds_the_burst_and_is_cut_before_scaling():
    # 40 s of weak noise with a 2 s burst at 21-23 s: the strongest 5 s window contains the burst
    rng = np.random.default_rng(1)
    dt = 0.01
    t = np.arange(4001) * dt
    e = 0.01 * rng.standard_normal(t.size)
    burst = (t >= 21.0) & (t <= 23.0)
    e[burst] += 2.0 * np.sin(2 * np.pi * 2.0 * t[burst])
    n = 0.5 * e
    t0 = gmod.arias_window_start(e, n, dt, 5.0)
    assert 18.0 <= t0 <= 21.0 and t0 + 5.0 >= 23.0
    ae, an, start = gmod.cut_window(e, n, dt, 5.0, "arias")
    assert start == pytest.approx(t0) and ae.size == an.size == 501
    assert ae[0] == 0.0  # tapered in: the building at rest sees no step of ground acceleration
    assert np.max(np.abs(ae)) == pytest.approx(np.max(np.abs(e[burst])))
    # a window as long as the record, or none, is the whole record from 0
    assert gmod.cut_window(e, n, dt, None)[2] == 0.0
    assert gmod.cut_window(e, None, dt, 50.0)[0].size == e.size
    # a given start
    ae, _, start = gmod.cut_window(e, None, dt, 2.0, 10.0)
    assert start == 10.0 and ae.size == 201


def test_bad_window_is_a_clear_error():
    e = np.ones(1001)
    with pytest.raises(ValueError, match="duration 0.0 s must be > 0"):
        gmod.cut_window(e, None, 0.01, 0.0)
    with pytest.raises(ValueError, match="duration -1.0 s must be > 0"):
        gmod.cut_window(e, None, 0.01, -1.0)
    with pytest.raises(ValueError, match="outside the record"):
        gmod.cut_window(e, None, 0.01, 1.0, 10.5)
    with pytest.raises(ValueError, match="neither a number"):
        gmod.cut_window(e, None, 0.01, 1.0, "strongest")


def test_load_motion_scales_the_window_not_the_record():
    from solvers.ocm.run import load_motion

    files = [KNET / "AOM0051801241951.EW", KNET / "AOM0051801241951.NS"]
    ae, an, dt, meta = load_motion(files, scale_pga=12.0, duration=5.0)
    assert max(np.max(np.abs(ae)), np.max(np.abs(an))) == pytest.approx(12.0)
    assert ae.size == 501 and 25.0 < meta["window_start"] < 35.0  # AOM005: peak at 32-33 s
    # the first 5 s (before the S wave) hold a tiny fraction of the window's energy
    first, _, _, _ = load_motion(files, scale_pga=None, duration=5.0, window_start=0.0)
    strong, _, _, _ = load_motion(files, scale_pga=None, duration=5.0)
    assert np.sum(first ** 2) < 1e-3 * np.sum(strong ** 2)


def test_knet_sampling_duration_and_count_must_agree(tmp_path):
    src = (KNET / "CHB0031412312349.NS").read_text().splitlines()
    bad = tmp_path / "BAD0002.NS"
    lines = list(src)
    lines[10] = "Sampling Freq(Hz) 200Hz"  # 60 s at 200 Hz would be 12000 samples, not 6000
    bad.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"BAD0002\.NS, line 12: .*means 12000 samples, but the "
                                         r"file holds 6000"):
        gmod.read_knet(bad)
    bad.write_text("\n".join(src[:-10]))  # truncated: the last 80 samples missing
    with pytest.raises(ValueError, match=r"means 6000 samples, but the file holds 5920"):
        gmod.read_knet(bad)
    lines = list(src)
    lines[11] = "Duration Time(s)  sixty"
    bad.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"line 12: Duration Time 'sixty' is not a number"):
        gmod.read_knet(bad)
