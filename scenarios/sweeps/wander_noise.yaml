# Where a wandering heading stops being as good as a drift: the heading_wander recordings (66 s of
# random motion at 40 Hz, 9D-like band-limited random headings) with sensor 2's range 0 (no wander)
# or 120 deg, at gyro white noise from Xsens MTw class (1.75e-4 rad/s/sqrt(Hz)) to a poor MEMS
# (3e-3). The independent generator of tests/verdict_test.cc has about 1.1e-3. With the gyro
# heading taken out (auto, the default) the gyros' noise integrated is what is left of the wander.
name: wander_noise
base: ../default.yaml
set:
  motion: {kind: random, duration_s: 66, rate_hz: 40}
  heading: {preset: "", s1: {kind: wander}, s2: {kind: wander}}
  estimator: {heading_model: auto}
vary:
  estimator.gyro_heading: [off, auto]
  sensors.gyro.noise_density_rad_s_sqrthz: [1.75e-4, 5.0e-4, 1.0e-3, 3.0e-3]
  heading.s2.amplitude_deg: [0, 120]
seeds: 10
