# Merewether hit by a wave given as a time series at its northern edge (issue 16): the tsunami enters
# through an inflow boundary of the SPH model (solvers/sph/open_boundaries.py) driven by
# data/merewether/inflow_north.csv (the study's 12 m, 5 m/s wave as a level and velocity at the edge;
# the file says where its numbers come from) and leaves through an outflow at the southern edge.
# Use with the default config:
#   snakemake --cores all --configfile config/config.yaml config/scenarios/merewether_inflow.yaml
scenario: merewether_inflow
tsunami:
  input: inflow
  inflow:
    side: north
    forcing: {type: timeseries, file: data/merewether/inflow_north.csv}
    outflow_sides: [south]
  side_walls: [west, east]
sph:
  end_time: 10.0
  frame_interval: 0.5
