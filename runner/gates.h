// Accuracy regression gates: scenarios with thresholds on trial metrics (scenarios/gates.yaml).
//
//   gates:
//     - name: paper_worst_case
//       scenario: {motion: {kind: pick_and_place}}   # overrides on the built-in default
//       seeds: [1, 2, 3]
//       max: {axis1_err_deg: 1.0}                     # the worst seed must stay at or below
//       min: {identifiable: 1}                        # and at or above
#pragma once

#include <string>
#include <vector>

namespace elbowcal {

struct GateCheck {
  std::string gate, metric;
  bool is_max = true;  // threshold is an upper bound (else a lower bound)
  double worst = 0;    // worst value over the seeds
  double threshold = 0;
  uint64_t worst_seed = 0;
  bool passed = false;
};

// Runs every gate of the file; throws ConfigError for a malformed file.
std::vector<GateCheck> RunGates(const std::string& path, int jobs = 0);

}  // namespace elbowcal
