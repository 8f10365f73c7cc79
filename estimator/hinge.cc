#include "estimator/hinge.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "common/rotation.h"
#include "estimator/internal/kernels.h"
#include "estimator/internal/validate.h"

namespace elbowcal {
namespace {

// Rz(delta) x for c = cos(delta), s = sin(delta)
Eigen::Vector3d RotZ(double c, double s, const Eigen::Vector3d& x) {
  return {c * x.x() - s * x.y(), s * x.x() + c * x.y(), x.z()};
}

// R1^T Rz(delta) R2 at sample k: sensor 2's coordinates to sensor 1's through the two earth
// frames (the hinge's relative rotation)
Eigen::Matrix3d RelativeRotation(const ConstraintData& d, size_t k, double delta_rad) {
  const double c = std::cos(delta_rad), s = std::sin(delta_rad);
  Eigen::Matrix3d RzR2;
  for (int col = 0; col < 3; ++col) RzR2.col(col) = RotZ(c, s, d.R_E2S2[k].col(col));
  return d.R_E1S1[k].transpose() * RzR2;
}

// R1^T Rz R2 = A0 + cos(delta) Ac + sin(delta) As, per sample
struct HingeTerms {
  Eigen::Matrix3d a0, ac, as;
};
HingeTerms TermsAt(const ConstraintData& d, size_t k) {
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero(), Q = Eigen::Matrix3d::Identity(),
                  Z = Eigen::Matrix3d::Zero();
  P(2, 2) = 1;
  Q(2, 2) = 0;
  Z(0, 1) = -1;
  Z(1, 0) = 1;
  const Eigen::Matrix3d R1t = d.R_E1S1[k].transpose();
  return {R1t * P * d.R_E2S2[k], R1t * Q * d.R_E2S2[k], R1t * Z * d.R_E2S2[k]};
}

double Sigma1(const Eigen::Matrix3d& M) {
  return Eigen::JacobiSVD<Eigen::Matrix3d>(M).singularValues()(0);
}

// The Gauss-Newton problem on p = [theta1 phi1 theta2 phi2 a b], f = sum |r_k|^2 / 2.
class HingeLineProblem : public internal::DenseLeastSquares<6> {
 public:
  HingeLineProblem(const ConstraintData& d, const LinearHeadingParams& start) : d_(d), p_(start) {
    Linearize();
  }
  double Try(double alpha, const Vector& dx) {
    trial_ = Stepped(alpha, dx);
    trial_cost_ = Cost(trial_);
    return 0.5 * trial_cost_;
  }
  void Accept() {
    p_ = trial_;
    p_.j1.SwitchIfNeeded();
    p_.j2.SwitchIfNeeded();
    Linearize();
  }
  double StepSize(double alpha, const Vector& dx) const {
    Vector s = alpha * dx;
    s(4) *= std::max(d_.half_window_s, 1e-3);  // the slope as the change of delta it makes
    return s.norm();
  }
  const LinearHeadingParams& params() const { return p_; }

 private:
  LinearHeadingParams Stepped(double alpha, const Vector& dx) const {
    LinearHeadingParams q = p_;
    q.j1.theta += alpha * dx(0);
    q.j1.phi += alpha * dx(1);
    q.j2.theta += alpha * dx(2);
    q.j2.phi += alpha * dx(3);
    q.a_rad_s += alpha * dx(4);
    q.b_rad += alpha * dx(5);
    return q;
  }
  double Cost(const LinearHeadingParams& q) const {
    const Eigen::Vector3d j1 = q.j1.Vector(), j2 = q.j2.Vector();
    double sum = 0;
    for (size_t k = 0; k < d_.size(); ++k) {
      const double delta = q.Delta(d_.t_rel_s[k]);
      sum += (d_.R_E1S1[k] * j1 - RotZ(std::cos(delta), std::sin(delta), d_.R_E2S2[k] * j2))
                 .squaredNorm();
    }
    return sum;
  }
  void Linearize() {
    const internal::AxesTangents ax(p_.j1, p_.j2);
    H.setZero();
    g.setZero();
    cost = 0;
    for (size_t k = 0; k < d_.size(); ++k) {
      const double delta = p_.Delta(d_.t_rel_s[k]), c = std::cos(delta), s = std::sin(delta);
      const Eigen::Matrix3d& R1 = d_.R_E1S1[k];
      const Eigen::Matrix3d& R2 = d_.R_E2S2[k];
      const Eigen::Vector3d v = RotZ(c, s, R2 * ax.j2);
      const Eigen::Vector3d r = R1 * ax.j1 - v;
      const Eigen::Vector3d dr_ddelta(v.y(), -v.x(), 0.0);  // -(ez x v)
      Eigen::Matrix<double, 3, 6> J;
      J.col(0) = R1 * ax.j1_th;
      J.col(1) = R1 * ax.j1_ph;
      J.col(2) = -RotZ(c, s, R2 * ax.j2_th);
      J.col(3) = -RotZ(c, s, R2 * ax.j2_ph);
      J.col(4) = dr_ddelta * d_.t_rel_s[k];
      J.col(5) = dr_ddelta;
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
      cost += r.squaredNorm();
    }
  }

