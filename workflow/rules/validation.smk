# Validation of the SPH solver against analytic solutions and experiments (not part of `all`):
#   snakemake validate_hydrostatic | validate_dambreak | validate_spheric2 | validation
# Each target runs scripts/validate_<case>.py, which builds the case's particle file, runs
# `python -m solvers.sph run` (the code path of rule run_sph) for the solver's defaults and for the
# study's scheme without stabilisation, and writes metrics.json and a figure.

VALIDATION = os.path.join(config["results_dir"], "validation")
VAL = config["validation"]


rule validate_hydrostatic:
    """2D still-water tank: pressure vs rho0 g (H - z), max speed vs sqrt(gH) after settling."""
    output:
        metrics=os.path.join(VALIDATION, "hydrostatic", "metrics.json"),
        figure=os.path.join(VALIDATION, "hydrostatic", "hydrostatic.png"),
    log:
        os.path.join("logs", "validation", "validate_hydrostatic.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_hydrostatic.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["hydrostatic"],
    threads: VAL["threads"]
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_hydrostatic "
        "--out {params.out} --depth {params.cfg[depth]} --width {params.cfg[width]} "
        "--resolution {params.cfg[resolution]} --end-time {params.cfg[end_time]} "
        "--threads {threads} > {log} 2>&1"


rule validate_dambreak:
    """2D dam break: surge front vs Martin & Moyce (1952) and Koshizuka & Oka (1996), RMS error."""
    output:
        metrics=os.path.join(VALIDATION, "dambreak", "metrics.json"),
        figure=os.path.join(VALIDATION, "dambreak", "dambreak_front.png"),
    log:
        os.path.join("logs", "validation", "validate_dambreak.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_dambreak.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["dambreak"],
    threads: VAL["threads"]
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_dambreak "
        "--out {params.out} --column-width {params.cfg[column_width]} "
        "--resolution {params.cfg[resolution]} --threads {threads} > {log} 2>&1"


rule validate_spheric2:
    """SPHERIC Test 2 (Kleefsman et al. 2005): H1..H4 and P1..P4 vs experiment, RMS over 0-2 s."""
    output:
        metrics=os.path.join(VALIDATION, "spheric2", "metrics_default.json"),
        figure=os.path.join(VALIDATION, "spheric2", "spheric2_default.png"),
        study=os.path.join(VALIDATION, "spheric2", "metrics_study.json"),
    log:
        os.path.join("logs", "validation", "validate_spheric2.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_spheric2.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["spheric2"],
    threads: VAL["threads"]
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_spheric2 "
        "--out {params.out} --dx {params.cfg[dx]} --hdx {params.cfg[hdx]} "
        "--end-time {params.cfg[end_time]} --variant default --variant study "
        "--threads {threads} > {log} 2>&1"


rule validation:
    """All SPH validation cases."""
    input:
        rules.validate_hydrostatic.output,
        rules.validate_dambreak.output,
        rules.validate_spheric2.output,
