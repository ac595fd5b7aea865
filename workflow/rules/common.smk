# Helper functions of the rules (kept apart from the rules, as `snakemake --lint` asks).
import glob
import os

# the software environment (conda directive) of the jobs that run a script or command
CONDA_ENV = os.path.join(workflow.basedir, "workflow", "envs", "tsunamicity.yaml")


def mpi_layout(per_rank: int):
    """For an MPI job that reserves ``threads: tasks * per_rank`` cores: the params functions
    (ranks, threads per rank, launch command) of a job, with ``resources.tasks`` the ranks asked
    for and ``resources.mpi`` the launcher.

    Local (``mpiexec``): within the cores the job was given (Snakemake lowers a rule's threads to
    --cores), so ``--cores 1`` runs one rank of one thread, never more processes than cores.
    Under ``srun`` the SLURM allocation decides: ``resources.tasks`` ranks of
    ``resources.cpus_per_task`` threads (profiles/slurm, profiles/slurm-allocation), whatever the
    submitting host has. The launch command then names the CPUs of each rank (``srun -n N -c T``):
    since SLURM 22.05 srun no longer takes them from the job's --cpus-per-task, and a step inside
    one allocation for the whole DAG (profiles/slurm-allocation) must say what it needs."""

    def srun(resources):
        return str(resources.mpi).split()[0].endswith("srun")

    def ranks(wildcards, threads, resources):
        if srun(resources):
            return int(resources.tasks)
        return max(1, min(int(resources.tasks), threads // per_rank))

    def threads_per_rank(wildcards, threads, resources):
        if srun(resources):
            return int(getattr(resources, "cpus_per_task", per_rank))
        return max(1, min(per_rank, threads // ranks(wildcards, threads, resources)))

    def launch(wildcards, threads, resources):
        n = ranks(wildcards, threads, resources)
        if srun(resources):
            return f"{resources.mpi} -n {n} -c {threads_per_rank(wildcards, threads, resources)}"
        return f"{resources.mpi} -n {n}"

    return ranks, threads_per_rank, launch


def source_files(sources):
    """Expand the `path` of each source (file, folder or glob) into a sorted list of files."""
    from scripts._common import expand_source_path

    return [f for src in sources for f in expand_source_path(src["path"])[0]]


def sph_options(cfg):
    """The solver's command-line options from the `sph` config section."""
    opts = [f"--end-time {cfg['end_time']}", f"--cfl {cfg['cfl']}",
            f"--frame-interval {cfg['frame_interval']}", f"--xsph-eps {cfg['xsph_eps']}",
            f"--nu {cfg['nu']}", f"--alpha {cfg['alpha']}",
            f"--wall-viscosity {cfg['wall_viscosity']}",
            f"--wall-viscosity-direction {cfg['wall_viscosity_direction']}",
            f"--riemann-limiter {cfg['riemann_limiter']}",
            f"--density-diffusion {cfg['density_diffusion']}", f"--delta {cfg['delta']}",
            f"--boundary {cfg['boundary']}", f"--mdbc-extrapolation {cfg['mdbc_extrapolation']}",
            f"--interpolation {cfg['interpolation']}", f"--backend {cfg['backend']}",
            f"--precision {cfg['precision']}",
            f"--checkpoint-minutes {cfg['checkpoint_minutes']}"]
    # only when on: the command lines (and Snakemake's params) of runs without it stay as they were
    if cfg["wall_friction"]:
        opts.append(f"--wall-friction {cfg['wall_friction']}")
    if cfg["shifting"]:
        opts.append(f"--shifting {cfg['shifting']}")
        if cfg["shifting_tfs"] is not None:
            opts.append(f"--shifting-tfs {cfg['shifting_tfs']}")
    if cfg["loads_interval"] is not None:
        opts.append(f"--loads-interval {cfg['loads_interval']}")
    if cfg["dt"] is not None:
        opts.append(f"--dt {cfg['dt']}")
    return " ".join(opts)


def motion_files(gm):
    """The record files of the `ground_motion` section: [east] or [east, north]."""
    files = [gm["east"]["path"]]
    if gm.get("north"):
        files.append(gm["north"]["path"])
    return files


def sra_options(gm, solver):
    """Command-line options of `python -m solvers.ocm run` from the config."""
    comps = [gm["east"]] + ([gm["north"]] if gm.get("north") else [])
    fmts = {c.get("format", "auto") for c in comps}
    units = {c.get("units", "auto") for c in comps}
    if len(fmts) > 1 or len(units) > 1:
        raise ValueError("ground_motion: east and north must share `format` and `units` "
                         "(config) -- fix: set them alike or leave them auto")
    opts = [f"--format {fmts.pop()}", f"--units {units.pop()}"]
    for key, flag in (("scale_to_pga", "--scale-pga"), ("baseline_order", "--baseline-order"),
                      ("duration", "--duration"), ("window_start", "--window-start")):
        if gm.get(key) is not None:
            opts.append(f"{flag} {gm[key]}")
    opts += [f"--model {solver['model']}", f"--damping-ratio {solver['damping_ratio']}", f"--damping {solver['damping']}",
             f"--substeps {solver['substeps']}", f"--max-level {solver['max_level']}",
             f"--tol {solver['tol']}", f"--max-iter {solver['max_iter']}",
             f"--output-dt {solver['output_dt']}", f"--progress-s {solver['progress_s']}"]
    if not solver["p_delta"]:
        opts.append("--no-p-delta")
    return " ".join(opts)


# tsunami.input: inflow (solvers/sph/open_boundaries.py) and its far field (rule far_field)
INFLOW = config["tsunami"]["input"] == "inflow"
FAR_FIELD_SERIES = os.path.join(RESULTS, "tsunami", "far_field", "edge_series.nc")
_FORCING = config["tsunami"]["inflow"].get("forcing", {}) if INFLOW else {}
FAR_FIELD = _FORCING.get("type") == "far_field"


def inflow_forcing_file(wildcards):
    """The inflow's time series (tsunami.input: inflow with a timeseries or far_field forcing): an
    input of the particle model, so that a new wave reruns it and what follows."""
    if FAR_FIELD:
        return [FAR_FIELD_SERIES]
    f = _FORCING
    return [f["file"]] if f.get("type") == "timeseries" and f.get("file") else []


def particle_settings():
    """The tsunami section for build_particles (every key but small_footprints, which reaches the
    particles through the raster); a far-field forcing becomes the time series its rule writes."""
    t = {k: v for k, v in config["tsunami"].items() if k != "small_footprints"}
    if FAR_FIELD:
        t["inflow"] = dict(t["inflow"], forcing={"type": "timeseries", "file": FAR_FIELD_SERIES})
    return t
