#include "estimator/calibration.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/check.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/internal/kernels.h"
#include "estimator/internal/validate.h"

namespace elbowcal {

void CalibrationParams::Validate() const {
  const internal::FieldCheck need("calibration");
  need(loss_scale_rad_s > 0, "loss_scale_rad_s", "must be positive");
  need(max_iterations >= 1, "max_iterations", "must be at least 1");
  need(cost_tolerance >= 0 && step_tolerance >= 0,
       "cost_tolerance/step_tolerance",
       "must not be negative");
  need(heading_grid >= 1, "heading_grid", "must be at least 1");
  need(scan_als_iterations >= 1, "scan_als_iterations", "must be at least 1");
  need(scan_als_continued_iterations >= 0, "scan_als_continued_iterations", "must not be negative");
  need(scan_fresh_every >= 1, "scan_fresh_every", "must be at least 1 (it divides)");
  need(max_starts >= 1, "max_starts", "must be at least 1");
  need(race_iterations >= 1 && race_factor >= 1,
       "race_iterations/race_factor",
       "must be at least 1");
  need(scan_max_samples >= 10, "scan_max_samples", "must be at least 10");
  need(scan_blocks >= 1, "scan_blocks", "must be at least 1");
  need(scan_max_rate_deg_s > 0, "scan_max_rate_deg_s", "must be positive");
  need(min_duration_s >= 0, "min_duration_s", "must not be negative");
  need(min_relative_singular_value >= 0, "min_relative_singular_value", "must not be negative");
  need(min_abs_carrying_deg >= 0 && max_abs_carrying_deg > min_abs_carrying_deg &&
           max_abs_carrying_deg <= 90,
       "min_abs_carrying_deg/max_abs_carrying_deg",
       "must satisfy 0 <= min < max <= 90");
  need(max_axis_spread_deg > 0, "max_axis_spread_deg", "must be positive");
  need(max_relative_residual > 0 && max_residual_to_noise > 0,
       "max_relative_residual/max_residual_to_noise",
       "must be positive");
}
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d S;
  S << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return S;
}

LinearHeadingParams FromVectors(const Eigen::Vector3d& j1,
                                const Eigen::Vector3d& j2,
                                double a,
                                double b) {
  LinearHeadingParams p;
  p.j1 = SphericalAxis::FromVector(j1);
  p.j2 = SphericalAxis::FromVector(j2);
  p.a_rad_s = a;
  p.b_rad = b;
  return p;
}

// Alternating minimization of the ratio x^T Q x / x^T N x over x = vec(j1 j2^T): with one axis
// fixed, numerator and denominator are 3 x 3 forms in the other, and the ratio is minimized by
// the smallest generalized eigenvector. *j2 holds the initial guess.
void RankOneMinimum(const Eigen::Matrix<double, 9, 9>& Q,
                    const Eigen::Matrix<double, 9, 9>& N,
                    int iterations,
                    double* cost,
                    Eigen::Vector3d* j1,
                    Eigen::Vector3d* j2) {
  // smallest generalized eigenpair of (A, B), B positive definite, through B = L L^T and the
  // closed-form 3 x 3 symmetric eigensolver
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  auto smallest = [&eig](const Eigen::Matrix3d& A, const Eigen::Matrix3d& B, double* lambda) {
    const Eigen::LLT<Eigen::Matrix3d> llt(B);
    const Eigen::Matrix3d L = llt.matrixL();
    const Eigen::Matrix3d Li = L.triangularView<Eigen::Lower>().solve(Eigen::Matrix3d::Identity());
    eig.computeDirect(Li * A * Li.transpose());
    *lambda = eig.eigenvalues()(0);
    return Eigen::Vector3d(
        L.transpose().triangularView<Eigen::Upper>().solve(eig.eigenvectors().col(0)).normalized());
  };
  // x[i + 3 j] = j1_i j2_j: contract the forms with one of the axes
  auto with_j2 = [&](const Eigen::Matrix<double, 9, 9>& F) {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    for (int j = 0; j < 3; ++j)
      for (int jj = 0; jj < 3; ++jj) A += (*j2)[j] * (*j2)[jj] * F.block<3, 3>(3 * j, 3 * jj);
    return A;
  };
  auto with_j1 = [&](const Eigen::Matrix<double, 9, 9>& F) {
    Eigen::Matrix3d B;
    for (int j = 0; j < 3; ++j)
      for (int jj = 0; jj < 3; ++jj) B(j, jj) = j1->dot(F.block<3, 3>(3 * j, 3 * jj) * *j1);
    return B;
  };
  for (int it = 0; it < iterations; ++it) {
    *j1 = smallest(with_j2(Q), with_j2(N), cost);
    *j2 = smallest(with_j1(Q), with_j1(N), cost);
  }
}

