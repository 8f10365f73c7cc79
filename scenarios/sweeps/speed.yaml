# Motion speed of the seed's tasks.
name: speed
base: ../default.yaml
vary:
  motion.kind: [pick_and_place, drinking]
  motion.speed: [slow, medium, fast]
seeds: 10
