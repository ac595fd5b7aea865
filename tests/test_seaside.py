"""The nested Seaside OSU benchmark's pieces (scripts/validate_seaside.py): the dry tank over a
raster bed, the raster's column means, the far field's line record as the inflow's series, and the
gauge metrics."""

import math

import numpy as np
import pytest

from solvers.sph import cases
from solvers.sph.boundary_series import BoundarySeries

pytest.importorskip("rasterio")
from scripts import validate_seaside as V  # noqa: E402


def test_a_dry_tank_needs_its_sound_speed_and_holds_no_water():
    interior = ((0.0, 0.0, 0.0), (0.4, 0.2, 0.2))
    with pytest.raises(ValueError, match="needs its sound speed"):
        cases.tank_case(3, interior, None, 0.02)
    bed = lambda x, y: np.where(np.asarray(x) > 0.2, 0.06, 0.02)  # noqa: E731  a step of 2 dx
    arrays, attrs = cases.tank_case(3, interior, None, 0.02, bed=bed, c0=12.0)
    assert attrs["c0"] == 12.0
    assert (arrays["kind"] == 0).sum() == 0
    # every boundary particle starts at rho0: no water above any of them
    assert np.all(arrays["rho"] == 1000.0)
    # the ground: column tops at the bed (nearest lattice face), the step's face a wall
    top = {}
    for x, y, z in zip(arrays["x"], arrays["y"], arrays["z"]):
        if 0.0 < x < 0.4 and 0.0 < y < 0.2:   # inside the tank's walls
            top[round(x, 4)] = max(top.get(round(x, 4), -1.0), z + 0.01)
    assert top[0.05] == pytest.approx(0.02) and top[0.35] == pytest.approx(0.06)


def test_the_raster_bed_is_the_mean_of_the_pixels_a_column_holds():
    import rasterio

    with rasterio.open(V.FF.DATA / "bathy_raster.tif") as r:
        z = r.read(1).astype(float)
        tr = r.transform
    cx = tr.c + (np.arange(z.shape[1]) + 0.5) * tr.a     # pixel centres
    cy = tr.f - (np.arange(z.shape[0]) + 0.5) * tr.a
    for size, (x, y) in ((0.05, (34.025, -0.475)), (0.04, (35.1, 0.2)), (0.1, (33.7, -0.6))):
        i = np.flatnonzero(np.abs(cx - x) < size / 2)
        j = np.flatnonzero(np.abs(cy - y) < size / 2)
        assert i.size == j.size == round(size / tr.a)
        got = float(V.RasterBed(size)(np.array([x]), np.array([y]))[0])
        assert got == pytest.approx(z[np.ix_(j, i)].mean(), rel=1e-12)


def test_the_far_field_line_becomes_the_inflow_series_on_the_sph_clock():
    t = np.arange(0.0, 10.0, 0.5)
    stations = np.array([[31.2, -1.0], [31.2, 0.0]])
    ground = np.array([0.96, 0.97])
    stage = np.where(t[:, None] >= 4.0, ground + 0.1, ground + 0.0005)  # wet from t = 4 s
    u = np.where(t[:, None] >= 4.0, 1.5, 0.3)
    t0, rows = V.boundary_series({"t": t, "ground": ground, "stage": stage, "u": u}, stations, 1.0)
    assert t0 == 3.0
    s = BoundarySeries(*_columns(rows))
    assert s.t[0] == 0.0 and s.t[-1] == pytest.approx(t[-1] - 3.0)
    eta, uu = s.at(0.5)   # basin 3.5 s: dry, level 1 m under the ground, no velocity
    assert np.allclose(np.sort(eta), np.sort(ground - 1.0)) and np.all(uu == 0.0)
    eta, uu = s.at(2.0)   # basin 5 s: wet
    assert np.allclose(np.sort(eta), np.sort(ground + 0.1)) and np.allclose(uu, 1.5)
    with pytest.raises(RuntimeError, match="never wets"):
        V.boundary_series({"t": t, "ground": ground, "stage": stage * 0 + ground, "u": u},
                          stations, 1.0)


