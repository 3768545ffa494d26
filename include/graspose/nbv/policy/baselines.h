// The non-learned viewpoint policies of thesis 5.2.2 and the episode score of Table 5.1.
//
// The baselines look at the objects' centre: the mean of the cube's and the occluders' centres
// weighted by their volumes (the thesis's robot found it by perception; here the simulator
// gives it). Frames: W the world (z up), poses are of the tool (wrist camera) frame T, which
// looks along its +z (arm_world.h).
//  - random: a viewpoint uniform in a shell around the centre (distance [min, max], elevation
//    [min, max] deg above the table's plane, any azimuth), facing the centre;
//  - top-down: straight above the centre, looking down;
//  - orbit (a scripted search of ours): `count` views round the centre at one elevation and
//    distance, starting from the robot's side; the episode visits them in turn.
// An episode's score (Table 5.1): the rotation error, over the cube's symmetry, of the mean of
// its last 5 estimates (rotations of the cube in W, so that estimates from different views
// average), against the truth.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/nbv/world/arm_world.h"

namespace graspose::nbv {

/// The objects' centre (m, W), see the file comment.
Eigen::Vector3d ObjectsCentre(const NbvScenario& scenario);

/// The random baseline's ranges.
struct RandomViewRanges {
  /// Distance from the centre (m), 0 < min <= max. Default 0.2-0.45.
  double min_distance_m = 0.2;
  double max_distance_m = 0.45;
  /// Elevation above the table's plane (deg), 0 < min <= max <= 90. Default 20-85.
  double min_elevation_deg = 20.0;
  double max_elevation_deg = 85.0;
  /// Throws std::invalid_argument naming the field when out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a RandomViewRanges for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, RandomViewRanges& ranges);

/// The top-down view: `height_m` (> 0) above the centre, looking straight down.
geometry::RigidTransform TopDownView(const NbvScenario& scenario, double height_m = 0.35);
/// A random view (see the file comment) drawn from `rng`.
geometry::RigidTransform RandomView(const NbvScenario& scenario, core::Rng& rng,
                                    const RandomViewRanges& ranges = {});
/// The orbit: `count` (>= 1) views at `elevation_deg` and `distance_m` from the centre,
/// azimuths evenly spread over 360 deg from the robot's side (-y).
std::vector<geometry::RigidTransform> OrbitViews(const NbvScenario& scenario, int count = 6,
                                                 double distance_m = 0.3,
                                                 double elevation_deg = 45.0);

/// The mean of the last `last` (>= 1) of `estimates_R_WO` (all when fewer), each first turned
/// about the cube's red-face axis to the representative nearest an anchor (the kept estimate
/// whose set is tightest), so that symmetric readings average. Throws std::invalid_argument
/// when there is no estimate.
Eigen::Matrix3d LastEstimatesMean(const std::vector<Eigen::Matrix3d>& estimates_R_WO, int last = 5);

/// Table 5.1's score: LastEstimatesMean compared with `truth_R_WO` by CubeRotationError (rad).
/// Throws std::invalid_argument when there is no estimate.
double LastEstimatesError(const std::vector<Eigen::Matrix3d>& estimates_R_WO,
                          const Eigen::Matrix3d& truth_R_WO, int last = 5);

}  // namespace graspose::nbv
