// Mathematical constants and unit conversions used across graspose (SI inside: radians).
#pragma once

namespace graspose::core {

/// pi, to double precision.
inline constexpr double kPi = 3.14159265358979323846;

/// Degrees from radians.
constexpr double Degrees(double radians) { return radians * 180.0 / kPi; }
/// Radians from degrees.
constexpr double Radians(double degrees) { return degrees * kPi / 180.0; }

}  // namespace graspose::core
