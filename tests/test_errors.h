// The message a call throws, for tests of error messages ("" when it does not throw).
#pragma once

#include <exception>
#include <functional>
#include <string>

namespace elbowcal {

inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace elbowcal
