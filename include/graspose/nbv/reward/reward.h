// The next-best-view reward (thesis eq. 5.1): r = k_RE r_RE + k_IG r_IG - k_D r_D, from what the
// simulator knows about the view.
//
//  - r_RE, the pose estimator's error: minus the geodesic angle (rad, [0, pi]) between the
//    estimated and the true rotation of the cube in the camera frame, taken over the cube's
//    symmetry (the 4 turns about the red face's normal look the same: CubeRotationError).
//  - r_IG, the information gained: the cube's visible surface fraction now minus in the
//    previous view. The surface is sampled on a grid per face (samples_per_edge^2 points a
//    face; the red face's on its slab); a point is visible when it lies in the image, its face
//    turns towards the camera and the rendered depth at its pixel is its own (within
//    depth_tolerance_m / cos(incidence), at most 5x), not an occluder's. From outside a cube at
//    most 3 faces show, so the fraction lies in [0, 0.5].
//  - r_D, closeness to other objects: for each arm geom within `clearance_m` of the cube or an
//    occluder (MuJoCo's contacts within the objects' margin, ArmWorldConfig::object_margin_m;
//    each arm geom counted once, at its nearest object), (clearance - d) / clearance, plus
//    `collision_penalty` when the step's move was refused (whatever it hit, the table
//    included). The table itself is not penalised: the camera must come down to the cube.
// Defaults and why: k_RE = 1 makes a perfect estimate worth 0 and the worst pi a step; k_IG = 2
// makes seeing the whole cube from nothing (+0.5) worth a 1 rad better estimate; k_D = 0.5
// with collision_penalty 1 makes a refused move cost 0.5, about a 30 deg worse estimate,
// enough to steer round occluders without fearing the cube it must approach.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "graspose/nbv/world/arm_world.h"
#include "graspose/sim/camera_view.h"

namespace graspose::nbv {

struct RewardConfig {
  /// Weights of eq. 5.1, each finite and >= 0 (a negative weight is refused).
  double k_re = 1.0;
  double k_ig = 2.0;
  double k_d = 0.5;
  /// Distance (m) within which an arm geom is penalised, in (0, 0.2]. Default 0.05.
  double clearance_m = 0.05;
  /// r_D of a refused (colliding) move, >= 0. Default 1.
  double collision_penalty = 1.0;
  /// Surface samples per face edge, in [2, 64]. Default 8 (64 a face).
  int samples_per_edge = 8;
  /// How far the rendered depth may lie from a sample's own (m), in (0, 0.05]. Default 0.004.
  double depth_tolerance_m = 0.004;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, RewardConfig& config);
nlohmann::json ToJson(const RewardConfig& config);
RewardConfig RewardConfigFromJson(const nlohmann::json& json, const std::string& source);

/// The cube's symmetry: its k-th quarter turn (k in 0..3) about its local x, the red face's
/// normal (R_XO k-turned is R_XO * CubeTurn(k)).
Eigen::Matrix3d CubeTurn(int k);

/// The geodesic angle (rad, [0, pi]) between two rotations of the cube, R_CO_a and R_CO_b, up
/// to its symmetry: the smallest over b's 4 turns about its local x (the red face's normal).
double CubeRotationError(const Eigen::Matrix3d& R_CO_a, const Eigen::Matrix3d& R_CO_b);

/// What the view shows of the cube.
struct CubeVisibility {
  /// Visible surface samples over all (6 faces), in [0, 0.5] from outside the cube.
  double fraction = 0.0;
  /// Visible samples of the red face over that face's, in [0, 1].
  double red_fraction = 0.0;
};

/// The cube of `scenario` as seen through `view` with the rendered `depth_m` (CV_32FC1, the
/// view's size; 0 where nothing was hit). Throws std::invalid_argument for a depth of another
/// size or type.
CubeVisibility MeasureVisibility(const NbvScenario& scenario, const sim::CameraView& view,
                                 const cv::Mat& depth_m, const RewardConfig& config);

/// r_D of the world's current configuration and the last step.
double ProximityPenalty(const ArmWorld& world, const ArmStep& step, const RewardConfig& config);

/// One step's reward and its terms.
struct RewardTerms {
  double re = 0.0;  ///< r_RE (<= 0)
  double ig = 0.0;  ///< r_IG
  double d = 0.0;   ///< r_D (>= 0)
  double total = 0.0;
};

/// Eq. 5.1 from the terms' inputs: the estimator's error (rad), the visible fraction now and
/// before, and r_D.
RewardTerms CombineReward(double rotation_error_rad, double fraction_now, double fraction_before,
                          double proximity, const RewardConfig& config);

}  // namespace graspose::nbv
