// The forward information filter and Rauch-Tung-Striebel pass of the heading smoother and the
// joint refinement (estimator/internal/heading_blocks.h, RunRts): on the linear-Gaussian model
// the blocks define, its smoothed states and covariances are the exact posterior of all states
// given all blocks' information, which a dense solve over the stacked states gives directly.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "estimator/internal/heading_blocks.h"

namespace elbowcal::internal {
namespace {

TEST(HeadingRtsTest, TheSmoothedStatesAreTheExactPosterior) {
  constexpr size_t kBlocks = 9;
  Blocks b;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> step(0.3, 0.7), u(-1, 1);
  double t = 0;
  for (size_t i = 0; i < kBlocks; ++i) {
    b.t.push_back(t += step(rng));
    b.after_gap.push_back(i == 6);  // a gap before block 6: its jump enters there whole
  }
  std::vector<bool> jumps(kBlocks, false);
  jumps[3] = jumps[6] = true;
  const Transition transition(b, 0.02, &jumps, 0.5);
  // each block's information: a random positive semi-definite Y and a y; block 4 has none
  std::vector<Mat3> Y(kBlocks);
  std::vector<Vec3> y(kBlocks);
  for (size_t i = 0; i < kBlocks; ++i) {
    Eigen::Matrix<double, 3, 2> H;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 2; ++c) H(r, c) = u(rng);
    Y[i] = i == 4 ? Mat3::Zero() : Mat3(H * H.transpose() * 5);
    y[i] = i == 4 ? Vec3::Zero() : Vec3(u(rng), u(rng), u(rng));
  }
  const Vec3 prior(0.1, -0.05, 0.3);
  const Mat3 P0 = Vec3(1.0, 0.2, 0.5).asDiagonal();
  RtsPass<Vec3> pass(kBlocks);
  RunRts(
      transition,
      prior,
      P0,
      [&](size_t i, Mat3* Yi, Vec3* yi) {
        *Yi = Y[i];
        *yi = y[i];
        return i != 4;
      },
      true,
      &pass);

  // the stacked states X = A z, z = [x0, w1 .. w_n-1] with x_i = F_i x_i-1 + w_i
  constexpr int n = 3 * kBlocks;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n), Cz = Eigen::MatrixXd::Zero(n, n);
  Cz.block<3, 3>(0, 0) = P0;
  A.block<3, 3>(0, 0).setIdentity();
  for (size_t i = 1; i < kBlocks; ++i) {
    Mat3 F = Mat3::Identity();
    F(0, 1) = transition.h[i];
    A.block(3 * i, 0, 3, n) = F * A.block(3 * (i - 1), 0, 3, n);
    A.block<3, 3>(3 * i, 3 * i).setIdentity();
    Cz.block<3, 3>(3 * i, 3 * i) = transition.Predict(Mat3::Zero(), i);  // the process noise
  }
  Eigen::VectorXd z0 = Eigen::VectorXd::Zero(n);
  z0.head<3>() = prior;
  const Eigen::VectorXd mu = A * z0;
  const Eigen::MatrixXd Sigma = A * Cz * A.transpose();
  Eigen::MatrixXd Yb = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd yb(n);
  for (size_t i = 0; i < kBlocks; ++i) {
    Yb.block<3, 3>(3 * i, 3 * i) = Y[i];
    yb.segment<3>(3 * i) = y[i];
  }
  // the posterior without inverting Sigma (singular: sin(beta) is constant)
  const Eigen::MatrixXd K = (Eigen::MatrixXd::Identity(n, n) + Yb * Sigma).inverse();
  const Eigen::VectorXd mean = mu + Sigma * K * (yb - Yb * mu);
  const Eigen::MatrixXd cov = Sigma * K;
  for (size_t i = 0; i < kBlocks; ++i) {
    EXPECT_LT((pass.smoothed[i] - mean.segment<3>(3 * i)).norm(), 1e-9) << "block " << i;
    EXPECT_LT((pass.P_smoothed[i] - cov.block<3, 3>(3 * i, 3 * i)).norm(), 1e-9) << "block " << i;
  }
}

}  // namespace
}  // namespace elbowcal::internal
