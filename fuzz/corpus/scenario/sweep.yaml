name: s
base: {motion: {kind: random, duration_s: 20}}
set: {heading: {preset: "", s2: {kind: wander, amplitude_deg: 40}}}
vary:
  estimator.heading_model: [linear, auto]
  heading.s2.amplitude_deg: {from: 0, to: 40, step: 20}
seeds: 2