  const ConstraintData& d_;
  LinearHeadingParams p_, trial_;
  double trial_cost_ = 0;
};

// The start scan: the line (a, b) with the largest first singular value of M, over the elbow
// scan's slopes and heading_grid offsets, on at most scan_max_samples samples.
LinearHeadingParams ScanLine(const ConstraintData& d,
                             const CalibrationParams& scan,
                             const HingeParams& params) {
  const size_t n = d.size();
  const size_t stride = std::max<size_t>(1, n / std::max<size_t>(scan.scan_max_samples, 1));
  std::vector<HingeTerms> terms;
  std::vector<double> t;
  Eigen::Matrix3d a0 = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < n; k += stride) {
    terms.push_back(TermsAt(d, k));
    t.push_back(d.t_rel_s[k]);
    a0 += terms.back().a0;
  }
  std::vector<double> slopes = {0.0};
  const double window_s = std::max(2 * d.half_window_s, 1e-9);
  for (double change_deg : scan.scan_heading_change_deg) {
    const double rate = change_deg * kDegToRad / window_s;
    if (rate > scan.scan_max_rate_deg_s * kDegToRad) continue;
    slopes.push_back(rate);
    slopes.push_back(-rate);
  }
  double best = -1;
  LinearHeadingParams out;
  for (double a : slopes) {
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero(), S = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < terms.size(); ++i) {
      const double c = std::cos(a * t[i]), s = std::sin(a * t[i]);
      C += c * terms[i].ac + s * terms[i].as;
      S += c * terms[i].as - s * terms[i].ac;
    }
    for (int i = 0; i < params.heading_grid; ++i) {
      const double b = -kPi + 2 * kPi * i / params.heading_grid;
      const double sigma = Sigma1(a0 + std::cos(b) * C + std::sin(b) * S);
      if (sigma > best) {
        best = sigma;
        out.a_rad_s = a;
        out.b_rad = b;
      }
    }
  }
  std::vector<double> delta(n);
  for (size_t k = 0; k < n; ++k) delta[k] = out.Delta(d.t_rel_s[k]);
  Eigen::Vector3d j1, j2;
  HingeAxesFor(HingeMoment(d, delta), &j1, &j2);
  out.j1 = SphericalAxis::FromVector(j1);
  out.j2 = SphericalAxis::FromVector(j2);
  return out;
}

std::vector<double> LineDelta(const ConstraintData& d, const LinearHeadingParams& p) {
  std::vector<double> delta(d.size());
  for (size_t k = 0; k < d.size(); ++k) delta[k] = p.Delta(d.t_rel_s[k]);
  return delta;
}

// the jackknife standard error [rad] of the unit vectors est[c] about their mean
double JackknifeSe(const std::vector<Eigen::Vector3d>& est) {
  const double K = static_cast<double>(est.size());
  if (K < 2) return 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& e : est) mean += e;
  mean /= K;
  double sum = 0;
  for (const auto& e : est) sum += (e - mean).squaredNorm();
  return std::sqrt((K - 1) / K * sum);
}

}  // namespace

void HingeParams::Validate() const {
  const internal::FieldCheck need("hinge");
  need(heading_grid >= 8, "heading_grid", "must be at least 8");
  need(max_iterations >= 1, "max_iterations", "must be at least 1");
  need(min_hinge_rate_deg_s >= 0, "min_hinge_rate_deg_s", "must be >= 0");
  need(min_angle_spread_deg >= 0, "min_angle_spread_deg", "must be >= 0");
  need(max_misfit_deg > 0, "max_misfit_deg", "must be positive");
  need(min_axis_tilt_deg >= 0 && min_axis_tilt_deg < 90, "min_axis_tilt_deg", "must be in [0, 90)");
  need(min_mirror_tilt_deg >= 0 && min_mirror_tilt_deg < 90,
       "min_mirror_tilt_deg",
       "must be in [0, 90)");
  need(min_relative_singular_value >= 0 && min_relative_singular_value < 1,
       "min_relative_singular_value",
       "must be in [0, 1)");
}

Eigen::Matrix3d HingeMoment(const ConstraintData& d, const std::vector<double>& delta_rad) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < d.size(); ++k) M += RelativeRotation(d, k, delta_rad[k]);
  return M;
}

