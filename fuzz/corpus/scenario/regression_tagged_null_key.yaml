name: s
base: {motion: {kind: random, duration_s: 20}}
set: {heading: {preset: "",!s2: {kind: wander, amplitude_deg: 40}}}
vary:
  estimator.heading_model: [linear, auto]
  hee.amplitude_deg§§eeds:$2
