# How large a time-varying heading disturbance can the method take? Sensor 2's heading swings
# sinusoidally (30 s period, as when the arm moves past a steel frame) with growing amplitude.
# The heading models alone (gyro_heading off): by default the injected heading, which the gyros
# do not see, would be taken out first (heading_wander, heading_jumps).
name: heading_amplitude
base: ../default.yaml
set:
  motion: {kind: pick_and_place, speed: slow}
  heading: {preset: "", s2: {kind: sinusoid, period_s: 30}}
  estimator: {gyro_heading: "off"}
vary:
  estimator.heading_model: [linear, auto]
  heading.s2.amplitude_deg: [0, 10, 20, 40, 60, 80, 120, 180]
seeds: 10
