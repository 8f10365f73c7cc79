# Pick-and-place in a motion lab, orientations from 9D fusion: the heading errors emerge from the
# magnetometers seeing a field that differs from place to place. The subject stands at the origin
# (shoulder 1.3 m above the floor, the hand working 0.9 to 1.2 m high, 0.2 to 0.5 m in front).
#   - a steel table in front of the subject, its top (induced and remanent magnetization) at
#     0.8 m, 10 to 40 cm below the forearm sensor, on four steel legs;
#   - a steel cabinet 1 m to the right; a radiator on the wall 1.2 m behind;
#   - the reinforced concrete floor: remanent dipoles every 0.25 m, 5 cm below the surface.
# With these, the heading of a sensor is a few degrees off a metre above the floor and tens of
# degrees near the floor and the steel (README "Magnetic field"; sweeps/magnetic_*.yaml).
name: magnetic_lab
sensors:
  orientation: {source: fusion9d}
magnetic:
  earth_ut: 49.0
  dip_deg: 66.0
  disturbances:
    - {kind: steel, name: table top, center_m: [0.5, -0.1, 0.8], size_m: [0.8, 1.2, 0.02],
       moment_am2: 20.0, grid_m: 0.1}
    - {kind: random_dipoles, name: table top remanence, center_m: [0.5, -0.1, 0.8],
       size_m: [0.8, 1.2, 0.02], moment_am2: 0.15, grid_m: 0.1}
    - {kind: steel, name: table leg, center_m: [0.15, 0.45, 0.39], size_m: [0.04, 0.04, 0.76],
       moment_am2: 3.0, grid_m: 0.05}
    - {kind: steel, name: table leg, center_m: [0.85, 0.45, 0.39], size_m: [0.04, 0.04, 0.76],
       moment_am2: 3.0, grid_m: 0.05}
    - {kind: steel, name: table leg, center_m: [0.15, -0.65, 0.39], size_m: [0.04, 0.04, 0.76],
       moment_am2: 3.0, grid_m: 0.05}
    - {kind: steel, name: table leg, center_m: [0.85, -0.65, 0.39], size_m: [0.04, 0.04, 0.76],
       moment_am2: 3.0, grid_m: 0.05}
    - {kind: steel, name: cabinet, center_m: [0.2, -1.2, 0.9], size_m: [0.5, 0.4, 1.8],
       moment_am2: 6.0, grid_m: 0.15}
    - {kind: steel, name: radiator, center_m: [-1.2, 0.0, 0.5], size_m: [0.1, 1.0, 0.6],
       moment_am2: 2.0, grid_m: 0.1}
    - {kind: random_dipoles, name: floor rebar, center_m: [0, 0, -0.05], size_m: [4, 4, 0.02],
       moment_am2: 0.5, grid_m: 0.25}
