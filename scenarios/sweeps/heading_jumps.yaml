# Sudden heading jumps as indoors (a magnetometer passing steel): two jumps of the given size,
# random sign, within 0.3 s, in 30 s of pick-and-place; the seed's line against auto (the smoother),
# each with the gyro heading taken out first (gyro_heading auto, the default) and without (off).
name: heading_jumps
base: ../default.yaml
set:
  motion: {kind: pick_and_place, duration_s: 30}
  heading: {preset: "", s2: {kind: jumps, jumps: 2, transition_s: 0.3}}
vary:
  estimator.gyro_heading: [off, auto]
  estimator.heading_model: [linear, auto]
  heading.s2.jump_min_deg: [15, 30, 60, 90]
seeds: 10
