# Validation of the SPH solver (workflow/rules/validation.smk; scripts/validate_*.py).
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
properties:
  validation:
    type: object
    additionalProperties: false
    default: {}
    description: "SPH validation cases (targets validate_hydrostatic, validate_dambreak, validate_spheric2, validation); outputs in <results_dir>/validation/"
    properties:
      threads:
        type: integer
        minimum: 1
        default: 2
        description: "numba threads of each validation run"
      hydrostatic:
        type: object
        additionalProperties: false
        default: {}
        description: "2D still-water tank"
        properties:
          depth: {type: number, exclusiveMinimum: 0, default: 0.1, description: "water depth H (m)"}
          width: {type: number, exclusiveMinimum: 0, default: 0.2, description: "tank width (m)"}
          resolution: {type: integer, minimum: 4, default: 20, description: "H / dx (particle layers)"}
          end_time: {type: number, exclusiveMinimum: 0, default: 8.0, description: "simulated time (s); the square lattice rearranges during the first ~3 s"}
      dambreak:
        type: object
        additionalProperties: false
        default: {}
        description: "2D dam break, column L wide and 2L high (Martin & Moyce 1952, Koshizuka & Oka 1996)"
        properties:
          column_width: {type: number, exclusiveMinimum: 0, default: 0.1, description: "L (m)"}
          resolution: {type: integer, minimum: 4, default: 40, description: "L / dx (the pytest case: 20)"}
      spheric2:
        type: object
        additionalProperties: false
        default: {}
        description: "SPHERIC Test 2, 3D dam break on a box (Kleefsman et al. 2005)"
        properties:
          dx: {type: array, items: {type: number, exclusiveMinimum: 0}, default: [0.05, 0.025], description: "particle spacings (m), one validation run set each; 0.05: about 22,000 particles, ~10 min per variant on 2 cores; 0.025: about 100,000, ~40 min per variant"}
          hdx: {type: number, exclusiveMinimum: 0, default: 1.3, description: "h / dx"}
          end_time: {type: number, exclusiveMinimum: 0, default: 2.0, description: "simulated time (s); RMS errors over the first 2 s"}
      dambreak_wall:
        type: object
        additionalProperties: false
        default: {}
        description: "2D dam breaks against a wall with measured wall pressures (Lobovsky et al. 2014, Buchner 2002; scripts/validate_dambreak_wall.py)"
        properties:
          resolution: {type: integer, minimum: 10, default: 40, description: "H / dx (40: about 4,600 particles, ~5 min per variant on 1 core)"}
      solitary:
        type: object
        additionalProperties: false
        default: {}
        description: "a solitary wave from the inflow boundary along a 2D flume: crest speed vs sqrt(g (d + H)), height after 20 depths (scripts/validate_solitary.py)"
        properties:
          depth: {type: number, exclusiveMinimum: 0, default: 0.25, description: "still-water depth d (m)"}
          height: {type: number, exclusiveMinimum: 0, maximum: 0.6, default: 0.2, description: "wave height H / d"}
          resolution: {type: integer, minimum: 5, default: 10, description: "d / dx (10: about 3,500 particles, ~2 min per variant on 1 core; 20: about 15,000)"}
      runup:
        type: object
        additionalProperties: false
        default: {}
        description: "run-up of non-breaking solitary waves on a 1:19.85 beach against Synolakis' (1987) run-up law (scripts/validate_runup.py)"
        properties:
          depth: {type: number, exclusiveMinimum: 0, default: 0.2, description: "still-water depth d (m)"}
          heights: {type: array, items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.0296}, minItems: 1, default: [0.01, 0.0185, 0.028], description: "wave heights H / d, below the breaking limit 0.818 cot(beta)^(-10/9) = 0.0296"}
          resolution: {type: integer, minimum: 10, default: 20, description: "d / dx (20: about 6,800 particles, ~10 min per height and variant on 1 core)"}
          variants: {type: array, items: {type: string}, minItems: 1, default: ["default", "default-adami", "default-dbc"], description: "solver variants (scripts/_validation.py VARIANTS)"}
      seaside:
        type: object
        additionalProperties: false
        default: {}
        description: "the Seaside OSU benchmark nested: the ANUGA far field drives the inflow of a 3D SPH strip of the town around gauges B1-B9 (Park et al. 2013; scripts/validate_seaside.py)"
        properties:
          dx: {type: number, exclusiveMinimum: 0, default: 0.05, description: "SPH spacing (m); 0.05: about 65,000 boundary particles and up to ~40,000 fluid, ~30-40 min on 2 cores"}
          y_range: {type: array, items: {type: number}, minItems: 2, maxItems: 2, default: [-1.6, 0.6], description: "the SPH strip's extent across the basin (m, basin coordinates)"}
          end_time: {type: number, exclusiveMinimum: 0, default: 32.0, description: "basin time (s) the SPH run ends at: the first wave at B1-B9"}
          variant: {type: string, default: "default", description: "solver variant (scripts/_validation.py VARIANTS)"}
      force_convergence:
        type: object
        additionalProperties: false
        default: {}
        description: "convergence of the force on the SPHERIC Test 2 box (scripts/validate_force_convergence.py)"
        properties:
          dx: {type: array, items: {type: number, exclusiveMinimum: 0}, minItems: 3, default: [0.05, 0.035, 0.025], description: "particle spacings (m), coarse to fine"}
