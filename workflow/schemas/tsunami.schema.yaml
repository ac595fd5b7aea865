# Arrows (v) and (vi): CCD SHAPE -> GRID (building heights) and CCD GRID -> SPH particles.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
properties:
  tsunami:
    type: object
    additionalProperties: false
    default: {}
    description: "rasterisation of the buildings and the SPH particle model of the city and the input tsunami"
    properties:
      small_footprints:
        enum: [drop, keep_one_cell]
        default: keep_one_cell
        description: "footprints that hold no grid-cell centre: 'drop' them (GDAL's behaviour) or keep each as the one cell nearest to a point on its surface"
      particle_spacing:
        type: number
        exclusiveMinimum: 0
        default: 1.0
        description: "lattice spacing dx of the particles (m); an integer multiple or an integer fraction of the CCD grid spacing (the study: 1 m)"
      smoothing_length_factor:
        type: number
        exclusiveMinimum: 0
        default: 1.3
        description: "smoothing length h = factor x particle spacing (1); sets the boundary layers ceil(2h/dx)"
      rho0:
        type: number
        exclusiveMinimum: 0
        default: 1000.0
        description: "reference density of water (kg m-3, Table 3.1: 1.0e3)"
      c0:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: "reference speed of sound (m s-1); null: 10 x sqrt(|v0|^2 + 2 g F), F the fall (m) from the highest fluid particle to the lowest particle (the largest speed the water can reach; the solver checks the same bound)"
      gravity:
        type: number
        exclusiveMinimum: 0
        default: 9.81
        description: "gravitational acceleration (m s-2), acting along -z"
      input_region:
        type: object
        additionalProperties: false
        default: {side: west, width: 40.0}
        description: "plan area of the input tsunami block; give exactly one of box, polygon or side (coordinates in the scenario's crs, m)"
        properties:
          box:
            type: [object, "null"]
            default: null
            additionalProperties: false
            required: [xmin, ymin, xmax, ymax]
            description: "axis-aligned rectangle (m, scenario crs)"
            properties:
              xmin: {type: number, description: "west edge (m)"}
              ymin: {type: number, description: "south edge (m)"}
              xmax: {type: number, description: "east edge (m)"}
              ymax: {type: number, description: "north edge (m)"}
          polygon:
            type: [array, "null"]
            default: null
            minItems: 3
            items: {type: array, minItems: 2, maxItems: 2, items: {type: number}}
            description: "polygon vertices [[x, y], ...] (m, scenario crs), closed implicitly"
          side:
            enum: [west, east, south, north, null]
            default: null
            description: "a strip along this side of the domain, `width` wide, over the whole side"
          width:
            type: number
            exclusiveMinimum: 0
            default: 40.0
            description: "width of the `side` strip (m)"
      water:
        type: object
        additionalProperties: false
        default: {height: 12.0}
        description: "free surface of the input block; give exactly one of height or level"
        properties:
          height:
            type: [number, "null"]
            exclusiveMinimum: 0
            default: null
            description: "water surface this far above the ground of each column (m; the study: a block 12 m high)"
          level:
            type: [number, "null"]
            default: null
            description: "water surface at this elevation (m above the vertical datum of the elevation grid)"
      initial_velocity:
        type: array
        minItems: 3
        maxItems: 3
        items: {type: number}
        default: [5.0, 0.0, 0.0]
        description: "velocity of every fluid particle at t = 0 (m s-1, x y z; the study: 5 m s-1 towards the city)"
      side_walls:
        type: array
        uniqueItems: true
        items: {enum: [west, east, south, north]}
        default: []
        description: "domain sides closed by a vertical wall of boundary particles (boundary_layers thick, up to the trim level); other sides are open (particles leaving are removed by the solver)"
      trim:
        type: object
        additionalProperties: false
        default: {}
        description: "which boundary particles are left out because no fluid can reach them"
        properties:
          rule:
            enum: [head, none]
            default: head
            description: "'head': drop boundary particles above the head level z_max = max water surface + head_factor x (deepest column + |v0|^2 / 2g); 'none': keep all"
          head_factor:
            type: number
            minimum: 1.0
            default: 3.0
            description: "safety factor on the energy head (1); 3 covers the dam-break front (Ritter: speed 2 sqrt(g D), stagnation head 2 D) plus the initial velocity head with margin"
      input:
        enum: [block, inflow]
        default: block
        description: "how the tsunami enters: 'block' (the study's: a block of water given by input_region, water and initial_velocity) or 'inflow' (through an inflow zone along tsunami.inflow.side, driven by tsunami.inflow.forcing: solvers/sph/open_boundaries.py); with 'inflow', input_region, water and initial_velocity are derived from the inflow (the buffer strip, the forcing's highest level and speed) and the values given are not used"
      inflow:
        type: object
        additionalProperties: false
        default: {}
        description: "the inflow of tsunami.input: inflow (an open boundary of the SPH model, scripts/build_particles.py writes its specification open_boundaries.json)"
        properties:
          side:
            enum: [west, east, south, north]
            default: north
            description: "domain side the water enters through (the inflow line lies `layers` particle rows inside it)"
          layers:
            type: integer
            minimum: 3
            default: 4
            description: "particle layers of the inflow and outflow buffers (4 > the kernel support 2h = 2.6 dx)"
          forcing:
            type: object
            default: {type: steady, level: 30.0, velocity: 5.0}
            description: "water level and velocity at the inflow: {type: timeseries, file: PATH} (CF timeSeries .nc or CSV time,x,y,eta,u: level eta in m above the elevation datum, u in m/s into the domain, stations (x, y) in the scenario crs along the side, times in s from the start of the SPH run; solvers/sph/boundary_series.py), {type: steady, level: M, velocity: M_PER_S}, or {type: far_field}: the series written by rule far_field (a 2D shallow-water run of the approach, tsunami.far_field)"
            required: [type]
            properties:
              type: {enum: [timeseries, steady, far_field]}
              file: {type: string, description: "the time series (type timeseries)"}
              level: {type: number, description: "water level (m, type steady)"}
              velocity: {type: number, description: "velocity into the domain (m/s, type steady)"}
          outflow_sides:
            type: array
            uniqueItems: true
            items: {enum: [west, east, south, north]}
            default: []
            description: "domain sides with an outflow zone (water leaves without reflection; elsewhere an open side removes what leaves the domain box, a side wall reflects)"
      far_field:
        type: object
        additionalProperties: false
        default: {}
        description: "the 2D far-field run of tsunami.inflow.forcing {type: far_field} (rule far_field, scripts/far_field.py: ANUGA over the CCD elevation extended beyond the inflow side, driven by an offshore solitary wave)"
        properties:
          cell_size: {type: number, exclusiveMinimum: 0, default: 10.0, description: "mesh spacing of ANUGA's rectangular cross grid (m)"}
          extension: {type: number, exclusiveMinimum: 0, default: 400.0, description: "length of the synthetic approach beyond the inflow side (m), where the bed falls linearly from the side's elevation to offshore_depth below sea_level"}
          sea_level: {type: number, default: 15.0, description: "still-water level (m above the DEM's datum)"}
          offshore_depth: {type: number, exclusiveMinimum: 0, default: 20.0, description: "depth below sea_level at the far end of the approach (m)"}
          wave:
            type: object
            additionalProperties: false
            default: {amplitude: 6.0}
            description: "the offshore wave at the far end: a solitary wave of this amplitude"
            properties:
              amplitude: {type: number, exclusiveMinimum: 0, default: 6.0, description: "A (m) above sea_level"}
              t_peak: {type: [number, "null"], default: null, description: "time of the crest at the far end (s; null: when the wave there is 1 % of A at t = 0)"}
          duration: {type: number, exclusiveMinimum: 0, default: 120.0, description: "far-field simulated time (s); must cover the wave's travel plus the SPH end time"}
          output_interval: {type: number, exclusiveMinimum: 0, default: 0.5, description: "interval of the written series (s)"}
          lead: {type: number, minimum: 0, default: 1.0, description: "the SPH run starts this long before the wave first wets the side (s)"}
          friction: {type: number, minimum: 0, default: 0.025, description: "Manning's n (s m^-1/3)"}
          station_spacing: {type: number, exclusiveMinimum: 0, default: 10.0, description: "spacing of the stations along the side (m)"}
