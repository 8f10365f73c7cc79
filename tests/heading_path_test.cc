// The heading smoother's first step (estimator/heading_path.cc): the blocks of the recording and
// the Viterbi path of delta over them. With the true axes the path follows the simulator's true
// delta(t), its jumps included, and a gap in the time column costs blocks only up to the bound
// that lets the path turn by a full circle across it.
#include <gtest/gtest.h>

#include <cmath>

#include "common/rotation.h"
#include "estimator/internal/heading_blocks.h"
#include "sim/simulator.h"

namespace elbowcal::internal {
namespace {

TEST(HeadingPathTest, WithTheTrueAxesThePathFollowsTheTrueHeadingAndItsJumps) {
  Scenario sc = DefaultScenario();
  sc.motion.kind = MotionKind::kRandom;
  sc.motion.duration_s = 40;
  sc.heading.preset = HeadingPreset::kNone;
  sc.heading.s2 = {.kind = HeadingKind::kJumps, .transition_s = 0.3, .jump_min_deg = 60};
  const Simulation sim = Simulate(sc);
  const ConstraintData d = PrepareConstraintData(sim.recording);
  const FixedAxesResidual f = PrepareFixedAxes(d, sim.truth.j1_S1, sim.truth.j2_S2);
  const HeadingSmootherParams p;
  const Blocks b = MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p));
  const Path path = ViterbiPath(b, p, 0.0, {});
  ASSERT_EQ(path.delta.size(), b.size());
  // per block against the truth at the block's middle sample (the path's grid is 3 deg apart
  // and its steps are a block's: the jumps' 0.3 s transitions cost a block or two each)
  int far = 0;
  double sum_sq = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    const size_t k = (b.begin[i] + b.begin[i + 1]) / 2;
    const double e = Wrap180(path.delta[i] * kRadToDeg - sim.truth.delta_deg[k]);
    sum_sq += e * e;
    far += std::abs(e) > 10;
  }
  EXPECT_LT(std::sqrt(sum_sq / b.size()), 3.0);  // (measured 1.4)
  EXPECT_LE(far, 2);                             // (measured 1: a jump's transition)
  // each true jump (delta turning by 30 deg or more within 0.3 s) has a jump of the path within
  // a second of it (the path's candidates: the model selection tests each later)
  const auto events = JumpEvents(b, path.jump);
  int true_jumps = 0;
  for (size_t k = 30; k < sim.truth.t_s.size(); ++k) {
    if (std::abs(sim.truth.delta_deg[k] - sim.truth.delta_deg[k - 30]) < 30) continue;
    ++true_jumps;
    const double t = d.t_rel_s[k];  // (the blocks' times are the constraint's)
    bool seen = false;
    for (const auto& [first, last] : events)
      seen |= std::abs(b.t[first] - t) < 1.0 || std::abs(b.t[last] - t) < 1.0;
    EXPECT_TRUE(seen) << "the jump at " << t << " s";
    k += 100;  // (one jump, one check)
  }
  EXPECT_EQ(true_jumps, 2);
}

TEST(HeadingPathTest, AGapCostsNoMoreBlocksThanAFullTurnNeeds) {
  const Simulation sim = Simulate(DefaultScenario());
  Recording rec = sim.recording;
  const size_t half = rec.size() / 2;
  for (size_t k = half; k < rec.size(); ++k) rec.t_s[k] += 1e6;  // a logger's clock jump
  const ConstraintData d = PrepareConstraintData(rec), d0 = PrepareConstraintData(sim.recording);
  const HeadingSmootherParams p;
  const Blocks b = MakeBlocks(d, nullptr, p.block_s, MaxEmptyBlocks(p));
  const Blocks b0 = MakeBlocks(d0, nullptr, p.block_s, MaxEmptyBlocks(p));
  EXPECT_LE(b.size(), b0.size() + MaxEmptyBlocks(p) + 1);
  // every sample in exactly one block, the first after the gap flagged
  EXPECT_EQ(b.begin.back(), rec.size());
  size_t after_gap = 0;
  for (size_t i = 0; i < b.size(); ++i) {
    if (!b.after_gap[i]) continue;
    ++after_gap;
    EXPECT_EQ(b.begin[i], half) << i;
  }
  EXPECT_EQ(after_gap, 1u);
}

}  // namespace
}  // namespace elbowcal::internal
