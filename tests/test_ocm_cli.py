"""OCM solver end to end: model file -> run (one process and MPI) -> response file."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from solvers.ocm.condense import condense_building
from solvers.ocm.design import DesignConfig, design_building
from solvers.ocm.model_file import write_models
from solvers.ocm.response import read_response
from solvers.ocm.run import balance, load_motion, run
from solvers.ocm.storey import SolverOptions, StoreyModel, simulate

ROOT = Path(__file__).resolve().parent.parent
KNET = ROOT / "tests" / "data" / "ground_motion" / "knet"
MOTION = [str(KNET / "AOM0051801241951.EW"), str(KNET / "AOM0051801241951.NS")]
CFG = DesignConfig()


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    sks = [design_building(10 + i, lx, ly, 0.9 * lx * ly, 3.5 * n, n, CFG, angle=a,
                           centroid=(100.0 * i, 0.0))
           for i, (lx, ly, n, a) in enumerate([(12, 9, 1, 0.3), (15, 10, 2, -1.0),
                                              (20, 14, 3, 0.0), (10, 8, 2, 1.2)])]
    path = tmp_path_factory.mktemp("ocm") / "models.nc"
    write_models(path, sks, CFG, history="test")
    return path, sks


def test_run_writes_a_complete_response(models, tmp_path):
    path, sks = models
    out = tmp_path / "resp.nc"
    opt = SolverOptions(output_dt=0.05)
    summary = run(path, MOTION, out, opt, scale_pga=8.0, duration=40.0)
    ds = read_response(out)
    assert list(ds["bid"].values) == [10, 11, 12, 13]
    assert ds.sizes["floor"] == 8 and ds.sizes["time"] == 801  # 40 s every 0.05 s
    assert summary["failures"] == 0 and int(ds["failures"].sum()) == 0
    # inter-storey drift >= roof drift angle; the vector drift >= each axis
    assert np.all(ds["drift_max"] >= ds["roof_drift_max"] - 1e-12)
    assert np.all(ds["drift_max"] >= np.maximum(ds["drift_max_x"], ds["drift_max_y"]) - 1e-12)
    # the stored history reaches (up to decimation) the kernel's exact peak
    for b in range(4):
        f0, n = int(ds["floor_start"][b]), int(ds["floor_count"][b])
        roof = ds["disp"].values[f0 + n - 1]
        peak_hist = np.max(np.hypot(roof[0], roof[1])) / float(ds["height"][b])
        assert peak_hist <= float(ds["roof_drift_max"][b]) * (1 + 1e-5)
        assert peak_hist > 0.8 * float(ds["roof_drift_max"][b])
        # disp_peak is the roof displacement at t_peak
        assert np.hypot(*ds["disp_peak"].values[f0 + n - 1]) / float(ds["height"][b]) == \
            pytest.approx(float(ds["roof_drift_max"][b]), rel=1e-9)
    attrs = json.loads(ds.attrs["motion"])
    assert attrs["pga_east"] == pytest.approx(8.0) or attrs["pga_north"] == pytest.approx(8.0)
    # CF-1.8 (IOOS compliance checker): int32, numeric flagged direction, and a time coordinate
    # from the K-NET record's own clock: first sample 15 s before Record Time 2018/01/24 19:51:xx
    # JST, plus the window start
    from cfcheck import cf_check

    for f in (out, path):
        passed, report = cf_check(f)
        assert passed, report
    with xr.open_dataset(out) as raw:  # decoded: absolute UTC times
        t0 = raw["time"].values[0]
        assert str(t0).startswith("2018-01-24T10:5")
        assert raw["direction"].attrs["flag_meanings"] == "east north"
    assert ds["time"].values[0] == 0.0 and ds["time"].attrs["units"].startswith("seconds since")


def test_buildings_do_not_interact_in_the_kernel(models):
    # All buildings in one kernel call (numba threads over buildings) = each one alone.
    _, sks = models
    ae, an, dt, _ = load_motion(MOTION, scale_pga=8.0, duration=30.0)
    cond = [condense_building(s, CFG) for s in sks]
    opt = SolverOptions(output_dt=0.1)
    together = simulate(StoreyModel.from_buildings(cond), ae, an, dt, opt)
    so = np.concatenate([[0], np.cumsum([s.n for s in sks])])
    for b, c in enumerate(cond):
        alone = simulate(StoreyModel.from_buildings([c]), ae, an, dt, opt)
        np.testing.assert_array_equal(together.disp[so[b]:so[b + 1]], alone.disp)
        assert together.roof_max[b] == alone.roof_max[0]


def test_substeps_converge(models):
    # halving the step changes the peak drift by little, and less each time (second order)
    _, sks = models
    ae, an, dt, _ = load_motion(MOTION, scale_pga=8.0, duration=30.0)
    m = StoreyModel.from_buildings([condense_building(sks[2], CFG)])
    peaks = [simulate(m, ae, an, dt, SolverOptions(substeps=s)).drift_max.max() for s in (1, 2, 4)]
    d1, d2 = abs(peaks[0] - peaks[1]), abs(peaks[1] - peaks[2])
    assert d1 < 0.05 * peaks[2] and d2 < d1 + 1e-6 * peaks[2]


def test_balance_spreads_cost():
    costs = [12, 3, 3, 3, 3, 4, 4, 10]
    parts = balance(costs, 3)
    loads = sorted(sum(costs[i] for i in p) for p in parts)
    assert sorted(np.concatenate(parts).tolist()) == list(range(8))
    assert loads[-1] - loads[0] <= 4


def test_cli_bad_motion_file_names_it(models, tmp_path):
    path, _ = models
    bad = tmp_path / "BROKEN.NS"
    bad.write_text("Origin Time       2011/03/11 14:46:00\n" + "garbage\n" * 30)
    res = subprocess.run([sys.executable, "-m", "solvers.ocm", "run", str(path), "--motion",
                          str(bad), "--out", str(tmp_path / "r.nc")], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "BROKEN.NS, line 2" in res.stderr and "Lat." in res.stderr
    assert not (tmp_path / "r.nc").exists()


@pytest.mark.mpi
@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="mpiexec not on PATH")
def test_mpi_run_equals_single_process(models, tmp_path):
    path, _ = models
    one = tmp_path / "one.nc"
    two = tmp_path / "two.nc"
    args = ["run", str(path), "--motion", *MOTION, "--scale-pga", "8", "--duration", "20",
            "--output-dt", "0.1"]
    env = {"NUMBA_NUM_THREADS": "1"}
    import os
    env = dict(os.environ, **env)
    r1 = subprocess.run([sys.executable, "-m", "solvers.ocm", *args, "--out", str(one)],
                        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert r1.returncode == 0, r1.stderr[-2000:]
    r2 = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-m", "mpi4py", "-m", "solvers.ocm",
                         *args, "--out", str(two), "--log", str(tmp_path / "mpi.log")],
                        cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert r2.returncode == 0, r2.stderr[-2000:]
    a, b = xr.open_dataset(one), xr.open_dataset(two)
    for k in ("drift_max", "roof_drift_max", "t_peak", "disp", "storey_drift_max"):
        np.testing.assert_array_equal(a[k].values, b[k].values)
    assert json.loads(b.attrs["summary"])["ranks"] == 2
    assert "on 2 rank(s)" in (tmp_path / "mpi.log").read_text()


def test_substepping_rescues_steps_whose_newton_iterations_fail():
    # With only 2 Newton iterations per step, some steps (branch changes of the Takeda springs)
    # cannot converge: without sub-stepping they are accepted unconverged and counted; with
    # halving (up to 2^6 sub-steps) every record step converges and the peak drift equals the
    # fully converged one (same equations; 1e-3 covers the finer steps of the rescued ones).
    sk = design_building(1, 20.0, 14.0, 250.0, 10.5, 3, CFG)
    m = StoreyModel.from_buildings([condense_building(sk, CFG)])
    ae, an, dt, _ = load_motion(MOTION, scale_pga=12.0, duration=40.0)  # past yield: drift 1/50
    ref = simulate(m, ae, an, dt, SolverOptions())
    assert ref.counts[0, 0] == 0
    bare = simulate(m, ae, an, dt, SolverOptions(max_iter=2, max_level=0))
    assert bare.counts[0, 0] > 0
    rescued = simulate(m, ae, an, dt, SolverOptions(max_iter=2, max_level=6))
    assert rescued.counts[0, 0] == 0 and rescued.counts[0, 2] >= 1
    assert rescued.counts[0, 1] > ae.size - 1  # more solver steps than record steps
    assert rescued.drift_max.max() == pytest.approx(ref.drift_max.max(), rel=1e-3)


def test_bad_duration_or_window_stops_the_run_before_writing(models, tmp_path):
    path, _ = models
    out = tmp_path / "resp.nc"
    for extra, msg in ((["--duration", "0"], "duration 0.0 s must be > 0"),
                       (["--duration", "-5"], "duration -5.0 s must be > 0"),
                       (["--duration", "5", "--window-start", "soon"], "neither seconds nor 'arias'"),
                       (["--duration", "5", "--window-start", "500"], "outside the record")):
        r = subprocess.run([sys.executable, "-m", "solvers.ocm", "run", str(path), "--motion",
                            *MOTION, *extra, "--out", str(out)], cwd=ROOT, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 2 and msg in r.stderr, (extra, r.stderr[-1000:])
        assert not out.exists()
