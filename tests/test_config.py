"""Config schema: unknown keys rejected with the key and file named; defaults filled."""

import copy
from pathlib import Path

import pytest
import yaml

from ccd import CCDError
from scripts.configuration import load_config, validate_config


def test_default_config_validates_and_gets_defaults(root):
    config = load_config(root / "config" / "config.yaml")
    assert config["results_dir"] == "results"
    assert config["mpi"]["launcher"] == "mpiexec"
    assert config["buildings"]["min_area"] > 0


def test_misspelt_key_names_key_file_and_suggestion(root, tmp_path):
    config = yaml.safe_load((root / "config" / "config.yaml").read_text())
    config["buildings"]["min_aera"] = 3.0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(config))
    with pytest.raises(CCDError) as err:
        load_config(bad)
    msg = str(err.value)
    assert "bad.yaml" in msg and "'min_aera'" in msg and "buildings" in msg
    assert "did you mean 'min_area'" in msg


def test_unknown_top_level_key_and_wrong_type(root):
    base = yaml.safe_load((root / "config" / "config.yaml").read_text())
    config = copy.deepcopy(base)
    config["domian"] = {}
    with pytest.raises(CCDError, match="unknown key 'domian'"):
        validate_config(config, "cfg.yaml")
    config = copy.deepcopy(base)
    config["dem"]["resolution"] = -1
    with pytest.raises(CCDError, match=r"cfg\.yaml: invalid value at dem\.resolution"):
        validate_config(config, "cfg.yaml")


def test_solver_defaults_are_the_schemas(root):
    """One truth for a default: every option that both the workflow schema and a solver's option
    record define has the same default in both (the solver's record serves the command line, the
    schema the workflow), so a run from the command line and one from the workflow agree."""
    import dataclasses

    import yaml

    from solvers.ocm.storey import SolverOptions
    from solvers.sph.params import SPHParams

    def schema_defaults(name, *path):
        props = yaml.safe_load((root / "workflow" / "schemas" / name).read_text())["properties"]
        for key in path:
            props = props[key]["properties"]
        return {k: v["default"] for k, v in props.items() if "default" in v}

    checked = 0
    for record, defaults in ((SPHParams(), schema_defaults("sph.schema.yaml", "sph")),
                             (SolverOptions(), schema_defaults("seismic.schema.yaml", "seismic",
                                                               "solver"))):
        for f in dataclasses.fields(record):
            if f.name in defaults:
                assert getattr(record, f.name) == defaults[f.name], (type(record).__name__, f.name)
                checked += 1
    assert checked >= 12


def test_config_checker_names_the_file_and_line_of_malformed_yaml(tmp_path):
    """Snakemake's loader says only "Config file is not valid JSON or YAML"; the project's checker
    (README, troubleshooting) names the file, line and column, and validates the merged config."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parent.parent
    bad = tmp_path / "bad.yaml"
    bad.write_text("# my city\nsph:\n  end_time: [1\n  cfl: 0.2\n")
    res = subprocess.run([sys.executable, "-m", "scripts.configuration", str(bad)], cwd=root,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 1
    assert f"{bad}, line 4, column 6: not valid YAML" in res.stderr, res.stderr
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("sph:\n  end_time: 2.0\n  cfl: -1\n")
    res = subprocess.run([sys.executable, "-m", "scripts.configuration",
                          str(root / "config" / "scenarios" / "tiny.yaml"), str(wrong)], cwd=root,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 1 and "wrong.yaml, line 3: invalid value at sph.cfl" in res.stderr, res.stderr
    res = subprocess.run([sys.executable, "-m", "scripts.configuration",
                          str(root / "config" / "scenarios" / "tiny.yaml")], cwd=root,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.startswith("ok: "), res.stderr
