"""The check that an MPI job is one job: the solvers' world size against what the launcher started.

Under ``srun`` with the site default ``MpiDefault=none`` (or ``--mpi=pmix``, which the ``mpich``
wheel does not speak), every task of a 2-task step starts as its own 1-rank MPI world: both run the
whole case, log every line twice and write the same files, and nothing fails. The solvers call
:func:`check_world_size` before they write anything and stop with the fix instead.

The launcher's count is ``SLURM_STEP_NUM_TASKS`` inside an ``srun`` step (``SLURM_STEP_ID`` set),
else ``PMI_SIZE`` (set by MPICH's hydra ``mpiexec`` and by ``srun --mpi=pmi2``), else
``OMPI_COMM_WORLD_SIZE`` (Open MPI); the workflow's rules also pass ``--ranks N``, the ranks they
launched, which the world must equal.
"""

from __future__ import annotations

import os

FIX_SRUN = ("launch with `srun --mpi=pmi2` (the PMI the mpich wheel speaks; profiles/slurm does this "
            "through the `mpi` resource), or set SLURM_MPI_TYPE=pmi2; with an mpi4py built against "
            "the site's MPI use the --mpi type that MPI needs")


def launcher_tasks(env=None) -> tuple[int | None, str]:
    """(number of processes the launcher started, where that number comes from), read from the
    environment; (None, '') when it does not say."""
    env = os.environ if env is None else env
    if env.get("SLURM_STEP_ID") is not None and env.get("SLURM_STEP_NUM_TASKS"):
        n = env["SLURM_STEP_NUM_TASKS"]
        return int(n), f"srun started {n} tasks (SLURM_STEP_NUM_TASKS={n})"
    for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE"):
        if env.get(var):
            return int(env[var]), f"the launcher started {env[var]} processes ({var}={env[var]})"
    return None, ""


def check_world_size(size: int, told: int | None = None, program: str = "solver", env=None) -> None:
    """Raise ValueError (naming the fix) when the MPI world of ``size`` ranks is not the job that
    was launched: the launcher's task count (:func:`launcher_tasks`) or ``told`` (``--ranks``)."""
    env = os.environ if env is None else env
    in_srun = env.get("SLURM_STEP_ID") is not None
    launched, why = launcher_tasks(env)
    if launched is not None and launched != size:
        if size == 1 and launched > 1:
            what = (f"{program}: the MPI world has 1 rank but {why}: they run as {launched} "
                    "unconnected copies of the whole case, each writing the same files")
        else:
            what = f"{program}: the MPI world has {size} rank(s) but {why}"
        fix = FIX_SRUN if in_srun else ("launch it with the `mpiexec` of the MPI that mpi4py "
                                        "imports (the mpich wheel's)")
        raise ValueError(f"{what} -- fix: {fix}")
    if told is not None and int(told) != size:
        raise ValueError(f"{program}: the MPI world has {size} rank(s) but --ranks {int(told)} was "
                         f"given -- fix: launch {int(told)} processes (`mpiexec -n {int(told)}`, or "
                         f"`srun --mpi=pmi2 -n {int(told)}` on SLURM) or give --ranks {size}")
