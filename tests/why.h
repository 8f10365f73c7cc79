// A refusal's words, as the CLI shows them, for a test's checks of the words and its failure
// messages (the estimator's results carry the refusal as data only).
#pragma once

#include <string>

#include "estimator/pipeline.h"
#include "frontend/refusal_messages.h"

namespace elbowcal {

inline std::string Why(const CalibrationResult& c, JointModel model = JointModel::kElbow) {
  return RefusalMessage(c, model);
}
inline std::string Why(const PipelineResult& r) {
  return RefusalMessage(r.calibration, r.joint_model);
}
inline std::string Why(const ScreeningResult& s) {
  return s.conventions_ok ? std::string()
                          : RefusalMessage(Refusal::kConvention, s.convention, JointModel::kElbow);
}
inline std::string Why(const Verdict& v) {
  return RefusalMessage(v.refusal, v.detail, JointModel::kElbow);
}

}  // namespace elbowcal
