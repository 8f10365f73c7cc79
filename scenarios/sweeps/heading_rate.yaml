# A heading drift that grows linearly (the seed's model, eq. (5)) at increasing rates.
name: heading_rate
base: ../default.yaml
set:
  heading: {preset: "", s2: {kind: ramp}}
vary:
  heading.s2.rate_deg_s: [0, 2, 5, 10, 20, 40, 80]
seeds: 10
