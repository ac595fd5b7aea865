# Arrow (ii): DEM -> CCD GRID elevation.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
required: [dem]
properties:
  dem:
    type: object
    additionalProperties: false
    required: [sources]
    properties:
      sources:
        type: array
        minItems: 1
        description: "DEM tiles; several are mosaicked into one grid"
        items:
          type: object
          additionalProperties: false
          required: [path]
          properties:
            path: {type: string, description: "file or glob of DEM tiles"}
            format: {type: string, description: "reader name (see scripts/dem_readers); default: from the extension"}
            crs: {type: string, description: "CRS of the tile when the file does not say"}
      resolution:
        type: number
        exclusiveMinimum: 0
        default: 1.0
        description: "CCD grid spacing (m); the DEM is bilinearly interpolated onto it"
