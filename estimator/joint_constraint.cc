#include "estimator/joint_constraint.h"

#include <algorithm>

#include "estimator/internal/kernels.h"

namespace elbowcal {

SphericalAxis SphericalAxis::FromVector(const Eigen::Vector3d& j) {
  const Eigen::Vector3d n = j.normalized();
  // each representation is singular at its pole: take the one whose pole is farther from j
  return FromVector(n, std::abs(n.z()) <= std::abs(n.x()) ? kPoleZ : kPoleX);
}

SphericalAxis SphericalAxis::FromVector(const Eigen::Vector3d& j, Representation rep) {
  const Eigen::Vector3d n = j.normalized();
  SphericalAxis a;
  a.rep = rep;
  if (rep == kPoleZ) {
    a.theta = std::acos(std::clamp(n.z(), -1.0, 1.0));
    a.phi = std::atan2(n.y(), n.x());
  } else {
    a.theta = std::acos(std::clamp(n.x(), -1.0, 1.0));
    a.phi = std::atan2(n.y(), n.z());
  }
  return a;
}

Eigen::Vector3d SphericalAxis::Vector() const {
  const double st = std::sin(theta), ct = std::cos(theta), sp = std::sin(phi), cp = std::cos(phi);
  if (rep == kPoleZ) return {st * cp, st * sp, ct};
  return {ct, st * sp, st * cp};
}

Eigen::Vector3d SphericalAxis::DTheta() const {
  const double st = std::sin(theta), ct = std::cos(theta), sp = std::sin(phi), cp = std::cos(phi);
  if (rep == kPoleZ) return {ct * cp, ct * sp, -st};
  return {-st, ct * sp, ct * cp};
}

Eigen::Vector3d SphericalAxis::DPhi() const {
  const double st = std::sin(theta), sp = std::sin(phi), cp = std::cos(phi);
  if (rep == kPoleZ) return {-st * sp, st * cp, 0};
  return {0, st * cp, -st * sp};
}

bool SphericalAxis::SwitchIfNeeded() {
  if (std::abs(std::sin(theta)) >= 0.5) return false;
  *this = FromVector(Vector(), rep == kPoleZ ? kPoleX : kPoleZ);
  return true;
}

double UniformSpacing(const std::vector<double>& t) {
  const size_t n = t.size();
  if (n < 2) return 0.0;
  const double dt = (t[n - 1] - t[0]) / (n - 1);
  bool uniform = dt > 0;
  for (size_t i = 1; i < n && uniform; ++i) uniform = std::abs(t[i] - t[i - 1] - dt) <= 1e-9 * dt;
  return uniform ? dt : 0.0;
}

ConstraintData PrepareConstraintData(const Recording& rec, size_t begin, size_t end) {
  end = std::min(end, rec.size());
  begin = std::min(begin, end);
  ConstraintData d;
  if (end > begin) {
    d.t_ref_s = 0.5 * (rec.t_s[begin] + rec.t_s[end - 1]);
    d.half_window_s = 0.5 * (rec.t_s[end - 1] - rec.t_s[begin]);
  }
  const size_t n = end - begin;
  d.t_rel_s.resize(n);
  d.R_E1S1.resize(n);
  d.R_E2S2.resize(n);
  d.w_S1_E1.resize(n);
  d.w_S2_E2.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const size_t k = begin + i;
    d.t_rel_s[i] = rec.t_s[k] - d.t_ref_s;
    d.R_E1S1[i] = rec.q_E1S1[k].toRotationMatrix();
    d.R_E2S2[i] = rec.q_E2S2[k].toRotationMatrix();
    d.w_S1_E1[i] = d.R_E1S1[i] * rec.w_S1[k];
    d.w_S2_E2[i] = d.R_E2S2[i] * rec.w_S2[k];
  }
  d.uniform_dt_s = UniformSpacing(d.t_rel_s);
  return d;
}

ConstraintData ConstraintData::Slice(size_t begin, size_t end) const {
  end = std::min(end, size());
  begin = std::min(begin, end);
  ConstraintData d;
  if (end > begin) {
    const double t0 = t_rel_s[begin], t1 = t_rel_s[end - 1];
    d.t_ref_s = t_ref_s + 0.5 * (t0 + t1);
    d.half_window_s = 0.5 * (t1 - t0);
    for (size_t k = begin; k < end; ++k) d.t_rel_s.push_back(t_rel_s[k] - 0.5 * (t0 + t1));
  }
  d.R_E1S1.assign(R_E1S1.begin() + begin, R_E1S1.begin() + end);
  d.R_E2S2.assign(R_E2S2.begin() + begin, R_E2S2.begin() + end);
  d.w_S1_E1.assign(w_S1_E1.begin() + begin, w_S1_E1.begin() + end);
  d.w_S2_E2.assign(w_S2_E2.begin() + begin, w_S2_E2.begin() + end);
  d.uniform_dt_s = UniformSpacing(d.t_rel_s);
  return d;
}