// First weights for a robust scan, before any residual exists: a Hampel filter on each gyro
// axis (a sample further than 6 scaled MADs from the median of its +-2 neighbours is a spike,
// weight 0); the residual-based reweighting takes over after the first solve.
std::vector<double> SpikeWeights(const ConstraintData& d) {
  const size_t n = d.size();
  std::vector<double> w(n, 1.0);
  if (n < 5) return w;
  std::vector<double> dev;
  dev.reserve(n);
  auto jump = [&](const std::vector<Eigen::Vector3d>& rate, size_t k) {
    double worst = 0;
    for (int a = 0; a < 3; ++a) {
      const double m =
          Median5(rate[k - 2][a], rate[k - 1][a], rate[k][a], rate[k + 1][a], rate[k + 2][a]);
      worst = std::max(worst, std::abs(rate[k][a] - m));
    }
    return worst;
  };
  std::vector<double> j1(n, 0.0), j2(n, 0.0);
  for (size_t k = 2; k + 2 < n; ++k) {
    j1[k] = jump(d.w_S1_E1, k);
    j2[k] = jump(d.w_S2_E2, k);
    dev.push_back(std::max(j1[k], j2[k]));
  }
  const double mad = 1.4826 * Median(std::move(dev));
  for (size_t k = 2; k + 2 < n; ++k)
    if (std::max(j1[k], j2[k]) > 6 * std::max(mad, 1e-6)) w[k] = 0.0;
  return w;
}

using Mat27 = Eigen::Matrix<double, 27, 27>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

// A 27 x 27 moment matrix of m = [m0 mc ms] (three 9-vectors) as a 9 x 9 form in x at delta:
// F(delta) = A + c^2 B + s^2 C + c D + s E + cs F, c = cos(delta), s = sin(delta).
struct TrigForm {
  Mat9 A, B, C, D, E, F;
  explicit TrigForm(const Mat27& lower) {
    const Mat27 S = lower.selfadjointView<Eigen::Lower>();
    A = S.block<9, 9>(0, 0);
    B = S.block<9, 9>(9, 9);
    C = S.block<9, 9>(18, 18);
    D = S.block<9, 9>(0, 9) + S.block<9, 9>(9, 0);
    E = S.block<9, 9>(0, 18) + S.block<9, 9>(18, 0);
    F = S.block<9, 9>(9, 18) + S.block<9, 9>(18, 9);
  }
  TrigForm() = default;
  static TrigForm Zero() {
    TrigForm z;
    z.A = z.B = z.C = z.D = z.E = z.F = Mat9::Zero();
    return z;
  }
  Mat9 At(double c, double s) const {
    return A + c * c * B + s * s * C + c * D + s * E + c * s * F;
  }
  // adds weight * f at delta = b + theta, written as a form in b: with c = cb ct - sb st and
  // s = sb ct + cb st, collect the terms in cb^2, sb^2, cb sb, cb, sb
  void AccumulateShifted(const TrigForm& f, double ct, double st, double weight) {
    A += weight * f.A;
    B += weight * (ct * ct * f.B + st * st * f.C + ct * st * f.F);
    C += weight * (st * st * f.B + ct * ct * f.C - ct * st * f.F);
    F += weight * (2 * ct * st * (f.C - f.B) + (ct * ct - st * st) * f.F);
    D += weight * (ct * f.D + st * f.E);
    E += weight * (-st * f.D + ct * f.E);
  }
};

// One time block of the scan: the forms of the residual's and of u . v's moments, the block's
// mean time and its weight.
struct ScanBlock {
  TrigForm residual, dot;
  double t;
  double n;
};

