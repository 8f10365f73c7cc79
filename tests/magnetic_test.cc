// The simulated magnetic field: the earth's and its disturbances.
#include "sim/magnetic.h"

#include <gtest/gtest.h>

#include "common/rotation.h"
#include "sim/simulator.h"

namespace elbowcal {
namespace {

TEST(MagneticFieldTest, DipoleFieldIsTheTextbooks) {
  // on the axis of a dipole m = 1 A m^2 along z, 0.5 m away: B = 0.1 * 2 m / r^3 = 1.6 uT along z;
  // in its equatorial plane: -0.1 m / r^3 = -0.8 uT
  MagneticParams p;
  MagneticDisturbance d;
  d.kind = DisturbanceKind::kDipole;
  d.center_m = {0, 0, 1};
  d.moment_am2 = {0, 0, 1};
  p.disturbances.push_back(d);
  const MagneticField f(p);
  EXPECT_NEAR(f.DisturbanceAt({0, 0, 1.5}).z(), 1.6, 1e-12);
  EXPECT_NEAR(f.DisturbanceAt({0.5, 0, 1}).z(), -0.8, 1e-12);
  EXPECT_NEAR(f.earth_W().norm(), p.earth_ut, 1e-12);
  EXPECT_NEAR(std::asin(-f.earth_W().z() / f.earth_W().norm()) * kRadToDeg, p.dip_deg, 1e-9);
}

TEST(MagneticFieldTest, TheSimulatedMagnetometerSeesTheRoomsFieldAtTheSensor) {
  Scenario sc = LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  sc.mounting.s1.soft_tissue_deg = sc.mounting.s2.soft_tissue_deg = 0;
  const Simulation sim = Simulate(sc);
  const MagneticField field(sc.magnetic);
  for (size_t k = 0; k < sim.truth.t_s.size(); k += 97) {
    const Eigen::Vector3d expected = sim.truth.q_ES2[k].conjugate() *
                                     (field.earth_W() + field.DisturbanceAt(sim.truth.p_WS2[k]));
    EXPECT_LT((sim.truth.mag_S2[k] - expected).norm(), 1e-9) << "sample " << k;
  }
  EXPECT_EQ(sim.truth.orientation_source, "fusion9d");
  EXPECT_TRUE(sim.recording.has_acc() && sim.recording.has_mag());
}

TEST(MagneticFieldTest, TheLabsDisturbanceGrowsTowardsTheTableAndFloor) {
  // the heading error of a level sensor: a few degrees a metre above the floor, tens of degrees
  // close to the floor and to the table top
  const Scenario sc =
      LoadScenario(std::string(ELBOWCAL_SOURCE_DIR) + "/scenarios/magnetic_lab.yaml");
  const MagneticField f(sc.magnetic);
  auto heading_error_deg = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d b = f.earth_W() + f.DisturbanceAt(p);
    return std::abs(std::atan2(b.y(), b.x()) - std::atan2(f.earth_W().y(), f.earth_W().x())) *
           kRadToDeg;
  };
  double far = 0, near_floor = 0;
  // away from the table (x 0.1 to 0.9, y -0.7 to 0.5) and the cabinet
  for (double x : {-0.6, -0.3}) {
    for (double y : {0.3, 0.6}) {
      far = std::max(far, heading_error_deg({x, y, 1.0}));
      near_floor = std::max(near_floor, heading_error_deg({x, y, 0.05}));
    }
  }
  double near_table = 0;
  for (double x : {0.3, 0.5, 0.7})
    near_table = std::max(near_table, heading_error_deg({x, 0.0, 0.85}));
  EXPECT_GT(near_table, 10.0);
  EXPECT_LT(far, 8.0);
  EXPECT_GT(far, 0.3);
  EXPECT_GT(near_floor, 10.0);
}

}  // namespace
}  // namespace elbowcal
