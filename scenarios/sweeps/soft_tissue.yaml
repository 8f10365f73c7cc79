# Sensors that turn on their segments with the joint angle (soft tissue): deg of sensor rotation
# per 90 deg of FE (sensor 1) and PS (sensor 2); 66 s of random motion at 40 Hz.
name: soft_tissue
base: ../default.yaml
set:
  motion: {kind: random, duration_s: 66, rate_hz: 40}
vary:
  mounting.s1.soft_tissue_deg: [0, 2, 5, 10]
  mounting.s2.soft_tissue_deg: [0, 5, 10]
seeds: 5
