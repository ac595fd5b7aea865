"""The whole DAG on the tiny scenario: it runs end to end, its products make sense, the report builds,
and a change reruns only what it touches (issue: rerun behaviour).

One module-scoped run in a scratch folder (data copied there, so a footprint can be edited without
touching the repository). In CI this is the longest test: cold numba compilation of both solvers plus
two SPH runs of 1 s simulated time.
"""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ccd.grid import read_grid
from cfcheck import cf_check

pytestmark = pytest.mark.slow


def smk(root, workdir, *args, timeout=1200):
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(root / "Snakefile"),
           "--directory", str(workdir), "--configfile", str(workdir / "tiny.yaml"), *args]
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout)


def planned_jobs(stdout: str) -> list[tuple[str, str]]:
    """(rule, case wildcard or '') of every job a dry run lists."""
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:)", stdout):
        m = re.match(r"(?:local)?rule (\w+):", block.strip())
        if not m:
            continue
        w = re.search(r"wildcards: .*?case=(\w+)", block)
        jobs.append((m.group(1), w.group(1) if w else ""))
    return jobs


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = Path(__file__).resolve().parent.parent
    # a folder name with a space, as users have them: every path in a shell rule must be quoted
    work = tmp_path_factory.mktemp("tiny") / "my city"
    work.mkdir()
    shutil.copytree(root / "data", work / "data")
    shutil.copy(root / "config" / "scenarios" / "tiny.yaml", work / "tiny.yaml")
    res = smk(root, work, "--cores", "2")
    assert res.returncode == 0, (res.stdout[-4000:], res.stderr[-4000:])
    return root, work, work / "results" / "tiny"


def test_products_have_contract_and_non_trivial_values(tiny_run):
    _, _, out = tiny_run
    for case in ("intact", "damaged"):
        ds = read_grid(out / "ccd" / f"inundation_{case}.nc", ["max_depth", "max_speed", "arrival_time"])
        assert ds.attrs["crs"].to_epsg() == 32756
        assert ds["max_depth"].attrs["units"] == "m" and ds["max_speed"].attrs["units"] == "m s-1"
        assert ds["arrival_time"].attrs["units"] == "s"
        depth = ds["max_depth"].values
        # the 12-13 m block north of the houses: deep water in the input region ...
        assert np.nanmax(depth) > 5.0
        # ... and none at the southern edge, 80 m away, after 1 s (the surge moves < 20 m/s)
        south = ds["y"].values < ds["y"].values[0] + 20.0
        assert np.nanmax(np.nan_to_num(depth[south, :])) == 0.0
        # the flow reaches buildings: some building sees water around it
        table = np.genfromtxt(out / "ccd" / f"inundation_buildings_{case}.csv", delimiter=",",
                              names=True)
        assert np.nanmax(table["max_depth_m"]) > 0.1
    diff = read_grid(out / "ccd" / "inundation_difference.nc", ["max_depth_difference"])
    assert np.isfinite(diff["max_depth_difference"].values).any()
    counts = (out / "tsunami" / "intact" / "particle_counts.csv").read_text()
    assert "fluid" in counts and "boundary" in counts
    # the time series are CF timeSeries with real dates (products.time_origin) and no string coordinate
    import xarray as xr

    for f in ("ccd/gauges_intact.nc", "products/building_loads_damaged.nc"):
        with xr.open_dataset(out / f) as ts:
            assert ts.attrs["featureType"] == "timeSeries" and ts["time"].dtype.kind == "M", f
            assert all(ts[c].dtype.kind != "O" for c in ts.coords), f
    # every netCDF product passes the IOOS compliance checker's CF-1.8 suite
    for f in sorted([*(out / "ccd").glob("*.nc"), *(out / "products").glob("*.nc"),
                     *(out / "seismic").glob("*.nc")]):
        passed, report = cf_check(f)
        assert passed, report
    # the seismic stage damages the city: the strongest 5 s of the record collapse some houses, so
    # the damaged building layer (and the tsunami run on it) differs from the intact one
    import shapefile

    intact = shapefile.Reader(str(out / "ccd" / "buildings_intact.shp"))
    damaged = shapefile.Reader(str(out / "ccd" / "buildings_damaged.shp"))
    names = [f[0] for f in damaged.fields[1:]]
    collapsed = [bool(r[names.index("collapsed")]) for r in damaged.records()]
    assert 0 < sum(collapsed) < len(collapsed), collapsed
    h_int = sorted(r[[f[0] for f in intact.fields[1:]].index("height")] for r in intact.records())
    h_dam = sorted(r[names.index("height")] for r in damaged.records())
    assert h_int != h_dam
    # the tiny scenario runs both solvers on 2 MPI ranks (mpi: in tiny.yaml)
    import json

    for case in ("intact", "damaged"):
        info = json.loads((out / "tsunami" / case / "sph" / "run_info.json").read_text())
        assert info["status"] == "completed" and info["domain"]["ranks"] == 2
        assert info["mass_balance_rel"] == pytest.approx(0.0, abs=1e-12)


