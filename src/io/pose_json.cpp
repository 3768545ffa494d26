#include "graspose/io/pose_json.h"

#include <stdexcept>
#include <string>

#include "graspose/core/error.h"

namespace graspose::io {

using nlohmann::json;

json RowMajorToJson(const Eigen::Matrix3d& M) {
  json values = json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) values.push_back(M(r, c));
  }
  return values;
}

Eigen::Matrix3d RowMajorMatrix3(const std::array<double, 9>& values) {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M(r, c) = values[static_cast<size_t>(3 * r + c)];
  }
  return M;
}

json Vector3ToJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json PoseToJson(const geometry::RigidTransform& X, const char* rotation_key) {
  return {{rotation_key, RowMajorToJson(X.rotation())}, {"t_m", Vector3ToJson(X.translation())}};
}

geometry::RigidTransform ReadPoseFields(const JsonFields& fields) {
  if (fields.Has("matrix")) {
    const auto m = fields.Required<std::array<double, 16>>("matrix");
    fields.RejectUnknownKeys();
    try {
      return Matrix4FromJson(json(m));
    } catch (const std::invalid_argument& error) {
      fields.ThrowFieldError("matrix", error.what());
    }
  }
  const Eigen::Matrix3d R = RowMajorMatrix3(fields.Required<std::array<double, 9>>("R"));
  const auto t = fields.Required<std::array<double, 3>>("t_m");
  fields.RejectUnknownKeys();
  try {
    return geometry::RigidTransform(R, Eigen::Vector3d(t[0], t[1], t[2]));
  } catch (const std::invalid_argument& error) {
    fields.ThrowFieldError("R", error.what());
  }
}

json Matrix4ToJson(const geometry::RigidTransform& X) {
  const Eigen::Matrix4d M = X.ToMatrix4();
  json values = json::array();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) values.push_back(M(r, c));
  }
  return values;
}

geometry::RigidTransform Matrix4FromJson(const json& values) {
  GRASPOSE_CHECK_ARG(values.is_array() && values.size() == 16,
                     "a 4x4 matrix needs 16 numbers, got " << JsonValueForMessage(values));
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      const json& value = values[static_cast<size_t>(4 * r + c)];
      GRASPOSE_CHECK_ARG(value.is_number(), "a 4x4 matrix needs 16 numbers, got "
                                                << JsonValueForMessage(value) << " at ["
                                                << 4 * r + c << "]");
      M(r, c) = value.get<double>();
    }
  }
  return geometry::RigidTransform::FromMatrix4(M);
}

}  // namespace graspose::io
