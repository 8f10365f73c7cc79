# A loose forearm mount: a band-limited (1 Hz) random rotation of sensor 2 on its segment, RMS [deg];
# where does elbowcal stop answering, and is what it answers right?
name: loose_mount
base: ../default.yaml
set:
  motion: {kind: random, duration_s: 30, rate_hz: 40}
  mounting: {s2: {loose_bandwidth_hz: 1}}
vary:
  mounting.s2.loose_deg: [0, 1, 2, 5, 10, 20]
seeds: 10
