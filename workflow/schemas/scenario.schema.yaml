# Top-level scenario settings shared by every stage.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
required: [scenario, crs, domain]
properties:
  scenario:
    type: string
    pattern: "^[A-Za-z0-9_-]+$"
    description: "name of the scenario; outputs go to results/<scenario>/"
  crs:
    type: string
    description: "projected CRS of all CCD layers, in metres (e.g. EPSG:32756 for UTM 56S, EPSG:6678 for JGD2011 zone X)"
  domain:
    type: object
    additionalProperties: false
    required: [xmin, ymin, xmax, ymax]
    description: "analysis domain in the scenario CRS (m)"
    properties:
      xmin: {type: number, description: "west edge (m)"}
      ymin: {type: number, description: "south edge (m)"}
      xmax: {type: number, description: "east edge (m)"}
      ymax: {type: number, description: "north edge (m)"}
  results_dir:
    type: string
    default: "results"
    description: "folder under which results/<scenario>/ is written"
  mpi:
    type: object
    additionalProperties: false
    default: {}
    description: "how solvers are launched"
    properties:
      launcher: {type: string, default: "mpiexec", description: "MPI launcher command (mpiexec, srun)"}
      sph_tasks: {type: integer, minimum: 1, default: 1, description: "MPI ranks of the SPH solver"}
      ocm_tasks: {type: integer, minimum: 1, default: 1, description: "MPI ranks of the OCM solver"}
