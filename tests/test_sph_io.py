"""Command line, outputs, checkpoints / bit-identical restart, removal and failure handling."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from solvers.sph import cases
from solvers.sph.__main__ import main
from solvers.sph.output import load_checkpoint, open_frames, read_csv_table
from solvers.sph.params import SPHParams
from solvers.sph.particle_file import write_particle_file
from solvers.sph.runner import RunOptions, run
from solvers.sph.solver import Simulation, SPHError

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def small_dam(tmp_path_factory):
    """A 2D dam break of 200 fluid particles (L = 5 cm, dx = L/10)."""
    d = tmp_path_factory.mktemp("sph_io")
    arrays, attrs = cases.dam_break_2d(column_width=0.05, dx=0.005)
    return write_particle_file(d / "dam.nc", arrays, attrs), arrays, attrs


def _final_state(out):
    ck = sorted(Path(out).glob("checkpoints/ckpt_*.npz"))[-1]
    d, meta = load_checkpoint(ck)
    return d, meta


def test_cli_outputs_and_bit_identical_restart(small_dam, tmp_path):
    path, arrays, _ = small_dam
    a, b = tmp_path / "a", tmp_path / "b"
    common = ["--frame-interval", "0.01", "--diag-every", "5", "--quiet"]
    assert main(["run", str(path), "--out", str(a), "--end-time", "0.04", *common]) == 0
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.02", *common]) == 0
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.04", "--restart", str(b),
                 *common]) == 0
    da, _ = _final_state(a)
    db, meta = _final_state(b)
    assert float(da["t"]) == float(db["t"]) and int(da["step"]) == int(db["step"]) > 100
    for k in ("x", "y", "z", "vx", "vy", "vz", "rho", "pid"):
        assert np.array_equal(da[f"state_{k}"], db[f"state_{k}"]), k  # bit-identical
    # frames: one xarray time series; VTK collection with the same frames
    ds = open_frames(a)
    nf = int((arrays["kind"] == 0).sum())
    assert ds.sizes["particle"] == nf and ds.sizes["time"] >= 5
    assert np.all(np.diff(ds.time.values) > 0)
    dsb = open_frames(b)
    assert np.array_equal(ds.time.values, dsb.time.values)
    assert np.array_equal(ds.x.values[-1], dsb.x.values[-1])
    pvd = (a / "fluid.pvd").read_text()
    assert pvd.count('part="0"') == ds.sizes["time"]
    assert pvd.count('part="1" file="vtk/boundary.vtu"') == ds.sizes["time"]  # the walls show too
    import pyvista as pv

    grid = pv.read(a / "vtk" / "fluid_000001.vtu")
    assert grid.n_points == nf
    assert np.allclose(np.asarray(grid["pressure"]), ds.p.values[1])
    units = "Points: m; velocity: m s-1; pressure: Pa; density: kg m-3; pid: 1"
    assert grid.field_data["units"][0] == units
    walls = pv.read(a / "vtk" / "boundary.vtu")
    assert walls.n_points == int((arrays["kind"] == 1).sum())
    assert set(walls.point_data.keys()) == {"pressure", "density", "pid"}  # same names as the fluid
    assert walls.field_data["units"][0] == units.replace("velocity: m s-1; ", "")
    diag = read_csv_table(a / "diagnostics.csv")
    assert set(diag) >= {"time", "dt", "kinetic_energy", "max_speed", "n_fluid", "fluid_mass",
                         "removed"}
    assert np.all(diag["n_fluid"] == nf) and np.all(diag["removed"] == 0)
    # mass conserved to round-off: masses never change and no particle is lost
    assert np.all(np.abs(diag["fluid_mass"] - diag["fluid_mass"][0]) <= 1e-12 * diag["fluid_mass"][0])
    info = json.loads((a / "run_info.json").read_text())
    assert info["status"] == "completed" and abs(info["mass_balance_rel"]) < 1e-12
    assert "run from" in (a / "run.log").read_text()
    # the restarted run's diagnostics continue the first part's
    db_diag = read_csv_table(b / "diagnostics.csv")
    assert np.all(np.diff(db_diag["time"]) >= 0) and db_diag["time"][-1] == pytest.approx(0.04, abs=1e-3)
    # a restart keeps the stored options
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.05", "--restart", str(b),
                 "--alpha", "0.3", "--quiet"]) == 2
    stored = {k: v for k, v in meta["params"].items() if k != "c0"}
    assert stored == {k: v for k, v in SPHParams().to_dict().items() if k != "c0"}


def test_blowup_stops_naming_step_particle_position_and_writes_last_frame(small_dam, tmp_path):
    _, arrays, attrs = small_dam
    # a run that exceeds its speed limit (here set to 0.3 m/s) after some steps
    sim = Simulation.from_arrays(arrays, attrs, SPHParams(max_speed=0.3))
    with pytest.raises(SPHError) as e:
        run(sim, tmp_path / "blow", RunOptions(end_time=0.2, vtk=False))
    msg = str(e.value)
    m = re.match(r"step (\d+), t=\S+ s: fluid particle (\d+) at \(([^)]*)\) m has speed", msg)
    assert m, msg
    step, pid = int(m.group(1)), int(m.group(2))
    assert step > 10 and sim.step_count == step
    frames = sorted((tmp_path / "blow" / "frames").glob("frame_*.nc"))
    assert len(frames) == 2  # the initial frame and the state at failure, for inspection
    last = xr.open_dataset(frames[-1])
    speed = np.hypot(last.vx.sel(particle=pid).item(), last.vz.sel(particle=pid).item())
    assert speed > 0.3 and last.x.sel(particle=pid).item() == pytest.approx(
        float(m.group(3).split(",")[0]), rel=1e-5)
    last.close()
    info = json.loads((tmp_path / "blow" / "run_info.json").read_text())
    assert info["status"].startswith("failed")
    # an invalid input stops before the first step
    bad = {k: v.copy() for k, v in arrays.items()}
    i = int(np.flatnonzero(bad["kind"] == 0)[5])
    bad["vx"][i] = 1.0e3
    sim = Simulation.from_arrays(bad, attrs, SPHParams())
    with pytest.raises(SPHError, match=rf"step 0, t=0 s: fluid particle {i} at .* has speed"):
        run(sim, tmp_path / "blow0", RunOptions(end_time=0.01, vtk=False))


def test_fixed_dt_is_checked_against_the_cfl_condition(small_dam, tmp_path):
    path, _, attrs = small_dam
    rc = main(["run", str(path), "--out", str(tmp_path / "dt"), "--end-time", "0.01",
               "--dt", "0.001", "--quiet"])
    assert rc == 2
    log = (tmp_path / "dt" / "run.log").read_text()
    assert "violates the cfl condition" in log
    # a step below the limit runs
    h, c0 = attrs["h"], attrs["c0"]
    dt_ok = 0.2 * h / (1.2 * c0)
    assert main(["run", str(path), "--out", str(tmp_path / "dt2"), "--end-time", str(20 * dt_ok),
                 "--dt", repr(dt_ok), "--quiet", "--no-vtk"]) == 0


def test_particles_leaving_the_domain_are_removed_and_counted(small_dam, tmp_path):
    _, arrays, attrs = small_dam
    arrays = {k: v.copy() for k, v in arrays.items()}
    attrs = dict(attrs)
    top = np.flatnonzero(arrays["kind"] == 0)
    i = int(top[np.argmax(arrays["z"][top])])
    arrays["z"][i] = 0.12  # a drop above the column, flying up out of the domain box
    arrays["vz"][i] = 2.0
    attrs["domain_max"] = [attrs["domain_max"][0], attrs["domain_max"][1], 0.125]
    sim = Simulation.from_arrays(arrays, attrs, SPHParams())
    info = run(sim, tmp_path / "rm", RunOptions(end_time=0.03, vtk=False))
    d = read_csv_table(tmp_path / "rm" / "diagnostics.csv")
    assert info["removed"] == 1 and d["removed"][-1] == 1
    assert d["n_fluid"][-1] == d["n_fluid"][0] - 1
    assert abs(info["mass_balance_rel"]) < 1e-14  # fluid + removed mass = initial


def test_input_validation(small_dam, tmp_path):
    _, arrays, attrs = small_dam
    bad = {k: v.copy() for k, v in arrays.items()}
    bad["y"][0] = 0.01
    with pytest.raises(ValueError, match="x-z plane"):
        Simulation.from_arrays(bad, attrs, SPHParams())
    with pytest.raises(ValueError, match="density_diffusion"):
        SPHParams(density_diffusion="foo")
    with pytest.raises(ValueError, match=r"shifting=-1.0 is out of range: it must be in \[0, 10\]"):
        SPHParams(shifting=-1.0)
    with pytest.raises(ValueError, match=r"cfl=0 is out of range: it must be in \(0, 1\]"):
        SPHParams(cfl=0)
    assert main(["run", str(tmp_path / "missing.nc"), "--out", str(tmp_path / "m"),
                 "--end-time", "1", "--quiet"]) == 2


def test_bad_particle_files_name_the_file_and_the_fix(small_dam, tmp_path):
    from solvers.sph.particle_file import read_particle_file

    _, arrays, attrs = small_dam
    with pytest.raises(ValueError, match=r"missing\.nc: particle file does not exist -- fix: write"):
        read_particle_file(tmp_path / "missing.nc")
    junk = tmp_path / "junk.nc"
    junk.write_bytes(b"not netCDF at all")
    with pytest.raises(ValueError, match=r"junk\.nc: cannot read the particle file as netCDF"):
        read_particle_file(junk)
    partial = tmp_path / "partial.nc"
    xr.Dataset({"x": ("particle", arrays["x"])}).to_netcdf(partial)
    with pytest.raises(ValueError, match=r"partial\.nc: variables \['y', 'z'.* are missing from the "
                                         r"particle file"):
        read_particle_file(partial)
    # a write that fails leaves neither the target nor a temporary file behind
    out = tmp_path / "out" / "p.nc"
    with pytest.raises(Exception):
        write_particle_file(out, {**arrays, "x": arrays["x"][:-1]}, attrs)
    assert not out.exists() and list(out.parent.glob("*")) == []


def test_runs_under_mpi4py_module_launcher(small_dam, tmp_path):
    path, _, _ = small_dam
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "mpi4py", "-m", "solvers.sph", "run", str(path),
                        "--out", str(tmp_path / "mpi"), "--end-time", "0.002", "--no-vtk",
                        "--quiet"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "mpi" / "run_info.json").read_text())["status"] == "completed"


def test_a_fresh_run_clears_the_old_frames_and_checkpoints(small_dam, tmp_path):
    path, _, _ = small_dam
    out = tmp_path / "reuse"
    assert main(["run", str(path), "--out", str(out), "--end-time", "0.01", "--frame-interval",
                 "0.001", "--quiet", "--checkpoint-every", "10"]) == 0
    n_long = len(list((out / "frames").glob("frame_*.nc")))
    assert main(["run", str(path), "--out", str(out), "--end-time", "0.002", "--frame-interval",
                 "0.001", "--quiet"]) == 0
    ds = open_frames(out)
    assert ds.sizes["time"] < n_long and float(ds.time.values[-1]) < 0.003
    assert (out / "fluid.pvd").read_text().count("part=\"0\"") == ds.sizes["time"]
    assert len(list((out / "checkpoints").glob("ckpt_*.npz"))) == 1


def test_restart_falls_back_past_a_corrupt_newest_checkpoint(small_dam, tmp_path, capsys):
    path, _, _ = small_dam
    a, b = tmp_path / "a", tmp_path / "b"
    common = ["--quiet", "--threads", "1", "--checkpoint-every", "40"]
    assert main(["run", str(path), "--out", str(a), "--end-time", "0.03", *common]) == 0
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.03", *common]) == 0
    cks = sorted((b / "checkpoints").glob("ckpt_*.npz"))
    assert len(cks) >= 3
    cks[-1].write_bytes(cks[-1].read_bytes()[:1000])  # a run killed while writing its checkpoint
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.03", "--restart", str(b),
                 *common]) == 0
    log = (b / "run.log").read_text()
    assert f"skipping {cks[-1]}" in log and f"restart from {cks[-2]}" in log
    da, _ = _final_state(a)
    db, _ = _final_state(b)
    assert int(da["step"]) == int(db["step"])
    assert np.array_equal(da["state_x"], db["state_x"])  # still bit-identical to the straight run
    # no readable checkpoint at all: a message with the fix, not a traceback
    for ck in (b / "checkpoints").glob("ckpt_*.npz"):
        ck.write_bytes(b"junk")
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(b), "--end-time", "0.04", "--restart", str(b),
                 *common]) == 2
    assert "no readable checkpoint" in capsys.readouterr().err


def test_an_unwritable_output_folder_is_a_clear_error(small_dam, tmp_path, capsys):
    path, _, _ = small_dam
    for bad in (path / "sub", Path("/proc/sph_out")):  # under a file; on a filesystem refusing it
        assert main(["run", str(path), "--out", str(bad), "--end-time", "0.01", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"--out {bad}: cannot write there" in err and "fix:" in err


def test_an_interrupted_run_resumes_from_its_work_folder(small_dam, tmp_path):
    """The workflow's run_sph (`--work OUT.partial --resume`): a run stopped before its end
    (`--max-steps`, as a killed job) leaves --out empty and its frames and checkpoints in the work
    folder; the rerun continues from the newest checkpoint and the finished run, moved into --out,
    equals an uninterrupted one bit for bit. A changed option or particle file starts afresh and
    the log says why."""
    path, arrays, attrs = small_dam
    ref, out, work = tmp_path / "ref", tmp_path / "out", tmp_path / "out.partial"
    common = ["--end-time", "0.04", "--frame-interval", "0.01", "--quiet"]
    assert main(["run", str(path), "--out", str(ref), *common]) == 0
    staged = ["--out", str(out), "--work", str(work), "--resume", *common]
    assert main(["run", str(path), *staged, "--max-steps", "60"]) == 0
    assert not any(out.iterdir()) and sorted(work.glob("checkpoints/ckpt_*.npz"))
    assert "no checkpoint" in (work / "run.log").read_text()
    assert main(["run", str(path), *staged]) == 0
    assert not work.exists()
    log = (out / "run.log").read_text()
    assert "--resume: continuing from" in log and "ckpt_000000060" in log
    info = json.loads((out / "run_info.json").read_text())
    assert info["restart_from_step"] == 60 and info["status"] == "completed"
    assert info["source_sha256"] and len(info["source_sha256"]) == 64
    da, _ = _final_state(ref)
    db, _ = _final_state(out)
    assert int(da["step"]) == int(db["step"])
    for k in ("x", "z", "vx", "vz", "rho", "pid"):
        assert np.array_equal(da[f"state_{k}"], db[f"state_{k}"]), k
    fa, fb = open_frames(ref), open_frames(out)
    assert np.array_equal(fa.time.values, fb.time.values)
    assert np.array_equal(fa.x.values, fb.x.values)
    # the same diagnostics, row for row (no row twice at the step the first part stopped)
    assert (out / "diagnostics.csv").read_text() == (ref / "diagnostics.csv").read_text()
    # interrupted again, then rerun with another option: afresh, saying which option
    assert main(["run", str(path), *staged, "--max-steps", "30"]) == 0
    assert main(["run", str(path), *staged, "--max-steps", "30", "--alpha", "0.05"]) == 0
    assert "option alpha=0.05 differs" in (work / "run.log").read_text()
    # another particle file (same name, other content): afresh
    arrays2 = {k: np.array(v, copy=True) for k, v in arrays.items()}
    arrays2["vx"] = arrays2["vx"] + 1e-3 * (arrays2["kind"] == 0)
    other = write_particle_file(tmp_path / "dam.nc", arrays2, attrs)
    assert main(["run", str(other), *staged, "--max-steps", "5", "--alpha", "0.05"]) == 0
    assert "another particle file" in (work / "run.log").read_text()