// Rz(delta) = P0 + cos(delta) Pc + sin(delta) Ps; the moments of m_k = vec([M0_k Mc_k Ms_k]),
// M_i = R1^T (P_i [w2]x - [w1]x P_i) R2, so that e_k = vec(M0 + c Mc + s Ms) . vec(j1 j2^T), and
// of c_k = vec(R1^T P_i R2) (u . v = c_k(delta) . x), accumulated per time block (delta held
// constant within a block, at its centre) so that a heading slope can be scanned too; at most
// options.scan_max_samples samples, evenly strided
std::vector<ScanBlock> ScanMoments(const ConstraintData& d,
                                   const CalibrationParams& options,
                                   const std::vector<double>& weights) {
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
  const Eigen::Matrix3d P0 = ez * ez.transpose();
  const Eigen::Matrix3d Pc = Eigen::Matrix3d::Identity() - P0;
  const Eigen::Matrix3d Ps = Skew(ez);
  const Eigen::Matrix3d* P[3] = {&P0, &Pc, &Ps};
  const double T = 2 * d.half_window_s;
  const int n_blocks = std::clamp(static_cast<int>(std::lround(T)), 1, options.scan_blocks);
  struct Moments {
    Mat27 S = Mat27::Zero();  // of m_k (the residual)
    Mat27 C = Mat27::Zero();  // of c_k
    double t_sum = 0;
    double n = 0;  // sum of the sample weights
  };
  std::vector<Moments> blocks(n_blocks);
  const size_t stride =
      std::max<size_t>(1, d.size() / std::max<size_t>(1, options.scan_max_samples));
  // columns gathered per time block, added to the moments as one rank-k update each
  constexpr int kCols = 64;
  Eigen::Matrix<double, 27, kCols> Mb, Cb;
  int cols = 0, current = 0;
  auto flush = [&] {
    if (cols == 0) return;
    blocks[current].S.selfadjointView<Eigen::Lower>().rankUpdate(Mb.leftCols(cols));
    blocks[current].C.selfadjointView<Eigen::Lower>().rankUpdate(Cb.leftCols(cols));
    cols = 0;
  };
  for (size_t k = 0; k < d.size(); k += stride) {
    const int bi =
        T > 0 ? std::min(n_blocks - 1, static_cast<int>((d.t_rel_s[k] + 0.5 * T) / T * n_blocks))
              : 0;
    if (bi != current || cols == kCols) {
      flush();
      current = bi;
    }
    const Eigen::Matrix3d W1 = Skew(d.w_S1_E1[k]), W2 = Skew(d.w_S2_E2[k]);
    const Eigen::Matrix3d R1t = d.R_E1S1[k].transpose();
    // a sample weight w enters both moments as sqrt(w) on the columns
    const double sw = weights.empty() ? 1.0 : std::sqrt(weights[k]);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Matrix3d R1tP = R1t * *P[i];
      const Eigen::Matrix3d M = (R1tP * W2 - R1t * W1 * *P[i]) * d.R_E2S2[k];
      const Eigen::Matrix3d C = R1tP * d.R_E2S2[k];
      Mb.col(cols).segment<9>(9 * i) = sw * Eigen::Map<const Eigen::Matrix<double, 9, 1>>(M.data());
      Cb.col(cols).segment<9>(9 * i) = sw * Eigen::Map<const Eigen::Matrix<double, 9, 1>>(C.data());
    }
    ++cols;
    blocks[bi].t_sum += sw * sw * d.t_rel_s[k];
    blocks[bi].n += sw * sw;
  }
  flush();
  std::vector<ScanBlock> forms;
  for (const Moments& b : blocks)
    if (b.n > 1e-12) forms.push_back({TrigForm(b.S), TrigForm(b.C), b.t_sum / b.n, b.n});
  return forms;
}

// the heading slopes scanned [rad/s]: zero and +-change / T for each of
// options.scan_heading_change_deg within options.scan_max_rate_deg_s, ascending
std::vector<double> ScanSlopes(double T, const CalibrationParams& options) {
  std::vector<double> slopes = {0.0};
  if (T > 0) {
    for (double change_deg : options.scan_heading_change_deg) {
      if (change_deg / T > options.scan_max_rate_deg_s) continue;
      slopes.push_back(change_deg * kDegToRad / T);
      slopes.push_back(-change_deg * kDegToRad / T);
    }
  }
  std::sort(slopes.begin(), slopes.end());
  return slopes;
}

// The best rank-one x = vec(j1 j2^T) at each point of a (slope, offset) grid, offset b =
// -pi + 2 pi ib / nb. (The forms' own smallest eigenvector is useless here: near-rotation
// matrices X also make them small, since e vanishes for X = R1^T Rz R2 whenever the relative
// orientation is constant.)
struct ScanGrid {
  struct Point {
    double cost = std::numeric_limits<double>::infinity();
    Eigen::Vector3d j1 = Eigen::Vector3d::Zero(), j2 = Eigen::Vector3d::Zero();
  };
  std::vector<double> slopes;
  int nb = 0;
  std::vector<Point> points;  // points[ia * nb + ib]
  double Offset(int ib) const { return -kPi + 2 * kPi * ib / nb; }
};

