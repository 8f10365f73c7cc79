// The column rules of a recording's CSV, written once for elbowcal's format and a generic CSV with
// its own names (internal: not installed): which columns come as a group (all or none), which are
// required, and the one message each rule gives, naming the column as the file has it.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace elbowcal {

// A group of elbowcal's columns that come all or none.
struct ColumnGroup {
  const char* what;                // for messages: "the quaternion columns"
  std::vector<std::string> names;  // elbowcal's names, in the order the reader takes them
};

// elbowcal's groups: each sensor's gyro, the quaternions, accelerometers, magnetometers and the
// reference angles
extern const ColumnGroup kGyro1Columns, kGyro2Columns, kQuatColumns, kAccColumns, kMagColumns,
    kReferenceColumns;

// What a format asks of its header beyond the groups.
struct ColumnRules {
  bool gyro_required = true;  // false: without gyro columns the rates come from the quaternions
};

// A header's columns by elbowcal's name: the index where the file has it. shown(name): the
// column's name in the file (a generic CSV's mapped name), for messages.
class ColumnLayout {
 public:
  // Checks every rule, throwing InputError(path, header_line, column, why) for the first broken:
  // t required; each group all or none; both sensors' gyros or neither; gyros (or, where the
  // rules allow, quaternions); quaternions or accelerometers; magnetometers with accelerometers
  // (the fusion's).
  ColumnLayout(std::map<std::string, size_t> index,
               std::function<std::string(const std::string&)> shown,
               const ColumnRules& rules,
               const std::string& path,
               int header_line);
  bool has(const ColumnGroup& g) const { return !columns(g).empty(); }
  // the group's indices in its names' order (empty: absent)
  const std::vector<size_t>& columns(const ColumnGroup& g) const { return groups_.at(g.what); }
  size_t at(const std::string& name) const { return index_.at(name); }

 private:
  std::vector<size_t> Resolve(const ColumnGroup& g, const std::string& path, int line) const;
  std::map<std::string, size_t> index_;
  std::function<std::string(const std::string&)> shown_;
  std::map<std::string, std::vector<size_t>> groups_;
};

}  // namespace elbowcal
