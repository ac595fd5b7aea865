"""No silent copies: a solver whose MPI world is not the job the launcher started stops with the fix
(issue: the cluster path). Unit checks of the rule, and both solvers' command lines started as a
1-rank world inside what looks like a 2-task srun step (what plain `srun -n 2` does with the mpich
wheel under MpiDefault=none); tests/test_slurm_cluster.py does it under a real srun."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from solvers.mpi_launch import check_world_size, launcher_tasks

ROOT = Path(__file__).resolve().parent.parent
SRUN_COPY = {"SLURM_STEP_ID": "0", "SLURM_STEP_NUM_TASKS": "2", "SLURM_NTASKS": "2"}


def test_launcher_tasks_reads_srun_then_pmi():
    assert launcher_tasks({})[0] is None
    assert launcher_tasks({"SLURM_NTASKS": "4"})[0] is None  # a batch script, not an srun step
    assert launcher_tasks(SRUN_COPY)[0] == 2
    assert launcher_tasks({"PMI_SIZE": "3"})[0] == 3
    assert launcher_tasks({"OMPI_COMM_WORLD_SIZE": "5"})[0] == 5


def test_copies_under_srun_are_refused_with_the_pmi_fix():
    with pytest.raises(ValueError, match=r"1 rank but srun started 2 tasks.*unconnected copies"
                                         r".*srun --mpi=pmi2"):
        check_world_size(1, None, "x", env=SRUN_COPY)
    # even when the rule's --ranks agrees with what each copy was told
    with pytest.raises(ValueError, match="unconnected copies"):
        check_world_size(1, 1, "x", env=SRUN_COPY)


def test_agreeing_worlds_pass_and_ranks_mismatch_is_refused():
    check_world_size(2, 2, "x", env={**SRUN_COPY, "PMI_SIZE": "2"})
    check_world_size(1, None, "x", env={})
    check_world_size(4, 4, "x", env={"PMI_SIZE": "4"})
    with pytest.raises(ValueError, match=r"1 rank\(s\) but --ranks 2 was given.*mpiexec -n 2"):
        check_world_size(1, 2, "x", env={})
    with pytest.raises(ValueError, match="PMI_SIZE=3"):
        check_world_size(2, None, "x", env={"PMI_SIZE": "3"})


def _env(extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "PMI_", "OMPI_"))}
    return {**env, **extra}


@pytest.mark.parametrize("solver", ["sph", "ocm"])
def test_solver_command_lines_refuse_a_copy_and_write_nothing(solver, tmp_path):
    out = tmp_path / "out"
    if solver == "sph":
        cmd = [sys.executable, "-m", "mpi4py", "-m", "solvers.sph", "run",
               str(tmp_path / "missing.nc"), "--out", str(out), "--end-time", "0.1",
               "--ranks", "2"]
    else:
        cmd = [sys.executable, "-m", "mpi4py", "-m", "solvers.ocm", "run", str(tmp_path / "m.nc"),
               "--motion", str(tmp_path / "a.txt"), "--out", str(out / "r.nc"), "--ranks", "2"]
    res = subprocess.run(cmd, cwd=ROOT, env=_env(SRUN_COPY), capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 2, (res.stdout, res.stderr)
    assert "unconnected copies" in res.stderr and "srun --mpi=pmi2" in res.stderr, res.stderr
    assert not out.exists()
