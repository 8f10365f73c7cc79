// The words of a refusal, for the person who reads them: made here, for the front ends, from the
// refusal's data (estimator/refusal.h): what was measured against which limit, what usually
// causes it and the option that would change the outcome, rendered for the front end
// (common/option_text.h: the CLI's flags, Python's keyword arguments).
#pragma once

#include <string>

#include "common/option_text.h"
#include "estimator/calibration.h"
#include "estimator/options.h"

namespace elbowcal {

// One refusal's message; empty for Refusal::kNone. `model`: the joint model that refused
// (kElbow or kHinge; their words differ where their checks do).
std::string RefusalMessage(Refusal refusal,
                           const RefusalDetail& detail,
                           JointModel model,
                           Frontend frontend = Frontend::kCli);

// A calibration's: its refusal's, then the hinge model's where --joint auto tried it as well
// ("...; as a hinge: ..."); empty where the answer is usable.
std::string RefusalMessage(const CalibrationResult& c,
                           JointModel model,
                           Frontend frontend = Frontend::kCli);

}  // namespace elbowcal
