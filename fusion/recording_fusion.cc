#include "fusion/recording_fusion.h"

#include <stdexcept>

#include "common/names.h"

namespace elbowcal::fusion {

namespace {
constexpr NameTable<Source, 3> kSources = {
    {{Source::kFile, "file"}, {Source::k6D, "6d"}, {Source::k9D, "9d"}}};
}  // namespace

Source SourceFromName(const std::string& name) {
  return ParseName(kSources, name, "orientation source");
}
std::string SourceName(Source source) { return PrintName(kSources, source); }

Source DefaultSource(const Recording& rec) { return rec.has_quat() ? Source::kFile : Source::k6D; }

void RequireColumns(const Recording& rec, Source source, const std::string& file) {
  if (source == Source::kFile && !rec.has_quat())
    throw InputError(
        file,
        0,
        "quat1_w",
        "the recording has no quaternion columns: use {--fusion 6d} or {--fusion 9d} to compute "
        "them from acc1_*, acc2_* (and mag1_*, mag2_*)");
  if (source != Source::kFile && !rec.has_acc())
    throw InputError(
        file,
        0,
        "acc1_x",
        "{--fusion " + SourceName(source) + "} needs the accelerometer columns acc1_x .. acc2_z");
  if (source == Source::k9D && !rec.has_mag())
    throw InputError(
        file, 0, "mag1_x", "{--fusion 9d} needs the magnetometer columns mag1_x .. mag2_z");
}

void FuseOrientations(Recording& rec,
                      Source source,
                      const std::string& file,
                      const FilterParams& params,
                      const std::array<std::vector<ClippedRun>, 2>& clipped_runs,
                      Recording* forward_only) {
  RequireColumns(rec, source, file);
  if (forward_only) *forward_only = rec;
  if (source == Source::kFile) return;
  const double rate = rec.rate_hz();
  if (!(rate > 0)) throw InputError(file, 0, "t", "no sample rate (fewer than two samples)");
  // the parts between long gaps, and within them how many bridge samples precede each sample
  const size_t n = rec.size();
  std::vector<size_t> part_begin = {0}, bridge(n, 0);
  for (const TimeGap& g : rec.TimeGaps()) {
    if (!g.is_long())
      bridge[g.sample] = g.missing;
    else
      part_begin.push_back(g.sample);
  }
  part_begin.push_back(n);
  auto bridged = [&](const std::vector<Eigen::Vector3d>& v, size_t begin, size_t end) {
    std::vector<Eigen::Vector3d> out;
    out.reserve(end - begin);
    for (size_t k = begin; k < end; ++k) {
      for (size_t j = 1; j <= bridge[k]; ++j) {
        const double f = static_cast<double>(j) / static_cast<double>(bridge[k] + 1);
        out.push_back((1 - f) * v[k - 1] + f * v[k]);
      }
      out.push_back(v[k]);
    }
    return out;
  };
  for (int sensor = 0; sensor < 2; ++sensor) {
    const auto& w = sensor == 0 ? rec.w_S1 : rec.w_S2;
    const auto& a = sensor == 0 ? rec.acc_S1 : rec.acc_S2;
    const auto& m = sensor == 0 ? rec.mag_S1 : rec.mag_S2;
    auto& q = sensor == 0 ? rec.q_E1S1 : rec.q_E2S2;
    q.resize(n);
    std::vector<Eigen::Quaterniond>* q_forward = nullptr;
    if (forward_only) {
      q_forward = sensor == 0 ? &forward_only->q_E1S1 : &forward_only->q_E2S2;
      q_forward->resize(n);
    }
    for (size_t p = 0; p + 1 < part_begin.size(); ++p) {
      const size_t begin = part_begin[p], end = part_begin[p + 1];
      const std::vector<Eigen::Vector3d> m_part =
          source == Source::k9D ? bridged(m, begin, end) : std::vector<Eigen::Vector3d>{};
      // the part's clipped runs, at their samples' places among the bridged ones
      std::vector<ClippedRun> runs;
      for (const ClippedRun& run : clipped_runs[sensor]) {
        if (run.first < begin || run.last >= end || run.first > run.last) continue;
        ClippedRun at = {run.first - begin, run.last - begin, run.axis};
        for (size_t k = begin; k <= run.last; ++k) {
          if (k <= run.first) at.first += bridge[k];
          at.last += bridge[k];
        }
        runs.push_back(at);
      }
      std::vector<Eigen::Quaterniond> forward_part;
      const std::vector<Eigen::Quaterniond> q_part =
          FuseOffline(bridged(w, begin, end),
                      bridged(a, begin, end),
                      source == Source::k9D ? &m_part : nullptr,
                      1.0 / rate,
                      params,
                      kWarmStartS,
                      runs,
                      q_forward ? &forward_part : nullptr);
      for (size_t k = begin, at = 0; k < end; ++k) {
        at += bridge[k];
        if (q_forward) (*q_forward)[k] = forward_part[at];
        q[k] = q_part[at++];
      }
    }
  }
}

}  // namespace elbowcal::fusion
