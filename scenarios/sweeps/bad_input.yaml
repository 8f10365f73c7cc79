# Inputs a careful user must not get a confident answer from: quaternions stored x, y, z, w, and
# one 30 rad/s gyro spike in 15 s with and without the default despiking.
name: bad_input
base: ../default.yaml
set:
  motion: {duration_s: 15}
  sensors: {artifacts: {spike_at_s: 7.3}}
vary:
  sensors.orientation.quat_order: [wxyz, xyzw]
  sensors.artifacts.spike_rad_s: [0, 30]
  estimator.despike: [true, false]
seeds: 5