ScanGrid EvaluateScanGrid(const std::vector<ScanBlock>& forms,
                          std::vector<double> slopes,
                          const CalibrationParams& options) {
  ScanGrid grid;
  grid.slopes = std::move(slopes);
  grid.nb = std::max(4, options.heading_grid);
  const int na = static_cast<int>(grid.slopes.size()), nb = grid.nb;
  grid.points.resize(na * nb);
  double n_samples = 0;
  for (const ScanBlock& f : forms) n_samples += f.n;
  for (int ia = 0; ia < na; ++ia) {
    // the blocks merged into one form in the offset b for this slope
    TrigForm residual = TrigForm::Zero(), dot = TrigForm::Zero();
    for (const ScanBlock& f : forms) {
      const double theta = grid.slopes[ia] * f.t;
      residual.AccumulateShifted(f.residual, std::cos(theta), std::sin(theta), 1.0);
      dot.AccumulateShifted(f.dot, std::cos(theta), std::sin(theta), 1.0);
    }
    for (int ib = 0; ib < nb; ++ib) {
      const double c = std::cos(grid.Offset(ib)), s = std::sin(grid.Offset(ib));
      // Q: sum of e_k^2; N: sum of |j_n|^2 = sum (1 - (u . v)^2), the normalization that keeps
      // the scan away from the trivial u || v, where j_n and so e vanish whatever the motion
      const Mat9 Q = residual.At(c, s);
      const Mat9 N = n_samples * Mat9::Identity() - dot.At(c, s);
      // continued from the previous offset (few steps: it starts close), and every
      // scan_fresh_every offsets also from a coordinate axis (cycled), which finds new branches
      ScanGrid::Point& best = grid.points[ia * nb + ib];
      best = ScanGrid::Point{};  // cost infinite, axes zero
      for (int init = 0; init < 2; ++init) {
        const bool fresh = init == 0;
        if (fresh && ib % options.scan_fresh_every != 0 && ib > 0) continue;
        if (!fresh && ib == 0) continue;
        ScanGrid::Point g = {
            0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Unit((ib / options.scan_fresh_every) % 3)};
        if (!fresh) g.j2 = grid.points[ia * nb + ib - 1].j2;
        RankOneMinimum(Q,
                       N,
                       fresh ? options.scan_als_iterations : options.scan_als_continued_iterations,
                       &g.cost,
                       &g.j1,
                       &g.j2);
        if (g.cost < best.cost) best = g;
      }
    }
  }
  return grid;
}

// the grid's local minima (circular in the offset), lowest first
std::vector<int> GridMinima(const ScanGrid& grid) {
  const int na = static_cast<int>(grid.slopes.size()), nb = grid.nb;
  std::vector<int> minima;
  for (int ia = 0; ia < na; ++ia) {
    for (int ib = 0; ib < nb; ++ib) {
      const double l = grid.points[ia * nb + ib].cost;
      bool is_min = true;
      for (int da = -1; da <= 1; ++da) {
        for (int db = -1; db <= 1; ++db) {
          const int ja = ia + da, jb = (ib + db + nb) % nb;
          if ((da || db) && ja >= 0 && ja < na && grid.points[ja * nb + jb].cost < l)
            is_min = false;
        }
      }
      if (is_min) minima.push_back(ia * nb + ib);
    }
  }
  std::sort(minima.begin(), minima.end(), [&](int a, int b) {
    return grid.points[a].cost < grid.points[b].cost;
  });
  return minima;
}

}  // namespace

std::vector<LinearHeadingParams> GlobalStarts(const ConstraintData& d,
                                              const CalibrationParams& options,
                                              const std::vector<double>& weights) {
  if (d.size() == 0) return {};
  const ScanGrid grid = EvaluateScanGrid(
      ScanMoments(d, options, weights), ScanSlopes(2 * d.half_window_s, options), options);
  std::vector<LinearHeadingParams> starts;
  for (int idx : GridMinima(grid)) {
    if (static_cast<int>(starts.size()) >= options.max_starts) break;
    const ScanGrid::Point& g = grid.points[idx];
    starts.push_back(
        FromVectors(g.j1, g.j2, grid.slopes[idx / grid.nb], grid.Offset(idx % grid.nb)));
  }
  return starts;
}

LocalSolution SolveGaussNewton(const ConstraintData& d,
                               const LinearHeadingParams& start,
                               const CalibrationParams& options,
                               double abandon_above) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  // the problem of internal::MinimizeGaussNewton: f = cost / 2; each trial computes the normal
  // equations too, ready for the next step when it is accepted
  struct Problem : internal::DenseLeastSquares<6> {
    Problem(const ConstraintData& d, const CalibrationParams& options, double abandon_above)
        : d(d),
          loss(RobustLoss::Make(options.loss, options.loss_scale_rad_s)),
          options(options),
          abandon_above(abandon_above) {}
    const ConstraintData& d;
    const RobustLoss loss;
    const CalibrationParams& options;
    double abandon_above;
    LinearHeadingParams params, trial;
    double trial_cost = 0;
    Eigen::Matrix<double, 6, 6> H_trial;
    Vec6 g_trial;
    double Try(double alpha, const Vec6& dx) {
      const Vec6 step = alpha * dx;
      trial = params;
      internal::StepAxes(step.data(), &trial.j1, &trial.j2);
      trial.a_rad_s += step[4];
      trial.b_rad += step[5];
      trial_cost = EvaluateNormalEquations(d, trial, &H_trial, &g_trial, loss);
      return 0.5 * trial_cost;
    }
    void Accept() {
      params = trial;
      cost = trial_cost;
      H = H_trial;
      g = g_trial;
      const bool s1 = params.j1.SwitchIfNeeded(), s2 = params.j2.SwitchIfNeeded();
      if (s1 || s2) cost = EvaluateNormalEquations(d, params, &H, &g, loss);  // new coordinates
    }
    // in rad: the slope a counts with its effect over the half window
    double StepSize(double alpha, const Vec6& dx) const {
      Vec6 scaled = dx.cwiseAbs();
      scaled[4] *= d.half_window_s;
      return alpha * scaled.maxCoeff();
    }
    bool Abandon(int it) const { return it >= options.race_iterations && cost > abandon_above; }
  };
  Problem p(d, options, abandon_above);
  p.params = start;
  p.params.j1.SwitchIfNeeded();
  p.params.j2.SwitchIfNeeded();
  p.cost = EvaluateNormalEquations(d, p.params, &p.H, &p.g, p.loss);
  internal::GaussNewtonControls controls;
  controls.max_iterations = options.max_iterations;
  controls.cost_tolerance = options.cost_tolerance;
  controls.step_tolerance = options.step_tolerance;
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<Problem, Vec6>(p, controls);
  LocalSolution sol;
  sol.params = p.params;
  sol.cost = p.cost;
  sol.iterations = out.iterations;
  sol.converged = out.converged;
  return sol;
}

