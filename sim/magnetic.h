// The magnetic field of a room: the earth's homogeneous field plus disturbances that depend on
// the position, as point dipoles (scenario section `magnetic`, sim/scenario.h).
//
// A dipole of moment m [A m^2] at p_i gives at p, with r = p - p_i:
//   B(p) = mu0 / (4 pi) * (3 r_hat (m . r_hat) - m) / |r|^3,  mu0 / (4 pi) = 0.1 uT m^3 / (A m^2)
// |r| is kept at least half the dipole spacing of its object, so that a sensor that touches a
// grid of dipoles sees a smooth, finite field (the field inside an object is not modelled).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/scenario.h"

namespace elbowcal {

class MagneticField {
 public:
  explicit MagneticField(const MagneticParams& params);

  // the earth's field in world coordinates [uT]
  const Eigen::Vector3d& earth_W() const { return earth_W_; }
  // the disturbances' field at p_W (world, metres) [uT]; without the earth's field
  Eigen::Vector3d DisturbanceAt(const Eigen::Vector3d& p_W) const;
  size_t dipoles() const { return pos_.size(); }

 private:
  Eigen::Vector3d earth_W_;
  std::vector<Eigen::Vector3d> pos_, moment_;
  std::vector<double> min_r_;
};

}  // namespace elbowcal
