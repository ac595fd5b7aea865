# Arrow (i): building footprints -> CCD SHAPE.
$schema: "https://json-schema.org/draft/2020-12/schema"
type: object
required: [buildings]
properties:
  buildings:
    type: object
    additionalProperties: false
    required: [sources]
    properties:
      sources:
        type: array
        minItems: 1
        description: "footprint inputs; each is read by the reader chosen by `format` or the file extension"
        items:
          type: object
          additionalProperties: false
          required: [path]
          properties:
            path: {type: string, description: "file, folder or glob of the source (relative to the working directory)"}
            format: {type: string, description: "reader name (see scripts/building_readers); default: from the extension"}
            crs: {type: string, description: "CRS of the source when the file does not say (e.g. EPSG:4326)"}
      min_area:
        type: number
        minimum: 0
        default: 4.0
        description: "footprints (or parts) smaller than this (m^2) are slivers and dropped"
