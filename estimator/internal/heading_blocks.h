// The heading smoother's parts (estimator/heading_smoother.h explains the model): the recording in
// blocks with their moments, the path search over a delta grid (heading_path.cc) and the iterated
// Rauch-Tung-Striebel smoother (heading_rts.cc), shared by the model selection
// (heading_smoother.cc) and the joint refinement of axes and delta (axis_refinement.cc). Not
// installed.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "common/rotation.h"
#include "estimator/heading_smoother.h"
#include "estimator/internal/kernels.h"
#include "estimator/joint_constraint.h"

namespace elbowcal::internal {

// the smoother's state per block: [delta, rate, sin(beta)] (sin(beta) constant)
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

constexpr double kJumpMergeS = 1.0;  // jump blocks closer than this are one event [s]

// the path search's smooth step per block, tau = rate * block_s (at least one grid step)
inline double PathTau(const HeadingSmootherParams& p) {
  return std::max(p.path_rate_deg_s * kDegToRad * p.block_s, 2 * kPi / p.grid_states);
}

// cos and sin of the delta grid -pi + 2 pi j / states, and the products BlockCost weighs the
// moments with (formed as it forms them, so that Costs and BlockCost agree to the bit)
struct StateGrid {
  std::vector<double> c, s, c2, s2, cc, cs2, ss;  // 2c, 2s, c^2, 2cs, s^2
  explicit StateGrid(int states)
      : c(states), s(states), c2(states), s2(states), cc(states), cs2(states), ss(states) {
    for (int j = 0; j < states; ++j) {
      const double delta = -kPi + 2 * kPi * j / states;
      c[j] = std::cos(delta);
      s[j] = std::sin(delta);
      c2[j] = 2 * c[j];
      s2[j] = 2 * s[j];
      cc[j] = c[j] * c[j];
      cs2[j] = 2 * c[j] * s[j];
      ss[j] = s[j] * s[j];
    }
  }
  int size() const { return static_cast<int>(c.size()); }
  // BlockCost(m, c[j], s[j]) for every state j (the loop over states vectorizes)
  void Costs(const std::array<double, 6>& m, double* out) const {
    for (int j = 0; j < size(); ++j)
      out[j] = m[0] + c2[j] * m[1] + s2[j] * m[2] + cc[j] * m[3] + cs2[j] * m[4] + ss[j] * m[5];
  }
};

// cos and sin of delta along consecutive blocks whose delta is each a line, delta_k = x0 + rate
// (t_k - t_block): at a block's first sample a rotation of the previous sample's by the
// difference of their angles (the path is continuous), then a rotation by rate * dt per sample
// (uniform sampling: one rotation per block; otherwise each step's), each from its small-angle
// series. Exact every kResync blocks, after Break() (a block skipped) and where an angle step is
// beyond the series (a jump, a gap), so that rounding stays near 1e-15.
class BlockPhase {
 public:
  explicit BlockPhase(const ConstraintData& d) : d_(d) {}
  void Break() { chained_ = kResync; }
  // the next block's line: delta at t_block and its rate
  void Begin(double x0, double rate, double t_block) {
    x0_ = x0;
    rate_ = rate;
    t_block_ = t_block;
    first_ = true;
    if (d_.uniform_dt_s > 0) {
      const double step = rate * d_.uniform_dt_s;
      if (!internal::SmallAngleCosSin(step, &cr_, &sr_)) cr_ = std::cos(step), sr_ = std::sin(step);
    }
  }
  // sample k, the block's next one
  void Next(size_t k) {
    const double angle = x0_ + rate_ * (d_.t_rel_s[k] - t_block_);
    double cd, sd;
    if (first_ && chained_ < kResync && internal::SmallAngleCosSin(angle - last_, &cd, &sd)) {
      Rotate(cd, sd);
      ++chained_;
    } else if (first_ || (d_.uniform_dt_s <= 0 &&
                          !internal::SmallAngleCosSin(
                              rate_ * (d_.t_rel_s[k] - d_.t_rel_s[k - 1]), &cr_, &sr_))) {
      c_ = std::cos(angle);
      s_ = std::sin(angle);
      if (first_) chained_ = 0;
    } else {
      Rotate(cr_, sr_);
    }
    first_ = false;
    last_ = angle;
  }
  double c() const { return c_; }
  double s() const { return s_; }