void Diagnose(const ConstraintData& d, const CalibrationParams& options, CalibrationResult* r) {
  std::vector<double> delta(d.size());
  for (size_t k = 0; k < d.size(); ++k) delta[k] = r->a_rad_s * d.t_rel_s[k] + r->b_rad;
  DiagnoseTrack(d, options, delta, r);
}

double NoiseFloor(const ConstraintData& d) {
  // white gyro noise of std s gives second differences of std sqrt(6) s; smooth motion adds
  // little at the sample rates of IMUs, and more only makes the floor (and the check) lenient
  std::vector<double> dev;
  dev.reserve(6 * d.size());
  for (size_t k = 1; k + 1 < d.size(); ++k) {
    const Eigen::Vector3d a = d.w_S1_E1[k + 1] - 2 * d.w_S1_E1[k] + d.w_S1_E1[k - 1];
    const Eigen::Vector3d b = d.w_S2_E2[k + 1] - 2 * d.w_S2_E2[k] + d.w_S2_E2[k - 1];
    for (int i = 0; i < 3; ++i) {
      dev.push_back(std::abs(a[i]));
      dev.push_back(std::abs(b[i]));
    }
  }
  if (dev.empty()) return 0;
  const double sigma = 1.4826 * Median(std::move(dev)) / std::sqrt(6.0);
  // e = w_rel . j_n: both gyros' noise along j_n (|j_n| <= 1)
  return std::sqrt(2.0) * sigma;
}

