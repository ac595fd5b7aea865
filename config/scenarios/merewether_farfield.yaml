# Merewether hit by a wave from a 2D far-field model (issue 16): rule far_field runs ANUGA over the CCD
# elevation extended 400 m north by a synthetic approach (the DEM has no sea: the bed falls from the
# northern edge's ground to 20 m below a sea level of 15 m), driven by an offshore solitary wave of
# 6 m, and writes the level and velocity along the northern edge; the SPH inflow takes them from
# there (tsunami.far_field in workflow/schemas/tsunami.schema.yaml). Use with the default config:
#   snakemake --cores all --configfile config/config.yaml config/scenarios/merewether_farfield.yaml
scenario: merewether_farfield
tsunami:
  input: inflow
  inflow:
    side: north
    forcing: {type: far_field}
    outflow_sides: [south]
  side_walls: [west, east]
  far_field: {cell_size: 10.0, extension: 400.0, sea_level: 15.0, offshore_depth: 20.0,
              wave: {amplitude: 6.0}, duration: 120.0}
sph:
  end_time: 10.0
  frame_interval: 0.5
