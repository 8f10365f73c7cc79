// The options structs' Validate checks, with one message form: "PREFIX.FIELD WHAT". Internal:
// not installed with the public headers.
#pragma once

#include <stdexcept>
#include <string>

namespace elbowcal::internal {

// need(ok, field, what) throws std::invalid_argument("prefix.field what") unless ok
class FieldCheck {
 public:
  explicit FieldCheck(const char* prefix) : prefix_(prefix) {}
  void operator()(bool ok, const char* field, const std::string& what) const {
    if (!ok) throw std::invalid_argument(prefix_ + "." + field + " " + what);
  }

 private:
  std::string prefix_;
};

}  // namespace elbowcal::internal
