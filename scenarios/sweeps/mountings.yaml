# Does the start matter? 1000 random sensor mountings (one per seed) of the default scenario;
# the summary's axis error maximum says whether any start strategy run ended in a wrong basin.
name: mountings
base: ../default.yaml
seeds: 1000
