# Tiny scenario for CI and the workflow tests: the north-east corner of Merewether (about 16 houses
# on 108 m x 120 m), 2 m particles, 1 s of tsunami, the strongest 5 s of ground motion. Complete on
# its own, so it works whether Snakemake merges it over config/config.yaml or uses it alone.
scenario: tiny
crs: "EPSG:32756"
domain: {xmin: 382460.0, ymin: 6354560.0, xmax: 382568.0, ymax: 6354680.0}

buildings:
  sources:
    - {path: "data/merewether/houses", format: merewether_csv, crs: "EPSG:32756"}
  min_area: 4.0
  height_model: {storeys_coef: 1.0, storeys_exponent: 0.0, storey_height: 3.0, roof_height: 1.5}

dem:
  sources:
    - {path: "data/merewether/topography1.zip", format: esri_ascii, crs: "EPSG:32756"}
  resolution: 1.0

# The 5 s of strongest shaking (window_start: arias, the default), cut before scaling to the default
# scenario's 14 m/s^2: 4 of the 18 houses collapse (member-level model; 7 with the storey chain), so
# the damaged case differs from the intact one.
ground_motion:
  scale_to_pga: 14.0
  duration: 5.0

tsunami:
  particle_spacing: 2.0
  input_region: {box: {xmin: 382460.0, ymin: 6354640.0, xmax: 382568.0, ymax: 6354680.0}}
  water: {level: 30.0}
  initial_velocity: [0.0, -5.0, 0.0]
  side_walls: [north, west, east]

sph:
  end_time: 1.0
  frame_interval: 0.25
  threads: 1

# Both solvers on 2 MPI ranks of 1 thread each, so the CI run of the whole DAG goes through the k-d
# tree decomposition (SPH) and the building distribution (OCM) under mpiexec, as on a cluster.
mpi: {sph_tasks: 2, ocm_tasks: 2}

products:
  gauges:
    - {name: street, x: 382500.0, y: 6354600.0}
    - {name: south, x: 382500.0, y: 6354565.0}
seismic: {solver: {threads: 1}}
