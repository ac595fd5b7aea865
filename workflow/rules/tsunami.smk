# Tsunami stage, CCD -> SPH input. Arrow (v): building SHAPE -> GRID (scanline fill); arrow (vi):
# GRID -> particles on the lattice vertices. Each runs once per case: `intact` (the city as built)
# and `damaged` (after the seismic stage's arrow iv writes buildings_damaged.shp).

TSUNAMI = os.path.join(RESULTS, "tsunami")
INFLOW = config["tsunami"]["input"] == "inflow"


def inflow_forcing_file(wildcards):
    """The inflow's time series (tsunami.input: inflow with a timeseries forcing): an input of the
    particle model, so that a new wave reruns it and what follows."""
    f = config["tsunami"]["inflow"].get("forcing", {})
    return [f["file"]] if INFLOW and f.get("type") == "timeseries" and f.get("file") else []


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
        # every key but small_footprints (that one reaches the particles through the raster)
        tsunami={k: v for k, v in config["tsunami"].items() if k != "small_footprints"},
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
