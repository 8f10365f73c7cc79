# The magnetic lab as real recordings see it (magnetic_lab_real.yaml: stale magnetometer
# calibration and a motor beside the workspace; the emergent relative heading wanders by tens of
# degrees within the minute, as the shared real recordings' 9D orientations do): the gyro heading
# off and on (auto), the seed's line against auto.
name: magnetic_real_lab
base: ../magnetic_lab_real.yaml
vary:
  estimator.gyro_heading: ["off", auto]
  estimator.heading_model: [linear, auto]
seeds: 5
