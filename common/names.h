// One table per named option: parse a name to its enum value (an unknown name is an error that
// lists the accepted ones) and print a value back. Used by every option that has names in files or
// on the command line (estimator/options.h, common/formats.h, fusion/recording_fusion.h).
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <utility>

namespace elbowcal {

template <typename E, size_t N>
using NameTable = std::array<std::pair<E, const char*>, N>;

// Throws std::invalid_argument "unknown WHAT 'NAME' (accepted: a, b, c)".
template <typename E, size_t N>
E ParseName(const NameTable<E, N>& table, const std::string& name, const char* what) {
  std::string accepted;
  for (const auto& [value, text] : table) {
    if (name == text) return value;
    accepted += (accepted.empty() ? "" : ", ") + std::string(text);
  }
  throw std::invalid_argument(std::string("unknown ") + what + " '" + name +
                              "' (accepted: " + accepted + ")");
}

template <typename E, size_t N>
std::string PrintName(const NameTable<E, N>& table, E value) {
  for (const auto& [v, text] : table)
    if (v == value) return text;
  throw std::logic_error("an option value without a name");
}

}  // namespace elbowcal