namespace {

// The statistics the verdict looks at, of the fit r at delta per sample, into r: the residual,
// the Jacobian's singular values, the carrying angle and the hinge rates. Returns the normal
// matrix J^T J of the axes and a local heading perturbation.
Eigen::Matrix<double, 6, 6> MeasureTrack(const ConstraintData& d,
                                         const std::vector<double>& delta,
                                         CalibrationResult* r) {
  const size_t n = d.size();
  // residuals and the Jacobian in the axes and a local heading perturbation
  // delta_k + db + da t_rel_k / half_window (both in rad, so that a recording's length does not
  // change the columns' scale)
  const SphericalAxis a1 = SphericalAxis::FromVector(r->j1_S1),
                      a2 = SphericalAxis::FromVector(r->j2_S2);
  const internal::AxesTangents ax(a1, a2);
  const Eigen::Vector3d &v1 = ax.j1, &v2 = ax.j2;
  const double hw = std::max(d.half_window_s, 1e-9);
  Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
  double cost = 0, beta_sum = 0, fe2 = 0, ps2 = 0, wrel2 = 0;
  SampleDerivatives s;
  for (size_t k = 0; k < n; ++k) {
    double e;
    const double cd = std::cos(delta[k]), sd = std::sin(delta[k]);
    auto rz = [cd, sd](const Eigen::Vector3d& x) {
      return Eigen::Vector3d(cd * x.x() - sd * x.y(), sd * x.x() + cd * x.y(), x.z());
    };
    EvaluateSampleCS(d, k, v1, v2, cd, sd, &e, &s);
    cost += e * e;
    Eigen::Matrix<double, 6, 1> row;
    row << ax.Row(s), s.de_ddelta * d.t_rel_s[k] / hw, s.de_ddelta;
    JtJ.selfadjointView<Eigen::Lower>().rankUpdate(row);
    // carrying angle and the hinge rates: w_rel = -(w_fe j1 + w_ps j2) + residual
    const Eigen::Vector3d u = d.R_E1S1[k] * v1;
    const Eigen::Vector3d v = rz(d.R_E2S2[k] * v2);
    const Eigen::Vector3d w_rel = d.w_S1_E1[k] - rz(d.w_S2_E2[k]);
    wrel2 += w_rel.squaredNorm();
    const double c = u.dot(v);
    beta_sum += std::asin(std::clamp(c, -1.0, 1.0));
    Eigen::Matrix2d G;
    G << 1, c, c, 1;
    const Eigen::Vector2d rates = -G.ldlt().solve(Eigen::Vector2d(u.dot(w_rel), v.dot(w_rel)));
    fe2 += rates.x() * rates.x();
    ps2 += rates.y() * rates.y();
  }
  JtJ = JtJ.selfadjointView<Eigen::Lower>();
  r->cost = cost;
  r->rms_residual = n ? std::sqrt(cost / n) : 0;
  const Eigen::Matrix<double, 6, 1> ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>>(JtJ, Eigen::EigenvaluesOnly)
          .eigenvalues();
  for (int i = 0; i < 6; ++i) r->singular_values[i] = std::sqrt(std::max(0.0, ev[5 - i]));
  r->carrying_angle_deg = n ? beta_sum / n * kRadToDeg : 0;
  r->rms_fe_rate_deg_s = n ? std::sqrt(fe2 / n) * kRadToDeg : 0;
  r->rms_ps_rate_deg_s = n ? std::sqrt(ps2 / n) * kRadToDeg : 0;
  r->noise_floor_rad_s = NoiseFloor(d);
  r->relative_residual = wrel2 > 0 ? std::sqrt(cost / wrel2) : 0;
  return JtJ;
}

// Identifiability from the statistics (MeasureTrack's JtJ among them), most specific refusal
// first: r->identifiable, its refusal and the numbers behind it.
void JudgeIdentifiability(const ConstraintData& d,
                          const CalibrationParams& options,
                          const Eigen::Matrix<double, 6, 6>& JtJ,
                          CalibrationResult* r) {
  const size_t n = d.size();
  const double duration = 2 * d.half_window_s;
  const double sv_ratio =
      r->singular_values[0] > 0 ? r->singular_values[5] / r->singular_values[0] : 0.0;
  const double abs_beta = std::abs(r->carrying_angle_deg);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::pair<std::string, double> rates[] = {{"rms_fe_rate_deg_s", r->rms_fe_rate_deg_s},
                                                  {"rms_ps_rate_deg_s", r->rms_ps_rate_deg_s}};
  r->identifiable = false;
  r->refusal = Refusal::kNone;
  r->refusal_detail = {};
  RefusalDetail& detail = r->refusal_detail;
  if (n < options.min_samples || duration < options.min_duration_s) {
    r->refusal = Refusal::kTooShort;
    detail = {"duration_s",
              duration,
              options.min_duration_s,
              nan,
              Finding::kNone,
              {{"samples", static_cast<double>(n)},
               {"min_samples", static_cast<double>(options.min_samples)}}};
  } else if (r->rms_fe_rate_deg_s < options.min_joint_rate_deg_s &&
             r->rms_ps_rate_deg_s < options.min_joint_rate_deg_s) {
    r->refusal = Refusal::kNotMoving;
    detail = {"rms_joint_rate_deg_s",
              std::max(r->rms_fe_rate_deg_s, r->rms_ps_rate_deg_s),
              options.min_joint_rate_deg_s,
              nan,
              Finding::kNone,
              {std::begin(rates), std::end(rates)}};
  } else if (abs_beta > options.max_abs_carrying_deg || abs_beta < options.min_abs_carrying_deg) {
    r->refusal = Refusal::kImplausibleCarrying;
    detail = {"carrying_angle_deg",
              r->carrying_angle_deg,
              options.min_abs_carrying_deg,
              options.max_abs_carrying_deg};
  } else if (r->relative_residual > options.max_relative_residual &&
             r->rms_residual > options.max_residual_to_noise * r->noise_floor_rad_s) {
    r->refusal = Refusal::kConstraintDoesNotFit;
    detail = {"relative_residual",
              r->relative_residual,
              options.max_relative_residual,
              nan,
              Finding::kNone,
              {{"rms_residual_rad_s", r->rms_residual},
               {"noise_floor_rad_s", r->noise_floor_rad_s},
               {"max_residual_to_noise", options.max_residual_to_noise}}};
  } else if (r->rms_ps_rate_deg_s < options.min_joint_rate_deg_s) {
    r->refusal = Refusal::kFlexionOnly;
    detail = {"rms_ps_rate_deg_s", r->rms_ps_rate_deg_s, options.min_joint_rate_deg_s};
  } else if (r->rms_fe_rate_deg_s < options.min_joint_rate_deg_s) {
    r->refusal = Refusal::kPronationOnly;
    detail = {"rms_fe_rate_deg_s", r->rms_fe_rate_deg_s, options.min_joint_rate_deg_s};
  } else if (sv_ratio < options.min_relative_singular_value) {
    r->refusal = Refusal::kIllConditioned;
    // which parameters the weakest direction moves
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(JtJ);
    const Eigen::Matrix<double, 6, 1> v = es.eigenvectors().col(0).cwiseAbs2();
    const double w1 = v[0] + v[1], w2 = v[2] + v[3], wh = v[4] + v[5];
    detail = {"relative_singular_value",
              sv_ratio,
              options.min_relative_singular_value,
              nan,
              w1 >= w2 && w1 >= wh ? Finding::kWeakestJ1
              : w2 >= wh           ? Finding::kWeakestJ2
                                   : Finding::kWeakestHeading};
  } else {
    r->identifiable = true;
  }
}

}  // namespace

