# The magnetic lab's disturbances at 0 to 8 times their strength (magnetic.scale multiplies every
# moment): 6D against 9D fusion, and the seed's line against auto on the 9D orientations.
name: magnetic_strength
base: ../magnetic_lab.yaml
set:
  motion: {duration_s: 30}
vary:
  sensors.orientation.source: [fusion6d, fusion9d]
  estimator.heading_model: [linear, auto]
  magnetic.scale: [0, 1, 2, 4, 8]
seeds: 5
