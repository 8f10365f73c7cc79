# Trial duration: how much motion does calibration need?
name: duration
base: ../default.yaml
set:
  motion: {kind: random}
vary:
  motion.duration_s: [2, 3, 4, 6, 8, 12, 17, 25]
seeds: 10
