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
  # Merewether is a suburb of detached houses, almost all single-storey (the ARR Project 15 report
  # models them as solid blocks); the PLATEAU-derived default relation (Japanese mid-rise stock) would
  # make 36 of them two-storey. Assumption: one storey of 3.0 m plus 1.5 m of pitched roof.
  height_model: {storeys_coef: 1.0, storeys_exponent: 0.0, storey_height: 3.0, roof_height: 1.5}

dem:
  sources:
    - {path: "data/merewether/topography1.zip", format: esri_ascii, crs: "EPSG:32756"}
  resolution: 1.0

# Seismic stage. The embedded record is K-NET AOM005 (2018, 29 gal; data/ground_motion/README.md),
# far weaker than what the study used (K-NET MYG013, Sendai, 2011; see README for the download).
# It is scaled to a peak of 14 m/s^2, of the order of the >1 g peaks K-NET recorded in Miyagi in 2011,
# so that the damaged case differs from the intact one (25 of the 58 houses collapse with the default
# member-level model, 32 with seismic.solver.model: storey_chain).
ground_motion:
  scale_to_pga: 14.0

# Arrows (v) and (vi): the tsunami model. A block of water with its surface at 30 m (12.5-13.5 m deep
# over the low northern valley, dry on the hills: the study's 12 m block) along the north edge, moving
# south at 5 m/s into the streets; a wall behind it; 2 m particles so the default runs in minutes.
tsunami:
  particle_spacing: 2.0
  # north of the northernmost houses (y < 6354625), to the domain edges
  input_region: {box: {xmin: 382251.0, ymin: 6354630.0, xmax: 382570.0, ymax: 6354680.0}}
  water: {level: 30.0}
  initial_velocity: [0.0, -5.0, 0.0]
  side_walls: [north, west, east]   # the flow leaves only through the open southern edge

# The SPH run: 10 s of the surge running through the first rows of houses; the whole default scenario
# runs in about 7 minutes on 2 idle cores, 3 of them for each SPH case (173,084 particles, 3,521
# steps at c0 = 194 m/s; config/scenarios/merewether_full.yaml: 1 m particles, 50 s).
sph:
  end_time: 10.0
  frame_interval: 0.5

# Products back into CCD: time series at the five observation points of the Merewether data set
# (data/merewether/ObservationPoints.csv, IDs 0-4; stages observed in the 2007 flood).
products:
  gauges:
    - {name: obs0, x: 382424.400, y: 6354478.333}
    - {name: obs1, x: 382509.714, y: 6354548.221}
    - {name: obs2, x: 382339.416, y: 6354297.837}
    - {name: obs3, x: 382354.610, y: 6354365.208}
    - {name: obs4, x: 382373.515, y: 6354387.837}
