#include "estimator/heading_smoother.h"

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
#include "estimator/internal/kernels.h"

namespace elbowcal {
namespace {

// the smoother's state per block: [delta, rate, sin(beta)] (sin(beta) constant)
using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

constexpr double kJumpMergeS = 1.0;  // jump blocks closer than this are one event [s]

// the path search's smooth step per block, tau = rate * block_s (at least one grid step)
double PathTau(const HeadingSmootherParams& p) {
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
Blocks SubBlocks(const Blocks& b, size_t lo, size_t hi) {
  Blocks w;
  w.begin.assign(b.begin.begin() + lo, b.begin.begin() + hi + 2);
  w.t.assign(b.t.begin() + lo, b.t.begin() + hi + 1);
  w.m.assign(b.m.begin() + lo, b.m.begin() + hi + 1);
  w.mc.assign(b.mc.begin() + lo, b.mc.begin() + hi + 1);
  w.gc.assign(b.gc.begin() + lo, b.gc.begin() + hi + 1);
  w.after_gap.assign(b.after_gap.begin() + lo, b.after_gap.begin() + hi + 1);
  return w;
}

// jump blocks grouped into events: [first, last] block, consecutive jump blocks closer than
// kJumpMergeS in one; a jump after a gap in the recording is an event of its own (the gap places
// it, so that it is kept or not apart from the path's jumps beside it)
std::vector<std::pair<size_t, size_t>> JumpEvents(const Blocks& b, const std::vector<bool>& jump) {
  std::vector<std::pair<size_t, size_t>> events;
  bool alone = false;  // the last event is a gap's
  for (size_t i = 0; i < jump.size(); ++i) {
    if (!jump[i]) continue;
    const bool gap = b.after_gap[i];
    if (!events.empty() && !gap && !alone && b.t[i] - b.t[events.back().second] < kJumpMergeS)
      events.back().second = i;
    else
      events.push_back({i, i});
    alone = gap;
  }
  return events;
}

void AddMoments(double a, double b, double g, std::array<double, 6>* m) {
  (*m)[0] += a * a;
  (*m)[1] += a * b;
  (*m)[2] += a * g;
  (*m)[3] += b * b;
  (*m)[4] += b * g;
  (*m)[5] += g * g;
}

// f: the moments' residuals (nullptr: the blocks' samples and times alone). Blocks of block_s
// seconds on a grid from the first sample; within a time gap of the recording at most max_empty
// empty blocks are kept (the grid moves on to the next sample's block), so that the blocks are
// bounded by the samples, not the gaps' length: max_empty is chosen so that the path search can
// turn by a full circle across them anyway (MaxEmptyBlocks), and the smoother's transition over
// the gap is exact whatever the number of blocks in it.
Blocks MakeBlocks(const ConstraintData& d,
                  const FixedAxesResidual* f,
                  double block_s,
                  size_t max_empty) {
  Blocks b;
  const size_t n = d.size();
  double origin = d.t_rel_s.front();  // the grid's origin, moved on past skipped empty blocks
  const double last = d.t_rel_s.back();
  size_t k = 0;
  for (size_t i = 0;; ++i) {
    const double end = origin + (i + 1) * block_s;
    const bool final = std::floor((last - origin) / block_s + 1e-9) <= static_cast<double>(i);
    b.begin.push_back(k);
    b.m.push_back({0, 0, 0, 0, 0, 0});
    b.mc.push_back({0, 0, 0, 0, 0, 0});
    b.gc.push_back({0, 0, 0});
    double ts = 0;
    size_t count = 0;
    for (; k < n && (d.t_rel_s[k] < end || final); ++k, ++count) {
      ts += d.t_rel_s[k];
      if (!f) continue;
      AddMoments(f->alpha[k], f->beta[k], f->gamma[k], &b.m.back());
      AddMoments(f->dot0[k], f->dotc[k], f->dots[k], &b.mc.back());
      b.gc.back()[0] += f->dot0[k];
      b.gc.back()[1] += f->dotc[k];
      b.gc.back()[2] += f->dots[k];
    }
    b.t.push_back(count ? ts / count : origin + (i + 0.5) * block_s);
    if (final) break;
    // a gap: the empty blocks before the next sample's beyond max_empty are skipped
    if (k < n) {
      const double empty = std::floor((d.t_rel_s[k] - end) / block_s + 1e-9);
      if (empty > static_cast<double>(max_empty))
        origin += (empty - static_cast<double>(max_empty)) * block_s;
    }
  }
  const size_t nb = b.t.size();
  b.begin.push_back(n);
  b.after_gap.assign(nb, 0);
  for (size_t i = 1; i < nb; ++i) {
    const size_t k = b.begin[i];
    b.after_gap[i] = k > 0 && k < b.begin[i + 1] && d.t_rel_s[k] - d.t_rel_s[k - 1] > kLongTimeGapS;
  }
  return b;
}

// the empty blocks across which the path search turns by a full circle in smooth steps
size_t MaxEmptyBlocks(const HeadingSmootherParams& p) {
  return static_cast<size_t>(std::ceil(2 * kPi / PathTau(p))) + 1;
}

double BlockCost(const std::array<double, 6>& m, double c, double s) {
  return m[0] + 2 * c * m[1] + 2 * s * m[2] + c * c * m[3] + 2 * c * s * m[4] + s * s * m[5];
}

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
                 bool minima_only = false) {
  const int S = p.grid_states;
  const size_t nb = b.size();
  const StateGrid grid(S);
  // noise floor: the median over blocks of the best constant-delta fit per sample
  std::vector<double> floor_per_sample;
  std::vector<double> node(nb * S);
  for (size_t i = 0; i < nb; ++i) {
    double* row = node.data() + i * S;
    grid.Costs(b.m[i], row);
    double lo = std::numeric_limits<double>::infinity();
    for (int j = 0; j < S; ++j) {
      row[j] = std::max(0.0, row[j]);
      lo = std::min(lo, row[j]);
    }
    const size_t count = b.begin[i + 1] - b.begin[i];
    if (count >= 2) floor_per_sample.push_back(lo / (count - 1));
  }
  Path path;
  double sigma2 = 0;
  if (!floor_per_sample.empty()) sigma2 = Median(std::move(floor_per_sample));
  double scale = 0;
  for (size_t i = 0; i < nb; ++i) scale += b.m[i][0] + b.m[i][3] + b.m[i][5];
  sigma2 = std::max(sigma2, 1e-12 * scale / std::max<size_t>(1, b.begin.back()) + 1e-300);
  if (sigma2_given > 0) sigma2 = sigma2_given;
  path.sigma2 = sigma2;
  const double res = 2 * kPi / S;
  if (minima_only) {
    path.jump.assign(nb, false);
    path.delta.resize(nb);
    for (size_t i = 0; i < nb; ++i)
      path.delta[i] =
          -kPi + res * (std::min_element(node.begin() + i * S, node.begin() + (i + 1) * S) -
                        (node.begin() + i * S));
    return path;
  }

  const double tau = PathTau(p);
  const int K = std::clamp(static_cast<int>(std::ceil(3 * tau / res)), 1, S);
  std::vector<double> quad(K + 1);
  for (int dk = 0; dk <= K; ++dk)
    quad[dk] = std::min(0.5 * (dk * res) * (dk * res) / (tau * tau), p.path_jump_cost);
  // each block's cost in nats: the constraint's and the carrying angle's
  {
    std::vector<double> carrying_nats(S);
    for (size_t i = 0; i < nb; ++i) {
      carrying.Nats(b, i, grid, carrying_nats.data());
      for (int j = 0; j < S; ++j)
        node[i * S + j] = node[i * S + j] / (2 * sigma2) + carrying_nats[j];
    }
  }
  // forward: each block's row of node becomes the best path's value into each of its states,
  // the best of a jump from the previous block's best state and the window of smooth steps (the
  // window's offsets outermost: the loop over states vectorizes). The back pointers are not
  // stored: the backtrack finds the one it needs from the previous row
  std::vector<double> Vpad(S + 2 * K);
  auto pad = [&](const double* V) {  // V padded circularly, so that the window needs no modulo
    std::copy(V + S - K, V + S, Vpad.begin());
    std::copy(V, V + S, Vpad.begin() + K);
    std::copy(V, V + K, Vpad.begin() + K + S);
  };
  // each block's best state, where a jump into the next block comes from
  std::vector<int> jump_from(nb);
  for (size_t i = 1; i < nb; ++i) {
    const double* V = node.data() + (i - 1) * S;
    double* Vn = node.data() + i * S;
    pad(V);
    jump_from[i - 1] = static_cast<int>(std::min_element(V, V + S) - V);
    const double jump_value = V[jump_from[i - 1]] + p.path_jump_cost;
    // (in chunks of kChunk states held in registers over the window)
    constexpr int kChunk = 8;
    using Chunk = Eigen::Array<double, kChunk, 1>;
    int j0 = 0;
    for (; j0 + kChunk <= S; j0 += kChunk) {
      Chunk chunk = Chunk::Constant(jump_value);
      for (int dk = -K; dk <= K; ++dk)
        chunk = chunk.min(Eigen::Map<const Chunk>(Vpad.data() + K + dk + j0) + quad[std::abs(dk)]);
      Eigen::Map<Chunk>(Vn + j0) += chunk;
    }
    for (int j = j0; j < S; ++j) {
      double v = jump_value;
      for (int dk = -K; dk <= K; ++dk) v = std::min(v, Vpad[K + dk + j] + quad[std::abs(dk)]);
      Vn[j] += v;
    }
  }
  // backtrack: into state j of block i, the transition of the forward pass's minimum (ties go
  // to the jump, then to the smallest dk), then unwrap
  std::vector<int> state(nb);
  {
    const double* V = node.data() + (nb - 1) * S;
    state[nb - 1] = static_cast<int>(std::min_element(V, V + S) - V);
  }
  path.jump.assign(nb, false);
  for (size_t i = nb - 1; i > 0; --i) {
    const double* V = node.data() + (i - 1) * S;
    const int j = state[i], jump_state = jump_from[i - 1];
    double best = V[jump_state] + p.path_jump_cost;
    int from = jump_state;
    path.jump[i] = true;
    for (int dk = -K; dk <= K; ++dk) {
      const int prev = (j + dk + S) % S;
      const double v = V[prev] + quad[std::abs(dk)];
      if (v < best) {
        best = v;
        from = prev;
        path.jump[i] = false;
      }
    }
    state[i - 1] = from;
  }
  path.delta.resize(nb);
  path.delta[0] = -kPi + res * state[0];
  for (size_t i = 1; i < nb; ++i) {
    const double raw = -kPi + res * state[i];
    path.delta[i] = path.delta[i - 1] + WrapPi(raw - path.delta[i - 1]);
    // a run of steps faster than wandering (beyond 2 tau per block) is a jump too, spread over a
    // few blocks; each jump must then pay for itself in the smoother
    if (std::abs(path.delta[i] - path.delta[i - 1]) > 2 * tau) path.jump[i] = true;
  }
  return path;
}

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

// jump flags per block from jump times: the first block at or after each time
void MarkJumpBlocks(const Blocks& b, const std::vector<double>& t_rel_s, std::vector<bool>* jump) {
  for (double t : t_rel_s) {
    const size_t i = std::lower_bound(b.t.begin(), b.t.end(), t) - b.t.begin();
    if (i < b.size()) (*jump)[i] = true;
  }
}

// jump flags at the blocks after a gap in the recording longer than kLongTimeGapS (each
// modelled jump must then pay for itself, as the path's). The gap is the part's step: within
// margin_s of either side of it there is too little data to tell a jump of the path's from an
// artifact (as at the recording's ends), so none is modelled there.
void MarkGapJumps(const ConstraintData& d,
                  const Blocks& b,
                  double margin_s,
                  std::vector<bool>* jump) {
  const size_t nb = b.size();
  for (size_t i = 1; i < nb; ++i) {
    if (!b.after_gap[i]) continue;
    (*jump)[i] = true;
    const double before = d.t_rel_s[b.begin[i] - 1], after = d.t_rel_s[b.begin[i]];
    for (size_t j = i; j-- > 0 && b.t[j] > before - margin_s;)
      if (!b.after_gap[j]) (*jump)[j] = false;
    for (size_t j = i + 1; j < nb && b.t[j] < after + margin_s; ++j)
      if (!b.after_gap[j]) (*jump)[j] = false;
  }
}

// e_k and de/ddelta with c = cos(delta), s = sin(delta) given; with h: also
// h_k = u . Rz(delta) v2 and dh/ddelta
void EvaluateCS(const FixedAxesResidual& f,
                size_t k,
                double c,
                double s,
                double* e,
                double* de,
                double* h = nullptr,
                double* dh = nullptr) {
  *e = f.alpha[k] + f.beta[k] * c + f.gamma[k] * s;
  *de = -f.beta[k] * s + f.gamma[k] * c;
  if (!h) return;
  *h = f.dot0[k] + f.dotc[k] * c + f.dots[k] * s;
  *dh = -f.dotc[k] * s + f.dots[k] * c;
}

// the same at delta
void Evaluate(const FixedAxesResidual& f,
              size_t k,
              double delta,
              double* e,
              double* de,
              double* h = nullptr,
              double* dh = nullptr) {
  EvaluateCS(f, k, std::cos(delta), std::sin(delta), e, de, h, dh);
}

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

SmootherRun RunSmoother(const ConstraintData& d,
                        const FixedAxesResidual& f,
                        const Blocks& b,
                        std::vector<Vec3> x,  // linearization point per block
                        double q,
                        const std::vector<bool>* jumps,
                        double sigma2,
                        double inflation,
                        const CarryingPrior& carrying,
                        const HeadingSmootherParams& p,
                        const std::vector<char>* held_out = nullptr,
                        int iterations = -1,
                        const std::vector<Linearized>* lin_at_x = nullptr,
                        double rate_var0 = 1e2) {
  const size_t nb = b.size();
  const double jump_var = std::pow(p.jump_std_deg * kDegToRad, 2);
  // lin_at_x (optional): the blocks linearized at x (a run's lin on all blocks: its held-out
  // blocks' information is not used); rate_var0: the first block's rate's prior variance about
  // x[0]'s rate [rad^2/s^2]
  std::vector<Linearized> lin = lin_at_x ? *lin_at_x : std::vector<Linearized>(nb);
  if (!lin_at_x) Linearize(d, f, b, x, carrying, held_out, false, &lin);
  const Transition transition(b, q, jumps, jump_var);  // the same in every pass
  std::vector<Vec3> xf(nb), xp(nb), xs(nb);
  std::vector<Mat3> Pf(nb), Pp(nb), Ps(nb);
  SmootherRun run;
  const int passes = iterations > 0 ? iterations : p.iterations;
  for (int it = 0; it < passes; ++it) {
    // forward filter: predict, then the block's information (none in a held-out block: the
    // state only predicts there)
    Vec3 xe = x[0];
    Mat3 P = Mat3::Zero();
    P(0, 0) = 1e2;
    P(1, 1) = rate_var0;  // (about x[0]'s rate)
    P(2, 2) = 1.0;        // sin(beta) in [-1, 1]
    for (size_t i = 0; i < nb; ++i) {
      if (i > 0) {
        xe = xf[i - 1];
        xe[0] += transition.h[i] * xe[1];
        P = transition.Predict(Pf[i - 1], i);
      }
      xp[i] = xe;
      Pp[i] = P;
      // (an empty block, inside a gap of the recording, has no information either)
      if ((!held_out || !(*held_out)[i]) && b.count(i) > 0) {
        // Y = Y_e / sigma2 + Y_c / carrying_var from their distinct elements (Y_e's third row
        // and column are zero)
        const Linearized& l = lin[i];
        Mat3 Y;
        Vec3 y;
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
        // the information update with one inverse: P+ = (P^-1 + Y)^-1 = (I + P Y)^-1 P and
        // x+ = P+ (P^-1 x + y) = (I + P Y)^-1 (x + P y)
        const Mat3 A_inv = (Mat3::Identity() + P * Y).inverse();
        xe = A_inv * (xe + P * y);
        P = A_inv * P;
        P = 0.5 * (P + P.transpose()).eval();
      }
      xf[i] = xe;
      Pf[i] = P;
    }
    // the last pass of a run with held-out blocks: its score alone (the held-out blocks'
    // residuals at the estimate), without the covariances and the fit's own cost
    const bool score_only = held_out && it + 1 == passes;
    // backward (Rauch-Tung-Striebel)
    xs[nb - 1] = xf[nb - 1];
    Ps[nb - 1] = Pf[nb - 1];
    for (size_t i = nb - 1; i-- > 0;) {
      const Mat3 C = transition.SmootherGain(Pf[i], Pp[i + 1], i);
      xs[i] = xf[i] + C * (xs[i + 1] - xp[i + 1]);
      if (!score_only) Ps[i] = Pf[i] + C * (Ps[i + 1] - Pp[i + 1]) * C.transpose();
    }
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
      peff += (lin[i].Y_e * Ps[i]).trace() / sigma2;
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
    sigma2 = std::max(inflation * cost / std::max(1.0, n - peff), 1e-300);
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

}  // namespace

void HeadingSmootherParams::Validate() const {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("heading smoother: " + field + " " + why);
  };
  if (!(block_s > 0)) fail("block_s", "must be > 0");
  if (grid_states < 8 || grid_states > 0x7fff) fail("grid_states", "must be in [8, 32767]");
  if (!(path_rate_deg_s > 0)) fail("path_rate_deg_s", "must be > 0");
  if (!(path_jump_cost > 0)) fail("path_jump_cost", "must be > 0");
  if (!(jump_std_deg > 0)) fail("jump_std_deg", "must be > 0");
  if (!(jump_margin_s >= 0)) fail("jump_margin_s", "must be >= 0");
  if (!(jump_test_window_s > 0)) fail("jump_test_window_s", "must be > 0");
  if (iterations < 1) fail("iterations", "must be >= 1");
  if (!(carrying_std_deg >= 0)) fail("carrying_std_deg", "must be >= 0");
  if (!(cv_stop >= 0)) fail("cv_stop", "must be >= 0");
  if (q_grid.empty() && fixed_q < 0) fail("q_grid", "must not be empty");
  for (double q : q_grid)
    if (!(q >= 0)) fail("q_grid", "values must be >= 0");
}

HeadingSmootherResult SmoothHeading(const ConstraintData& d,
                                    const FixedAxesResidual& f,
                                    const HeadingSmootherParams& p,
                                    const std::vector<double>& start_delta,
                                    const std::vector<double>& start_jumps) {
  p.Validate();
  HeadingSmootherResult out;
  const size_t n = d.size();
  if (n < 2) {
    out.delta_rad.assign(n, start_delta.empty() ? 0.0 : start_delta.front());
    return out;
  }
  const Blocks b = MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p));
  const size_t nb = b.size();
  // the residuals of smooth motion are correlated from sample to sample (inclination errors,
  // soft tissue): from the first path's residuals, the variance inflation (1 + rho) / (1 - rho)
  // that makes n correlated residuals count as the n (1 - rho) / (1 + rho) independent ones they
  // are worth; the path is then searched again with the inflated variance
  auto residual_stats = [&](const std::vector<double>& delta_per_block, double* mean_e2) {
    double ee = 0, lag = 0, prev = 0;
    for (size_t i = 0; i < nb; ++i) {
      const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        double e, de;
        EvaluateCS(f, k, c, sn, &e, &de);
        ee += e * e;
        if (k > 0) lag += e * prev;
        prev = e;
      }
    }
    *mean_e2 = ee / n;
    return std::clamp(ee > 0 ? lag / ee : 0.0, 0.0, 0.99);
  };
  // linearization points from a path (rates by central differences) and a carrying angle
  auto states_from = [&](const std::vector<double>& delta_per_block, double sin_beta) {
    std::vector<Vec3> x(nb);
    for (size_t i = 0; i < nb; ++i) {
      const size_t lo = i > 0 ? i - 1 : i, hi = i + 1 < nb ? i + 1 : i;
      const double rate =
          hi > lo ? (delta_per_block[hi] - delta_per_block[lo]) / (b.t[hi] - b.t[lo]) : 0.0;
      x[i] = Vec3(delta_per_block[i], rate, sin_beta);
    }
    return x;
  };
  // the start per block, with its own jumps: steps beyond the path search's smooth range
  const bool have_start = start_delta.size() == n;
  Path start;
  if (have_start) {
    const double tau = PathTau(p);
    start.delta.resize(nb);
    start.jump.assign(nb, false);
    for (size_t i = 0; i < nb; ++i) start.delta[i] = start_delta[std::min(b.begin[i], n - 1)];
    if (start_jumps.empty()) {
      for (size_t i = 1; i < nb; ++i)
        start.jump[i] = std::abs(start.delta[i] - start.delta[i - 1]) > 3 * tau;
    }
    MarkJumpBlocks(b, start_jumps, &start.jump);
  }

  // the carrying angle of a path: the median of u . Rz(delta) v2 over its samples
  auto sin_beta_of = [&](const std::vector<double>& delta_per_block) {
    std::vector<double> v(n);
    for (size_t i = 0; i < nb; ++i) {
      const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        double e, de, h, dh;
        EvaluateCS(f, k, c, sn, &e, &de, &h, &dh);
        v[k] = h;
      }
    }
    return Median(std::move(v));
  };
  CarryingPrior carrying;
  if (p.carrying_std_deg > 0) carrying.var = std::pow(p.carrying_std_deg * kDegToRad, 2);

  Path path;
  double inflation = 1.0;
  if (have_start && !p.search_path) {
    double mean_e2;
    const double rho = residual_stats(start.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    path = start;
    path.sigma2 = mean_e2 * inflation;
    carrying.sin_beta = sin_beta_of(path.delta);
  } else {
    path = ViterbiPath(b, p, 0.0, {}, true);
    double mean_e2;
    const double rho = residual_stats(path.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    const double sigma2 = path.sigma2 * inflation;
    // the path from the constraint alone, whose carrying angle (its median: a wrong branch or a
    // false jump over a minority of the samples does not move it) then enters the search
    path = ViterbiPath(b, p, sigma2, {});
    // the residual correlation again, now from a continuous path (the blocks' own minima jump
    // between branches where the data are ambiguous, which correlates their residuals)
    const double floor = path.sigma2 / inflation;
    const double rho_path = residual_stats(path.delta, &mean_e2);
    inflation = (1 + rho_path) / (1 - rho_path);
    const double sigma2_path = floor * inflation;
    path.sigma2 = sigma2_path;
    if (carrying.on()) {
      carrying.sin_beta = sin_beta_of(path.delta);
      path = ViterbiPath(b, p, sigma2_path, carrying);
    }
    if (have_start) {
      // the given start, where it fits better than the path
      double cost_start = 0, cost_path = 0;
      for (size_t i = 0; i < nb; ++i) {
        cost_start += BlockCost(b.m[i], std::cos(start.delta[i]), std::sin(start.delta[i]));
        cost_path += BlockCost(b.m[i], std::cos(path.delta[i]), std::sin(path.delta[i]));
      }
      if (cost_start <= cost_path) {
        const double sigma2 = path.sigma2;
        path = start;
        path.sigma2 = sigma2;
      }
    }
  }
  MarkGapJumps(d, b, p.jump_margin_s, &path.jump);
  // (the carrying angle's first value: the path's; the smoother then estimates it with delta)
  if (carrying.on()) carrying.sin_beta = sin_beta_of(path.delta);
  const std::vector<Vec3> x0 = states_from(path.delta, carrying.sin_beta);
  const bool have_jumps =
      p.allow_jumps && std::find(path.jump.begin(), path.jump.end(), true) != path.jump.end();

  const std::vector<bool> candidates = path.jump;
  std::vector<double> qs;
  if (p.fixed_q >= 0) {
    qs = {p.fixed_q};
  } else {
    for (double q : p.q_grid)
      if (q == 0 || p.allow_wander) qs.push_back(q);
    std::sort(qs.begin(), qs.end());
  }
  // each (q, jumps), from the simplest up, scored by two-fold cross-validation over segments of
  // cv_segment_s: the residuals of the held-out half at the delta(t) the other half predicts
  // there. Residuals correlated over less than a segment (inclination errors, soft tissue) cannot
  // be fitted by a wiggling delta(t) there, so the score does not reward fitting them, which a
  // likelihood of white residuals would.
  std::vector<char> fold[2] = {std::vector<char>(nb), std::vector<char>(nb)};
  for (size_t i = 0; i < nb; ++i) {
    const long seg = static_cast<long>(std::floor((b.t[i] - b.t[0]) / p.cv_segment_s));
    fold[0][i] = seg % 2 == 0;
    fold[1][i] = seg % 2 == 1;
  }
  struct Model {
    double q;
    bool jumps;
    double cv;
    SmootherRun run;  // the fit on all blocks, which the folds start from
  };
  std::vector<Model> models;
  // every model's fit starts from x0, linearized once
  std::vector<Linearized> lin0(nb);
  Linearize(d, f, b, x0, carrying, nullptr, false, &lin0);
  double q_best_plain = 0;  // the best q without jumps
  // (scored only where there is a choice; jumps_only: the group with the jumps alone, every q)
  const bool compare = qs.size() > 1 || (have_jumps && !p.jumps_only);
  if (have_jumps && p.jumps_only) q_best_plain = qs.back();
  for (int with_jumps = have_jumps && p.jumps_only ? 1 : 0; with_jumps <= (have_jumps ? 1 : 0);
       ++with_jumps) {
    // the score over q has one minimum: once two q in a row past the group's best score
    // more than cv_stop above it, q further on are not tried. Without the jumps q rises from 0;
    // with them it falls from the best q without them, as q beyond it are not tried: without the
    // jumps the rate must also follow the steps, so the q they need is no larger (and a large q
    // with jumps fits the noise)
    std::vector<double> group_qs = qs;
    if (with_jumps) {
      std::erase_if(group_qs, [&](double q) { return q > q_best_plain; });
      std::reverse(group_qs.begin(), group_qs.end());
    }
    const size_t group_begin = models.size();
    double group_best = std::numeric_limits<double>::infinity();
    int worse = 0;
    for (double q : group_qs) {
      if (worse >= 2) break;
      const std::vector<bool>* jumps = with_jumps ? &path.jump : nullptr;
      Model m{q,
              with_jumps == 1,
              0.0,
              RunSmoother(
                  d, f, b, x0, q, jumps, path.sigma2, inflation, carrying, p, nullptr, -1, &lin0)};
      if (compare) {
        // (from the fit's own last linearization, which is at its estimate)
        for (const std::vector<char>& held : fold)
          m.cv += RunSmoother(d,
                              f,
                              b,
                              m.run.x,
                              q,
                              jumps,
                              path.sigma2,
                              inflation,
                              carrying,
                              p,
                              &held,
                              2,
                              &m.run.lin)
                      .held_out_cost;
      }
      m.run.lin = {};  // not needed further (a model's fit is kept for the choice)
      if (m.cv < group_best) {
        group_best = m.cv;
        if (!with_jumps) q_best_plain = q;
        worse = 0;
      } else if (m.cv > group_best * (1 + p.cv_stop)) {
        ++worse;
      }
      models.push_back(std::move(m));
    }
    // (the models from the simplest up, q rising within each group)
    if (with_jumps) std::reverse(models.begin() + group_begin, models.end());
  }
  // the best score; then the simplest model within cv_tolerance of it
  double best_cv = std::numeric_limits<double>::infinity();
  for (const Model& m : models) best_cv = std::min(best_cv, m.cv);
  size_t chosen = 0;
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].cv <= best_cv * (1 + p.cv_tolerance)) {
      chosen = i;
      break;
    }
  }
  for (const Model& m : models) out.tried.push_back({m.q, m.jumps, m.cv});
  const Model& m = models[chosen];
  SmootherRun run = m.run;
  // the blocks linearized at run.x, where the tests below start (a model's were not kept; a
  // run that replaces it brings its own)
  auto at_run = [&]() -> const std::vector<Linearized>* {
    if (run.lin.empty()) {
      run.lin.resize(nb);
      Linearize(d, f, b, run.x, carrying, nullptr, false, &run.lin);
    }
    return &run.lin;
  };
  // Each jump event is tested on a window: the blocks within jump_test_window_s of it, or the
  // whole recording where that would be a quarter of it or more (a window's test costs two runs
  // on it, the whole recording's one). With q > 0 the estimate near an event hardly depends on
  // data further away (with the grid's smallest q the rate wanders by 2.6 deg/s in 20 s: the
  // smoother's memory is a few seconds), so on a long recording with many jumps (a fusion filter
  // restarting after each gap) each test costs its window, not the whole recording. A window's runs
  // start from a diffuse state at its first block, with and without the change alike, and are
  // compared on the window; with q = 0 (a line between the jumps, whose rate is one for the whole
  // recording and which a window would free) the rate is held at the whole recording's there. An
  // accepted change replaces the estimate on the window's inner half, and the whole recording is
  // fitted once more after the tests.
  struct Window {
    size_t lo = 0, hi = 0;  // blocks, inclusive
    bool whole = true;
    Blocks blocks;  // lo to hi (empty where whole)
  };
  auto window_of = [&](size_t first, size_t last) {
    Window w;
    const double reach = p.jump_test_window_s;
    w.lo = std::lower_bound(b.t.begin(), b.t.end(), b.t[first] - reach) - b.t.begin();
    w.hi = std::upper_bound(b.t.begin(), b.t.end(), b.t[last] + reach) - b.t.begin() - 1;
    w.whole = 4 * (w.hi - w.lo + 1) >= nb;
    if (w.whole) {
      w.lo = 0;
      w.hi = nb - 1;
    } else {
      w.blocks = SubBlocks(b, w.lo, w.hi);
    }
    return w;
  };
  // a run on the window from x (the whole recording's states) with the jumps; from_run: x is
  // run.x, whose linearization is at hand
  auto run_on = [&](const Window& w,
                    const std::vector<Vec3>& x,
                    const std::vector<bool>& jumps,
                    int iterations,
                    bool from_run) {
    // (a window's slices of them)
    std::vector<Vec3> window_x;
    std::vector<bool> window_jumps;
    std::vector<Linearized> window_lin;
    if (!w.whole) {
      const auto lo = static_cast<std::ptrdiff_t>(w.lo),
                 end = static_cast<std::ptrdiff_t>(w.hi + 1);
      window_x.assign(x.begin() + lo, x.begin() + end);
      window_jumps.assign(jumps.begin() + lo, jumps.begin() + end);
      if (from_run) window_lin.assign(at_run()->begin() + lo, at_run()->begin() + end);
    }
    const std::vector<Linearized>* lin = !from_run ? nullptr : w.whole ? at_run() : &window_lin;
    return RunSmoother(d,
                       f,
                       w.whole ? b : w.blocks,
                       w.whole ? x : window_x,
                       m.q,
                       w.whole ? &jumps : &window_jumps,
                       path.sigma2,
                       inflation,
                       carrying,
                       p,
                       nullptr,
                       iterations,
                       lin,
                       !w.whole && m.q == 0 ? 1e-12 : 1e2);
  };
  // the current fit's cost on the window [nats, at run.sigma2]: the whole recording's run, or a
  // window's run from it
  auto current_nats = [&](const Window& w, int iterations) {
    return w.whole ? run.Nats(run.sigma2)
                   : run_on(w, run.x, path.jump, iterations, true).Nats(run.sigma2);
  };
  bool refit = false;  // a window's change was accepted: the whole recording is fitted again
  // a window's run replaces the fit: the whole run, or on the window's inner half (the states
  // there and their linearization), turns of 2 pi beyond it carried on to the end
  auto accept = [&](const Window& w, SmootherRun&& local) {
    if (w.whole) {
      run = std::move(local);
      return;
    }
    refit = true;
    const size_t span = w.hi - w.lo + 1;
    const size_t a = w.lo == 0 ? 0 : w.lo + span / 4;
    const size_t c = w.hi + 1 == nb ? w.hi : w.hi - span / 4;
    auto turns = [&](size_t i) {
      return std::round((local.x[i - w.lo][0] - run.x[i][0]) / (2 * kPi)) * 2 * kPi;
    };
    const double left = turns(a);
    for (Vec3& x : local.x) x[0] -= left;
    const double right = turns(c);
    at_run();
    for (size_t i = a; i <= c; ++i) {
      run.x[i] = local.x[i - w.lo];
      run.lin[i] = local.lin[i - w.lo];
    }
    for (size_t i = c + 1; i < nb && right != 0; ++i) run.x[i][0] += right;
    // (a shifted state's linearization is no longer its own: formed anew when next needed)
    if (left != 0 || right != 0) run.lin.clear();
  };
  if (m.jumps) {
    // each jump (adjacent jump blocks within a second are one) must pay for itself: without
    // it the fit's cost must rise by more than the path search's jump cost (in the fit's inflated
    // variance), else it goes (a jump where the data cannot tell two branches apart, say)
    const std::vector<std::pair<size_t, size_t>> events = JumpEvents(b, path.jump);
    for (const auto& [first, last] : events) {
      std::vector<bool> without = path.jump;
      for (size_t i = first; i <= last; ++i) without[i] = false;
      const Window w = window_of(first, last);
      SmootherRun trial = run_on(w, run.x, without, 2, true);
      if (trial.Nats(run.sigma2) - current_nats(w, 2) < p.path_jump_cost) {
        path.jump = without;
        accept(w, std::move(trial));
      }
    }
    // a kept jump must be a step of the heading. Within one the blocks' line fits poorly (delta
    // sweeps tens of degrees in a block), so the path may pass through the cost's other branch
    // there; and an event whose net step the rates on either side explain is no jump but an
    // excursion that returns: held samples of a dropout, a spike. Each event is fitted again from
    // the straight way between its neighbours: an excursion without its jump; a jump whose fit
    // departs from the straight way by more than its step (a detour) from the straight way,
    // the others where it fits better. A jump within jump_margin_s of an end has too little data
    // on that side to be told from an artifact: it is not modelled.
    const double tau = PathTau(p);
    for (const auto& [first, last] : events) {
      if (!path.jump[first]) continue;
      std::vector<bool> without = path.jump;
      for (size_t i = first; i <= last; ++i) without[i] = false;
      const size_t lo = first >= 3 ? first - 3 : 0, hi = std::min(nb - 1, last + 3);
      const Window w = window_of(first, last);
      const bool at_start = b.t[first] - b.t.front() < p.jump_margin_s;
      if (at_start || b.t.back() - b.t[last] < p.jump_margin_s) {
        // without the jump, from where the fit is and from the inner side's line carried to the
        // end (the end's few blocks may sit on the other branch): the better
        path.jump = without;
        std::vector<Vec3> x = run.x;
        const size_t from = at_start ? hi : lo;
        for (size_t i = at_start ? 0 : lo + 1; i < (at_start ? hi : nb); ++i)
          x[i] = Vec3(x[from][0] + x[from][1] * (b.t[i] - b.t[from]), x[from][1], x[from][2]);
        SmootherRun stay = run_on(w, run.x, without, -1, true);
        SmootherRun extended = run_on(w, x, without, -1, false);
        const bool better = extended.Nats(stay.sigma2) < stay.Nats(stay.sigma2);
        accept(w, better ? std::move(extended) : std::move(stay));
        continue;
      }
      std::vector<Vec3> x = run.x;
      const double step = WrapPi(x[hi][0] - x[lo][0]);
      const double shift = x[lo][0] + step - x[hi][0];  // a whole turn where the path went round
      const double rate = step / (b.t[hi] - b.t[lo]);
      double excursion = 0;
      for (size_t i = lo + 1; i < nb; ++i) {
        if (i < hi) {
          x[i][0] = x[lo][0] + rate * (b.t[i] - b.t[lo]);
          x[i][1] = rate;
          excursion = std::max(excursion, std::abs(run.x[i][0] - x[i][0]));
        } else {
          x[i][0] += shift;
        }
      }
      // the step beyond what the rates on either side carry; below the path search's smallest
      // jump it is no jump
      const double carried = 0.5 * (run.x[lo][1] + run.x[hi][1]) * (b.t[hi] - b.t[lo]);
      if (std::abs(step - carried) < 2 * tau) {
        path.jump = without;
        accept(w, run_on(w, x, without, -1, false));
        continue;
      }
      SmootherRun straight = run_on(w, x, path.jump, -1, false);
      if (excursion > std::abs(step) || straight.Nats(run.sigma2) < current_nats(w, -1))
        accept(w, std::move(straight));
    }
    if (refit)
      run = RunSmoother(d, f, b, run.x, m.q, &path.jump, path.sigma2, inflation, carrying, p);
  }
  for (size_t i = 0; i < nb && have_jumps; ++i)
    if (candidates[i]) out.candidate_jump_t_rel_s.push_back(b.t[i]);
  out.delta_rad = PerSample(d, b, run.x);
  if (m.jumps)
    run.cost += StepThroughJumps(d, f, b, run.x, path.jump, 2 * PathTau(p), &out.delta_rad);
  out.q_rad2_s3 = m.q;
  if (m.jumps)
    for (size_t i = 0; i < nb; ++i)
      if (path.jump[i]) out.jump_t_rel_s.push_back(b.t[i]);
  out.sigma_rad_s = std::sqrt(run.sigma2);
  out.cv_cost = m.cv;
  out.effective_parameters = run.effective_parameters;
  out.cost = run.cost;
  return out;
}