void DiagnoseTrack(const ConstraintData& d,
                   const CalibrationParams& options,
                   const std::vector<double>& delta,
                   CalibrationResult* r) {
  ELBOWCAL_CHECK(delta.size() == d.size());
  const Eigen::Matrix<double, 6, 6> JtJ = MeasureTrack(d, delta, r);
  JudgeIdentifiability(d, options, JtJ, r);
  if (r->identifiable && !r->converged) {
    r->refusal = Refusal::kNotConverged;
    r->refusal_detail = {};
  }
}

AxisSpread AxisSpreadOf(const ConstraintData& d,
                        const Eigen::Vector3d& j1,
                        const Eigen::Vector3d& j2,
                        const std::vector<double>& delta,
                        const std::vector<double>& fe_deg,
                        const std::vector<double>& ps_deg,
                        int clusters,
                        std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>* fold_axes) {
  using Mat4 = Eigen::Matrix4d;
  using Vec4 = Eigen::Vector4d;
  const size_t n = d.size();
  ELBOWCAL_CHECK(delta.size() == n && fe_deg.size() == n && ps_deg.size() == n);
  ELBOWCAL_CHECK(clusters >= 2);
  AxisSpread out;
  if (n < static_cast<size_t>(4 * clusters)) return out;
  const internal::AxesTangents ax(SphericalAxis::FromVector(j1), SphericalAxis::FromVector(j2));
  // each sample's gradient row and residual, once
  std::vector<Vec4> rows(n);
  std::vector<double> e(n);
  SampleDerivatives s;
  for (size_t k = 0; k < n; ++k) {
    EvaluateSample(d, k, ax.j1, ax.j2, delta[k], &e[k], &s);
    rows[k] = ax.Row(s);
  }
  // the cluster of each sample: its time block, or its angle's quantile bin
  auto quantile_bins = [&](const std::vector<double>& angle) {
    std::vector<size_t> order(n);
    for (size_t k = 0; k < n; ++k) order[k] = k;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return angle[a] < angle[b]; });
    std::vector<int> bin(n);
    for (size_t i = 0; i < n; ++i) bin[order[i]] = static_cast<int>(i * clusters / n);
    return bin;
  };
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> folds, worst_folds;
  double worst = -1;
  auto spread = [&](const std::vector<int>& bin) {
    std::vector<Mat4> H(clusters, Mat4::Zero());
    std::vector<Vec4> g(clusters, Vec4::Zero());
    for (size_t k = 0; k < n; ++k) {
      H[bin[k]].selfadjointView<Eigen::Lower>().rankUpdate(rows[k]);
      g[bin[k]] += rows[k] * e[k];
    }
    Mat4 H_all = Mat4::Zero();
    Vec4 g_all = Vec4::Zero();
    for (int c = 0; c < clusters; ++c) {
      H[c] = H[c].selfadjointView<Eigen::Lower>();
      H_all += H[c];
      g_all += g[c];
    }
    const Vec4 full = internal::DenseStep<4>(H_all, g_all);  // ~0 at a least-squares solution
    // each axis' displacement without cluster c, as a vector (the tangent directions)
    std::vector<Eigen::Vector3d> d1(clusters), d2(clusters);
    Eigen::Vector3d m1 = Eigen::Vector3d::Zero(), m2 = Eigen::Vector3d::Zero();
    for (int c = 0; c < clusters; ++c) {
      const Vec4 x = internal::DenseStep<4>(Mat4(H_all - H[c]), Vec4(g_all - g[c])) - full;
      d1[c] = ax.j1_th * x[0] + ax.j1_ph * x[1];
      d2[c] = ax.j2_th * x[2] + ax.j2_ph * x[3];
      m1 += d1[c] / clusters;
      m2 += d2[c] / clusters;
    }
    double v1 = 0, v2 = 0;
    for (int c = 0; c < clusters; ++c) {
      v1 += (d1[c] - m1).squaredNorm();
      v2 += (d2[c] - m2).squaredNorm();
    }
    const double f = (clusters - 1.0) / clusters;  // the jackknife's variance factor
    const double se = std::sqrt(f * std::max(v1, v2)) * kRadToDeg;
    if (fold_axes && se > worst) {
      worst = se;
      worst_folds.clear();
      for (int c = 0; c < clusters; ++c)
        worst_folds.emplace_back((ax.j1 + d1[c]).normalized(), (ax.j2 + d2[c]).normalized());
    }
    return se;
  };
  std::vector<int> block(n);
  for (size_t k = 0; k < n; ++k) block[k] = static_cast<int>(k * clusters / n);
  out.time_deg = spread(block);
  out.fe_deg = spread(quantile_bins(fe_deg));
  out.ps_deg = spread(quantile_bins(ps_deg));
  if (fold_axes) *fold_axes = std::move(worst_folds);
  return out;
}

