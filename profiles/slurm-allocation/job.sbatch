#!/usr/bin/env bash
#SBATCH --job-name=tsunamicity
#SBATCH --output=slurm-tsunamicity-%j.log
# The whole DAG in one SLURM allocation (profiles/slurm-allocation/config.yaml says how). Submit it
# from the project's folder (the Snakefile's), with the environment that has the project installed
# active (sbatch passes it on); arguments after the script go to Snakemake:
#
#   sbatch -A ACCOUNT -p PARTITION --nodes 1 --ntasks 2 --cpus-per-task 1 --time 30 \
#       profiles/slurm-allocation/job.sbatch --configfile config/scenarios/tiny.yaml
#
# Ask for at least the CPUs of the largest solver job (mpi.sph_tasks x sph.threads, and
# mpi.ocm_tasks x seismic.solver.threads); the job's log is slurm-tsunamicity-<jobid>.log here,
# each rule's own log under logs/<scenario>/ as in a local run.
set -euo pipefail
if [ -z "${SLURM_JOB_ID:-}" ]; then
    echo "job.sbatch: not inside a SLURM job; submit it with sbatch (see its first lines)" >&2
    exit 2
fi
cd "${SLURM_SUBMIT_DIR:-.}"
cores=${SLURM_CPUS_ON_NODE:?SLURM did not say how many CPUs this node has (SLURM_CPUS_ON_NODE)}
echo "job.sbatch: SLURM job $SLURM_JOB_ID on $(hostname -s), $cores CPU(s) here, nodes ${SLURM_JOB_NODELIST:-?}"
# sbatch runs a copy of this script from its spool folder: the profile is the folder of the script
# that was submitted (SLURM's record of the job), else profiles/slurm-allocation here
script=$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null | sed -n 's/^ *Command=\([^ ]*\).*/\1/p' | head -n 1)
profile=$(dirname "${script:-profiles/slurm-allocation/job.sbatch}")
[ -f "$profile/config.yaml" ] || { echo "job.sbatch: no profile at $profile/config.yaml" >&2; exit 2; }
exec python -m snakemake --profile "$profile" --cores "$cores" "$@"
