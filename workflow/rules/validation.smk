# Validation of the SPH solver against analytic solutions and experiments (not part of `all`):
#   snakemake validate_hydrostatic | validate_dambreak | validate_spheric2 | validation
# Each target runs scripts/validate_<case>.py, which builds the case's particle file, runs
# `python -m solvers.sph run` (the code path of rule run_sph) for the solver's defaults and for the
# study's scheme without stabilisation, and writes metrics.json and a figure.

VALIDATION = os.path.join(config["results_dir"], "validation")
VAL = config["validation"]
# every wall treatment with both schemes, and the Riemann dissipation on the default (scripts/_validation.py)
VALIDATION_VARIANTS = ("default-dbc", "default-mdbc", "study-dbc", "study-mdbc", "default-mdbc-riemann")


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
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_hydrostatic "
        "--out {params.out:q} --depth {params.cfg[depth]} --width {params.cfg[width]} "
        "--resolution {params.cfg[resolution]} --end-time {params.cfg[end_time]} "
        "--threads {threads} > {log:q} 2>&1"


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
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_dambreak "
        "--out {params.out:q} --column-width {params.cfg[column_width]} "
        "--resolution {params.cfg[resolution]} --threads {threads} > {log:q} 2>&1"


rule validate_spheric2_dx:
    """SPHERIC Test 2 (Kleefsman et al. 2005) at one spacing: H1..H4 and P1..P4 (wall sensors on the
    box) vs experiment over 0-2 s, the force on the box, every wall treatment with both schemes."""
    output:
        metrics=expand(os.path.join(VALIDATION, "spheric2", "dx{{dx}}", "metrics_{variant}.json"),
                       variant=VALIDATION_VARIANTS),
        figure=os.path.join(VALIDATION, "spheric2", "dx{dx}", "spheric2_default-mdbc.png"),
    log:
        os.path.join("logs", "validation", "validate_spheric2_dx{dx}.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_spheric2_dx{dx}.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.figure),
        cfg=VAL["spheric2"],
        variants=" ".join(f"--variant {v}" for v in VALIDATION_VARIANTS),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_spheric2 "
        "--out {params.out:q} --dx {wildcards.dx} --hdx {params.cfg[hdx]} "
        "--end-time {params.cfg[end_time]} {params.variants} --threads {threads} > {log:q} 2>&1"


rule validate_spheric2:
    """SPHERIC Test 2 at every spacing of the config (validation.spheric2.dx)."""
    input:
        expand(os.path.join(VALIDATION, "spheric2", "dx{dx}", "metrics_{variant}.json"),
               dx=VAL["spheric2"]["dx"], variant=VALIDATION_VARIANTS),


rule validate_dambreak_wall:
    """2D dam breaks against a wall (Lobovsky et al. 2014; Buchner 2002): wall pressures vs
    experiment, force on the wall, every wall treatment with both schemes, to t sqrt(g/H) = 8."""
    output:
        metrics=os.path.join(VALIDATION, "dambreak_wall", "{wallcase}", "metrics.json"),
        figure=os.path.join(VALIDATION, "dambreak_wall", "{wallcase}", "dambreak_wall.png"),
    log:
        os.path.join("logs", "validation", "validate_dambreak_wall_{wallcase}.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_dambreak_wall_{wallcase}.tsv")
    wildcard_constraints:
        wallcase="lobovsky|buchner",
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["dambreak_wall"],
        variants=" ".join(f"--variant {v}" for v in VALIDATION_VARIANTS),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_dambreak_wall "
        "--case {wildcards.wallcase} --out {params.out:q} --resolution {params.cfg[resolution]} "
        "{params.variants} --threads {threads} > {log:q} 2>&1"


rule validate_solitary:
    """A solitary wave generated by the inflow boundary (issue 16): crest speed within 2 % of
    sqrt(g (d + H)), crest height within 5 % after 20 depths, both schemes."""
    output:
        metrics=os.path.join(VALIDATION, "solitary", "metrics.json"),
        figure=os.path.join(VALIDATION, "solitary", "solitary.png"),
    log:
        os.path.join("logs", "validation", "validate_solitary.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_solitary.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["solitary"],
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_solitary "
        "--out {params.out:q} --depth {params.cfg[depth]} --height {params.cfg[height]} "
        "--resolution {params.cfg[resolution]} --threads {threads} > {log:q} 2>&1"


rule validate_runup:
    """Run-up of non-breaking solitary waves on a 1:19.85 beach (issue 16) against Synolakis' (1987)
    run-up law R/d = 2.831 sqrt(cot beta) (H/d)^(5/4), target within 10 %."""
    output:
        metrics=os.path.join(VALIDATION, "runup", "metrics.json"),
        figure=os.path.join(VALIDATION, "runup", "runup.png"),
    log:
        os.path.join("logs", "validation", "validate_runup.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_runup.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["runup"],
        heights=" ".join(str(h) for h in VAL["runup"]["heights"]),
        variants=" ".join(f"--variant {v}" for v in VAL["runup"]["variants"]),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS=1 nice -n 10 python -m scripts.validate_runup --out {params.out:q} "
        "--depth {params.cfg[depth]} --heights {params.heights} --resolution "
        "{params.cfg[resolution]} {params.variants} --threads 1 --jobs {threads} > {log:q} 2>&1"


rule validate_seaside_far_field:
    """The far field (ANUGA, as rule far_field runs it) over the Seaside OSU basin (Park et al. 2013,
    NTHMP currents benchmark 4) against the basin gauges WG3/WG4 and the town gauges B1-B9."""
    output:
        metrics=os.path.join(VALIDATION, "seaside_far_field", "metrics.json"),
        figure=os.path.join(VALIDATION, "seaside_far_field", "seaside_far_field.png"),
    log:
        os.path.join("logs", "validation", "validate_seaside_far_field.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_seaside_far_field.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "nice -n 10 python -m scripts.validate_seaside_far_field --out {params.out:q} "
        "--threads {threads} > {log:q} 2>&1"


rule validate_seaside:
    """The Seaside OSU benchmark nested (issue 16): the far field (ANUGA) over the basin, its level
    and velocity along x = 31.2 m driving the inflow of a 3D SPH strip of the town; depth, speed and
    momentum flux at B1, B4, B6, B9 against the measurements (Park et al. 2013)."""
    output:
        metrics=os.path.join(VALIDATION, "seaside", "metrics.json"),
        figure=os.path.join(VALIDATION, "seaside", "seaside.png"),
    log:
        os.path.join("logs", "validation", "validate_seaside.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_seaside.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        cfg=VAL["seaside"],
        y=" ".join(str(v) for v in VAL["seaside"]["y_range"]),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_seaside --out "
        "{params.out:q} --dx {params.cfg[dx]} --y-range {params.y} --end-time "
        "{params.cfg[end_time]} --variant {params.cfg[variant]} --threads {threads} > {log:q} 2>&1"


rule validate_force_convergence:
    """The force on the SPHERIC box at the spacings of validation.force_convergence.dx: the change
    between successive resolutions must shrink."""
    output:
        metrics=os.path.join(VALIDATION, "force_convergence", "metrics.json"),
        figure=os.path.join(VALIDATION, "force_convergence", "force_convergence.png"),
    log:
        os.path.join("logs", "validation", "validate_force_convergence.log"),
    benchmark:
        os.path.join("benchmarks", "out", "validation", "validate_force_convergence.tsv")
    params:
        out=lambda wc, output: os.path.dirname(output.metrics),
        dx=" ".join(f"--dx {d}" for d in VAL["force_convergence"]["dx"]),
    threads: VAL["threads"]
    conda:
        CONDA_ENV
    shell:
        "NUMBA_NUM_THREADS={threads} nice -n 10 python -m scripts.validate_force_convergence "
        "--out {params.out:q} {params.dx} --threads {threads} > {log:q} 2>&1"


rule validation:
    """All SPH validation cases."""
    input:
        rules.validate_hydrostatic.output,
        rules.validate_dambreak.output,
        rules.validate_spheric2.input,
        expand(os.path.join(VALIDATION, "dambreak_wall", "{wallcase}", "metrics.json"),
               wallcase=("lobovsky", "buchner")),
        rules.validate_force_convergence.output,
        rules.validate_solitary.output,
        rules.validate_runup.output,
        rules.validate_seaside_far_field.output,
        rules.validate_seaside.output,
