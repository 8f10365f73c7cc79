// The heading model's choice: the BIC and the evidence a richer model needs.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "estimator/pipeline.h"

namespace elbowcal {
namespace {

// white residuals of a given RMS, reproducible
std::vector<double> WhiteResiduals(size_t n, double rms, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, rms);
  std::vector<double> e(n);
  for (double& x : e) x = g(rng);
  return e;
}
double Cost(const std::vector<double>& e) {
  double c = 0;
  for (double x : e) c += x * x;
  return c;
}

TEST(SelectByBicTest, BicIsTheFormulaAndTheSimplestWinsWithoutStrongEvidence) {
  const std::vector<double> line = WhiteResiduals(1000, 0.01, 1);
  const std::vector<double> flexible = WhiteResiduals(1000, 0.0099, 2);
  const BicChoice c =
      SelectByBic({{&line, Cost(line), 6}, {&flexible, Cost(flexible), 20}}, 0, 10.0);
  // white residuals: rho near 0, N_eff near N
  EXPECT_LT(c.lag1_correlation, 0.1);
  EXPECT_NEAR(c.bic[0], c.n_eff * std::log(Cost(line)) + 6 * std::log(c.n_eff), 1e-9);
  // 1% lower cost does not pay for 14 more parameters
  EXPECT_EQ(c.chosen, 0u);
}

TEST(SelectByBicTest, ARicherModelWinsOnStrongEvidenceWhateverTheOrder) {
  const std::vector<double> line = WhiteResiduals(1000, 0.02, 3);
  const std::vector<double> flexible = WhiteResiduals(1000, 0.01, 4);
  // listed richer first: the order of the list does not matter, the parameter count does
  const BicChoice c =
      SelectByBic({{&flexible, Cost(flexible), 20}, {&line, Cost(line), 6}}, 1, 10.0);
  EXPECT_EQ(c.chosen, 0u);
  // just below the evidence threshold: the simpler is kept
  const double needed = c.bic[1] - c.bic[0];
  EXPECT_EQ(SelectByBic({{&flexible, Cost(flexible), 20}, {&line, Cost(line), 6}}, 1, needed + 1e-6)
                .chosen,
            1u);
}

TEST(SelectByBicTest, CorrelatedResidualsAskForMoreEvidence) {
  // the same costs with residuals correlated from sample to sample (a misfitting line): fewer
  // effectively independent residuals, so the 25% lower cost no longer pays for 40 parameters
  const size_t n = 2000;
  std::vector<double> smooth(n);
  for (size_t k = 0; k < n; ++k) smooth[k] = 0.01 * std::sin(0.01 * k);
  const std::vector<double> white = WhiteResiduals(n, std::sqrt(Cost(smooth) / n), 5);
  const double richer_cost = 0.75 * Cost(smooth);
  const BicChoice correlated =
      SelectByBic({{&smooth, Cost(smooth), 6}, {&smooth, richer_cost, 46}}, 0, 10.0);
  const BicChoice independent =
      SelectByBic({{&white, Cost(white), 6}, {&white, 0.75 * Cost(white), 46}}, 0, 10.0);
  EXPECT_GT(correlated.lag1_correlation, 0.9);
  EXPECT_LT(correlated.n_eff, 0.1 * independent.n_eff);
  EXPECT_EQ(independent.chosen, 1u);
  EXPECT_EQ(correlated.chosen, 0u);
  EXPECT_THROW(SelectByBic({}, 0, 10.0), std::invalid_argument);
}

}  // namespace
}  // namespace elbowcal
