# Soft mounts: the upper-arm sensor wobbles on its segment (a foam pad, skin) as a band-limited (10 Hz)
# random rotation, RMS [deg], beside the arm's own motion (60 s of random motion at 40 Hz, as the
# real chain's recordings). The constraint's gyros as recorded (gyro_lowpass off) against the
# default, which low-passes them where the answer is refused or poorly pinned, the cut-off chosen
# by the smallest axis spread.
name: soft_mount
base: ../default.yaml
set:
  motion: {kind: random, duration_s: 60, rate_hz: 40}
  mounting: {s1: {loose_bandwidth_hz: 10}, s2: {loose_bandwidth_hz: 10}}
vary:
  mounting.s1.loose_deg: [0, 1, 2, 3, 5]
  estimator.gyro_lowpass: ["off", auto]
seeds: 6
