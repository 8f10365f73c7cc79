# Without reference angles the four sign-equivalent axis pairs are told apart by anatomy only
# (carrying angle positive, upper arm hanging): signs_ok says how often that picks the truth's.
name: no_reference
base: ../default.yaml
set:
  reference: {enabled: false}
vary:
  motion.kind: [pick_and_place, drinking, random]
seeds: 20
