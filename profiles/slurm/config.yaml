# Run the same DAG on a SLURM cluster, every rule a SLURM job of its own (needs
# `pip install -e '.[slurm]'`, i.e. snakemake-executor-plugin-slurm):
#
#   snakemake --profile profiles/slurm --configfile config/scenarios/<city>.yaml
#
# For a DAG of many short rules, profiles/slurm-allocation runs it all inside one SLURM job
# instead (each rule here costs two Snakemake starts and a status query: the tiny scenario takes
# 3.6-4.0x its local time this way, about its local time in one allocation).
#
# What you set (README, "Running on a cluster"):
# * slurm_account and slurm_partition below (or on the command line:
#   --default-resources slurm_account=ACC slurm_partition=PART; --slurm-no-account where the site
#   has no accounts);
# * the ranks of the solver jobs in the scenario config, not here: mpi.sph_tasks, mpi.ocm_tasks, and
#   the threads of each rank, sph.threads, seismic.solver.threads (the rules pass them to sbatch as
#   tasks and cpus_per_task);
# * how the MPI ranks are started: `mpi` below. The mpich wheel that `pip install` brings speaks
#   PMI-2, so srun must be told `--mpi=pmi2` (a site default of MpiDefault=none or pmix starts
#   unconnected copies; the solvers stop with an error if that happens). With an mpi4py built
#   against the site's MPI, put the launcher that MPI wants, e.g. "srun --mpi=pmix".
# * the job-status command: `sacct` needs SLURM accounting; on a cluster without it (sacct says
#   "Slurm accounting storage is disabled") keep `slurm-status-command: squeue` below (set
#   MinJobAge >= 300 s in slurm.conf there so that squeue still lists finished jobs).
# Runtime is in minutes, memory per CPU in MB.
executor: slurm
jobs: 50
latency-wait: 60
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
slurm-status-command: squeue
# First job-status query this many seconds after a submission or a finished job; the plugin then
# waits 10 s longer after every query that finds nothing finished (at most 180 s). Its default, 40 s,
# adds 40-60 s to every level of the DAG (the tiny scenario on a 2-core node: 615 s instead of 371 s); one squeue every 5 s
# while jobs finish is a light load, but raise it where the site asks for fewer queries.
slurm-init-seconds-before-status-checks: 5
default-resources:
  slurm_account: "CHANGE_ME"
  slurm_partition: "CHANGE_ME"
  runtime: 60
  mem_mb_per_cpu: 2000
set-resources:
  run_sph:
    mpi: "srun --mpi=pmi2"
    runtime: 3600
    mem_mb_per_cpu: 4000
  run_sra:
    mpi: "srun --mpi=pmi2"
    runtime: 120
# The MPI jobs' cores come from tasks x cpus_per_task (the rules' resources): one Snakemake thread
# so that the plugin does not also read the rules' `threads` as CPUs per task.
set-threads:
  run_sph: 1
  run_sra: 1
