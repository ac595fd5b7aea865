# Arrow (i): building footprints -> CCD SHAPE (scripts/build_buildings.py, scripts/building_readers/).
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
            format:
              type: string
              default: ""
              description: "reader name: shapefile, geojson, gsi_bld, plateau, merewether_csv or one registered with scripts.building_readers.register_reader; '' = from the file extension"
            crs:
              type: string
              default: ""
              description: "CRS of the source when the file does not say (e.g. EPSG:4326); '' = the file's own (.prj, GML srsName, GeoJSON crs / CRS84)"
            footprint:
              type: string
              enum: [auto, lod0, lod1]
              default: auto
              description: "plateau only: footprint from lod0FootPrint (lod0), the base of lod1Solid (lod1) or the first present (auto)"
            fields:
              type: object
              additionalProperties: false
              default: {}
              description: "shapefile/geojson only: attribute names holding each value; '' = try common names (height, measuredHeight, storeys, floors, levels, type, usage, id, ...)"
              properties:
                id: {type: string, default: "", description: "attribute with the source's building id"}
                height: {type: string, default: "", description: "attribute with the measured height (m)"}
                storeys: {type: string, default: "", description: "attribute with the number of storeys above ground"}
                type: {type: string, default: "", description: "attribute with the building type or usage"}
      min_area:
        type: number
        minimum: 0
        default: 4.0
        description: "footprints (or parts) smaller than this (m^2) are slivers and dropped"
      snap_tolerance:
        type: number
        minimum: 0
        default: 0.001
        description: "consecutive vertices closer than this (m, after reprojection) are one vertex; a ring whose ends are closer is closed"
      invalid:
        type: string
        enum: [repair, drop, error]
        default: repair
        description: "a self-intersecting (invalid) footprint is repaired with shapely.make_valid, dropped, or stops the rule; each case is logged with file and record"
      clip:
        type: object
        additionalProperties: false
        default: {}
        description: "how footprints are clipped to the analysis domain"
        properties:
          mode:
            type: string
            enum: [intersect, centroid, within]
            default: intersect
            description: "intersect: cut footprints at the domain edge; centroid: keep whole footprints whose centroid is inside; within: keep only footprints entirely inside"
      duplicates:
        type: object
        additionalProperties: false
        default: {}
        description: "rules for footprints that overlap (duplicates across or within sources)"
        properties:
          iou:
            type: number
            minimum: 0
            maximum: 1
            default: 0.9
            description: "two footprints whose intersection over union is at least this are one building: the one with a measured height is kept, else the first read"
          contained:
            type: number
            minimum: 0
            maximum: 1
            default: 0.95
            description: "a footprint with at least this fraction of its area inside a larger one is contained in it"
          aggregates:
            type: string
            enum: [keep_parts, keep_aggregate]
            default: keep_parts
            description: "a larger footprint covered (to `contained`) by the footprints inside it is an aggregate of them: keep the parts (separate buildings for the seismic analysis) or the aggregate; a contained footprint that is not part of such an aggregate is dropped"
      height_model:
        type: object
        additionalProperties: false
        default: {}
        description: >-
          Statistical relation for footprints without a measured height: storeys = round(storeys_coef * area^storeys_exponent)
          (area in m^2, clipped to [min_storeys, max_storeys]) and height = roof_height + storey_height * storeys.
          The default numbers were derived with `python -m scripts.build_buildings derive` (scripts.build_buildings.derive_height_model,
          least squares) from the 12 building units (10 buildings and the 2 parts of an 11th) of the PLATEAU Yokosuka tile 52397519 (3D都市モデル（Project PLATEAU）横須賀市（2020年度）,
          tests/data/gis/plateau_yokosuka/) that carry both bldg:measuredHeight and bldg:storeysAboveGround; on all 14 units the estimate's
          mean absolute height error is 1.92 m (RMSE 2.33 m, max 4.31 m; leave-one-out MAE 2.60 m, against 2.08 m for a
          constant median height: area is a weak predictor on so small a sample, see tests/test_buildings_heights.py).
          Re-derive for your city when it has measured buildings.
        properties:
          storeys_coef:
            type: number
            exclusiveMinimum: 0
            default: 1.148
            description: "c in storeys = c * area^p (area in m^2); PLATEAU Yokosuka 52397519, log-log least squares"
          storeys_exponent:
            type: number
            default: 0.05926
            description: "p in storeys = c * area^p; PLATEAU Yokosuka 52397519, log-log least squares"
          storey_height:
            type: number
            exclusiveMinimum: 0
            default: 2.793
            description: "height per storey (m), slope of measuredHeight on storeysAboveGround; PLATEAU Yokosuka 52397519, least squares"
          roof_height:
            type: number
            minimum: 0
            default: 4.004
            description: "height added to the storeys (m: roof, parapet, raised ground floor), intercept of measuredHeight on storeysAboveGround; PLATEAU Yokosuka 52397519"
          min_storeys: {type: integer, minimum: 1, default: 1, description: "lower bound of estimated storeys"}
          max_storeys: {type: integer, minimum: 1, default: 60, description: "upper bound of estimated storeys"}
          measured_range:
            type: array
            items: {type: number, minimum: 0}
            minItems: 2
            maxItems: 2
            default: [1.0, 1000.0]
            description: "measured heights outside [min, max] (m) are treated as missing and estimated instead (logged)"
