# Seismic stage: arrow (iii) CCD buildings -> OCM skeletons; the SRA (OCM + Takeda, MPI over
# buildings); arrow (iv) drift > r0 -> damaged CCD layer; the pictures (Figs. 3.2-3.4).
# Each rule gets only its own config section through params: the drift threshold reaches
# apply_damage and the plots, never build_ocm_models or run_sra.

SEISMIC = os.path.join(RESULTS, "seismic")


rule build_ocm_models:
    """Arrow (iii): every CCD building -> an RC frame skeleton designed to the Japanese code
    (C0 = 0.2, Ai, drift <= 1/200) with OCM spring properties (solvers/ocm/design.py)."""
    input:
        buildings=os.path.join(CCD, "buildings_intact.shp"),
    output:
        models=os.path.join(SEISMIC, "ocm_models.nc"),
    log:
        os.path.join(LOGS, "build_ocm_models.log"),
    benchmark:
        os.path.join(BENCH, "build_ocm_models.tsv")
    params:
        model=config["seismic"]["model"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_ocm_models.py"


# (ranks, threads per rank, launch command) of the solver job: one layout, three params
SRA_MPI = mpi_layout(config["seismic"]["solver"]["threads"])


rule run_sra:
    """Seismic response analysis of every building under MPI:
    `{resources.mpi} -n {resources.tasks} python -m mpi4py -m solvers.ocm run` (mpiexec locally,
    srun under the SLURM profile)."""
    input:
        models=os.path.join(SEISMIC, "ocm_models.nc"),
        motion=motion_files(config["ground_motion"]),
    output:
        response=os.path.join(SEISMIC, "response.nc"),
    log:
        os.path.join(LOGS, "run_sra.log"),
    benchmark:
        os.path.join(BENCH, "run_sra.tsv")
    params:
        options=sra_options(config["ground_motion"], config["seismic"]["solver"]),
        ranks=SRA_MPI[0],
        per_rank=SRA_MPI[1],
        launch=SRA_MPI[2],
    threads: config["mpi"]["ocm_tasks"] * config["seismic"]["solver"]["threads"]
    resources:
        mpi=config["mpi"]["launcher"],
        tasks=config["mpi"]["ocm_tasks"],
        cpus_per_task=config["seismic"]["solver"]["threads"],
    conda:
        CONDA_ENV
    shell:
        "echo 'run_sra: {params.ranks} MPI rank(s) x {params.per_rank} thread(s) under {resources.mpi} "
        "({resources.tasks} rank(s) asked for; {threads} core(s) reserved here)' > {log:q}; "
        "NUMBA_NUM_THREADS={params.per_rank} {params.launch} "
        "python -m mpi4py -m solvers.ocm run {input.models:q} --motion {input.motion:q} "
        "{params.options} --ranks {params.ranks} --out {output.response:q} >> {log:q} 2>&1"


rule apply_damage:
    """Arrow (iv): drift angle > r0 -> collapsed (height x 1/4, footprint x 3/2 about the centroid);
    a NEW CCD layer buildings_damaged (drift_max, collapsed) and a per-building summary CSV."""
    input:
        buildings=os.path.join(CCD, "buildings_intact.shp"),
        response=os.path.join(SEISMIC, "response.nc"),
    output:
        multiext(os.path.join(CCD, "buildings_damaged"), *SHAPE_EXT),
        summary=os.path.join(SEISMIC, "damage_summary.csv"),
    log:
        os.path.join(LOGS, "apply_damage.log"),
    benchmark:
        os.path.join(BENCH, "apply_damage.tsv")
    params:
        damage=config["seismic"]["damage"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/apply_damage.py"


rule plot_seismic:
    """Figs. 3.4 (drift map, damaged over intact city) and 3.2/3.3 (deformed buildings x 20)."""
    input:
        intact=os.path.join(CCD, "buildings_intact.shp"),
        damaged=os.path.join(CCD, "buildings_damaged.shp"),
        response=os.path.join(SEISMIC, "response.nc"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        drift_map=report(os.path.join(FIGURES, "sra_drift_map.png"), caption="../report/sra_drift_map.rst",
                         category="3.1 Seismic response", subcategory="Fig. 3.4: damage"),
        damage_map=report(os.path.join(FIGURES, "sra_damage_map.png"),
                          caption="../report/sra_damage_map.rst",
                          category="3.1 Seismic response", subcategory="Fig. 3.4: damage"),
        deformed=report(os.path.join(FIGURES, "sra_deformed.png"), caption="../report/sra_deformed.rst",
                        category="3.1 Seismic response", subcategory="Figs. 3.2, 3.3: deformation"),
        deformed_closeup=report(os.path.join(FIGURES, "sra_deformed_closeup.png"),
                                caption="../report/sra_deformed_closeup.rst",
                                category="3.1 Seismic response", subcategory="Figs. 3.2, 3.3: deformation"),
    log:
        os.path.join(LOGS, "plot_seismic.log"),
    benchmark:
        os.path.join(BENCH, "plot_seismic.tsv")
    params:
        threshold=config["seismic"]["damage"]["drift_threshold"],
        magnification=config["seismic"]["plots"]["magnification"],
        closeup_radius=config["seismic"]["plots"]["closeup_radius"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_seismic.py"


rule seismic:
    """The seismic stage: models, response, damaged CCD layer, summary and pictures."""
    input:
        os.path.join(SEISMIC, "ocm_models.nc"),
        os.path.join(SEISMIC, "response.nc"),
        os.path.join(CCD, "buildings_damaged.shp"),
        os.path.join(SEISMIC, "damage_summary.csv"),
        rules.plot_seismic.output,
