# Seismic stage: ground motion, arrow (iii) model generation, the SRA solver, arrow (iv) damage, plots.
# Each rule receives only its own section through params, so that e.g. changing the drift threshold
# reruns apply_damage and what follows, never build_ocm_models or run_sra.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
properties:
  ground_motion:
    type: object
    additionalProperties: false
    default: {}
    description: "input strong motion of the SRA: the two horizontal components (the study: K-NET MYG013, Sendai, 2011-03-11 14:46; see README for the download)"
    properties:
      east:
        type: object
        additionalProperties: false
        default: {}
        description: "component along the CRS x axis (K-NET .EW)"
        properties:
          path: {type: string, default: "data/ground_motion/knet/AOM0051801241951.EW", description: "record file (K-NET ASCII .NS/.EW/.UD, PEER .AT2 or two-column text)"}
          format: {enum: [auto, knet, at2, two_column], default: auto, description: "file format; auto: from the extension"}
          units: {enum: [auto, g, gal, m/s2], default: auto, description: "units of a two-column file; auto: from its header"}
      north:
        type: [object, "null"]
        additionalProperties: false
        default: {path: "data/ground_motion/knet/AOM0051801241951.NS"}
        description: "component along the CRS y axis (K-NET .NS); null: excite x only"
        properties:
          path: {type: string, description: "record file"}
          format: {enum: [auto, knet, at2, two_column], default: auto, description: "file format"}
          units: {enum: [auto, g, gal, m/s2], default: auto, description: "units of a two-column file"}
      scale_to_pga: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "scale both components by one factor so that the larger peak ground acceleration is this (m/s^2); null: as recorded"}
      baseline_order: {type: [integer, "null"], minimum: 0, maximum: 3, default: null, description: "polynomial baseline correction of the velocity, order 0-3; null: none (K-NET and PEER records are already processed)"}
      duration: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "run a window of this many seconds of the record, cut before scaling (s); null: all of it"}
      window_start:
        oneOf: [{type: number, minimum: 0}, {const: arias}]
        default: arias
        description: "start of the window: seconds from the record's first sample, or arias: the window of strongest shaking (largest Arias intensity of both components); a window starting inside the record is tapered in over min(1 s, 5 %)"
  seismic:
    type: object
    additionalProperties: false
    default: {}
    description: "OCM models, the SRA solver, the damage rule and the pictures"
    properties:
      model:
        type: object
        additionalProperties: false
        default: {}
        description: "arrow (iii): skeleton generation and Japanese seismic design (solvers/ocm/design.py states every formula)"
        properties:
          floor_weight: {type: number, default: 12000.0, description: "floor weight per m^2 of footprint at every floor incl. the roof (slab, finishes, members, seismic live load); 12 kN/m^2 is usual for RC (N/m^2)"}
          span: {type: number, default: 6.0, description: "target column spacing; spans = round(side / span), at least 1 (m)"}
          concrete_strength: {type: number, default: 24000000.0, description: "concrete design strength F_c (Pa)"}
          concrete_unit_weight: {type: number, default: 24000.0, description: "unit weight of concrete in the AIJ Young's modulus formula (N/m^3)"}
          steel_yield: {type: number, default: 345000000.0, description: "nominal yield strength of the main bars (SD345) (Pa)"}
          stirrup_yield: {type: number, default: 295000000.0, description: "nominal yield strength of hoops and stirrups (SD295) (Pa)"}
          steel_strength_factor: {type: number, default: 1.1, description: "expected / nominal yield strength used in ultimate strengths (BCJ: 1.1) (1)"}
          steel_modulus: {type: number, default: 205000000000.0, description: "Young's modulus of the bars (Pa)"}
          poisson: {type: number, default: 0.2, description: "Poisson's ratio of concrete (shear modulus) (1)"}
          C0: {type: number, default: 0.2, description: "standard base shear coefficient of the primary design (1)"}
          Z: {type: number, default: 1.0, description: "seismic zone factor (1)"}
          Tc: {type: number, default: 0.6, description: "soil corner period of R_t: 0.4 / 0.6 / 0.8 for soil class I / II / III (s)"}
          drift_limit: {type: number, default: 0.005, description: "storey drift angle limit under the design forces (1/200) (rad)"}
          column_min: {type: number, default: 0.55, description: "smallest column side (m)"}
          beam_depth_min: {type: number, default: 0.55, description: "smallest beam depth (m)"}
          beam_width_min: {type: number, default: 0.35, description: "smallest beam width (m)"}
          beam_depth_span: {type: number, default: 0.11, description: "beam depth / longest span at the start of the sizing (1)"}
          size_step: {type: number, default: 0.05, description: "increment of column and beam sizes when a check fails (m)"}
          max_size: {type: number, default: 2.0, description: "largest column side before the design is declared impossible (error) (m)"}
          axial_ratio_max: {type: number, default: 0.3333333333333333, description: "largest long-term axial stress ratio N / (b D F_c) of a column (1)"}
          cover: {type: number, default: 0.06, description: "distance from the concrete face to the centroid of the tension bars (m)"}
          slab_factor_interior: {type: number, default: 2.0, description: "beam stiffness factor for the slab on both sides (1)"}
          slab_factor_edge: {type: number, default: 1.5, description: "beam stiffness factor for the slab on one side (1)"}
          pt_min_beam: {type: number, default: 0.004, description: "minimum tension steel ratio of beams (AIJ 0.4 %) (1)"}
          pg_min_column: {type: number, default: 0.008, description: "minimum total steel ratio of columns (AIJ 0.8 %) (1)"}
          pt_max: {type: number, default: 0.025, description: "largest tension steel ratio before the section grows (1)"}
          pw_min: {type: number, default: 0.002, description: "minimum shear reinforcement ratio (AIJ 0.2 %) (1)"}
          pw_max: {type: number, default: 0.012, description: "largest shear reinforcement ratio before the section grows (1.2 %) (1)"}
          shear_margin: {type: number, default: 1.1, description: "ultimate shear strength / shear at flexural yielding required (ductile members) (1)"}
          shear_design_factor: {type: number, default: 1.5, description: "n in Q_D = Q_L + n Q_E of the allowable-stress shear check (1)"}
          arakawa_coefficient: {type: number, default: 0.068, description: "first coefficient of Arakawa's shear formula (0.068 mean, 0.053 lower bound) (1)"}
          kappa: {type: number, default: 1.2, description: "shear shape factor of rectangular sections for the shear stiffness (1)"}
          post_yield_ratio: {type: number, default: 0.01, description: "flexural stiffness after yield / elastic stiffness (springs and storey springs) (1)"}
          shear_ultimate_strain: {type: number, default: 0.004, description: "shear strain of a column (storey drift / height) at the ultimate shear strength (rad)"}
          shear_post_ratio: {type: number, default: 0.001, description: "shear spring stiffness after the ultimate strength / elastic (1)"}
          unloading_exponent: {type: number, default: 0.4, description: "Takeda unloading exponent gamma in k_y (d_y / d_m)^gamma (0.4) (1)"}
          column_beam_strength_ratio: {type: number, minimum: 0, default: 1.0, description: "strong column / weak beam: least sum of column yield moments / sum of beam yield moments at every joint below the roof (1.0 beam-sway mechanism, AIJ 1990; ACI 318: 1.2; 0: no check) (1)"}
          Ds: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.3, description: "structural characteristic factor of the ultimate lateral capacity check Q_u >= D_s F_es Q_ud (RC moment frame: 0.30 rank FA ... 0.45 rank FD) (1)"}
          ultimate_C0: {type: number, exclusiveMinimum: 0, default: 1.0, description: "standard shear coefficient of Q_ud in the ultimate check (1)"}
      solver:
        type: object
        additionalProperties: false
        default: {}
        description: "time integration of python -m solvers.ocm run"
        properties:
          model: {enum: [members, storey_chain], default: members, description: "members: the designed frame member by member (lumped planar frames, Takeda end and shear springs; solvers/ocm/members.py); storey_chain: condensed to one flexural + shear spring per storey (solvers/ocm/condense.py), several times faster"}
          damping_ratio: {type: number, minimum: 0, maximum: 0.5, default: 0.03, description: "viscous damping ratio at the first mode (1)"}
          damping: {enum: [stiffness, rayleigh], default: stiffness, description: "initial-stiffness proportional, or Rayleigh on modes 1 and 2"}
          p_delta: {type: boolean, default: true, description: "include the P-Delta effect of the gravity load"}
          substeps: {type: integer, minimum: 1, default: 1, description: "Newmark steps per record step (ground motion interpolated linearly)"}
          max_level: {type: integer, minimum: 0, maximum: 12, default: 6, description: "a step whose Newton iterations fail is retried with up to 2^max_level sub-steps"}
          tol: {type: number, exclusiveMinimum: 0, default: 1.0e-6, description: "Newton residual tolerance relative to the building weight (1)"}
          max_iter: {type: integer, minimum: 1, default: 20, description: "Newton iterations per step"}
          output_dt: {type: number, exclusiveMinimum: 0, default: 0.1, description: "interval of the stored floor displacement histories (s)"}
          progress_s: {type: number, exclusiveMinimum: 0, default: 10.0, description: "simulated seconds between progress lines in the log (s)"}
          threads: {type: integer, minimum: 1, default: 2, description: "numba threads per MPI rank"}
      damage:
        type: object
        additionalProperties: false
        default: {}
        description: "arrow (iv): collapse rule of the study (App. B.3)"
        properties:
          drift_threshold: {type: number, exclusiveMinimum: 0, default: 0.02, description: "a building collapses when its drift angle exceeds r0 (rad; the study: 1/50)"}
          height_factor: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.25, description: "height of a collapsed building / its height (1; the study: 1/4)"}
          footprint_factor: {type: number, minimum: 1, default: 1.5, description: "footprint of a collapsed building scaled about its centroid by this in both horizontal directions (1; the study: 3/2)"}
          measure: {enum: [interstorey, roof], default: interstorey, description: "drift angle compared with r0: max inter-storey drift (the CCD drift_max) or roof drift max|u|/H (the study's r)"}
      plots:
        type: object
        additionalProperties: false
        default: {}
        description: "pictures of the seismic stage (Figs. 3.2-3.4)"
        properties:
          magnification: {type: number, exclusiveMinimum: 0, default: 20.0, description: "deformation magnification of the 3D views (1; the study: 20)"}
          closeup_radius: {type: number, exclusiveMinimum: 0, default: 60.0, description: "half width of the close-up view around the most deformed building (m)"}
