"""The seismic rules on the default scenario: a short real run, then what a config change reruns."""

import shutil
import subprocess
import sys

import pytest

from tests.test_workflow_dag import planned_rules


def smk(root, *args):
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(root / "Snakefile"),
           "--directory", str(root), *args]
    return subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=600)


@pytest.fixture
def scratch_scenario(root):
    yield "seistest"
    for d in (root / "logs" / "seistest", root / "benchmarks" / "out" / "seistest"):
        shutil.rmtree(d, ignore_errors=True)


@pytest.mark.slow
def test_seismic_stage_runs_and_reruns_only_what_a_change_touches(root, tmp_path,
                                                                    scratch_scenario):
    base = tmp_path / "base.yaml"
    # 8 s of the record scaled to 12 m/s^2: enough to crack and yield, quick to run
    base.write_text(f"results_dir: {tmp_path}/res\nscenario: seistest\n"
                    "ground_motion: {scale_to_pga: 12.0, duration: 8.0}\n")
    cfg = ["--configfile", str(root / "config" / "config.yaml"), str(base)]
    ccd = tmp_path / "res" / "seistest" / "ccd"
    res = smk(root, "--cores", "2", str(ccd / "buildings_damaged.shp"), *cfg)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (ccd / "buildings_intact.shp").exists() and (ccd / "buildings_damaged.dbf").exists()
    log = (root / "logs" / "seistest" / "run_sra.log").read_text()
    assert "SRA done" in log
    # nothing to do when nothing changed
    res = smk(root, "-n", str(ccd / "buildings_damaged.shp"), *cfg)
    assert res.returncode == 0 and "Nothing to be done" in res.stdout + res.stderr
    # the drift threshold reruns apply_damage only
    thr = tmp_path / "thr.yaml"
    thr.write_text("seismic: {damage: {drift_threshold: 0.01}}\n")
    res = smk(root, "-n", str(ccd / "buildings_damaged.shp"), *cfg, str(thr))
    assert res.returncode == 0, res.stderr[-3000:]
    assert set(planned_rules(res.stdout)) == {"apply_damage"}, res.stdout[-2000:]
    # the ground motion reruns the SRA and the damage, not the models
    pga = tmp_path / "pga.yaml"
    pga.write_text("ground_motion: {scale_to_pga: 10.0}\n")
    res = smk(root, "-n", str(ccd / "buildings_damaged.shp"), *cfg, str(pga))
    assert set(planned_rules(res.stdout)) == {"run_sra", "apply_damage"}, res.stdout[-2000:]
    # a design parameter reruns the models and everything after them
    fw = tmp_path / "fw.yaml"
    fw.write_text("seismic: {model: {floor_weight: 13000.0}}\n")
    res = smk(root, "-n", str(ccd / "buildings_damaged.shp"), *cfg, str(fw))
    assert set(planned_rules(res.stdout)) == {"build_ocm_models", "run_sra", "apply_damage"}
