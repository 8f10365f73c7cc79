# A wandering relative heading as 9D fusion gives it indoors: both sensors' headings band-limited
# random (0.02 to 0.15 Hz), sensor 2's range as varied (sensor 1: range 0); 66 s of random
# motion at 40 Hz, as the real chain's recordings. The gyros do not see it (as a 9D filter's
# magnetometer corrections): with gyro_heading auto (the default) it is taken out before the
# heading model, off shows the heading models alone.
name: heading_wander
base: ../default.yaml
set:
  motion: {kind: random, duration_s: 66, rate_hz: 40}
  heading: {preset: "", s1: {kind: wander}, s2: {kind: wander}}
vary:
  estimator.gyro_heading: [off, auto]
  estimator.heading_model: [linear, auto]
  heading.s2.amplitude_deg: [0, 40, 80, 120, 160]
seeds: 10
