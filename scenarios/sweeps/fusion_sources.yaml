# The seed's twelve trials (paper.yaml: pick-and-place and drinking at three speeds) in the
# magnetic lab, with the orientations from three sources: injected (the truth plus the paper's
# 80 deg drift and a 0.2 deg inclination error), or this project's 6D or 9D fusion on the
# simulated raw signals, where the heading and inclination errors emerge.
name: fusion_sources
base: ../magnetic_lab.yaml
vary:
  sensors.orientation.source: [injected, fusion6d, fusion9d]
  motion.kind: [pick_and_place, drinking]
  motion.speed: [slow, medium, fast]
seeds: 2