double ProfileCost(const ConstraintData& d,
                   const FixedAxesResidual& f,
                   const HeadingSmootherParams& p) {
  p.Validate();
  if (d.size() < 2) return 0;
  const Blocks b = MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p));
  const StateGrid grid(p.grid_states);
  double cost = 0;
  std::vector<double> costs(p.grid_states);
  for (size_t i = 0; i < b.size(); ++i) {
    grid.Costs(b.m[i], costs.data());
    cost += std::max(0.0, *std::min_element(costs.begin(), costs.end()));
  }
  return cost;
}

double RefineJointly(const ConstraintData& d,
                     const HeadingSmootherParams& p,
                     double q,
                     const std::vector<double>& jump_t_rel_s,
                     double sigma_rad_s,
                     int iterations,
                     Eigen::Vector3d* j1,
                     Eigen::Vector3d* j2,
                     std::vector<double>* delta,
                     bool* converged) {
  const size_t n = d.size();
  if (converged) *converged = false;
  if (n < 2 || delta->size() != n) return std::numeric_limits<double>::quiet_NaN();
  p.Validate();
  SphericalAxis a1 = SphericalAxis::FromVector(*j1), a2 = SphericalAxis::FromVector(*j2);
  const Blocks b = MakeBlocks(d, nullptr, p.block_s, MaxEmptyBlocks(p));
  const size_t nb = b.size();
  const double sigma2 = std::max(sigma_rad_s * sigma_rad_s, 1e-300);
  const double carrying_var = std::pow(p.carrying_std_deg * kDegToRad, 2);
  const double jump_var = std::pow(p.jump_std_deg * kDegToRad, 2);
  // the jumps' blocks, their variance spread as in the smoother
  std::vector<bool> jump(nb, false);
  MarkJumpBlocks(b, jump_t_rel_s, &jump);
  const Transition transition(b, q, &jump, jump_var);
  // a jump's blocks and their neighbours do not inform the axes: the blocks' line cannot follow
  // a jump (within a sample, say), and its residuals there would pull the axes (a jump after a
  // gap is in the gap)
  std::vector<bool> use(nb, true);
  for (size_t i = 0; i < nb; ++i)
    if (jump[i] && !b.after_gap[i])
      for (size_t j = i >= 1 ? i - 1 : 0; j <= std::min(nb - 1, i + 1); ++j) use[j] = false;
  // the path's state per block: [delta, rate, sin(beta)]
  std::vector<Vec3> x(nb);
  auto sample_delta = [&](size_t i, size_t k) {
    return x[i][0] + x[i][1] * (d.t_rel_s[k] - b.t[i]);
  };
  {
    std::vector<double> sb;
    for (size_t k = 0; k < n; ++k) sb.push_back(AxesDot(d, k, *j1, *j2, (*delta)[k]));
    const double sin_beta = Median(std::move(sb));
    for (size_t i = 0; i < nb; ++i) {
      const size_t k0 = b.begin[i], k1 = b.begin[i + 1];
      if (k1 == k0) {
        x[i] = i > 0 ? x[i - 1] : Vec3::Zero();
        continue;
      }
      // delta at the block time and its rate, from the block's first and last samples
      const double rate = k1 - k0 >= 2 ? ((*delta)[k1 - 1] - (*delta)[k0]) /
                                             std::max(1e-9, d.t_rel_s[k1 - 1] - d.t_rel_s[k0])
                                       : 0.0;
      x[i] = Vec3((*delta)[k0] + rate * (b.t[i] - d.t_rel_s[k0]), rate, sin_beta);
    }
  }
  // the data's cost at the current axes and states, sum e^2 / (2 sigma2) plus the carrying
  // angle's (the path's prior is not in it: the steps it accepts are the joint Gauss-Newton
  // steps', halved where they would raise it)
  auto objective = [&](const Eigen::Vector3d& u1, const Eigen::Vector3d& u2) {
    double nats = 0;
    BlockPhase phase(d);
    for (size_t i = 0; i < nb; ++i) {
      if (!use[i]) {
        phase.Break();
        continue;
      }
      double carrying = 0;
      phase.Begin(x[i][0], x[i][1], b.t[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        phase.Next(k);
        const double c = phase.c(), sn = phase.s();
        double e;
        EvaluateSampleCS(d, k, u1, u2, c, sn, &e, nullptr);
        nats += e * e / (2 * sigma2);
        const double r = AxesDotCS(d, k, u1, u2, c, sn) - x[i][2];
        carrying += r * r;
      }
      if (carrying_var > 0 && b.count(i) > 0) nats += carrying / (2 * carrying_var * b.count(i));
    }
    return nats;
  };
  double nats = objective(*j1, *j2);
  // the joint linear system, path states x and axis steps a, is block tridiagonal in x with a
  // dense border in a. It is solved by the smoother's recursions with five right-hand sides
  // (the path's information and the four columns of its coupling to a, through the same gains),
  // then the 4 x 4 Schur complement in a: x(a) = x_hat - M a, (D - B^T M) a = y_a - B^T x_hat
  using Mat35 = Eigen::Matrix<double, 3, 5>;
  using Mat34 = Eigen::Matrix<double, 3, 4>;
  std::vector<Mat3> Yxx(nb), Pf(nb), Pp(nb);
  std::vector<Mat35> V(nb), Mf(nb), Mp(nb), Ms(nb);  // V: [y_x, Y_xa] per block
  std::vector<Vec3> xs(nb);
  for (int it = 0; it < iterations; ++it) {
    const internal::AxesTangents ax(a1, a2);
    Eigen::Matrix4d D = Eigen::Matrix4d::Identity() * 1e-2;  // the axis steps' vague prior
    Eigen::Vector4d y_a = Eigen::Vector4d::Zero();
    // each block's samples linearized at its state and the current axes (steps 0): a row
    // [H_x, H_a] adds H_x H_x^T to Y_xx, H_x H_a^T to Y_xa, H_a H_a^T to D
    auto add = [&](size_t i, const Vec3& hx, const Eigen::Vector4d& ha, double r, double var) {
      const double z = hx.dot(x[i]) - r;
      Yxx[i] += hx * hx.transpose() / var;
      V[i].col(0) += hx * z / var;
      V[i].rightCols<4>() += hx * ha.transpose() / var;
      D += ha * ha.transpose() / var;
      y_a += ha * z / var;
    };
    BlockPhase phase(d);
    for (size_t i = 0; i < nb; ++i) {
      Yxx[i].setZero();
      V[i].setZero();
      if (!use[i]) {
        phase.Break();
        continue;
      }
      const double carrying_n = carrying_var * b.count(i);
      phase.Begin(x[i][0], x[i][1], b.t[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        const double tau = d.t_rel_s[k] - b.t[i];
        phase.Next(k);
        const double c = phase.c(), sn = phase.s();
        double e;
        SampleDerivatives sd;
        EvaluateSampleCS(d, k, ax.j1, ax.j2, c, sn, &e, &sd);
        add(i, Vec3(sd.de_ddelta, sd.de_ddelta * tau, 0), ax.Row(sd), e, sigma2);
        if (carrying_var <= 0) continue;
        // h = u . Rz(delta) v2 - sin(beta), its derivatives in delta and the axes
        const Eigen::Vector3d u = d.R_E1S1[k] * ax.j1, v2 = d.R_E2S2[k] * ax.j2;
        const Eigen::Vector3d v(c * v2.x() - sn * v2.y(), sn * v2.x() + c * v2.y(), v2.z());
        const Eigen::Vector3d ut(c * u.x() + sn * u.y(), -sn * u.x() + c * u.y(), u.z());
        const double dh = u.x() * -v.y() + u.y() * v.x();  // u . (ez x v)
        const Eigen::Vector3d dh_dj1 = d.R_E1S1[k].transpose() * v;
        const Eigen::Vector3d dh_dj2 = d.R_E2S2[k].transpose() * ut;
        const Eigen::Vector4d ga(
            dh_dj1.dot(ax.j1_th), dh_dj1.dot(ax.j1_ph), dh_dj2.dot(ax.j2_th), dh_dj2.dot(ax.j2_ph));
        add(i, Vec3(dh, dh * tau, -1), ga, u.dot(v) - x[i][2], carrying_n);
      }
    }
    // forward filter (the path's prior mean in column 0, none for the coupling's columns), then
    // Rauch-Tung-Striebel
    Mat35 M = Mat35::Zero();
    M.col(0) = x[0];
    Mat3 P = Mat3::Zero();
    P.diagonal() << 1e2, 1e2, 1.0;
    for (size_t i = 0; i < nb; ++i) {
      if (i > 0) {
        M = Mf[i - 1];
        M.row(0) += transition.h[i] * M.row(1);
        P = transition.Predict(Pf[i - 1], i);
      }
      Mp[i] = M;
      Pp[i] = P;
      const Mat3 A_inv = (Mat3::Identity() + P * Yxx[i]).inverse();
      M = A_inv * (M + P * V[i]);
      P = A_inv * P;
      P = 0.5 * (P + P.transpose()).eval();
      Mf[i] = M;
      Pf[i] = P;
    }
    Ms[nb - 1] = Mf[nb - 1];
    for (size_t i = nb - 1; i-- > 0;) {
      const Mat3 C = transition.SmootherGain(Pf[i], Pp[i + 1], i);
      Ms[i] = Mf[i] + C * (Ms[i + 1] - Mp[i + 1]);
    }
    Eigen::Vector4d g = y_a;
    for (size_t i = 0; i < nb; ++i) {
      const Mat34 B = V[i].rightCols<4>();
      D -= B.transpose() * Ms[i].rightCols<4>();
      g -= B.transpose() * Ms[i].col(0);
    }
    const Eigen::Vector4d step = (0.5 * (D + D.transpose())).ldlt().solve(g);
    if (!step.allFinite()) break;
    for (size_t i = 0; i < nb; ++i) xs[i] = Ms[i].col(0) - Ms[i].rightCols<4>() * step;
    // the step, taken where it lowers the cost (halved until it does)
    const std::vector<Vec3> x_old = x;
    const SphericalAxis b1 = a1, b2 = a2;
    double trial = std::numeric_limits<double>::infinity();
    for (double alpha = 1; alpha > 1e-3; alpha *= 0.5) {
      a1 = b1;
      a2 = b2;
      const Eigen::Vector4d dx = alpha * step;
      internal::StepAxes(dx.data(), &a1, &a2);
      for (size_t i = 0; i < nb; ++i) x[i] = x_old[i] + alpha * (xs[i] - x_old[i]);
      trial = objective(a1.Vector(), a2.Vector());
      if (trial < nats) break;
    }
    if (!(trial < nats)) {  // no step lowers the cost: at its minimum
      a1 = b1;
      a2 = b2;
      x = x_old;
      if (converged) *converged = true;
      break;
    }
    a1.SwitchIfNeeded();
    a2.SwitchIfNeeded();
    const double decrease = nats - trial;
    nats = trial;
    if (decrease < 1e-6 * nats) {
      if (converged) *converged = true;
      break;
    }
  }
  *j1 = a1.Vector();
  *j2 = a2.Vector();
  for (size_t i = 0; i < nb; ++i)
    for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) (*delta)[k] = sample_delta(i, k);
  return nats;
}

double RefineAxes(const ConstraintData& d,
                  const std::vector<double>& delta,
                  int iterations,
                  Eigen::Vector3d* j1,
                  Eigen::Vector3d* j2,
                  bool* converged) {
  using Vec4 = Eigen::Vector4d;
  // the problem of internal::MinimizeGaussNewton: f = cost / 2 in the axes alone
  struct Problem : internal::DenseLeastSquares<4> {
    Problem(const ConstraintData& d, const std::vector<double>& delta) : d(d) {
      for (double x : delta) c.push_back(std::cos(x)), s.push_back(std::sin(x));
    }
    const ConstraintData& d;
    std::vector<double> c, s;  // cos and sin of delta_k
    SphericalAxis a1, a2, b1, b2;
    double trial_cost = 0;
    double Evaluate(const SphericalAxis& p1, const SphericalAxis& p2, bool normal_equations) {
      const internal::AxesTangents ax(p1, p2);
      double f = 0;
      if (normal_equations) H.setZero(), g.setZero();
      SampleDerivatives sd;
      for (size_t k = 0; k < d.size(); ++k) {
        double e;
        EvaluateSampleCS(d, k, ax.j1, ax.j2, c[k], s[k], &e, normal_equations ? &sd : nullptr);
        f += e * e;
        if (!normal_equations) continue;
        const Vec4 row = ax.Row(sd);
        H.selfadjointView<Eigen::Lower>().rankUpdate(row);
        g += row * e;
      }
      if (normal_equations) H = H.selfadjointView<Eigen::Lower>();
      return f;
    }
    double Try(double alpha, const Vec4& dx) {
      const Vec4 step = alpha * dx;
      b1 = a1;
      b2 = a2;
      internal::StepAxes(step.data(), &b1, &b2);
      trial_cost = Evaluate(b1, b2, false);
      return 0.5 * trial_cost;
    }
    void Accept() {
      a1 = b1;
      a2 = b2;
      a1.SwitchIfNeeded();
      a2.SwitchIfNeeded();
      cost = Evaluate(a1, a2, true);
    }
    double StepSize(double alpha, const Vec4& dx) const { return alpha * dx.cwiseAbs().maxCoeff(); }
  };
  Problem p(d, delta);
  p.a1 = SphericalAxis::FromVector(*j1);
  p.a2 = SphericalAxis::FromVector(*j2);
  p.cost = p.Evaluate(p.a1, p.a2, true);
  internal::GaussNewtonControls controls;
  controls.max_iterations = iterations;
  controls.max_halvings = 20;
  const internal::GaussNewtonOutcome out =
      internal::MinimizeGaussNewton<Problem, Vec4>(p, controls);
  if (converged) *converged = out.converged;
  *j1 = p.a1.Vector();
  *j2 = p.a2.Vector();
  return p.cost;
}

}  // namespace elbowcal
