#!/usr/bin/env bash
# The tiny scenario three ways on this machine, interleaved, numba's cache warm: locally
# (`snakemake --cores N`), in one SLURM allocation (profiles/slurm-allocation/job.sbatch) and as a
# SLURM job per rule (profiles/slurm), on the one-node test cluster of tests/slurm/cluster.sh.
# Prints each run's wall time; for the allocation also the job's own time (submission to
# completion, from slurmctld's log), since `sbatch --wait` itself polls the job's state at growing
# intervals and returns up to ~30 s after the job ended.
#
#   benchmarks/bench_slurm.sh [REPEATS] [WORKDIR]     (default 2, a new folder under /tmp)
#
# Run it from the project's folder with the project's environment active. A first local run
# compiles the solvers' kernels into numba's cache so that every timed run finds them there.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
repeats=${1:-2}
base=${2:-$(mktemp -d /tmp/bench_slurm.XXXXXX)}
mkdir -p "$base"
cluster="$base/cluster"
bash "$root/tests/slurm/cluster.sh" start "$cluster" >/dev/null
export SLURM_CONF="$cluster/slurm.conf"
trap 'bash "$root/tests/slurm/cluster.sh" stop "$cluster"' EXIT
cores=$(env -u OMP_NUM_THREADS nproc)

fresh() {
    rm -rf "$1"; mkdir -p "$1"
    cp -r "$root/data" "$1/"; cp "$root/config/scenarios/tiny.yaml" "$1/"
}
smk=(python -m snakemake --snakefile "$root/Snakefile" --directory . --configfile tiny.yaml)

fresh "$base/warm"; (cd "$base/warm" && "${smk[@]}" --cores "$cores" --quiet >run.log 2>&1)
for rep in $(seq "$repeats"); do
    for mode in local allocation per-rule; do
        w="$base/$mode-$rep"; fresh "$w"; cd "$w"
        t0=$(date +%s.%N)
        case $mode in
            local) "${smk[@]}" --cores "$cores" --quiet >run.log 2>&1 ;;
            allocation) sbatch --wait --parsable -p test --ntasks "$cores" --cpus-per-task 1 \
                --time 30 "$root/profiles/slurm-allocation/job.sbatch" --snakefile "$root/Snakefile" \
                --directory . --configfile tiny.yaml >run.log 2>&1 ;;
            per-rule) "${smk[@]}" --profile "$root/profiles/slurm" --default-resources \
                slurm_account=test slurm_partition=test runtime=30 mem_mb_per_cpu=1000 >run.log 2>&1 ;;
        esac
        wall=$(echo "$(date +%s.%N) - $t0" | bc)
        extra=""
        if [ $mode = allocation ]; then
            job=$(head -n 1 run.log | cut -d';' -f1)
            extra=$(python3 - "$cluster/slurmctld.log" "$job" <<'PY'
import datetime, re, sys
log, job = open(sys.argv[1]).read(), sys.argv[2]
stamp = lambda pat: datetime.datetime.fromisoformat(re.search(r"\[([^\]]+)\] " + pat, log).group(1))
t = stamp(rf"_job_complete: JobId={job} done") - stamp(rf"_slurm_rpc_submit_batch_job: JobId={job} ")
print(f"  job {job}: {t.total_seconds():.1f} s from submission to completion")
PY
)
        fi
        printf '%-10s run %d: %6.1f s wall%s\n' "$mode" "$rep" "$wall" "$extra"
        cd "$base"
    done
done