def test_report_builds_with_every_figure(tiny_run):
    root, work, out = tiny_run
    res = smk(root, work, "--report", str(work / "report.html"), timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    html = (work / "report.html").read_text(errors="replace")
    for fig in sorted((out / "figures").glob("*.png")):
        assert fig.name in html, fig.name


def _netcdf_and_csv(out: Path) -> dict:
    """Every netCDF and CSV product under a results folder, by its path relative to it (logs,
    benchmarks and run_info, which hold wall times and paths, are not products)."""
    files = {}
    for f in sorted([*out.rglob("*.nc"), *out.rglob("*.csv")]):
        rel = f.relative_to(out)
        if rel.parts[0] in ("logs", "benchmarks") or "checkpoints" in rel.parts:
            continue
        files[str(rel)] = f
    return files


def _same_products(out: Path, ref: Path):
    """Every NetCDF and CSV product under ``out`` equals the one under ``ref``, value for value."""
    import xarray as xr

    mine, theirs = _netcdf_and_csv(out), _netcdf_and_csv(ref)
    assert sorted(mine) == sorted(theirs)
    for rel, f in mine.items():
        if f.suffix == ".nc":
            with xr.open_dataset(f, decode_times=False) as a, \
                    xr.open_dataset(theirs[rel], decode_times=False) as b:
                xr.testing.assert_equal(a.load(), b.load())
        else:
            assert f.read_bytes() == theirs[rel].read_bytes(), rel


def _check_two_rank_solvers(work: Path, launcher: str):
    """Both SPH cases and the OCM run of the tiny scenario in ``work`` ran on 2 MPI ranks under
    ``launcher`` (their logs' first lines, run_info) and completed."""
    import json

    for case in ("intact", "damaged"):
        info = json.loads((work / "results" / "tiny" / "tsunami" / case / "sph" / "run_info.json")
                          .read_text())
        assert info["domain"]["ranks"] == 2 and info["status"] == "completed"
        first = (work / "logs" / "tiny" / f"run_sph_{case}.log").read_text().splitlines()[0]
        assert first.startswith("run_sph: 2 MPI rank(s)") and launcher in first, first
    sra = (work / "logs" / "tiny" / "run_sra.log").read_text()
    assert sra.count("on 2 rank(s)") == 1 and launcher in sra.splitlines()[0], sra[-2000:]


def _tiny_workdir(root: Path, base: Path, name: str) -> Path:
    work = base / name
    work.mkdir()
    shutil.copytree(root / "data", work / "data")
    shutil.copy(root / "config" / "scenarios" / "tiny.yaml", work / "tiny.yaml")
    return work


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    """A one-node SLURM cluster of this machine (tests/slurm/cluster.sh: Debian's slurm-wlm and
    munge, no accounting, MpiDefault=none) for this module's SLURM tests: (cluster folder, env).
    Not skipped when it cannot start: the tests fail with the reason."""
    import os

    root = Path(__file__).resolve().parent.parent
    cluster = tmp_path_factory.mktemp("slurm") / "cluster"
    script = root / "tests" / "slurm" / "cluster.sh"
    start = subprocess.run(["bash", str(script), "start", str(cluster)], capture_output=True,
                           text=True, timeout=900)
    if start.returncode != 0:
        pytest.fail(f"the test SLURM cluster did not start: {start.stderr[-3000:]}")
    try:
        yield cluster, {**os.environ, "SLURM_CONF": str(cluster / "slurm.conf")}
    finally:
        subprocess.run(["bash", str(script), "stop", str(cluster)], timeout=120)


@pytest.mark.slurm
def test_slurm_cluster_runs_the_tiny_scenario_like_a_local_run(tiny_run, slurm_cluster,
                                                                tmp_path_factory):
    """The shipped SLURM profile (profiles/slurm) on a real one-node SLURM cluster: every rule but
    `all` runs as a SLURM job, both solvers run one 2-rank MPI job each (srun --mpi=pmi2), a plain
    `srun` of a solver is refused as unconnected copies, and the products equal the local run's."""
    root, _, local_out = tiny_run
    _, env = slurm_cluster
    base = tmp_path_factory.mktemp("slurm-jobs")
    work = _tiny_workdir(root, base, "slurm city")
    # a plain srun of an MPI solver (MpiDefault=none): two 1-rank copies, refused by both
    plain = subprocess.run(
        ["srun", "-n", "2", sys.executable, "-m", "mpi4py", "-m", "solvers.sph", "run",
         str(work / "none.nc"), "--out", str(base / "copies"), "--end-time", "0.1"],
        cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert plain.returncode != 0 and "unconnected copies" in plain.stderr, plain.stderr
    assert not (base / "copies").exists()
    plan = smk(root, work, "-n", "--cores", "2")
    assert plan.returncode == 0, plan.stderr[-3000:]
    planned = sorted(r for r, _ in planned_jobs(plan.stdout) if r != "all")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(root / "Snakefile"),
           "--directory", str(work), "--configfile", str(work / "tiny.yaml"),
           "--profile", str(root / "profiles" / "slurm"),
           "--default-resources", "slurm_account=test", "slurm_partition=test",
           "runtime=30", "mem_mb_per_cpu=1000",
           "--slurm-keep-successful-logs", "--latency-wait", "10"]
    res = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, (res.stdout[-4000:], res.stderr[-4000:])
    # every planned job went through sbatch (the plugin keeps one log per SLURM job)
    logs = sorted(p.relative_to(work / ".snakemake" / "slurm_logs").parts[0][len("rule_"):]
                  for p in (work / ".snakemake" / "slurm_logs").rglob("*.log"))
    assert logs == planned, (logs, planned)
    _check_two_rank_solvers(work, "srun --mpi=pmi2")
    _same_products(work / "results" / "tiny", local_out)


@pytest.mark.slurm
def test_one_slurm_allocation_runs_the_tiny_scenario_like_a_local_run(tiny_run, slurm_cluster,
                                                                      tmp_path_factory):
    """The whole DAG in one SLURM job (profiles/slurm-allocation/job.sbatch): one batch job, the
    two solver rules' MPI runs as its only job steps (3: run_sra and the two run_sph), each on 2
    ranks under `srun --mpi=pmi2 --exact`, and the products equal the local run's."""
    root, _, local_out = tiny_run
    cluster, env = slurm_cluster
    work = _tiny_workdir(root, tmp_path_factory.mktemp("slurm-allocation"), "one job")
    res = subprocess.run(
        ["sbatch", "--wait", "--parsable", "-p", "test", "--ntasks", "2", "--cpus-per-task", "1",
         "--time", "30", str(root / "profiles" / "slurm-allocation" / "job.sbatch"),
         "--snakefile", str(root / "Snakefile"), "--directory", str(work),
         "--configfile", str(work / "tiny.yaml")],
        cwd=work, env=env, capture_output=True, text=True, timeout=1800)
    job = res.stdout.strip().split(";")[0]
    joblog = work / f"slurm-tsunamicity-{job}.log"
    text = joblog.read_text() if joblog.exists() else ""
    assert res.returncode == 0, (res.stderr[-2000:], text[-4000:])
    assert "39 of 39 steps (100%) done" in text, text[-4000:]
    steps = re.findall(rf"launch task StepId={job}\.(\d+)", (cluster / "slurmd.log").read_text())
    assert sorted(set(steps)) == ["0", "1", "2"], steps
    _check_two_rank_solvers(work, "srun --mpi=pmi2 --exact")
    _same_products(work / "results" / "tiny", local_out)


def test_threshold_change_reruns_only_damage_and_the_damaged_case(tiny_run):
    root, work, _ = tiny_run
    (work / "thr.yaml").write_text("seismic: {damage: {drift_threshold: 0.01}}\n")
    res = smk(root, work, "-n", "--configfile", str(work / "tiny.yaml"), str(work / "thr.yaml"))
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = planned_jobs(res.stdout)
    rules = {r for r, _ in jobs}
    assert "apply_damage" in rules
    for case_rule in ("rasterise_buildings", "build_particles", "run_sph", "map_inundation"):
        assert (case_rule, "damaged") in jobs, (case_rule, jobs)
    assert not rules & {"run_sra", "build_ocm_models", "build_buildings", "build_elevation"}, jobs
    assert not [j for j in jobs if j[1] == "intact"], jobs


def test_footprint_change_does_not_rerun_the_dem(tiny_run):
    root, work, _ = tiny_run
    house = work / "data" / "merewether" / "houses" / "house049.csv"
    rows = house.read_text().splitlines()
    x, y = rows[0].split(",")
    rows[0] = f"{float(x) + 0.5},{y}"
    house.write_text("\n".join(rows) + "\n")
    res = smk(root, work, "-n")
    assert res.returncode == 0, res.stderr[-3000:]
    rules = {r for r, _ in planned_jobs(res.stdout)}
    assert "build_buildings" in rules and "build_ocm_models" in rules
    assert "build_elevation" not in rules
