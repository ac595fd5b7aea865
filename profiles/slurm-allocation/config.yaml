# The whole DAG inside ONE SLURM allocation (profiles/slurm-allocation/job.sbatch submits it):
#
#   sbatch -A ACCOUNT -p PARTITION --nodes 1 --ntasks 2 --cpus-per-task 1 --time 30 \
#       profiles/slurm-allocation/job.sbatch --configfile config/scenarios/<city>.yaml
#
# Snakemake runs inside the job with its local executor: every rule runs on the allocation's first
# node as a plain process (no sbatch, no second Snakemake start per rule, no status queries), and
# the two solver rules start their MPI ranks as job steps, `srun --mpi=pmi2 --exact -n N -c T`
# (mpi.sph_tasks / mpi.ocm_tasks ranks of sph.threads / seismic.solver.threads CPUs), which may
# span the allocation's nodes. `--exact` gives a step only the CPUs it asks for, so steps and
# rules share the allocation. For a DAG of many short rules (the tiny scenario: 38 jobs, most
# under a second) this costs one queue wait instead of one per rule; profiles/slurm (a job per
# rule) suits cases whose solvers need more nodes or time than one allocation should hold.
# Snakemake's --cores is the first node's CPUs (the job script passes it), so the rules that are
# not MPI jobs never oversubscribe the node they run on.
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
# outputs of steps on other nodes of the allocation appear on a shared filesystem with a delay
latency-wait: 30
set-resources:
  run_sph:
    mpi: "srun --mpi=pmi2 --exact"
  run_sra:
    mpi: "srun --mpi=pmi2 --exact"
