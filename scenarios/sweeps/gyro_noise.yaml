# Gyroscope white noise density, from a tactical-grade 1e-5 to a poor MEMS 1e-2 rad/s/sqrt(Hz)
# (Xsens MTw: 1.75e-4).
name: gyro_noise
base: ../default.yaml
vary:
  sensors.gyro.noise_density_rad_s_sqrthz: [1.0e-5, 1.0e-4, 1.75e-4, 5.0e-4, 1.0e-3, 3.0e-3, 1.0e-2]
seeds: 10
