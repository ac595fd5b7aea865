# The SPH tsunami run of each case: particles.nc -> frames, VTK, diagnostics (solvers/sph).


def sph_options(cfg):
    """The solver's command-line options from the `sph` config section."""
    opts = [f"--end-time {cfg['end_time']}", f"--cfl {cfg['cfl']}",
            f"--frame-interval {cfg['frame_interval']}", f"--xsph-eps {cfg['xsph_eps']}",
            f"--nu {cfg['nu']}", f"--alpha {cfg['alpha']}",
            f"--density-diffusion {cfg['density_diffusion']}", f"--delta {cfg['delta']}",
            f"--checkpoint-minutes {cfg['checkpoint_minutes']}"]
    if cfg["dt"] is not None:
        opts.append(f"--dt {cfg['dt']}")
    return " ".join(opts)


rule run_sph:
    """SPH of one case under MPI: `{resources.mpi} -n {resources.tasks} python -m mpi4py -m solvers.sph`."""
    input:
        os.path.join(TSUNAMI, "{case}", "particles.nc"),
    output:
        frames=directory(os.path.join(TSUNAMI, "{case}", "sph", "frames")),
        diagnostics=os.path.join(TSUNAMI, "{case}", "sph", "diagnostics.csv"),
        pvd=os.path.join(TSUNAMI, "{case}", "sph", "fluid.pvd"),
        info=os.path.join(TSUNAMI, "{case}", "sph", "run_info.json"),
    log:
        os.path.join(LOGS, "run_sph_{case}.log"),
    benchmark:
        os.path.join(BENCH, "run_sph_{case}.tsv")
    params:
        options=sph_options(config["sph"]),
        out=lambda wc: os.path.join(TSUNAMI, wc.case, "sph"),
    threads: config["sph"]["threads"]
    resources:
        mpi=config["mpi"]["launcher"],
        tasks=config["mpi"]["sph_tasks"],
    shell:
        "NUMBA_NUM_THREADS={threads} {resources.mpi} -n {resources.tasks} "
        "python -m mpi4py -m solvers.sph run {input} --out {params.out} {params.options} "
        "--threads {threads} --progress-seconds 10 > {log} 2>&1"