void HingeAxesFor(const Eigen::Matrix3d& M,
                  Eigen::Vector3d* j1_S1,
                  Eigen::Vector3d* j1_S2,
                  double* gap) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  *j1_S1 = svd.matrixU().col(0);
  *j1_S2 = svd.matrixV().col(0);
  if (j1_S1->dot(M * *j1_S2) < 0) *j1_S2 = -*j1_S2;
  const Eigen::Vector3d sv = svd.singularValues();
  if (gap) *gap = sv(0) > 0 ? 1 - 0.5 * (sv(1) + sv(2)) / sv(0) : 0;
}

HingeResult FitHingeLine(const ConstraintData& d,
                         const CalibrationParams& scan,
                         const HingeParams& params) {
  params.Validate();
  HingeResult r;
  r.t_ref_s = d.t_ref_s;
  if (d.size() < 2) return r;
  HingeLineProblem problem(d, ScanLine(d, scan, params));
  internal::GaussNewtonControls controls;
  controls.max_iterations = params.max_iterations;
  controls.cost_tolerance = scan.cost_tolerance;
  controls.step_tolerance = scan.step_tolerance;
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<HingeLineProblem, HingeLineProblem::Vector>(problem, controls);
  r.converged = out.converged;
  r.iterations = out.iterations;
  r.line = problem.params();
  {
    Eigen::Matrix<double, 6, 6> H = problem.H;
    const double w = std::max(d.half_window_s, 1e-3);
    H.row(4) /= w;
    H.col(4) /= w;
    const Eigen::Matrix<double, 6, 1> ev =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(H).eigenvalues();
    r.relative_singular_value = ev(5) > 0 ? std::sqrt(std::max(ev(0), 0.0) / ev(5)) : 0.0;
  }
  r.line.b_rad = std::remainder(r.line.b_rad, 2 * kPi);
  r.j1_S1 = r.line.j1.Vector();
  r.j1_S2 = r.line.j2.Vector();
  DiagnoseHinge(d, LineDelta(d, r.line), &r);
  return r;
}

void DiagnoseHinge(const ConstraintData& d, const std::vector<double>& delta_rad, HingeResult* r) {
  const size_t n = d.size();
  if (n == 0) return;
  double misfit2 = 0, rate2 = 0, horizontal2 = 0, cost = 0;
  for (size_t k = 0; k < n; ++k) {
    const double c = std::cos(delta_rad[k]), s = std::sin(delta_rad[k]);
    const Eigen::Vector3d u = d.R_E1S1[k] * r->j1_S1;
    const Eigen::Vector3d v = RotZ(c, s, d.R_E2S2[k] * r->j1_S2);
    const double chord = (u - v).norm();
    cost += chord * chord;
    misfit2 += std::pow(2 * std::asin(std::min(1.0, 0.5 * chord)), 2);
    rate2 += std::pow((d.w_S1_E1[k] - RotZ(c, s, d.w_S2_E2[k])).dot(u), 2);
    horizontal2 += u.x() * u.x() + u.y() * u.y();
  }
  r->cost = cost;
  r->rms_misfit_deg = std::sqrt(misfit2 / n) * kRadToDeg;
  r->rms_rate_deg_s = std::sqrt(rate2 / n) * kRadToDeg;
  r->axis_tilt_deg = std::asin(std::min(1.0, std::sqrt(horizontal2 / n))) * kRadToDeg;
  // sigma2 / sigma1 of M is |mean exp(i angle)|: the circular spread sqrt(-2 ln R)
  const Eigen::Vector3d sv =
      Eigen::JacobiSVD<Eigen::Matrix3d>(HingeMoment(d, delta_rad)).singularValues();
  const double R = sv(0) > 0 ? std::clamp(0.5 * (sv(1) + sv(2)) / sv(0), 1e-12, 1.0) : 1.0;
  r->angle_spread_deg = std::sqrt(-2 * std::log(R)) * kRadToDeg;
  double mirror2 = 0;
  for (size_t k = 0; k < n; ++k) {
    const double c = std::cos(delta_rad[k] + kPi), s = std::sin(delta_rad[k] + kPi);
    const double chord = (d.R_E1S1[k] * r->j1_S1 + RotZ(c, s, d.R_E2S2[k] * r->j1_S2)).norm();
    mirror2 += std::pow(2 * std::asin(std::min(1.0, 0.5 * chord)), 2);
  }
  r->mirror_misfit_deg = std::sqrt(mirror2 / n) * kRadToDeg;
}

