// The heading smoother's path search: the recording in blocks with their moments, and the
// Viterbi search over a delta grid (step 1 of estimator/heading_smoother.h).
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
namespace {

void AddMoments(double a, double b, double g, std::array<double, 6>* m) {
  (*m)[0] += a * a;
  (*m)[1] += a * b;
  (*m)[2] += a * g;
  (*m)[3] += b * b;
  (*m)[4] += b * g;
  (*m)[5] += g * g;
}
}  // namespace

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
size_t MaxEmptyBlocks(const HeadingSmootherParams& p) {
  return static_cast<size_t>(std::ceil(2 * kPi / PathTau(p))) + 1;
}
double BlockCost(const std::array<double, 6>& m, double c, double s) {
  return m[0] + 2 * c * m[1] + 2 * s * m[2] + c * c * m[3] + 2 * c * s * m[4] + s * s * m[5];
}
Path ViterbiPath(const Blocks& b,
                 const HeadingSmootherParams& p,
                 double sigma2_given,
                 const CarryingPrior& carrying,
                 bool minima_only) {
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
void MarkJumpBlocks(const Blocks& b, const std::vector<double>& t_rel_s, std::vector<bool>* jump) {
  for (double t : t_rel_s) {
    const size_t i = std::lower_bound(b.t.begin(), b.t.end(), t) - b.t.begin();
    if (i < b.size()) (*jump)[i] = true;
  }
}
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
}  // namespace elbowcal::internal
