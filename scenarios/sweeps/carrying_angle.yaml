# Carrying angle of the arm model.
name: carrying_angle
base: ../default.yaml
vary:
  model.carrying_angle_deg: [-10, 0, 5, 12, 20, 25]
seeds: 10
