# Figures and tables of the tsunami results and of the report (issue 6, items 4 and 5): Figs. 3.6 and
# 3.7 (flow snapshots of both cases), the inundation maps and their difference, the gauge time series,
# an animation per case, and Table 3.1, the building damage and the flow around each building as
# pages of the report. Captions: workflow/report/*.rst; `snakemake --report report.html` after a run.

FLOW_KEYS = ("n_snapshots", "snapshot_times", "speed_max", "closeup", "panel_size", "max_points")

SPH_FRAMES = os.path.join(TSUNAMI, "{case}", "sph", "frames")   # rule run_sph's frames folder


rule plot_flow:
    """Figs. 3.6 (overview) and 3.7 (close-up): the flow coloured by speed, intact beside damaged,
    at the same frame times."""
    input:
        frames_intact=SPH_FRAMES.format(case="intact"),
        frames_damaged=SPH_FRAMES.format(case="damaged"),
        elevation=os.path.join(CCD, "elevation.nc"),
        buildings_intact=os.path.join(CCD, "buildings_intact.shp"),
        buildings_damaged=os.path.join(CCD, "buildings_damaged.shp"),
    output:
        overview=report(os.path.join(FIGURES, "flow_overview.png"), caption="../report/flow_overview.rst",
                        category="3.2 Tsunami", subcategory="Figs. 3.6, 3.7: flow snapshots"),
        closeup=report(os.path.join(FIGURES, "flow_closeup.png"), caption="../report/flow_closeup.rst",
                       category="3.2 Tsunami", subcategory="Figs. 3.6, 3.7: flow snapshots"),
    log:
        os.path.join(LOGS, "plot_flow.log"),
    benchmark:
        os.path.join(BENCH, "plot_flow.tsv")
    params:
        figures={k: config["figures"][k] for k in FLOW_KEYS},
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_flow.py"