double AngleSpreadOf(const std::vector<double>& full,
                     const std::vector<std::vector<double>>& fold) {
  const size_t K = fold.size(), n = full.size();
  if (K < 2 || n == 0) return 0;
  // each fold's difference from the full series, its mean over the samples taken out
  std::vector<std::vector<double>> diff(K, std::vector<double>(n));
  for (size_t c = 0; c < K; ++c) {
    double mean = 0;
    for (size_t k = 0; k < n; ++k) mean += (diff[c][k] = Wrap180(fold[c][k] - full[k])) / n;
    for (double& x : diff[c]) x -= mean;
  }
  double sum = 0;
  for (size_t k = 0; k < n; ++k) {
    double m = 0, v = 0;
    for (size_t c = 0; c < K; ++c) m += diff[c][k] / K;
    for (size_t c = 0; c < K; ++c) v += (diff[c][k] - m) * (diff[c][k] - m);
    sum += (K - 1.0) / K * v;
  }
  return std::sqrt(sum / n);
}

AngleUncertainty AngleUncertaintyOf(const std::vector<double>& fe_deg,
                                    const std::vector<double>& ps_deg,
                                    const std::vector<double>& carrying_deg,
                                    const std::vector<std::vector<double>>& fe_folds,
                                    const std::vector<std::vector<double>>& ps_folds) {
  AngleUncertainty u;
  u.fe_se_deg = AngleSpreadOf(fe_deg, fe_folds);
  u.ps_se_deg = AngleSpreadOf(ps_deg, ps_folds);
  u.carrying_std_deg = Summarize(carrying_deg).std;
  u.fe_deg = std::hypot(u.fe_se_deg, u.carrying_std_deg);
  u.ps_deg = std::hypot(u.ps_se_deg, u.carrying_std_deg);
  return u;
}

CalibrationResult Calibrate(const Recording& rec, const CalibrationParams& options) {
  return Calibrate(PrepareConstraintData(rec), options);
}

CalibrationResult Calibrate(const ConstraintData& d, const CalibrationParams& options) {
  options.Validate();
  const auto t0 = std::chrono::steady_clock::now();
  CalibrationResult r;
  r.solver = SolverName(options.solver);
  r.t_ref_s = d.t_ref_s;

  LocalSolution best;
  best.cost = std::numeric_limits<double>::infinity();
  // with a robust loss the scan's quadratic moments are themselves spoilt by outliers: after a
  // first solve the scan is repeated with the loss's weights rho'(e^2) at that solution
  const RobustLoss loss = RobustLoss::Make(options.loss, options.loss_scale_rad_s);
  std::vector<double> weights;
  if (loss.kind != LossKind::kNone) weights = SpikeWeights(d);
  for (int round = 0; round < (loss.kind == LossKind::kNone ? 1 : 3); ++round) {
    const std::vector<LinearHeadingParams> starts = GlobalStarts(d, options, weights);
    // starts best first; a later one still far above the best solution after a few iterations
    // is in another basin and is abandoned
    for (const LinearHeadingParams& s : starts) {
      const double abandon = options.race_factor * best.cost;
      const LocalSolution sol = options.solver == Solver::kCeres
                                    ? SolveCeres(d, s, options, abandon)
                                    : SolveGaussNewton(d, s, options, abandon);
      if (sol.cost < best.cost) best = sol;
    }
    r.starts += static_cast<int>(starts.size());
    if (loss.kind == LossKind::kNone || !std::isfinite(best.cost)) break;
    Eigen::VectorXd e;
    EvaluateResiduals(d, best.params, &e, nullptr);
    weights.resize(d.size());
    for (size_t k = 0; k < d.size(); ++k) {
      double rho;
      loss.Evaluate(e[k] * e[k], &rho, &weights[k]);
    }
  }
  if (std::isfinite(best.cost)) {
    r.j1_S1 = best.params.j1.Vector();
    r.j2_S2 = best.params.j2.Vector();
    r.a_rad_s = best.params.a_rad_s;
    r.b_rad = WrapPi(best.params.b_rad);
    r.iterations = best.iterations;
    r.converged = best.converged;
  }
  Diagnose(d, options, &r);
  r.solve_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace elbowcal