std::pair<size_t, size_t> ConstraintData::Within(double t0_s, double t1_s) const {
  const size_t lo =
      std::lower_bound(t_rel_s.begin(), t_rel_s.end(), t0_s - t_ref_s) - t_rel_s.begin();
  const size_t hi =
      std::upper_bound(t_rel_s.begin(), t_rel_s.end(), t1_s - t_ref_s) - t_rel_s.begin();
  return {lo, std::max(lo, hi)};
}

FixedAxesResidual PrepareFixedAxes(const ConstraintData& d,
                                   const Eigen::Vector3d& j1,
                                   const Eigen::Vector3d& j2) {
  FixedAxesResidual f;
  const size_t n = d.size();
  f.alpha.resize(n);
  f.beta.resize(n);
  f.gamma.resize(n);
  f.dot0.resize(n);
  f.dotc.resize(n);
  f.dots.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d u = d.R_E1S1[k] * j1, v2 = d.R_E2S2[k] * j2;
    const Eigen::Vector3d p = d.w_S1_E1[k].cross(u), m = v2.cross(d.w_S2_E2[k]);
    f.alpha[k] = p.z() * v2.z() - u.z() * m.z();
    f.beta[k] = p.x() * v2.x() + p.y() * v2.y() - u.x() * m.x() - u.y() * m.y();
    f.gamma[k] = -p.x() * v2.y() + p.y() * v2.x() + u.x() * m.y() - u.y() * m.x();
    // u . Rz v2 = u_z v2_z + cos (u_x v2_x + u_y v2_y) + sin (u_y v2_x - u_x v2_y)
    f.dot0[k] = u.z() * v2.z();
    f.dotc[k] = u.x() * v2.x() + u.y() * v2.y();
    f.dots[k] = u.y() * v2.x() - u.x() * v2.y();
  }
  return f;
}

void EvaluateResiduals(const ConstraintData& d,
                       const LinearHeadingParams& p,
                       Eigen::VectorXd* e,
                       Eigen::MatrixXd* J) {
  const internal::AxesTangents ax(p.j1, p.j2);
  const size_t n = d.size();
  e->resize(n);
  if (J) J->resize(n, 6);
  SampleDerivatives s;
  for (size_t k = 0; k < n; ++k) {
    double ek;
    EvaluateSample(d, k, ax.j1, ax.j2, p.Delta(d.t_rel_s[k]), &ek, J ? &s : nullptr);
    (*e)[k] = ek;
    if (J) {
      J->row(k).head<4>() = ax.Row(s);
      (*J)(k, 4) = s.de_ddelta * d.t_rel_s[k];
      (*J)(k, 5) = s.de_ddelta;
    }
  }
}

double EvaluateNormalEquations(const ConstraintData& d,
                               const LinearHeadingParams& p,
                               Eigen::Matrix<double, 6, 6>* JtJ,
                               Eigen::Matrix<double, 6, 1>* Jte,
                               const RobustLoss& loss) {
  const internal::AxesTangents ax(p.j1, p.j2);
  const bool want = JtJ && Jte;
  // Jacobian rows in blocks, so that J^T J is a vectorized rank-k update per block
  constexpr int kBlock = 64;
  Eigen::Matrix<double, kBlock, 6> Jb;
  Eigen::Matrix<double, kBlock, 1> eb;
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  auto flush = [&](int rows) {
    H.selfadjointView<Eigen::Lower>().rankUpdate(Jb.topRows(rows).transpose());
    g.noalias() += Jb.topRows(rows).transpose() * eb.head(rows);
  };
  double cost = 0;
  SampleDerivatives s;
  internal::HeadingPhase phase(d, p.a_rad_s, p.b_rad, 0);
  int r = 0;
  for (size_t k = 0; k < d.size(); ++k, phase.Next()) {
    double ek;
    EvaluateSampleCS(d, k, ax.j1, ax.j2, phase.c(), phase.s(), &ek, want ? &s : nullptr);
    double rho = ek * ek, drho = 1.0;
    if (loss.kind != LossKind::kNone) loss.Evaluate(ek * ek, &rho, &drho);
    cost += rho;
    if (!want) continue;
    const double sw = loss.kind != LossKind::kNone ? std::sqrt(drho) : 1.0;
    Jb.row(r).head<4>() = sw * ax.Row(s);
    Jb(r, 4) = sw * s.de_ddelta * d.t_rel_s[k];
    Jb(r, 5) = sw * s.de_ddelta;
    eb[r] = sw * ek;
    if (++r == kBlock) {
      flush(r);
      r = 0;
    }
  }
  if (want) {
    if (r > 0) flush(r);
    *JtJ = H.selfadjointView<Eigen::Lower>();
    *Jte = g;
  }
  return cost;
}

}  // namespace elbowcal