 private:
  static constexpr int kResync = 8;
  void Rotate(double c, double s) {
    const double c_next = c_ * c - s_ * s;
    s_ = s_ * c + c_ * s;
    c_ = c_next;
  }
  const ConstraintData& d_;
  double x0_ = 0, rate_ = 0, t_block_ = 0;
  double c_ = 1, s_ = 0, cr_ = 1, sr_ = 0, last_ = 0;
  int chained_ = kResync;  // blocks since the last exact cos, sin
  bool first_ = true;
};

// samples grouped into blocks of block_s, with the 3 x 3 moments of [alpha beta gamma]
struct Blocks {
  std::vector<size_t> begin;  // first sample of each block; begin.back() = n (sentinel)
  std::vector<double> t;      // block time: the mean of its samples' t_rel (or nominal if empty)
  // moments, upper triangle: aa ab ag bb bg gg
  std::vector<std::array<double, 6>> m;
  // the same of [dot0 dotc dots], and their sums
  std::vector<std::array<double, 6>> mc;
  std::vector<std::array<double, 3>> gc;
  // the block's first sample follows a gap in the recording longer than kLongTimeGapS: its
  // motion is unknown (a fusion filter restarts there), so delta may step there by anything
  std::vector<char> after_gap;
  size_t count(size_t i) const { return begin[i + 1] - begin[i]; }
  size_t size() const { return t.size(); }
};

// blocks lo to hi of b (inclusive), a window of the recording: the same samples, moments and flags
Blocks SubBlocks(const Blocks& b, size_t lo, size_t hi);

// jump blocks grouped into events: [first, last] block, consecutive jump blocks closer than
// kJumpMergeS in one; a jump after a gap in the recording is an event of its own (the gap places
// it, so that it is kept or not apart from the path's jumps beside it)
std::vector<std::pair<size_t, size_t>> JumpEvents(const Blocks& b, const std::vector<bool>& jump);

// f: the moments' residuals (nullptr: the blocks' samples and times alone). Blocks of block_s
// seconds on a grid from the first sample; within a time gap of the recording at most max_empty
// empty blocks are kept (the grid moves on to the next sample's block), so that the blocks are
// bounded by the samples, not the gaps' length: max_empty is chosen so that the path search can
// turn by a full circle across them anyway (MaxEmptyBlocks), and the smoother's transition over
// the gap is exact whatever the number of blocks in it.
Blocks MakeBlocks(const ConstraintData& d,
                  const FixedAxesResidual* f,
                  double block_s,
                  size_t max_empty);

// the empty blocks across which the path search turns by a full circle in smooth steps
size_t MaxEmptyBlocks(const HeadingSmootherParams& p);

double BlockCost(const std::array<double, 6>& m, double c, double s);

// The carrying angle's prior: u . Rz(delta) v2 = sin_beta, with a std of std per block (one
// observation per block: the carrying angle's deviations are smooth, so its samples are not
// independent). off: std <= 0.
struct CarryingPrior {
  double sin_beta = 0;
  double var = 0;  // std^2 per block; 0: off
  bool on() const { return var > 0; }
  // block i's cost sum_k (dot_k(delta) - sin_beta)^2 / (2 var n_b) [nats] at every state of
  // the grid, into out
  void Nats(const Blocks& b, size_t i, const StateGrid& grid, double* out) const {
    const size_t n = b.count(i);
    if (!on() || n == 0) {
      std::fill(out, out + grid.size(), 0.0);
      return;
    }
    const auto& g = b.gc[i];
    grid.Costs(b.mc[i], out);
    for (int j = 0; j < grid.size(); ++j) {
      const double sum = out[j] - 2 * sin_beta * (g[0] + grid.c[j] * g[1] + grid.s[j] * g[2]) +
                         n * sin_beta * sin_beta;
      out[j] = std::max(0.0, sum) / (2 * var * n);
    }
  }
};

struct Path {
  std::vector<double> delta;  // per block, unwrapped
  std::vector<bool> jump;     // a jump into this block
  double sigma2 = 0;          // the noise floor seen by the path search
};

// 1. Viterbi over a delta grid; sigma2 > 0: the noise variance to use, else estimated.
// minima_only: each block's own best state, without transitions (for the residual statistics)
Path ViterbiPath(const Blocks& b,
                 const HeadingSmootherParams& p,
                 double sigma2_given,
                 const CarryingPrior& carrying,
                 bool minima_only = false);

// A block's samples linearized at a state x_i, 0 = r0 + H (x - x_i) + n, as information about
// the state: Y = sum H H^T, y = sum H (H x_i - r0), the constraint's and the carrying angle's
// apart (the filter divides each by its own variance). One evaluation per sample serves the
// filter and the residuals of the previous estimate.
struct Linearized {
  Mat3 Y_e = Mat3::Zero(), Y_c = Mat3::Zero();
  Vec3 y_e = Vec3::Zero(), y_c = Vec3::Zero();
  double cost = 0, held = 0, carrying_sq = 0;  // sum e^2 (held-out blocks apart), sum r_c^2
};

// 2. iterated Kalman smoother around a path of states; returns the per-block smoothed states
struct SmootherRun {
  std::vector<Vec3> x;          // per block [delta, rate, sin(beta)]
  std::vector<Linearized> lin;  // the blocks linearized at x (empty for a held-out run)
  double cost = 0;
  double effective_parameters = 0;
  double sigma2 = 0;
  double held_out_cost = 0;  // sum of e_k^2 over the held-out blocks' samples
  double carrying_nats = 0;  // the carrying angle's cost [nats]
  // the data's cost in nats at a given noise variance (runs compared at the same one: each run
  // re-estimates its own from its residuals, which would absorb a worse fit)
  double Nats(double sigma2_common) const { return cost / (2 * sigma2_common) + carrying_nats; }
};

// The transition between blocks: delta advances by its rate over h_i, the rate wanders with
// intensity q, and a jump's variance (jump_var) is spread over the blocks within two of it (the
// path search places a jump to within a block or two), except at a block after a gap in the
// recording, where the whole variance enters that block's transition (the step is in the gap).
struct Transition {
  std::vector<double> h, q_delta;
  double q = 0;
  Transition(const Blocks& b, double q_rad2_s3, const std::vector<bool>* jumps, double jump_var)
      : h(b.size(), 0.0), q_delta(b.size(), 0.0), q(q_rad2_s3) {
    const size_t nb = b.size();
    for (size_t i = 1; i < nb; ++i) h[i] = b.t[i] - b.t[i - 1];
    if (!jumps) return;
    for (size_t j = 0; j < nb; ++j) {
      if (!(*jumps)[j]) continue;
      if (b.after_gap[j]) {
        q_delta[j] = jump_var;
        continue;
      }
      for (size_t i = j >= 2 ? j - 2 : 1; i <= std::min(nb - 1, j + 2); ++i)
        q_delta[i] = std::max(q_delta[i], jump_var / 5);
    }
  }
  // block i's predicted covariance from block i - 1's: F P F^T for F = [1 h 0; 0 1 0; 0 0 1]
  // (delta advanced by its rate over h; row 0 first, then column 0), plus the process noise.
  // Element by element: the Mat3 stays in registers on the filter's sequential path
  Mat3 Predict(const Mat3& P, size_t i) const {
    const double hi = h[i];
    const double p01 = P(0, 1) + hi * P(1, 1), p02 = P(0, 2) + hi * P(1, 2);
    const double p00 = (P(0, 0) + hi * P(1, 0)) + hi * p01;
    Mat3 out;
    out(0, 0) = p00 + (q * hi * hi * hi / 3 + q_delta[i]);
    out(0, 1) = p01 + q * hi * hi / 2;
    out(0, 2) = p02;
    out(1, 0) = out(0, 1);
    out(1, 1) = P(1, 1) + q * hi;
    out(1, 2) = P(1, 2);
    out(2, 0) = P(2, 0) + hi * P(2, 1);
    out(2, 1) = P(2, 1);
    out(2, 2) = P(2, 2);
    return out;
  }
  // the Rauch-Tung-Striebel gain of block i, C = Pf F^T Pp^-1 (Pp: block i + 1's prediction)
  Mat3 SmootherGain(const Mat3& Pf, const Mat3& Pp, size_t i) const {
    Mat3 PfFt = Pf;
    PfFt.col(0) += h[i + 1] * PfFt.col(1);
    return PfFt * Pp.inverse();
  }
};

// One forward information filter and Rauch-Tung-Striebel backward pass over the blocks, which
// the smoother and the joint refinement of axes and delta share. R is the state (Vec3), or the
// state with further columns (a 3 x k matrix) that pass through the same gains: the refinement's
// coupling of the states to the axes. The filter starts from `prior` with covariance P0 at block
// 0; info(i, &Y, &y) sets block i's information (y shaped as R) and returns false where the
// block has none (held out, empty), which leaves the prediction as it is. The covariances of the
// smoothed states are formed only where asked for.
template <class R>
struct RtsPass {
  std::vector<R> filtered, predicted, smoothed;
  std::vector<Mat3> P_filtered, P_predicted, P_smoothed;
  explicit RtsPass(size_t n)
      : filtered(n), predicted(n), smoothed(n), P_filtered(n), P_predicted(n), P_smoothed(n) {}
};

template <class R, class Info>
void RunRts(const Transition& transition,
            const R& prior,
            const Mat3& P0,
            Info&& info,
            bool smoothed_covariances,
            RtsPass<R>* pass) {
  const size_t nb = pass->filtered.size();
  R xe = prior;
  Mat3 P = P0;
  Mat3 Y;
  R y;
  for (size_t i = 0; i < nb; ++i) {
    if (i > 0) {
      // delta advances by its rate over h_i
      xe = pass->filtered[i - 1];
      xe.row(0) += transition.h[i] * xe.row(1);
      P = transition.Predict(pass->P_filtered[i - 1], i);
    }
    pass->predicted[i] = xe;
    pass->P_predicted[i] = P;
    if (info(i, &Y, &y)) {
      // the information update with one inverse: P+ = (P^-1 + Y)^-1 = (I + P Y)^-1 P and
      // x+ = P+ (P^-1 x + y) = (I + P Y)^-1 (x + P y)
      const Mat3 A_inv = (Mat3::Identity() + P * Y).inverse();
      xe = A_inv * (xe + P * y);
      P = A_inv * P;
      P = 0.5 * (P + P.transpose()).eval();
    }
    pass->filtered[i] = xe;
    pass->P_filtered[i] = P;
  }
  pass->smoothed[nb - 1] = pass->filtered[nb - 1];
  pass->P_smoothed[nb - 1] = pass->P_filtered[nb - 1];
  for (size_t i = nb - 1; i-- > 0;) {
    const Mat3 C = transition.SmootherGain(pass->P_filtered[i], pass->P_predicted[i + 1], i);
    pass->smoothed[i] = pass->filtered[i] + C * (pass->smoothed[i + 1] - pass->predicted[i + 1]);
    if (smoothed_covariances)
      pass->P_smoothed[i] =
          pass->P_filtered[i] +
          C * (pass->P_smoothed[i + 1] - pass->P_predicted[i + 1]) * C.transpose();
  }
}

// jump flags per block from jump times: the first block at or after each time
void MarkJumpBlocks(const Blocks& b, const std::vector<double>& t_rel_s, std::vector<bool>* jump);

// jump flags at the blocks after a gap in the recording longer than kLongTimeGapS (each
// modelled jump must then pay for itself, as the path's). The gap is the part's step: within
// margin_s of either side of it there is too little data to tell a jump of the path's from an
// artifact (as at the recording's ends), so none is modelled there.
void MarkGapJumps(const ConstraintData& d,
                  const Blocks& b,
                  double margin_s,
                  std::vector<bool>* jump);

// e_k and de/ddelta with c = cos(delta), s = sin(delta) given; with h: also
// h_k = u . Rz(delta) v2 and dh/ddelta
void EvaluateCS(const FixedAxesResidual& f,
                size_t k,
                double c,
                double s,
                double* e,
                double* de,
                double* h = nullptr,
                double* dh = nullptr);

// the same at delta
void Evaluate(const FixedAxesResidual& f,
              size_t k,
              double delta,
              double* e,
              double* de,
              double* h = nullptr,
              double* dh = nullptr);

// Each block's samples linearized at its state at[i] (Linearized). held_out (optional): blocks
// whose residuals are summed apart (held), without information; held_only: those blocks alone,
// the others left as they are (all the last pass of a held-out run needs).
void Linearize(const ConstraintData& d,
               const FixedAxesResidual& f,
               const Blocks& b,
               const std::vector<Vec3>& at,
               const CarryingPrior& carrying,
               const std::vector<char>* held_out,
               bool held_only,
               std::vector<Linearized>* linearized);

// What the smoother's runs on one recording share: the data at fixed axes, the carrying angle's
// prior, the noise variance the first pass starts from and the inflation of the residuals'
// variance for their correlation (heading_smoother.cc).
struct SmootherProblem {
  const ConstraintData& d;
  const FixedAxesResidual& f;
  const HeadingSmootherParams& p;
  CarryingPrior carrying;
  double sigma2 = 0;
  double inflation = 1;
};

// One run's choices.
struct SmootherRunSpec {
  double q = 0;                              // the rate's wander [rad^2/s^3]
  const std::vector<bool>* jumps = nullptr;  // blocks a jump enters (nullptr: none)
  // blocks whose residuals are scored apart, without their information (cross-validation)
  const std::vector<char>* held_out = nullptr;
  int iterations = -1;  // passes; -1: p.iterations
  // the blocks linearized at the start x (a run's lin on all blocks), which saves the first
  // linearization; nullptr: formed here
  const std::vector<Linearized>* lin_at_x = nullptr;
  double rate_var0 = 1e2;  // the first block's rate's prior variance about x[0]'s [rad^2/s^2]
};

// The iterated smoother from the linearization point x per block: each pass filters and smooths
// (RunRts) the blocks linearized at the previous pass's estimate, with the noise variance
// re-estimated from its residuals.
SmootherRun RunSmoother(const SmootherProblem& problem,
                        const Blocks& b,
                        std::vector<Vec3> x,
                        const SmootherRunSpec& spec);

std::vector<double> PerSample(const ConstraintData& d, const Blocks& b, const std::vector<Vec3>& x);

// A jump within a block (a 9D filter's heading can jump within a sample): the block's line
// cannot step, and the fit there may overshoot beyond both levels. Where the fit over a jump
// event's blocks and two blocks on either side leaves the band between the line before and the
// line after by more than tolerance, delta as a step from one line to the other, at the sample
// where the step fits best, replaces it if it fits better. (A fit inside the band is a
// transition of some length, which the step would not be.) Returns the change of the cost.
double StepThroughJumps(const ConstraintData& d,
                        const FixedAxesResidual& f,
                        const Blocks& b,
                        const std::vector<Vec3>& x,
                        const std::vector<bool>& jump,
                        double tolerance,
                        std::vector<double>* delta);

}  // namespace elbowcal::internal
