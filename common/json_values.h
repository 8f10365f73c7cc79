// The JSON spelling of elbowcal's values (nlohmann-json), shared by every writer: numbers with
// non-finite values as null (JSON has no NaN), vectors, and quaternions as [w, x, y, z].
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>

namespace elbowcal {

template <class Json = nlohmann::ordered_json>
Json JsonNumber(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

template <class Json = nlohmann::ordered_json>
Json JsonArray(const double* v, int n) {
  Json a = Json::array();
  for (int i = 0; i < n; ++i) a.push_back(JsonNumber<Json>(v[i]));
  return a;
}

template <class Json = nlohmann::ordered_json>
Json JsonVector(const Eigen::Vector3d& v) {
  return JsonArray<Json>(v.data(), 3);
}

template <class Json = nlohmann::ordered_json>
Json JsonQuaternion(const Eigen::Quaterniond& q) {
  const double wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
  return JsonArray<Json>(wxyz, 4);
}

}  // namespace elbowcal
