# The seed's worst-case amplitude (80 deg) varying ever faster: where does the linear model of
# the calibration window stop holding?
# The heading models alone (gyro_heading off), as in heading_amplitude.
name: heading_period
base: ../default.yaml
set:
  motion: {kind: pick_and_place, speed: slow}
  heading: {preset: "", s2: {kind: sinusoid, amplitude_deg: 80}}
  estimator: {gyro_heading: "off"}
vary:
  estimator.heading_model: [linear, auto]
  heading.s2.period_s: [240, 120, 60, 40, 30, 20, 10]
seeds: 10
