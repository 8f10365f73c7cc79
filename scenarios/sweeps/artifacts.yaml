# Gyro spikes (2 rad/s, one sample) and dropouts (both signals of a sensor held for 0.1 s) at
# growing rates, with the plain least squares of the seed and with the robust losses.
name: artifacts
base: ../default.yaml
vary:
  sensors.artifacts.spikes_per_s: [0, 0.5, 2, 5]
  sensors.artifacts.dropouts_per_s: [0, 0.5]
  estimator.loss: [none, huber, cauchy]
seeds: 10
