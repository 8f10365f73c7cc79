# One hinge moving: flexion alone (shoulder still, or moving), pronation alone, beside random motion
# of both hinges. The 2-DoF model's answer is degenerate there; the default joint model (auto)
# answers with the hinge model: its axis against the true FE axis, the hinge angle against FE.
# Under the seed's worst-case heading drift (80 deg over the trial).
name: hinge
base: ../default.yaml
set:
  motion: {duration_s: 30}
vary:
  motion.kind: [fe_only, fe_shoulder, ps_only, random]
seeds: 10
