# The built-in default scenario, spelled out (elbowcal simulate without --scenario runs this).
# Every key is optional; units are in the key names. See README "Scenarios".
name: default
seed: 1
model:
  carrying_angle_deg: 12.0     # fixed rotation about x' between the FE and PS hinges
  upper_arm_length_m: 0.30
  forearm_length_m: 0.26
mounting:
  mode: random                 # sensor orientations drawn from the mounting stream
  s1: {distance_from_distal_m: 0.08, radial_offset_m: 0.04}   # upper arm, 8 cm above the elbow
  s2: {distance_from_distal_m: 0.08, radial_offset_m: 0.04}   # forearm, 8 cm before the wrist
motion:
  kind: pick_and_place
  speed: medium                # 12 s, two cycles
  rate_hz: 100
sensors:
  gyro:
    noise_density_rad_s_sqrthz: 1.75e-4   # 0.01 deg/s/sqrt(Hz), Xsens MTw class
    bias_rad_s: 3.5e-3                     # 0.2 deg/s constant bias (std per axis)
    bias_walk_rad_s2_sqrthz: 1.0e-5
  orientation:
    inclination_deg: 0.2       # time-varying inclination error of the fusion filter
    correlation_s: 1.0
heading:
  preset: paper_worst_case     # sensor 2 drifts by 80 deg over the trial (the seed's worst case)
reference:
  enabled: true                # write fe_deg, carrying_deg, ps_deg (as from optical motion capture)
  noise_deg: 0.0
estimator:
  solver: gn
  window_s: 4.0
  step_s: 0.25
