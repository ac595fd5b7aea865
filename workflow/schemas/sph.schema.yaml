# The SPH run of each case (solvers/sph; the study's Sec. 2.1 and Table 3.1).
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
properties:
  sph:
    type: object
    additionalProperties: false
    default: {}
    description: "settings of the SPH tsunami solver (python -m solvers.sph run)"
    properties:
      end_time: {type: number, exclusiveMinimum: 0, default: 20.0, description: "simulated time (s); the study: 50 s"}
      dt: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "fixed time step (s), checked against the CFL, viscous and force conditions; null: adaptive (the study: 0.001 s fixed)"}
      cfl: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.25, description: "CFL number of the adaptive step / the fixed-step check"}
      frame_interval: {type: number, exclusiveMinimum: 0, default: 1.0, description: "simulated seconds between output frames"}
      xsph_eps: {type: number, minimum: 0, maximum: 1, default: 0.0, description: "XSPH coefficient epsilon (Monaghan 1989); 0 (off) is the solver's validated default, the study used 0.5 (solvers/sph/params.py says why)"}
      nu: {type: number, minimum: 0, default: 1.0e-6, description: "kinematic viscosity (m^2/s) of the Lo & Shao (2002) term; Table 3.1"}
      alpha: {type: number, minimum: 0, default: 0.02, description: "Monaghan artificial viscosity (beyond the study; the solver's validated default); 0 = off, as in the study"}
      wall_viscosity: {type: number, minimum: 0, default: 1.0, description: "factor on alpha for fluid-wall pairs (DualSPHysics' ViscoBoundFactor); 0 removes the numerical wall friction of the artificial viscosity (solvers/sph/params.py gives the validation figures of both)"}
      wall_viscosity_direction: {enum: [pair, normal], default: pair, description: "the fluid-wall artificial viscosity along each pair's line (pair: DualSPHysics' way, a numerical friction along walls) or on the wall-normal velocity only (normal: damps impacts, lets the fluid slide; solvers/sph/physics.py monaghan_wall_normal_pi)"}
      wall_friction: {type: number, minimum: 0, maximum: 0.1, default: 0.0, description: "C_f of a quadratic bed-shear law tau = rho C_f |u| u on the fluid at every wall (the drag law of shallow-water tsunami models; Manning's n gives C_f = g n^2 / d^(1/3) at depth d: n = 0.012 at d = 0.1 m is 0.003); 0 = off. With wall_viscosity_direction normal it is the only friction along walls (solvers/sph/physics.py wall_friction_pair)"}
      riemann_limiter: {type: number, minimum: 0, default: 0.0, description: "the dissipation of a linearised Riemann solver with the low-dissipation limiter of Zhang, Hu & Adams (2017) on every pair (3 in the paper); 0 = off (solvers/sph/physics.py riemann_pi)"}
      shifting: {type: number, minimum: 0, maximum: 10, default: 0.0, description: "particle shifting coefficient A (the Fickian shift of Skillen et al. 2013 as DualSPHysics has it: each fluid particle moved by -A h |v| dt grad C, none at a free surface; 2 is DualSPHysics' ShiftCoef -2); 0 = off (solvers/sph/physics.py shifting_velocity)"}
      shifting_tfs: {type: [number, "null"], minimum: 0, maximum: 3, default: null, description: "div r below which a particle is not shifted (a free surface); null: 1.5 in 2D, 2.75 in 3D (DualSPHysics' ShiftTFS)"}
      density_diffusion: {enum: [none, molteni, fourtakas], default: fourtakas, description: "delta-SPH density diffusion (beyond the study: Fourtakas et al. 2019, the solver's validated default); none = the study's scheme"}
      delta: {type: number, minimum: 0, default: 0.1, description: "density diffusion coefficient"}
      boundary: {enum: [dbc, mdbc, adami], default: mdbc, description: "wall treatment: dbc (dynamic boundary particles, Crespo et al. 2007, the study's), mdbc (modified DBC, English et al. 2022: boundary densities extrapolated from ghost points mirrored into the fluid) or adami (Adami, Hu & Adams 2012: boundary pressure from the fluid around each boundary particle plus the hydrostatic head); solvers/sph/boundaries.py"}
      backend: {enum: [cpu, cuda], default: cpu, description: "where the SPH kernels run: cpu (numba on the host's cores, threads per MPI rank) or cuda (numba-cuda, one GPU per MPI rank: pip install -e '.[gpu]'); solvers/sph/backends"}
      precision: {enum: [double, single], default: double, description: "floating-point type of the particle state: double, or single (cuda only: half the memory and memory traffic)"}
      mdbc_extrapolation: {enum: [gradient, hydrostatic], default: gradient, description: "mdbc: from the ghost point to the boundary particle with the interpolated density gradient (English et al. 2022) or with the hydrostatic gradient (pressure cloning, DualSPHysics mDBC2)"}
      interpolation: {enum: [linear, shepard], default: linear, description: "interpolation of the fluid at probes, gauges and building faces: first-order corrected (linear) or Shepard (solvers/sph/interpolation.py)"}
      loads_interval: {type: [number, "null"], exclusiveMinimum: 0, default: 0.05, description: "simulated seconds between samples of the loads on buildings (loads.csv); null: every 10 steps"}
      checkpoint_minutes: {type: number, exclusiveMinimum: 0, default: 10.0, description: "wall-clock minutes between checkpoints (for --restart)"}
      threads: {type: integer, minimum: 1, default: 2, description: "numba threads per MPI rank"}
