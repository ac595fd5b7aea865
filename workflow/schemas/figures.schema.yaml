# Figures of the tsunami results (scripts/plot_flow.py, scripts/plot_inundation.py, scripts/animate_flow.py).
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
properties:
  figures:
    type: object
    additionalProperties: false
    default: {}
    description: "snapshots of the flow (Figs. 3.6, 3.7), inundation maps, gauge plots and the animations"
    properties:
      n_snapshots:
        type: integer
        minimum: 1
        maximum: 8
        default: 3
        description: "number of snapshot times (rows) of Figs. 3.6 and 3.7, spread over the frames common to both cases (1)"
      snapshot_times:
        type: [array, "null"]
        items: {type: number, minimum: 0}
        default: null
        description: "snapshot times (s), each a frame time of both runs; null: n_snapshots times chosen automatically"
      speed_max:
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
        description: "upper limit of the flow-speed colour scale (m s-1) of the snapshots and animations; null: the 99.5th percentile of the particle speeds shown"
      closeup:
        type: object
        additionalProperties: false
        default: {}
        description: "the close-up window of Fig. 3.7 (scenario CRS, m); null values are chosen from the data (where the water meets the collapsed buildings)"
        properties:
          x: {type: [number, "null"], default: null, description: "easting of the window centre (m)"}
          y: {type: [number, "null"], default: null, description: "northing of the window centre (m)"}
          half_width: {type: [number, "null"], exclusiveMinimum: 0, default: null, description: "half the side of the square window (m); null: a fifth of the shorter domain side, at least 10 m"}
      panel_size:
        type: array
        items: {type: integer, minimum: 100, maximum: 4000}
        minItems: 2
        maxItems: 2
        default: [900, 620]
        description: "width and height (px) of one rendered panel of Figs. 3.6 and 3.7"
      max_points:
        type: integer
        minimum: 1000
        default: 300000
        description: "most fluid particles drawn per panel (random subsample, drawing only) (1)"
      animation:
        type: object
        additionalProperties: false
        default: {}
        description: "the animated GIF of each case"
        properties:
          max_frames: {type: integer, minimum: 2, maximum: 300, default: 60, description: "most images of the animation, evenly spread over the run's frames, first and last kept (1)"}
          fps: {type: number, exclusiveMinimum: 0, maximum: 50, default: 6.0, description: "images per second of animation (s-1)"}
          size:
            type: array
            items: {type: integer, minimum: 100, maximum: 2000}
            minItems: 2
            maxItems: 2
            default: [640, 440]
            description: "width and height of the animation (px)"
          max_points: {type: integer, minimum: 1000, default: 200000, description: "most fluid particles drawn per image (1)"}
