// Rigid transforms in JSON files: the one way graspose writes and reads poses outside BOP
// files (which keep BOP's millimetres, bop_dataset.h).
//
// Units: metres. Rotations are row-major 3x3. Two layouts:
//   {"R": [9 numbers], "t_m": [x, y, z]}    PoseToJson / ReadPoseFields (the key of R may differ)
//   [16 numbers]                            a row-major 4x4 matrix: Matrix4ToJson / Matrix4FromJson
// ReadPoseFields also takes {"matrix": [16 numbers]}, the form a hand-eye tool writes.
#pragma once

#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>

#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/json_config.h"

namespace graspose::io {

/// A 3x3 matrix as 9 numbers, row by row.
nlohmann::json RowMajorToJson(const Eigen::Matrix3d& M);
/// The 3x3 matrix of 9 numbers given row by row.
Eigen::Matrix3d RowMajorMatrix3(const std::array<double, 9>& values);
/// A vector as [x, y, z].
nlohmann::json Vector3ToJson(const Eigen::Vector3d& v);

/// {"<rotation_key>": R row-major, "t_m": [x, y, z]}.
nlohmann::json PoseToJson(const geometry::RigidTransform& X, const char* rotation_key = "R");
/// The pose of `fields`: {"R": [9], "t_m": [3]} or {"matrix": [16]} (row-major 4x4, metres,
/// last row 0 0 0 1), other keys rejected. Throws std::invalid_argument naming the source and
/// the field (a wrong count, or a matrix that is not a rotation).
geometry::RigidTransform ReadPoseFields(const JsonFields& fields);

/// X as a row-major 4x4 matrix of 16 numbers.
nlohmann::json Matrix4ToJson(const geometry::RigidTransform& X);
/// The transform of 16 row-major numbers. Throws std::invalid_argument for another count, a
/// non-number, or a matrix that is not a rigid transform.
geometry::RigidTransform Matrix4FromJson(const nlohmann::json& values);

}  // namespace graspose::io
