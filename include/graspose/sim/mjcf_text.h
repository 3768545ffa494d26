// Text forms of numbers and poses shared by the simulated scenes: MJCF attribute values for the
// models they write, and the pose layout of their JSON summaries.
#pragma once

#include <initializer_list>
#include <string>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::sim {

/// `values` separated by single spaces, each with 17 significant digits so that the MJCF states
/// them exactly (a double read back is the same double), e.g. "0.5 1 0.10000000000000001".
std::string MjcfNumbers(std::initializer_list<double> values);

/// The MJCF pose attributes of a body or geom at X_PB in its parent P:
/// `pos="x y z" quat="w x y z"` (m; quaternion (w, x, y, z) as MuJoCo reads it).
std::string MjcfPoseAttributes(const geometry::RigidTransform& X_PB);

}  // namespace graspose::sim
