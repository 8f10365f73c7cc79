# The seed's validation (Laidig, Mueller, Seel 2017, section 3), simulated: 12 trials of
# pick-and-place and drinking at three velocities (7 to 17 s), an 80 deg heading disturbance and
# Xsens-MTw-like sensor errors (default.yaml: gyro noise 0.01 deg/s/sqrt(Hz) as in the MTw
# datasheet, 0.2 deg/s residual bias, 0.2 deg time-varying inclination error of the fusion).
# The summary prints the seed's Table 1 beside these trials.
name: paper
table1: true
base: default.yaml
set:
  heading: {preset: paper_worst_case}
vary:
  motion.kind: [pick_and_place, drinking]
  motion.speed: [slow, medium, fast]
seeds: 2
