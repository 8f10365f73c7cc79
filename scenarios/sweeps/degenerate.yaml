# Motions that do not excite both hinges must come out as not identifiable; random motion of all
# joints is the contrast.
name: degenerate
base: ../default.yaml
vary:
  motion.kind: [random, fe_only, ps_only, shoulder_only]
seeds: 10
