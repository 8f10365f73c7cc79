# Samples lost in the time column (a wireless logger's dropped packets: the rows of both sensors
# are missing), 0.1 gaps per second of 0.05, 0.5 or 2 s, in 60 s of random motion in the magnetic
# lab with 6D fusion. The estimator uses either the on-sensor filter's quaternions (file: the
# filter ran through the gaps) or fuses the raw signals itself (6d: it bridges gaps up to 0.1 s
# and restarts after longer ones, where the relative heading then jumps; the smoother is offered
# a jump at every long gap).
name: gaps
base: ../magnetic_lab.yaml
set:
  motion: {kind: random, duration_s: 60, rate_hz: 100}
  sensors: {orientation: {source: fusion6d}}
vary:
  sensors.artifacts.gaps_per_s: [0, 0.1]
  sensors.artifacts.gap_s: [0.05, 0.5, 2]
  estimator.fusion: [file, 6d]
seeds: 5
