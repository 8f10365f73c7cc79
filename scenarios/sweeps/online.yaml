# Online calibration: time until the streaming estimate's axes stay within 2 deg of the offline
# solution, and its cost per sample, for the tasks and random motion over 30 s.
name: online
base: ../default.yaml
set:
  motion: {duration_s: 30}
  estimator: {online: true}
vary:
  motion.kind: [pick_and_place, drinking, random]
seeds: 10
