#include "common/internal/column_groups.h"

#include "common/recording.h"

namespace elbowcal {

const ColumnGroup kGyro1Columns = {"the gyro columns of sensor 1", {"gyr1_x", "gyr1_y", "gyr1_z"}};
const ColumnGroup kGyro2Columns = {"the gyro columns of sensor 2", {"gyr2_x", "gyr2_y", "gyr2_z"}};
const ColumnGroup kQuatColumns = {
    "the quaternion columns",
    {"quat1_w", "quat1_x", "quat1_y", "quat1_z", "quat2_w", "quat2_x", "quat2_y", "quat2_z"}};
const ColumnGroup kAccColumns = {"the accelerometer columns",
                                 {"acc1_x", "acc1_y", "acc1_z", "acc2_x", "acc2_y", "acc2_z"}};
const ColumnGroup kMagColumns = {"the magnetometer columns",
                                 {"mag1_x", "mag1_y", "mag1_z", "mag2_x", "mag2_y", "mag2_z"}};
const ColumnGroup kReferenceColumns = {"the reference angles",
                                       {"fe_deg", "carrying_deg", "ps_deg"}};

std::vector<size_t> ColumnLayout::Resolve(const ColumnGroup& g,
                                          const std::string& path,
                                          int line) const {
  std::vector<size_t> cols;
  const std::string* present = nullptr;
  for (const std::string& c : g.names)
    if (index_.count(c)) present = &c;
  if (!present) return cols;
  for (const std::string& c : g.names) {
    if (!index_.count(c))
      throw InputError(path,
                       line,
                       shown_(c),
                       "required column is missing (" + shown_(*present) + " is present: " +
                           g.what + " come as a set of " + std::to_string(g.names.size()) + ")");
    cols.push_back(index_.at(c));
  }
  return cols;
}

ColumnLayout::ColumnLayout(std::map<std::string, size_t> index,
                           std::function<std::string(const std::string&)> shown,
                           const ColumnRules& rules,
                           const std::string& path,
                           int header_line)
    : index_(std::move(index)), shown_(std::move(shown)) {
  if (!index_.count("t"))
    throw InputError(path, header_line, shown_("t"), "required column is missing");
  for (const ColumnGroup* g : {&kGyro1Columns,
                               &kGyro2Columns,
                               &kQuatColumns,
                               &kAccColumns,
                               &kMagColumns,
                               &kReferenceColumns})
    groups_[g->what] = Resolve(*g, path, header_line);
  const bool g1 = has(kGyro1Columns), g2 = has(kGyro2Columns);
  if (g1 != g2)
    throw InputError(path,
                     header_line,
                     shown_(g1 ? "gyr2_x" : "gyr1_x"),
                     "required column is missing (gyro columns for one sensor only)");
  if (!g1 && (rules.gyro_required || !has(kQuatColumns)))
    throw InputError(path,
                     header_line,
                     shown_("gyr1_x"),
                     rules.gyro_required
                         ? "required column is missing"
                         : "required column is missing (or quaternion columns: without gyro "
                           "columns the rates come from the quaternions)");
  if (!has(kQuatColumns) && !has(kAccColumns))
    throw InputError(path,
                     header_line,
                     shown_("quat1_w"),
                     "required column is missing (or give acc1_x .. acc2_z, and mag1_x .. mag2_z, "
                     "to compute the orientations by fusion)");
  if (has(kMagColumns) && !has(kAccColumns))
    throw InputError(path,
                     header_line,
                     shown_("acc1_x"),
                     "required column is missing (magnetometer columns need the accelerometer "
                     "columns)");
}

}  // namespace elbowcal
