# Default scenario: Merewether (Newcastle, NSW, Australia), a real urban area of 60 houses on a 1 m
# DEM, embedded in data/merewether/ (source: GeoscienceAustralia/anuga_core validation data, provided
# by UNSW Water Research Laboratory; ANUGA is Apache-2.0, see data/merewether/anuga_LICENSE.txt).
scenario: merewether
crs: "EPSG:32756"          # WGS 84 / UTM zone 56S, the CRS of the source data
domain: {xmin: 382251.0, ymin: 6354266.0, xmax: 382570.0, ymax: 6354680.0}   # inside the DEM (cell centres 382250.29 .. 382570.27 E)

buildings:
  sources:
    - {path: "data/merewether/houses", format: merewether_csv, crs: "EPSG:32756"}
  min_area: 4.0

dem:
  sources:
    - {path: "data/merewether/topography1.zip", format: esri_ascii, crs: "EPSG:32756"}
  resolution: 1.0
