# The time-varying inclination error of the sensor fusion (std, 1 s correlation): the error
# source the method is most sensitive to.
name: inclination_noise
base: ../default.yaml
vary:
  sensors.orientation.inclination_deg: [0, 0.1, 0.2, 0.5, 1.0, 2.0]
seeds: 10
