# The magnetic lab as real recordings see it: the room of magnetic_lab.yaml with a motor (a
# permanent dipole of 4 A m^2 per axis, x and z) 0.5 m to the right of the workspace at hand
# height, and magnetometers whose hard-iron calibration is stale: a residual offset of 10 uT per
# axis (about a third of the field; the shared real chain recordings' magnetometers, fitted to a
# sphere, show offsets of 10 to 50 % of their field). This project's 9D filter (VQF-like, with its
# disturbance rejection) on 60 s of wide random motion. The emergent relative heading: std 3 to 48
# deg over seeds 1 to 5, median 39 deg, ranges of 13 to 151 deg within the minute (the shared
# recordings' outside 9D filter: std 16 to 43 deg, ranges 81 to 162 deg); magnetic_lab.yaml's is
# 0.4 deg (docs/results.md, sweep magnetic_real_lab).
name: magnetic_lab_real
motion: {kind: random, duration_s: 60, amplitude_deg: 60}
sensors:
  orientation: {source: fusion9d}
  magnetometer: {bias_ut: 10}
magnetic:
  earth_ut: 49.0
  dip_deg: 66.0
  disturbances:
    - {kind: dipole, name: motor, center_m: [0.45, -0.5, 1.0], moment_am2: [4.0, 0, 4.0]}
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
