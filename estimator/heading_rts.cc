// The heading smoother's iterated Rauch-Tung-Striebel smoother around a path (step 2 of
// estimator/heading_smoother.h), its evaluation per sample and the steps through jumps.
#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/recording.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/internal/heading_blocks.h"
#include "estimator/internal/kernels.h"

namespace elbowcal::internal {

void EvaluateCS(const FixedAxesResidual& f,
                size_t k,
                double c,
                double s,
                double* e,
                double* de,
                double* h,
                double* dh) {
  *e = f.alpha[k] + f.beta[k] * c + f.gamma[k] * s;
  *de = -f.beta[k] * s + f.gamma[k] * c;
  if (!h) return;
  *h = f.dot0[k] + f.dotc[k] * c + f.dots[k] * s;
  *dh = -f.dotc[k] * s + f.dots[k] * c;
}
void Evaluate(const FixedAxesResidual& f,
              size_t k,
              double delta,
              double* e,
              double* de,
              double* h,
              double* dh) {
  EvaluateCS(f, k, std::cos(delta), std::sin(delta), e, de, h, dh);
}
void Linearize(const ConstraintData& d,
               const FixedAxesResidual& f,
               const Blocks& b,
               const std::vector<Vec3>& at,
               const CarryingPrior& carrying,
               const std::vector<char>* held_out,
               bool held_only,
               std::vector<Linearized>* linearized) {
  const size_t nb = b.size();
  std::vector<Linearized>& lin = *linearized;
  BlockPhase phase(d);
  for (size_t i = 0; i < nb; ++i) {
    const bool out = held_out && (*held_out)[i];
    if (held_only && !out) {
      phase.Break();
      continue;
    }
    Linearized& l = lin[i];
    l = Linearized{};
    // the rows H = [de, de tau, 0] and Hc = [dh, dh tau, -1] summed as their distinct
    // products (the symmetric 3 x 3 sums of H H^T written out: this loop is the smoother's cost)
    double e00 = 0, e01 = 0, e11 = 0, ey0 = 0, ey1 = 0;
    double c00 = 0, c01 = 0, c02 = 0, c11 = 0, c12 = 0, c22 = 0, cy0 = 0, cy1 = 0, cy2 = 0;
    const bool with_carrying = carrying.on();
    phase.Begin(at[i][0], at[i][1], b.t[i]);
    for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
      const double tau = d.t_rel_s[k] - b.t[i];
      phase.Next(k);
      double e, de, h, dh;
      EvaluateCS(f, k, phase.c(), phase.s(), &e, &de, &h, &dh);
      if (out) {
        l.held += e * e;
        continue;
      }
      l.cost += e * e;
      const double h0 = de, h1 = de * tau;
      e00 += h0 * h0;
      e01 += h0 * h1;
      e11 += h1 * h1;
      const double ze = h0 * at[i][0] + h1 * at[i][1] - e;
      ey0 += h0 * ze;
      ey1 += h1 * ze;
      if (with_carrying) {
        // sin(beta) = h + m: the residual h - sin(beta), linear in the state's third component
        const double r = h - at[i][2];
        const double g0 = dh, g1 = dh * tau;
        l.carrying_sq += r * r;
        c00 += g0 * g0;
        c01 += g0 * g1;
        c02 -= g0;
        c11 += g1 * g1;
        c12 -= g1;
        c22 += 1;
        const double zc = g0 * at[i][0] + g1 * at[i][1] - at[i][2] - r;
        cy0 += g0 * zc;
        cy1 += g1 * zc;
        cy2 -= zc;
      }
    }
    l.Y_e << e00, e01, 0, e01, e11, 0, 0, 0, 0;
    l.y_e << ey0, ey1, 0;
    if (with_carrying) {
      l.Y_c << c00, c01, c02, c01, c11, c12, c02, c12, c22;
      l.y_c << cy0, cy1, cy2;
    }
  }
}
SmootherRun RunSmoother(const SmootherProblem& problem,
                        const Blocks& b,
                        std::vector<Vec3> x,
                        const SmootherRunSpec& spec) {
  const ConstraintData& d = problem.d;
  const FixedAxesResidual& f = problem.f;
  const CarryingPrior& carrying = problem.carrying;
  const std::vector<char>* held_out = spec.held_out;
  const size_t nb = b.size();
  const double jump_var = std::pow(problem.p.jump_std_deg * kDegToRad, 2);
  std::vector<Linearized> lin = spec.lin_at_x ? *spec.lin_at_x : std::vector<Linearized>(nb);
  if (!spec.lin_at_x) Linearize(d, f, b, x, carrying, held_out, false, &lin);
  const Transition transition(b, spec.q, spec.jumps, jump_var);  // the same in every pass
  RtsPass<Vec3> pass(nb);
  SmootherRun run;
  double sigma2 = problem.sigma2;
  // a block's information: Y = Y_e / sigma2 + Y_c / carrying_var from their distinct elements
  // (Y_e's third row and column are zero); none in a held-out block (the state only predicts
  // there) nor in an empty one, inside a gap of the recording
  auto information = [&](size_t i, Mat3* Y_out, Vec3* y_out) {
    if ((held_out && (*held_out)[i]) || b.count(i) == 0) return false;
    const Linearized& l = lin[i];
    Mat3& Y = *Y_out;
    Vec3& y = *y_out;
    Y(0, 0) = l.Y_e(0, 0) / sigma2;
    Y(0, 1) = l.Y_e(0, 1) / sigma2;
    Y(1, 1) = l.Y_e(1, 1) / sigma2;
    y << l.y_e[0] / sigma2, l.y_e[1] / sigma2, 0;
    Y(0, 2) = Y(1, 2) = Y(2, 2) = 0;
    if (carrying.on()) {
      const double carrying_var = carrying.var * b.count(i);
      Y(0, 0) += l.Y_c(0, 0) / carrying_var;
      Y(0, 1) += l.Y_c(0, 1) / carrying_var;
      Y(1, 1) += l.Y_c(1, 1) / carrying_var;
      Y(0, 2) = l.Y_c(0, 2) / carrying_var;
      Y(1, 2) = l.Y_c(1, 2) / carrying_var;
      Y(2, 2) = l.Y_c(2, 2) / carrying_var;
      y += l.y_c / carrying_var;
    }
    Y(1, 0) = Y(0, 1);
    Y(2, 0) = Y(0, 2);
    Y(2, 1) = Y(1, 2);
    return true;
  };
  const int passes = spec.iterations > 0 ? spec.iterations : problem.p.iterations;
  for (int it = 0; it < passes; ++it) {
    Mat3 P0 = Mat3::Zero();
    P0(0, 0) = 1e2;
    P0(1, 1) = spec.rate_var0;  // (about x[0]'s rate)
    P0(2, 2) = 1.0;             // sin(beta) in [-1, 1]
    // the last pass of a run with held-out blocks: its score alone (the held-out blocks'
    // residuals at the estimate), without the covariances and the fit's own cost
    const bool score_only = held_out && it + 1 == passes;
    RunRts(transition, x[0], P0, information, !score_only, &pass);
    const std::vector<Vec3>& xs = pass.smoothed;
    // residuals and data information at the new estimate (its linearization for the next pass)
    Linearize(d, f, b, xs, carrying, held_out, score_only, &lin);
    x = xs;
    run.x = xs;
    if (score_only) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      run.held_out_cost = 0;
      for (size_t i = 0; i < nb; ++i)
        if ((*held_out)[i]) run.held_out_cost += lin[i].held;
      run.cost = run.effective_parameters = run.carrying_nats = run.sigma2 = nan;
      break;
    }
    double cost = 0, peff = 0, held = 0, carrying_nats = 0;
    for (size_t i = 0; i < nb; ++i) {
      cost += lin[i].cost;
      held += lin[i].held;
      peff += (lin[i].Y_e * pass.P_smoothed[i]).trace() / sigma2;
      if (carrying.on() && b.count(i) > 0)
        carrying_nats += lin[i].carrying_sq / (2 * carrying.var * b.count(i));
    }
    run.cost = cost;
    run.effective_parameters = peff;
    run.held_out_cost = held;
    run.carrying_nats = carrying_nats;
    // the noise variance for the next pass, from the residuals (degrees of freedom removed)
    const double n = static_cast<double>(b.begin.back() - b.begin.front());
    run.sigma2 = sigma2;
    sigma2 = std::max(problem.inflation * cost / std::max(1.0, n - peff), 1e-300);
  }
  if (!held_out) run.lin = std::move(lin);
  return run;
}
std::vector<double> PerSample(const ConstraintData& d,
                              const Blocks& b,
                              const std::vector<Vec3>& x) {
  std::vector<double> delta(d.size());
  for (size_t i = 0; i < b.size(); ++i)
    for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k)
      delta[k] = x[i][0] + x[i][1] * (d.t_rel_s[k] - b.t[i]);
  return delta;
}
double StepThroughJumps(const ConstraintData& d,
                        const FixedAxesResidual& f,
                        const Blocks& b,
                        const std::vector<Vec3>& x,
                        const std::vector<bool>& jump,
                        double tolerance,
                        std::vector<double>* delta) {
  const size_t nb = b.size();
  auto e2 = [&](size_t k, double dl) {
    double e, de;
    Evaluate(f, k, dl, &e, &de);
    return e * e;
  };
  double change = 0;
  for (const auto& [first, last] : JumpEvents(b, jump)) {
    if (first < 2 || last + 2 >= nb) continue;
    const size_t lo = first - 2, hi = last + 2;
    const size_t k0 = b.begin[lo], k1 = b.begin[hi + 1];
    auto before = [&](size_t k) { return x[lo][0] + x[lo][1] * (d.t_rel_s[k] - b.t[lo]); };
    auto after = [&](size_t k) { return x[hi][0] + x[hi][1] * (d.t_rel_s[k] - b.t[hi]); };
    double fitted = 0, total_after = 0, outside = 0;
    for (size_t k = k0; k < k1; ++k) {
      fitted += e2(k, (*delta)[k]);
      total_after += e2(k, after(k));
      const double a = before(k), c = after(k);
      outside = std::max({outside, (*delta)[k] - std::max(a, c), std::min(a, c) - (*delta)[k]});
    }
    if (outside <= tolerance) continue;
    // the step at sample j: before on [k0, j), after on [j, k1)
    double best = total_after, sum_before = 0, sum_after = 0;
    size_t at = k0;
    for (size_t j = k0 + 1; j <= k1; ++j) {
      sum_before += e2(j - 1, before(j - 1));
      sum_after += e2(j - 1, after(j - 1));
      const double c = sum_before + total_after - sum_after;
      if (c < best) best = c, at = j;
    }
    if (best < fitted) {
      for (size_t k = k0; k < k1; ++k) (*delta)[k] = k < at ? before(k) : after(k);
      change += best - fitted;
    }
  }
  return change;
}
}  // namespace elbowcal::internal
