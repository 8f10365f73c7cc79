// The kinematic constraint of the 2-DoF elbow in angular rates, sections 2.1 to 2.3 of Laidig,
// Mueller, Seel 2017 ("the seed"), with its analytic derivatives.
//
// Frames: S1, S2 sensor frames; E1, E2 the two sensors' earth frames (z up), which differ by the
// heading offset delta: q_E1S2 = Rz(delta) * q_E2S2, eq. (1). Per sample k, with
// R1 = R(q_E1S1), R2 = R(q_E2S2), Rz = Rz(delta_k):
//
//   w_rel  = R1 w_S1 - Rz R2 w_S2                  relative angular rate in E1      eq. (4)
//   j_n    = (R1 j1_S1) x (Rz R2 j2_S2)            normal of the joint axes plane   eq. (4)
//   e_k    = w_rel . j_n                           the residual                      eq. (8)
//
// and the analytic derivatives (product rule; d(Rz x)/d delta = ez x (Rz x), Rodrigues):
//
//   de/dj1_S1  = R1^T (v x w_rel),                 v = Rz R2 j2_S2, u = R1 j1_S1
//   de/dj2_S2  = R2^T Rz^T (w_rel x u)
//   de/ddelta  = -(ez x Rz R2 w_S2) . j_n + w_rel . (u x (ez x v))
//
// The axes are parametrized by spherical coordinates, eq. (6) or (7), switching whenever
// |sin theta| < 0.5; delta(t) = a (t - t_ref) + b, eq. (5), t_ref the middle of the window.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "common/recording.h"
#include "estimator/options.h"

namespace elbowcal {

// A unit axis in spherical coordinates: eq. (6) j = [s(th)c(ph), s(th)s(ph), c(th)] (kPoleZ) or
// eq. (7) j = [c(th), s(th)s(ph), s(th)c(ph)] (kPoleX).
struct SphericalAxis {
  enum Representation { kPoleZ = 0, kPoleX = 1 };
  Representation rep = kPoleZ;
  double theta = 0;
  double phi = 0;

  static SphericalAxis FromVector(const Eigen::Vector3d& j);  // picks the better-conditioned one
  static SphericalAxis FromVector(const Eigen::Vector3d& j, Representation rep);
  Eigen::Vector3d Vector() const;
  Eigen::Vector3d DTheta() const;  // dj/dtheta
  Eigen::Vector3d DPhi() const;    // dj/dphi
  // re-expresses the same axis in the other representation when |sin theta| < 0.5, the seed's
  // rule against the singularity dj/dphi = 0; returns whether it switched
  bool SwitchIfNeeded();
};

// The measurements rearranged for the constraint: per sample R1, R2 and the rates in earth
// coordinates, all of which do not depend on the parameters (computed once).
struct ConstraintData {
  double t_ref_s = 0;                    // heading model reference time (middle of the window)
  double half_window_s = 0;              // half the window length [s]
  std::vector<double> t_rel_s;           // t - t_ref
  std::vector<Eigen::Matrix3d> R_E1S1;   // R(q_E1S1)
  std::vector<Eigen::Matrix3d> R_E2S2;   // R(q_E2S2)
  std::vector<Eigen::Vector3d> w_S1_E1;  // R_E1S1 w_S1
  std::vector<Eigen::Vector3d> w_S2_E2;  // R_E2S2 w_S2
  double uniform_dt_s = 0;  // the sample spacing when it is uniform (to 1e-9 relative), else 0
  size_t size() const { return t_rel_s.size(); }
  // samples [begin, end) as data of their own (t_ref their middle), copied rather than prepared
  // again from the recording
  ConstraintData Slice(size_t begin, size_t end) const;
  // the index range of the samples with t_ref + t_rel in [t0, t1]
  std::pair<size_t, size_t> Within(double t0_s, double t1_s) const;
};

// the spacing of the times t when it is uniform to 1e-9 relative, else 0
double UniformSpacing(const std::vector<double>& t);

// samples [begin, end) of a recording; end = -1: to the end
ConstraintData PrepareConstraintData(const Recording& rec,
                                     size_t begin = 0,
                                     size_t end = size_t(-1));

// With the axes fixed the residual is a trigonometric polynomial of first order in delta:
//   e_k(delta) = alpha_k + beta_k cos(delta) + gamma_k sin(delta),
// from e = (w1 x u) . Rz v2 - u . Rz (v2 x w2) and Rz = ez ez^T + cos (I - ez ez^T) + sin [ez]x
// (w1 = R1 w_S1, u = R1 j1_S1, v2 = R2 j2_S2, w2 = R2 w_S2). What heading tracking iterates on.
// So is the cosine of the axes' angle, sin(carrying angle) of the seed's Fig. 1 (constant for a
// 2-DoF joint): u . Rz(delta) v2 = dot0_k + dotc_k cos(delta) + dots_k sin(delta).
struct FixedAxesResidual {
  std::vector<double> alpha, beta, gamma;
  std::vector<double> dot0, dotc, dots;
};
FixedAxesResidual PrepareFixedAxes(const ConstraintData& d,
                                   const Eigen::Vector3d& j1_S1,
                                   const Eigen::Vector3d& j2_S2);

// The parameters of the seed's calibration, Phi = [theta1 phi1 theta2 phi2 a b].
struct LinearHeadingParams {
  SphericalAxis j1;
  SphericalAxis j2;
  double a_rad_s = 0;  // heading offset rate
  double b_rad = 0;    // heading offset at t_ref
  double Delta(double t_rel_s) const { return a_rad_s * t_rel_s + b_rad; }
};

// A robust loss rho(s) of the squared residual s = e^2, as in Ceres: none (rho = s), Huber
// (rho = s for s <= c^2, 2 c sqrt(s) - c^2 beyond) or Cauchy (rho = c^2 log(1 + s / c^2)), with
// scale c [rad/s]. Gauss-Newton on sum rho(e^2) is iteratively reweighted least squares with
// weights rho'(e^2).
struct RobustLoss {
  LossKind kind = LossKind::kNone;
  double scale = 0.05;
  static RobustLoss Make(LossKind kind, double scale) { return {kind, scale}; }
  void Evaluate(double s, double* rho, double* drho) const {
    const double c2 = scale * scale;
    if (kind == LossKind::kHuber && s > c2) {
      const double r = std::sqrt(s);
      *rho = 2 * scale * r - c2;
      *drho = scale / r;
    } else if (kind == LossKind::kCauchy) {
      *rho = c2 * std::log1p(s / c2);
      *drho = 1.0 / (1.0 + s / c2);
    } else {
      *rho = s;
      *drho = 1.0;
    }
  }
};

// Residuals e (N) and Jacobian J (N x 6, columns theta1 phi1 theta2 phi2 a b), eq. (9).
void EvaluateResiduals(const ConstraintData& d,
                       const LinearHeadingParams& p,
                       Eigen::VectorXd* e,
                       Eigen::MatrixXd* J);

// Sum of squared residuals, and optionally the Gauss-Newton normal equations J^T J, J^T e,
// accumulated without forming J.
// With a robust loss: sum rho(e_k^2), J^T W J and J^T W e with W = diag(rho'(e_k^2)).
double EvaluateNormalEquations(const ConstraintData& d,
                               const LinearHeadingParams& p,
                               Eigen::Matrix<double, 6, 6>* JtJ,
                               Eigen::Matrix<double, 6, 1>* Jte,
                               const RobustLoss& loss = {});

}  // namespace elbowcal
