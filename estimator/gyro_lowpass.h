// Soft mounts: the joint constraint on low-passed gyro signals.
//
// A sensor on a soft pad (foam, skin) wobbles on its segment: a rotation of a few degrees at the
// pad's resonance, driven by the segment's motion. Its rate enters the constraint's relative
// rate w_rel at the wobble's frequencies, several times faster than an arm moves, and at 40 Hz
// it can be as large as the joint's own rates: the fit then prefers a degenerate answer (j1 and
// j2 nearly parallel) or one whose axes depend on the part of the recording. The wobble's angle
// is small, so the orientations barely carry it; its rate is what the gyros see. Low-passing
// both gyros (the same filter on every axis, in sensor coordinates) keeps the arm's motion and
// takes out the wobble's rate; eq. (4) holds for the filtered rates to the extent that the
// orientations change little within the filter's time constant.
//
// The filter: a second-order Butterworth low-pass run forwards and backwards (zero phase, so that
// the filtered rates stay in time with the orientations; -6 dB at the cut-off, 4th-order
// roll-off), started from the first sample's value (no transient at rest), on each stretch of the
// recording between long time gaps (kLongTimeGapS) separately, at the median sample rate.
//
// The cut-off is chosen from the data (PipelineParams::gyro_lowpass): among a half-octave grid
// the one whose answer the recording pins best, the smallest jackknife axis spread
// (calibration.h's AxisSpread), which is a standard error of the axes that holds for correlated
// errors. The filter only feeds the constraint: fusion, the gyro heading and the joint angles
// use the gyros and orientations as recorded.
#pragma once

#include <vector>

#include "common/recording.h"

namespace elbowcal {

// The gyro columns of rec low-passed in place at cutoff_hz (zero phase, as above). Cut-offs at
// or above 0.45 times the sample rate leave the recording unchanged. Throws
// std::invalid_argument unless cutoff_hz is positive and finite.
void LowPassGyros(double cutoff_hz, Recording* rec);

// The cut-offs tried by the automatic choice for a recording at rate_hz: those of `grid_hz`
// below 0.45 times the rate, in the grid's order.
std::vector<double> LowpassCandidatesHz(const std::vector<double>& grid_hz, double rate_hz);

}  // namespace elbowcal
