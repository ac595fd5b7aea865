# Arrow (ii): DEM -> CCD GRID elevation (scripts/build_elevation.py, readers in scripts/dem_readers).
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
        description: >-
          DEM tiles; several are mosaicked into one grid. Where tiles of different resolution or CRS
          overlap, the source listed first wins.
        items:
          type: object
          additionalProperties: false
          required: [path]
          properties:
            path: {type: string, description: "file, folder or glob of DEM tiles (relative to the working directory)"}
            format:
              type: string
              description: >-
                reader name (esri_ascii, gsi_dem, geotiff, netcdf; see scripts/dem_readers) or
                'package.module:function'; default: from the extension (.asc .xml .tif .nc, .zip by its members)
            crs: {type: string, description: "CRS of the tile (e.g. EPSG:6668); needed when the file does not say; overrides the file when given"}
            variable: {type: string, description: "netCDF only: name of the elevation variable (default: the only 2-D one)"}
            band: {type: integer, minimum: 1, default: 1, description: "GeoTIFF only: band holding the elevation (m)"}
      resolution:
        type: number
        exclusiveMinimum: 0
        default: 1.0
        description: "CCD grid spacing (m); the DEM is bilinearly interpolated onto the grid vertices"
      sea_level:
        type: [number, "null"]
        default: 0.0
        description: >-
          elevation (m, in the DEM's vertical datum, T.P. for GSI) given to GSI sea-surface points
          (海水面, stored as -9999. in the file); null keeps them no-data
      nodata:
        type: object
        additionalProperties: false
        default: {}
        description: "what to do with grid vertices that get no elevation (no-data in the DEM, or outside every tile)"
        properties:
          policy:
            enum: [fill, fail]
            default: fill
            description: "fill: from valid neighbouring vertices (each one logged and flagged in elevation_filled); fail: stop with an error"
          method:
            enum: [idw, nearest]
            default: idw
            description: "fill method: inverse-distance weighting of the valid vertices around the hole, or the nearest valid vertex"
          max_distance:
            type: number
            exclusiveMinimum: 0
            default: 25.0
            description: "fill only vertices within this distance (m) of a valid one; farther ones are an error (default: five 5 m DEM cells)"
          neighbours:
            type: integer
            minimum: 1
            default: 8
            description: "idw: number of valid hole-edge vertices averaged"
          power:
            type: number
            exclusiveMinimum: 0
            default: 2.0
            description: "idw: weight = distance^-power"
