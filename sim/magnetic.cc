#include "sim/magnetic.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "common/rotation.h"

namespace elbowcal {
namespace {

constexpr double kMu0Over4PiUt = 0.1;  // uT m^3 / (A m^2)

// cell centres of a box divided into cells no larger than grid_m
std::vector<Eigen::Vector3d> Grid(const MagneticDisturbance& d, double shift_z_m) {
  int n[3];
  for (int i = 0; i < 3; ++i)
    n[i] = std::max(1, static_cast<int>(std::ceil(d.size_m[i] / d.grid_m - 1e-9)));
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        const int idx[3] = {i, j, k};
        Eigen::Vector3d p;
        for (int a = 0; a < 3; ++a)
          p[a] = d.center_m[a] + d.size_m[a] * ((idx[a] + 0.5) / n[a] - 0.5);
        p.z() += shift_z_m;
        out.push_back(p);
      }
  return out;
}

}  // namespace

MagneticField::MagneticField(const MagneticParams& p) {
  const double dip = p.dip_deg * kDegToRad, dec = p.declination_deg * kDegToRad;
  const Eigen::Vector3d north(std::cos(dec), std::sin(dec), 0.0);
  earth_W_ = p.earth_ut * (std::cos(dip) * north - std::sin(dip) * Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d earth_dir = earth_W_.normalized();

  std::mt19937_64 rng(p.layout_seed * 0x9E3779B97F4A7C15ull + 7);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (const MagneticDisturbance& d : p.disturbances) {
    if (d.kind == DisturbanceKind::kDipole) {
      pos_.emplace_back(d.center_m[0], d.center_m[1], d.center_m[2] + p.shift_z_m);
      moment_.push_back(p.scale *
                        Eigen::Vector3d(d.moment_am2[0], d.moment_am2[1], d.moment_am2[2]));
      min_r_.push_back(0.02);
      continue;
    }
    const std::vector<Eigen::Vector3d> cells = Grid(d, p.shift_z_m);
    const double spacing = std::min({d.grid_m, d.size_m[0], d.size_m[1], d.size_m[2]});
    for (const Eigen::Vector3d& c : cells) {
      pos_.push_back(c);
      if (d.kind == DisturbanceKind::kSteel) {
        // induced by the earth's field, spread evenly over the cells
        moment_.push_back(p.scale * d.strength_am2 / cells.size() * earth_dir);
      } else {
        // random remanence, RMS strength_am2 per dipole
        const Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
        moment_.push_back(p.scale * d.strength_am2 / std::sqrt(3.0) * dir);
      }
      min_r_.push_back(std::max(0.02, 0.5 * std::max(spacing, d.grid_m)));
    }
  }
}

Eigen::Vector3d MagneticField::DisturbanceAt(const Eigen::Vector3d& p_W) const {
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < pos_.size(); ++i) {
    const Eigen::Vector3d r = p_W - pos_[i];
    const double dist = std::max(r.norm(), min_r_[i]);
    const Eigen::Vector3d u =
        r.norm() > 0 ? Eigen::Vector3d(r / r.norm()) : Eigen::Vector3d::UnitZ();
    b += kMu0Over4PiUt * (3 * u * u.dot(moment_[i]) - moment_[i]) / (dist * dist * dist);
  }
  return b;
}

}  // namespace elbowcal
