# How close may the steel come? The magnetic lab's disturbances (the table under the workspace,
# its legs, the cabinet, the radiator, the floor) moved up by shift_z_m: at +0.1 the table top is
# at 0.9 m, within centimetres of the forearm sensor at the lowest point of the motion. 6D
# against 9D fusion, the default heading model (auto), 30 s of pick-and-place.
name: magnetic_distance
base: ../magnetic_lab.yaml
set:
  motion: {duration_s: 30}
vary:
  sensors.orientation.source: [fusion6d, fusion9d]
  magnetic.shift_z_m: [-0.6, -0.3, -0.15, 0.0, 0.05, 0.1]
seeds: 5