rule animate_flow:
    """An animated GIF of one case's flow (and a page showing it in the report)."""
    input:
        frames=SPH_FRAMES,
        elevation=os.path.join(CCD, "elevation.nc"),
        buildings=os.path.join(CCD, "buildings_{case}.shp"),
    output:
        gif=os.path.join(FIGURES, "flow_{case}.gif"),
        html=report(os.path.join(FIGURES, "flow_{case}.html"), caption="../report/flow_animation.rst",
                    category="3.2 Tsunami", subcategory="Animations",
                    labels={"case": "{case}", "figure": "animation"}),
    log:
        os.path.join(LOGS, "animate_flow_{case}.log"),
    benchmark:
        os.path.join(BENCH, "animate_flow_{case}.tsv")
    params:
        animation=config["figures"]["animation"],
        speed_max=config["figures"]["speed_max"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/animate_flow.py"


rule plot_inundation_maps:
    """Maximum depth, maximum speed and arrival time of both cases on the CCD grid."""
    input:
        intact=os.path.join(CCD, "inundation_intact.nc"),
        damaged=os.path.join(CCD, "inundation_damaged.nc"),
        buildings_intact=os.path.join(CCD, "buildings_intact.shp"),
        buildings_damaged=os.path.join(CCD, "buildings_damaged.shp"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        report(os.path.join(FIGURES, "inundation_maps.png"), caption="../report/inundation_maps.rst",
               category="3.2 Tsunami", subcategory="Inundation (results back into CCD)"),
    log:
        os.path.join(LOGS, "plot_inundation_maps.log"),
    benchmark:
        os.path.join(BENCH, "plot_inundation_maps.tsv")
    params:
        what="maps",
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_inundation.py"


rule plot_inundation_difference:
    """Damaged minus intact: the effect of the earthquake damage on the inundation."""
    input:
        difference=os.path.join(CCD, "inundation_difference.nc"),
        buildings_intact=os.path.join(CCD, "buildings_intact.shp"),
        buildings_damaged=os.path.join(CCD, "buildings_damaged.shp"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        report(os.path.join(FIGURES, "inundation_difference.png"),
               caption="../report/inundation_difference.rst",
               category="3.2 Tsunami", subcategory="Inundation (results back into CCD)"),
    log:
        os.path.join(LOGS, "plot_inundation_difference.log"),
    benchmark:
        os.path.join(BENCH, "plot_inundation_difference.tsv")
    params:
        what="difference",
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_inundation.py"


rule plot_gauges:
    """Depth and speed time series at the config's gauges, both cases."""
    input:
        intact=os.path.join(CCD, "gauges_intact.csv"),
        damaged=os.path.join(CCD, "gauges_damaged.csv"),
    output:
        report(os.path.join(FIGURES, "gauges.png"), caption="../report/gauges.rst",
               category="3.2 Tsunami", subcategory="Gauges"),
    log:
        os.path.join(LOGS, "plot_gauges.log"),
    benchmark:
        os.path.join(BENCH, "plot_gauges.tsv")
    params:
        what="gauges",
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_inundation.py"


rule table_particles:
    """Table 3.1 (settings and particle counts of both cases) as a page of the report."""
    input:
        intact=os.path.join(TSUNAMI, "intact", "particle_counts.csv"),
        damaged=os.path.join(TSUNAMI, "damaged", "particle_counts.csv"),
    output:
        report(os.path.join(FIGURES, "table_3_1.html"), caption="../report/table_3_1.rst",
               category="3.2 Tsunami", subcategory="Table 3.1: settings and particles",
               labels={"case": "intact and damaged"}),
    log:
        os.path.join(LOGS, "table_particles.log"),
    benchmark:
        os.path.join(BENCH, "table_particles.tsv")
    params:
        what="particles",
        tsunami=config["tsunami"],
        sph=config["sph"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_report_tables.py"


rule table_building_flow:
    """The flow around each building (scripts/map_inundation.py) as a page of the report."""
    input:
        os.path.join(CCD, "inundation_buildings_{case}.csv"),
    output:
        report(os.path.join(FIGURES, "building_flow_{case}.html"), caption="../report/building_flow.rst",
               category="3.2 Tsunami", subcategory="Flow around each building",
               labels={"case": "{case}", "figure": "building table"}),
    log:
        os.path.join(LOGS, "table_building_flow_{case}.log"),
    benchmark:
        os.path.join(BENCH, "table_building_flow_{case}.tsv")
    params:
        what="csv",
        title=lambda wc: f"Maximum flow depth and speed around each building ({wc.case} case)",
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_report_tables.py"


rule table_building_damage:
    """The seismic stage's per-building damage summary (scripts/apply_damage.py) as a report page."""
    input:
        os.path.join(SEISMIC, "damage_summary.csv"),
    output:
        report(os.path.join(FIGURES, "building_damage.html"), caption="../report/building_damage.rst",
               category="3.1 Seismic response", subcategory="Building damage table"),
    log:
        os.path.join(LOGS, "table_building_damage.log"),
    benchmark:
        os.path.join(BENCH, "table_building_damage.tsv")
    params:
        what="csv",
        title="Seismic damage of each building (drift angles, collapse, heights and areas before and after)",
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_report_tables.py"


rule plot_building_loads:
    """Maps of the maximum horizontal force and wall pressure on each building, and the SPH force
    against the design-code drag estimate, both cases."""
    input:
        intact=os.path.join(CCD, "building_loads_intact.shp"),
        damaged=os.path.join(CCD, "building_loads_damaged.shp"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        report(os.path.join(FIGURES, "building_loads.png"), caption="../report/building_loads.rst",
               category="3.2 Tsunami", subcategory="Loads on buildings"),
    log:
        os.path.join(LOGS, "plot_building_loads.log"),
    benchmark:
        os.path.join(BENCH, "plot_building_loads.tsv")
    conda:
        CONDA_ENV
    script:
        "../../scripts/plot_building_loads.py"


rule table_building_loads:
    """The load on each building (scripts/building_loads.py) as a page of the report."""
    input:
        os.path.join(CCD, "building_loads_{case}.csv"),
    output:
        report(os.path.join(FIGURES, "building_loads_{case}.html"),
               caption="../report/building_loads_table.rst",
               category="3.2 Tsunami", subcategory="Loads on buildings",
               labels={"case": "{case}", "figure": "load table"}),
    log:
        os.path.join(LOGS, "table_building_loads_{case}.log"),
    benchmark:
        os.path.join(BENCH, "table_building_loads_{case}.tsv")
    params:
        what="csv",
        title=lambda wc: f"Tsunami load on each building ({wc.case} case): SPH and design estimate",
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_report_tables.py"


rule table_layers:
    """The catalogue of every CCD layer of the run (file, kind, variables with units) for the report."""
    input:
        os.path.join(CCD, "elevation.nc"),
        expand(os.path.join(CCD, "buildings_{case}.{ext}"), case=CASES, ext=("shp", "nc")),
        rules.products.input,
    output:
        report(os.path.join(FIGURES, "ccd_layers.html"), caption="../report/ccd_layers.rst",
               category="4. CCD layers", subcategory="Catalogue"),
    log:
        os.path.join(LOGS, "table_layers.log"),
    benchmark:
        os.path.join(BENCH, "table_layers.tsv")
    conda:
        CONDA_ENV
    script:
        "../../scripts/list_layers.py"


rule figures:
    """Every figure and report table of the tsunami stage (both cases: setup, flow, products)."""
    input:
        rules.table_layers.output,
        rules.plot_flow.output,
        rules.plot_inundation_maps.output,
        rules.plot_inundation_difference.output,
        rules.plot_gauges.output,
        rules.table_particles.output,
        rules.table_building_damage.output,
        expand(os.path.join(FIGURES, "flow_{case}.{ext}"), case=CASES, ext=("gif", "html")),
        expand(os.path.join(FIGURES, "building_flow_{case}.html"), case=CASES),
        rules.plot_building_loads.output,
        expand(os.path.join(FIGURES, "building_loads_{case}.html"), case=CASES),
        expand(os.path.join(FIGURES, "{fig}_{case}.png"), fig=("tsunami_domain", "particle_model"),
               case=CASES),