def _columns(rows):
    a = np.array(rows)
    times = np.unique(a[:, 0])
    st, inv = np.unique(a[:, 1:3], axis=0, return_inverse=True)
    ti = np.searchsorted(times, a[:, 0])
    eta = np.empty((st.shape[0], times.size))
    u = np.empty_like(eta)
    eta[inv.ravel(), ti] = a[:, 3]
    u[inv.ravel(), ti] = a[:, 4]
    return times, st[:, 0], st[:, 1], eta, u


def test_peaks_count_the_first_wave_only_and_read_nan_as_dry():
    t = np.linspace(20.0, 40.0, 201)
    h = np.where((t > 25.0) & (t < 27.0), 0.2, np.nan)
    h[t > 35.0] = 0.5                       # a later wave, after the window
    u = np.where(np.isnan(h), np.nan, 2.0)
    p = V.peaks(t, h, u, 32.0)
    assert p["h"] == 0.2 and p["u"] == 2.0 and p["M"] == pytest.approx(0.2 * 4.0)
    assert p["arrival"] == pytest.approx(t[np.flatnonzero(t > 25.0)[0]])
    assert V.rms_depth(t, np.nan_to_num(h) * 1.1, t, h, 25.0, 32.0) == pytest.approx(
        math.sqrt(np.mean(np.where((t > 25.0) & (t < 27.0), 0.02, 0.0)[(t >= 25) & (t <= 32)]
                          ** 2)))


def test_a_dry_particle_file_keeps_its_c0_and_refuses_an_estimate(tmp_path):
    from solvers.sph.particle_file import write_particle_file
    from solvers.sph.solver import Simulation

    arrays, attrs = cases.tank_case(3, ((0.0, 0.0, 0.0), (0.2, 0.1, 0.1)), None, 0.02, c0=9.0)
    path = tmp_path / "dry.nc"
    write_particle_file(path, arrays, attrs)
    assert Simulation.from_particle_file(path).c0 == 9.0
    with pytest.raises(ValueError, match="no fluid particles to estimate c0"):
        Simulation.from_particle_file(path, c0_auto=True)


def test_the_far_field_is_reused_only_with_the_same_settings(tmp_path, monkeypatch):
    import json
    from types import SimpleNamespace

    stations = V.line_stations(31.2, (-1.6, 0.6), 0.2)
    assert stations.shape == (12, 2) and stations[-1, 1] == pytest.approx(0.6)
    a = SimpleNamespace(cell=0.2, friction=0.01, time_shift=0.0, end_time=32.0, threads=1)
    line = {"t": np.arange(3.0), "ground": np.zeros(12), "stage": np.ones((3, 12)),
            "u": np.zeros((3, 12))}
    calls = []

    def fake_run(args):
        calls.append(args)
        (tmp_path / "metrics.json").write_text(json.dumps({"wall_s": 5.0, "gauges": {}}))
        return {"wall_s": 5.0, "gauges": {}, "line": line}

    monkeypatch.setattr(V.FF, "run", fake_run)
    ff, wall = V.far_field(tmp_path, stations, a)
    assert len(calls) == 1 and calls[0].line is stations and wall == 5.0
    ff, _ = V.far_field(tmp_path, stations, a)                 # same settings: no new run
    assert len(calls) == 1 and np.array_equal(ff["line"]["stage"], line["stage"])
    V.far_field(tmp_path, stations, SimpleNamespace(**{**vars(a), "cell": 0.1}))
    assert len(calls) == 2                                      # another mesh: a new run


def test_a_spacing_off_the_strip_is_refused_before_the_far_field_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(V.FF, "run", lambda a: pytest.fail("the far field ran"))
    with pytest.raises(SystemExit):
        V.main(["--out", str(tmp_path), "--dx", "0.047"])
    assert "not a whole number of spacings" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        V.main(["--out", str(tmp_path), "--y-range", "-1.6", "-1.0"])
    assert "gauge B1" in capsys.readouterr().err
