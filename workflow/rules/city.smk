# City stage: GIS data -> CCD. Arrow (i): footprints -> SHAPE; arrow (ii): DEM -> GRID.


rule build_buildings:
    """Arrow (i): read building footprints (any registered format), reproject, clip, clean and
    estimate missing heights; write the intact CCD building layer."""
    input:
        source_files(config["buildings"]["sources"]),
    output:
        multiext(os.path.join(CCD, "buildings_intact"), *SHAPE_EXT),
    log:
        os.path.join(LOGS, "build_buildings.log"),
    benchmark:
        os.path.join(BENCH, "build_buildings.tsv")
    params:
        buildings=config["buildings"],
        crs=config["crs"],
        domain=config["domain"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_buildings.py"


rule build_elevation:
    """Arrow (ii): read DEM tiles, mosaic, reproject and interpolate bilinearly onto the CCD grid."""
    input:
        source_files(config["dem"]["sources"]),
    output:
        os.path.join(CCD, "elevation.nc"),
    log:
        os.path.join(LOGS, "build_elevation.log"),
    benchmark:
        os.path.join(BENCH, "build_elevation.tsv")
    params:
        dem=config["dem"],
        crs=config["crs"],
        domain=config["domain"],
    conda:
        CONDA_ENV
    script:
        "../../scripts/build_elevation.py"


rule render_city:
    """Fig. 3.1: terrain with the extruded buildings, rendered off screen."""
    input:
        buildings=os.path.join(CCD, "buildings_intact.shp"),
        elevation=os.path.join(CCD, "elevation.nc"),
    output:
        report(os.path.join(FIGURES, "city_model.png"), caption="../report/city_model.rst",
               category="2.2 City model", subcategory="Fig. 3.1: city model"),
    log:
        os.path.join(LOGS, "render_city.log"),
    benchmark:
        os.path.join(BENCH, "render_city.tsv")
    params:
        vertical_exaggeration=1.0,
    conda:
        CONDA_ENV
    script:
        "../../scripts/render_city.py"


rule city:
    """All CCD layers of the city stage and its figure."""
    input:
        os.path.join(CCD, "buildings_intact.shp"),
        os.path.join(CCD, "elevation.nc"),
        os.path.join(FIGURES, "city_model.png"),
