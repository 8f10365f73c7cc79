// What `elbowcal calibrate` writes, shared by the CLI, the sweep runner and the Python module.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/option_text.h"
#include "common/recording.h"
#include "estimator/online.h"
#include "estimator/pipeline.h"

namespace elbowcal {

// The result JSON (README "The CLI"), by nlohmann-json: strings escaped, doubles with the digits
// that round trip, non-finite numbers as null; the reason's options named for the front end
// (common/option_text.h).
std::string PipelineResultToJson(const PipelineResult& r,
                                 const PipelineParams& params,
                                 const Recording& rec,
                                 Frontend frontend = Frontend::kCli);

// axis_spread_deg of the result JSON (offline and online): {time, fe, ps}
nlohmann::ordered_json AxisSpreadToJson(const AxisSpread& s);

// The angles CSV: t, fe_deg, carrying_deg, ps_deg, delta_deg (the tracked heading offset wrapped
// to (-180, 180], in the convention q_E1S2 = Rz(delta) q_E2S2), every number with the digits
// that round trip.
std::string AnglesToCsv(const PipelineResult& r, const Recording& rec);
// Its reader: the angles and delta(t) of an angles CSV (calibrate's, or an online run's, whose
// rows before it was ready have them empty: NaN) into r->angles and r->heading.delta_rad.
// Throws InputError naming the file and line for a file that cannot be opened, another header,
// a row with fewer than five fields or a field that is not a number.
void ReadAnglesCsv(const std::string& path, PipelineResult* r);

// What `elbowcal calibrate --online` writes: the result JSON of the last estimate (mode "online",
// README "Online calibration"), and the per-sample estimates as CSV (the angles CSV's columns,
// then j1_x .. j2_z and ready), numbers as above.
std::string OnlineRunToJson(const OnlineRun& run, const OnlineParams& params);
std::string OnlineEstimatesToCsv(const OnlineRun& run, const Recording& rec);

}  // namespace elbowcal
