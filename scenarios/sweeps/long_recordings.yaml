# Recordings longer than a minute (the first version refused all of them): random motion at
# 100 Hz with a slow drift and a wandering heading on sensor 2 (80 deg range).
name: long_recordings
base: ../default.yaml
set:
  motion: {kind: random, rate_hz: 100}
  heading: {preset: "", s2: {kind: wander, amplitude_deg: 80}}
vary:
  motion.duration_s: [30, 60, 120, 300, 600]
seeds: 3