FixedAxesResidual PrepareHingeFixedAxes(const ConstraintData& d,
                                        const Eigen::Vector3d& j1_S1,
                                        const Eigen::Vector3d& j1_S2) {
  FixedAxesResidual f;
  const size_t n = d.size();
  for (auto* v : {&f.alpha, &f.beta, &f.gamma, &f.dot0, &f.dotc, &f.dots}) v->resize(n);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d u = d.R_E1S1[k] * j1_S1, v = d.R_E2S2[k] * j1_S2;
    // ez . (u x Rz v) = cos (u_x v_y - u_y v_x) + sin (u_x v_x + u_y v_y)
    f.alpha[k] = 0;
    f.beta[k] = u.x() * v.y() - u.y() * v.x();
    f.gamma[k] = u.x() * v.x() + u.y() * v.y();
    f.dot0[k] = u.z() * v.z();
    f.dotc[k] = u.x() * v.x() + u.y() * v.y();
    f.dots[k] = u.y() * v.x() - u.x() * v.y();
  }
  return f;
}

Eigen::Vector3d PerpendicularTo(const Eigen::Vector3d& axis) {
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  int least;
  axis.cwiseAbs().minCoeff(&least);
  e(least) = 1;
  return axis.cross(e).normalized();
}

std::vector<double> HingeAngleDeg(const ConstraintData& d,
                                  const Eigen::Vector3d& j1_S1,
                                  const Eigen::Vector3d& j1_S2,
                                  const std::vector<double>& delta_rad,
                                  size_t zero_index) {
  const size_t n = d.size();
  std::vector<double> out(n);
  if (n == 0) return out;
  zero_index = std::min(zero_index, n - 1);
  auto relative = [&](size_t k) { return RelativeRotation(d, k, delta_rad[k]); };
  // a direction perpendicular to the axis in S2, and where it points at the zero sample in S1
  const Eigen::Vector3d x2 = PerpendicularTo(j1_S2);
  auto perpendicular = [&](const Eigen::Vector3d& w) {
    return Eigen::Vector3d(w - w.dot(j1_S1) * j1_S1);
  };
  const Eigen::Vector3d x1 = perpendicular(relative(zero_index) * x2).normalized();
  const Eigen::Vector3d y1 = j1_S1.cross(x1);
  double prev = 0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d w = perpendicular(relative(k) * x2);
    double angle = std::atan2(w.dot(y1), w.dot(x1));
    if (k > 0) angle = prev + std::remainder(angle - prev, 2 * kPi);  // continuous
    out[k] = prev = angle;
  }
  const double zero = out[zero_index];
  for (double& a : out) a = (a - zero) * kRadToDeg;
  return out;
}

AxisSpread HingeAxisSpread(const ConstraintData& d,
                           const std::vector<double>& delta_rad,
                           const std::vector<double>& angle_deg,
                           int clusters,
                           std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>* fold_axes) {
  AxisSpread out;
  const size_t n = d.size();
  if (clusters < 2 || n < static_cast<size_t>(4 * clusters)) return out;
  std::vector<Eigen::Matrix3d> per(n);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < n; ++k) {
    per[k] = RelativeRotation(d, k, delta_rad[k]);
    M += per[k];
  }
  Eigen::Vector3d j1, j2;
  HingeAxesFor(M, &j1, &j2);
  // cluster[k]: by time, then by angle quantile
  double worst = -1;
  auto spread_of = [&](const std::vector<int>& cluster) {
    std::vector<Eigen::Matrix3d> part(clusters, Eigen::Matrix3d::Zero());
    for (size_t k = 0; k < n; ++k) part[cluster[k]] += per[k];
    std::vector<Eigen::Vector3d> e1, e2;
    for (int c = 0; c < clusters; ++c) {
      Eigen::Vector3d a1, a2;
      HingeAxesFor(M - part[c], &a1, &a2);
      if (a1.dot(j1) < 0) {
        a1 = -a1;
        a2 = -a2;
      }
      e1.push_back(a1);
      e2.push_back(a2);
    }
    const double se = std::max(JackknifeSe(e1), JackknifeSe(e2)) * kRadToDeg;
    if (fold_axes && se > worst) {
      worst = se;
      fold_axes->clear();
      for (int c = 0; c < clusters; ++c) fold_axes->emplace_back(e1[c], e2[c]);
    }
    return se;
  };
  std::vector<int> cluster(n);
  for (size_t k = 0; k < n; ++k) cluster[k] = static_cast<int>(k * clusters / n);
  out.time_deg = spread_of(cluster);
  if (angle_deg.size() == n) {
    std::vector<size_t> order(n);
    for (size_t k = 0; k < n; ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return angle_deg[a] < angle_deg[b];
    });
    for (size_t i = 0; i < n; ++i) cluster[order[i]] = static_cast<int>(i * clusters / n);
    out.fe_deg = spread_of(cluster);
  }
  return out;
}

}  // namespace elbowcal
