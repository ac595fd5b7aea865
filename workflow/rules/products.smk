# Products: the SPH results of each case back into the CCD (issue 6, item 3). Method and conventions:
# the docstrings of scripts/map_inundation.py, scripts/extract_gauges.py, scripts/compare_cases.py.



rule map_inundation:
    """SPH frames -> CCD GRID max_depth (m), max_speed (m s-1), arrival_time (s; NaN never wet) of one
    case, and the maximum flow depth and speed in a ring around each building (CSV keyed by bid)."""
    input:
        frames=os.path.join(RESULTS, "tsunami", "{case}", "sph", "frames"),
        particles=os.path.join(RESULTS, "tsunami", "{case}", "particles.nc"),
        elevation=os.path.join(CCD, "elevation.nc"),
        building_grid=os.path.join(CCD, "buildings_{case}.nc"),
        buildings=os.path.join(CCD, "buildings_{case}.shp"),
    output:
        grid=os.path.join(CCD, "inundation_{case}.nc"),
        buildings=os.path.join(CCD, "inundation_buildings_{case}.csv"),
    log:
        os.path.join(LOGS, "map_inundation_{case}.log"),
    benchmark:
        os.path.join(BENCH, "map_inundation_{case}.tsv")
    params:
        wet_threshold=config["products"]["wet_threshold"],
        bin_size=config["products"]["bin_size"],
        contiguity_gap=config["products"]["contiguity_gap"],
        arrival_interpolation=config["products"]["arrival_interpolation"],
        building_ring_width=config["products"]["building_ring_width"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/map_inundation.py"


rule extract_gauges:
    """Depth and speed time series at the config's gauge points (CSV and netCDF) of one case."""
    input:
        frames=os.path.join(RESULTS, "tsunami", "{case}", "sph", "frames"),
        particles=os.path.join(RESULTS, "tsunami", "{case}", "particles.nc"),
        elevation=os.path.join(CCD, "elevation.nc"),
        building_grid=os.path.join(CCD, "buildings_{case}.nc"),
    output:
        csv=os.path.join(CCD, "gauges_{case}.csv"),
        nc=os.path.join(CCD, "gauges_{case}.nc"),
    log:
        os.path.join(LOGS, "extract_gauges_{case}.log"),
    benchmark:
        os.path.join(BENCH, "extract_gauges_{case}.tsv")
    params:
        gauges=config["products"]["gauges"],
        time_origin=config["products"]["time_origin"],
        wet_threshold=config["products"]["wet_threshold"],
        bin_size=config["products"]["bin_size"],
        contiguity_gap=config["products"]["contiguity_gap"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/extract_gauges.py"


rule compare_cases:
    """Difference layers damaged minus intact of max_depth, max_speed and arrival_time."""
    input:
        intact=os.path.join(CCD, "inundation_intact.nc"),
        damaged=os.path.join(CCD, "inundation_damaged.nc"),
    output:
        os.path.join(CCD, "inundation_difference.nc"),
    log:
        os.path.join(LOGS, "compare_cases.log"),
    benchmark:
        os.path.join(BENCH, "compare_cases.tsv")
    conda:
        CONDA_ENV
    script:
        "../../scripts/compare_cases.py"


rule building_loads:
    """The load of the water on every building (SPH wall pressures x face areas) as a CF timeSeries
    and a CCD SHAPE layer, beside the design-code drag estimate 0.5 rho Cd B (h u^2)max."""
    input:
        loads=os.path.join(RESULTS, "tsunami", "{case}", "sph", "loads.csv"),
        buildings=os.path.join(CCD, "buildings_{case}.shp"),
        flows=os.path.join(CCD, "inundation_buildings_{case}.csv"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        nc=os.path.join(RESULTS, "products", "building_loads_{case}.nc"),
        shape=multiext(os.path.join(CCD, "building_loads_{case}"), *SHAPE_EXT),
        table=os.path.join(CCD, "building_loads_{case}.csv"),
    log:
        os.path.join(LOGS, "building_loads_{case}.log"),
    benchmark:
        os.path.join(BENCH, "building_loads_{case}.tsv")
    params:
        rho=config["tsunami"]["rho0"],
        drag_coefficient=config["products"]["drag_coefficient"],
        time_origin=config["products"]["time_origin"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/building_loads.py"


rule compare_building_loads:
    """Per building: the maximum horizontal force and the largest wall pressure, damaged minus intact."""
    input:
        intact=os.path.join(CCD, "building_loads_intact.shp"),
        damaged=os.path.join(CCD, "building_loads_damaged.shp"),
    output:
        os.path.join(CCD, "building_loads_difference.csv"),
    log:
        os.path.join(LOGS, "compare_building_loads.log"),
    benchmark:
        os.path.join(BENCH, "compare_building_loads.tsv")
    conda:
        CONDA_ENV
    script:
        "../../scripts/compare_building_loads.py"


rule export_geotiff:
    """The GRID layers (elevation, buildings and inundation of both cases, their difference) as
    north-up cloud-optimised GeoTIFFs for GIS users, one per variable."""
    input:
        os.path.join(CCD, "elevation.nc"),
        expand(os.path.join(CCD, "buildings_{case}.nc"), case=CASES),
        expand(os.path.join(CCD, "inundation_{case}.nc"), case=CASES),
        os.path.join(CCD, "inundation_difference.nc"),
    output:
        directory(os.path.join(RESULTS, "gis")),
    log:
        os.path.join(LOGS, "export_geotiff.log"),
    benchmark:
        os.path.join(BENCH, "export_geotiff.tsv")
    conda:
        CONDA_ENV
    script:
        "../../scripts/export_geotiff.py"


rule products:
    """Every CCD product of the SPH results: both cases' layers, building tables, gauges, difference."""
    input:
        expand(os.path.join(CCD, "inundation_{case}.nc"), case=CASES),
        expand(os.path.join(CCD, "inundation_buildings_{case}.csv"), case=CASES),
        expand(os.path.join(CCD, "gauges_{case}.{ext}"), case=CASES, ext=("csv", "nc")),
        os.path.join(CCD, "inundation_difference.nc"),
        expand(os.path.join(RESULTS, "products", "building_loads_{case}.nc"), case=CASES),
        expand(os.path.join(CCD, "building_loads_{case}.shp"), case=CASES),
        os.path.join(CCD, "building_loads_difference.csv"),
        rules.export_geotiff.output,
