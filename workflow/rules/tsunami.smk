# Tsunami stage, CCD -> SPH input. Arrow (v): building SHAPE -> GRID (scanline fill); arrow (vi):
# GRID -> particles on the lattice vertices. Each runs once per case: `intact` (the city as built)
# and `damaged` (after the seismic stage's arrow iv writes buildings_damaged.shp).

TSUNAMI = os.path.join(RESULTS, "tsunami")


rule far_field:
    """The far field (tsunami.inflow.forcing {type: far_field}): ANUGA over the CCD elevation
    extended beyond the inflow side, driven by an offshore wave; the level and velocity along the
    side as a CF timeSeries for the SPH inflow (arrow CCD GRID -> far field -> boundary series)."""
    input:
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        series=FAR_FIELD_SERIES,
        figure=report(os.path.join(FIGURES, "far_field_series.png"), caption="../report/far_field.rst",
                      category="3.2 Tsunami", subcategory="Far field"),
        sww=os.path.join(TSUNAMI, "far_field", "far_field.sww"),
    log:
        os.path.join(LOGS, "far_field.log"),
    benchmark:
        os.path.join(BENCH, "far_field.tsv")
    params:
        cfg=config["tsunami"]["far_field"],
        side=config["tsunami"]["inflow"]["side"],
        crs=config["crs"],
        time_origin=config["products"]["time_origin"],
        sph_end_time=config["sph"]["end_time"],
    threads: 2
    conda:
        CONDA_ENV
    script:
        "../../scripts/far_field.py"


rule rasterise_buildings:
    """Arrow (v): scanline polygon fill of the footprints onto the elevation grid (cell centre
    inside, even-odd); GRID layers building_id, building_height and surface."""
    input:
        buildings=os.path.join(CCD, "buildings_{case}.shp"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        os.path.join(CCD, "buildings_{case}.nc"),
    log:
        os.path.join(LOGS, "rasterise_buildings_{case}.log"),
    benchmark:
        os.path.join(BENCH, "rasterise_buildings_{case}.tsv")
    params:
        small_footprints=config["tsunami"]["small_footprints"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/rasterise_buildings.py"


rule build_particles:
    """Arrow (vi): boundary particles (ground, walls, roofs; dynamic boundary, ceil(2h/dx) layers)
    and the fluid particles of the input tsunami block; Table 3.1 as CSV; the open-boundary
    specification of tsunami.input: inflow (empty zone lists for a block)."""
    input:
        buildings=os.path.join(CCD, "buildings_{case}.nc"),
        elevation=os.path.join(CCD, "elevation.nc"),
        forcing=inflow_forcing_file,
    output:
        particles=os.path.join(TSUNAMI, "{case}", "particles.nc"),
        open_boundaries=os.path.join(TSUNAMI, "{case}", "open_boundaries.json"),
        counts=report(os.path.join(TSUNAMI, "{case}", "particle_counts.csv"),
                      caption="../report/particle_counts.rst", category="3.2 Tsunami",
                      subcategory="Table 3.1: settings and particles", labels={"case": "{case}"}),
    log:
        os.path.join(LOGS, "build_particles_{case}.log"),
    benchmark:
        os.path.join(BENCH, "build_particles_{case}.tsv")
    params:
        tsunami=particle_settings(),
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_particles.py"


rule render_tsunami_setup:
    """Fig. 3.5 (the analysis domain with the input tsunami in blue) and the particle model."""
    input:
        elevation=os.path.join(CCD, "elevation.nc"),
        buildings=os.path.join(CCD, "buildings_{case}.nc"),
        particles=os.path.join(TSUNAMI, "{case}", "particles.nc"),
    output:
        domain=report(os.path.join(FIGURES, "tsunami_domain_{case}.png"),
                      caption="../report/tsunami_domain.rst", category="3.2 Tsunami",
                      subcategory="Fig. 3.5: analysis domain", labels={"case": "{case}"}),
        particles=report(os.path.join(FIGURES, "particle_model_{case}.png"),
                         caption="../report/particle_model.rst", category="3.2 Tsunami",
                         subcategory="Particle model", labels={"case": "{case}"}),
    log:
        os.path.join(LOGS, "render_tsunami_setup_{case}.log"),
    benchmark:
        os.path.join(BENCH, "render_tsunami_setup_{case}.tsv")
    params:
        max_points=400_000,
    conda:
        CONDA_ENV
    script:
        "../../scripts/render_tsunami_setup.py"


rule tsunami_setup:
    """The SPH input of every case with its particle counts and pictures."""
    input:
        expand(os.path.join(TSUNAMI, "{case}", "particles.nc"), case=CASES),
        expand(os.path.join(TSUNAMI, "{case}", "particle_counts.csv"), case=CASES),
        expand(os.path.join(FIGURES, "tsunami_domain_{case}.png"), case=CASES),
        expand(os.path.join(FIGURES, "particle_model_{case}.png"), case=CASES),
