// Orientations of a whole recording from its raw columns (gyro, accelerometer, magnetometer).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/recording.h"
#include "fusion/orientation_filter.h"

namespace elbowcal::fusion {

// Where a recording's orientations come from:
//   file  the quaternion columns as recorded (another program's fusion);
//   6d    this project's filter on gyro + accelerometer: each sensor's heading is arbitrary and
//         drifts slowly with its residual gyro bias (the seed's delta(t) absorbs a slow drift);
//   9d    the same with the magnetometer: both headings towards the local magnetic north, which
//         differs between the sensors wherever the field is disturbed.
enum class Source { kFile, k6D, k9D };

// "file", "6d", "9d"; throws std::invalid_argument listing those for any other name.
Source SourceFromName(const std::string& name);
std::string SourceName(Source source);

// The default when the user gives none: the file's quaternions if it has them, else 6d.
Source DefaultSource(const Recording& rec);

// Throws InputError naming `file` and the first missing column when the recording lacks what the
// source needs (the quaternions for file, accelerometers for 6d, and magnetometers for 9d).
void RequireColumns(const Recording& rec, Source source, const std::string& file);

// Replaces rec.q_E1S1 and rec.q_E2S2 by the filter's output (source 6d or 9d; file leaves them).
// The sample time is the recording's median one, and the filter steps at that rate. Across a
// short gap (Recording::TimeGaps: samples lost, up to kLongTimeGapS) the signals are bridged
// linearly at that step and the bridge's outputs dropped again, so that the filter's time runs
// on. A longer gap's motion is unknown (the gyro's two ends cannot tell it): the parts between
// such gaps are fused one by one, each from its own warm start, so that the inclination is right
// from a part's first sample; the heading starts afresh in each part (6d: arbitrary; 9d: from
// the magnetometer), a jump of delta(t) at the gap (the heading smoother is offered a jump at
// every long gap). Carrying 6d's heading through the gap by the gyro interpolated between its
// ends instead was worse (a smaller step, but PS RMS 1.3 -> 4.1 deg on sweeps/gaps.yaml's 2 s
// gaps). Throws InputError naming `file` and the missing columns when the recording lacks what
// the source needs. clipped_runs: per sensor, the runs of samples whose gyro is at its range
// (FuseOffline's, in the recording's samples); forward_only, where given, receives the recording
// with the orientations of FuseOffline's first forward pass (the same as without clipped_runs;
// source file: the recording as it is).
void FuseOrientations(Recording& rec,
                      Source source,
                      const std::string& file,
                      const FilterParams& params = {},
                      const std::array<std::vector<ClippedRun>, 2>& clipped_runs = {},
                      Recording* forward_only = nullptr);

}  // namespace elbowcal::fusion
