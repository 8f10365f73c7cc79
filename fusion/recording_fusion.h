// Orientations of a whole recording from its raw columns (gyro, accelerometer, magnetometer).
#pragma once

#include <string>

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
// The sample time is the recording's median one. Throws InputError naming `file` and the missing
// columns when the recording lacks what the source needs.
void FuseOrientations(Recording& rec,
                      Source source,
                      const std::string& file,
                      const FilterParams& params = {});

}  // namespace elbowcal::fusion
