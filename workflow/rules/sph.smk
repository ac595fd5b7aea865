# The SPH tsunami run of each case: particles.nc -> frames, VTK, diagnostics (solvers/sph).


# (ranks, threads per rank, launch command) of the solver job: one layout, three params
SPH_MPI = mpi_layout(config["sph"]["threads"])


rule run_sph:
    """SPH of one case under MPI: `{resources.mpi} -n {resources.tasks} python -m mpi4py -m solvers.sph`;
    an interrupted run resumes from its last checkpoint (sph.partial/) when rerun."""
    input:
        particles=os.path.join(TSUNAMI, "{case}", "particles.nc"),
        open_boundaries=os.path.join(TSUNAMI, "{case}", "open_boundaries.json"),
    output:
        frames=directory(os.path.join(TSUNAMI, "{case}", "sph", "frames")),
        diagnostics=os.path.join(TSUNAMI, "{case}", "sph", "diagnostics.csv"),
        pvd=os.path.join(TSUNAMI, "{case}", "sph", "fluid.pvd"),
        info=os.path.join(TSUNAMI, "{case}", "sph", "run_info.json"),
        loads=os.path.join(TSUNAMI, "{case}", "sph", "loads.csv"),
        # declared so that --delete-all-output removes them and no stale .vtu outlives a rerun
        vtk=directory(os.path.join(TSUNAMI, "{case}", "sph", "vtk")),
    log:
        os.path.join(LOGS, "run_sph_{case}.log"),
    benchmark:
        os.path.join(BENCH, "run_sph_{case}.tsv")
    params:
        options=sph_options(config["sph"]),
        open_option=lambda wc, input: f"--open-boundaries {input.open_boundaries}" if INFLOW else "",
        out=lambda wc, output: os.path.dirname(output.diagnostics),
        # the run writes here and moves into sph/ when it reaches its end time: an interrupted job
        # leaves its checkpoints here (Snakemake deletes the declared outputs before a rerun), and
        # the rerun continues from the newest one written from the same particle file and options
        work=lambda wc, output: os.path.dirname(output.diagnostics) + ".partial",
        ranks=SPH_MPI[0],
        per_rank=SPH_MPI[1],
        launch=SPH_MPI[2],
    # every rank's threads are reserved (not one rank's), so two SPH cases never oversubscribe
    threads: config["mpi"]["sph_tasks"] * config["sph"]["threads"]
    resources:
        mpi=config["mpi"]["launcher"],
        tasks=config["mpi"]["sph_tasks"],
        cpus_per_task=config["sph"]["threads"],
    conda:
        CONDA_ENV
    shell:
        "echo 'run_sph: {params.ranks} MPI rank(s) x {params.per_rank} thread(s) under {resources.mpi} "
        "({resources.tasks} rank(s) asked for; {threads} core(s) reserved here)' > {log:q}; "
        "NUMBA_NUM_THREADS={params.per_rank} {params.launch} "
        "python -m mpi4py -m solvers.sph run {input.particles:q} {params.open_option} --out {params.out:q} --work {params.work:q} "
        "--resume {params.options} "
        "--threads {params.per_rank} --ranks {params.ranks} --progress-seconds 10 >> {log:q} 2>&1"
