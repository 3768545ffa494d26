// The next-best-view world (thesis 5.2): a 6-DoF arm beside a table with an RGB-D camera on
// its wrist, a cube that is blue but for one red face, and 0, 1 or 2 occluding boxes.
//
// Frames and units: W is the world (z up, the table top at z = table_top_z_m, the robot's base
// at (0, base_y_m) on a pedestal at the table's -y edge), metres and radians throughout. The
// tool frame T is the wrist camera's OpenCV frame (x right, y down, z along the optical axis
// and the tool axis), at the camera's centre; X_WT = X_WC of the wrist camera.
//
// The arm (UR5-like kinematics: shoulder pan, shoulder lift, elbow, wrist 1-3; UR5's link
// offsets and joint limits, +-2 pi but the elbow +-pi) is kinematic: a step sets the joints
// to their targets and MuJoCo's collision detection checks the new configuration; a move
// that would make an arm geom penetrate the table, the cube, an occluder or the pedestal is
// refused and the arm stays (the step reports the collision). Its own links do not collide
// with each other. No gravity acts, nothing else
// moves: the cube and the occluders are fixed (mocap) bodies placed at each reset.
//
// An action is a vector in [-1, 1]^6: the tool's translation (world frame, times
// max_translation_m) and rotation (axis * angle in the world frame about the tool's origin,
// times max_rotation_rad) for this step. The bounds are per axis: a step may move up to
// sqrt(3) times them along a diagonal. Damped-least-squares differential IK maps it to joint
// targets, q' = clamp(q + J^T (J J^T + lambda^2 I)^-1 [dp; dtheta], limits), with J the
// tool point's 6 x 6 Jacobian. A full step of 2.3 cm and 0.08 rad lands within 1.5 mm of the
// commanded motion (linearisation and damping, measured in the tests); a closed loop
// (PoseServo) reaches a reachable pose within 1 mm / 0.1 deg.
//
// Each episode starts with the camera looking straight down from home_height_m above the
// table at (0, home_y_m) (thesis 5.2.1), the scenario drawn from the episode's seed
// (SampleScenario). The horizon is `horizon` steps (thesis: 300).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/geometry/rigid_transform.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/world.h"

namespace graspose::nbv {

/// The world's settings.
struct ArmWorldConfig {
  /// Occluding boxes, 0, 1 (between the cube and the robot) or 2 (the second anywhere
  /// around the cube) (thesis 5.2.2).
  int occluders = 0;
  /// Steps per episode, >= 1. Default 300 (thesis 5.2.1).
  int horizon = 300;
  /// Largest tool translation per step (m), in (0, 0.2]. Default 0.02.
  double max_translation_m = 0.02;
  /// Largest tool rotation per step (rad), in (0, 0.5]. Default 0.08.
  double max_rotation_rad = 0.08;
  /// Wrist camera image size (px), each in [16, 1024]. Default 128 x 128.
  int image_width_px = 128;
  int image_height_px = 128;
  /// Wrist camera vertical field of view (deg), in [10, 120]. Default 60.
  double camera_fov_y_deg = 60.0;
  /// The cube's edge (m), in [0.02, 0.2]. Default 0.06.
  double cube_size_m = 0.06;
  /// Where the cube's centre may be on the table (m): x in [-cube_range_x_m, cube_range_x_m],
  /// y in [cube_min_y_m, cube_max_y_m]. Defaults: +-0.2, [-0.15, 0.1].
  double cube_range_x_m = 0.2;
  double cube_min_y_m = -0.15;
  double cube_max_y_m = 0.1;
  /// Occluder half extents (m): horizontal in [min, max], vertical in [min, max]. Defaults
  /// 0.025-0.06 and 0.03-0.09 (3-9 cm: up to three cubes tall).
  double occluder_min_half_xy_m = 0.025;
  double occluder_max_half_xy_m = 0.06;
  double occluder_min_half_z_m = 0.03;
  double occluder_max_half_z_m = 0.09;
  /// Distance of an occluder's centre from the cube's (m), in [min, max]. Defaults 0.1-0.2.
  double occluder_min_distance_m = 0.1;
  double occluder_max_distance_m = 0.2;
  /// The robot base's y (m), beyond the table's -y edge. Default -0.5.
  double base_y_m = -0.5;
  /// Home: the camera above (0, home_y_m) at home_height_m over the table, looking down.
  double home_y_m = -0.15;
  double home_height_m = 0.45;
  /// Seconds one step stands for (joint velocities are the step's change over it), > 0.
  /// Default 0.1.
  double control_period_s = 0.1;
  /// IK damping lambda (m or rad), in [1e-4, 1]. Default 0.01.
  double ik_damping = 0.01;
  /// MuJoCo's contact margin of the cube and the occluders (m), in [0, 0.2]: an arm geom this
  /// near one of them is reported (the reward's closeness term). Default 0.05.
  double object_margin_m = 0.05;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, ArmWorldConfig& config);
nlohmann::json ToJson(const ArmWorldConfig& config);
ArmWorldConfig ArmWorldConfigFromJson(const nlohmann::json& json, const std::string& source);

/// Table and arm constants (m).
inline constexpr double kTableTopZ = 0.75;
inline constexpr double kTableHalfX = 0.5;
inline constexpr double kTableHalfY = 0.4;
/// The arm's joints, base to tool.
inline constexpr std::array<const char*, 6> kArmJoints = {
    "shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"};

/// The red face's slab: its thickness outside the cube's +x face (m).
inline constexpr double kRedSlabThickness = 0.0016;

/// A box on the table: its pose (centre, axes) and half extents (m).
struct PlacedBox {
  geometry::RigidTransform X_WB;
  Eigen::Vector3d half_extents = Eigen::Vector3d::Zero();
};

/// One episode's objects.
struct NbvScenario {
  uint64_t seed = 0;
  /// The cube: its pose X_WO (centre; the red face is the local +x face, resting on a blue one)
  /// and edge.
  geometry::RigidTransform X_WO;
  double cube_size_m = 0.0;
  /// The occluders, 0 to 2.
  std::vector<PlacedBox> occluders;
  /// The red face's outward normal in W (horizontal by construction).
  Eigen::Vector3d red_normal_W() const { return X_WO.rotation().col(0); }
};

nlohmann::json ToJson(const NbvScenario& scenario);

/// Draws an episode's objects from `seed` alone. The cube's centre is uniform in the cube
/// region, resting on the table; its rotation is uniform over the 16 of the cube's 24 face
/// alignments that keep the red face vertical (never up, never down), then a uniform yaw.
/// Occluder 1 stands on the line from the cube towards the robot's base, its centre
/// [min, max] distance from the cube's; occluder 2 anywhere around the cube at that distance.
/// Sizes and yaws are uniform; no box overlaps another or the cube (bounding circles with
/// 1 cm clearance), and every box is on the table.
NbvScenario SampleScenario(const ArmWorldConfig& config, uint64_t seed);

/// What one step did.
struct ArmStep {
  /// A joint target was refused because the arm would have penetrated something.
  bool collided = false;
  /// Joint targets were clamped to a limit.
  bool at_limit = false;
  /// The geoms the arm touched, or came within object_margin_m of (the cube, an occluder), in
  /// the accepted configuration (or the refused one, when collided): "arm_geom/other_geom".
  std::vector<std::string> contacts;
  /// Seconds of this step in IK and in MuJoCo (setting the joints, collision detection).
  double ik_s = 0.0;
  double physics_s = 0.0;
};

/// The world. Not copyable; one per thread.
class ArmWorld {
 public:
  /// Builds the MJCF, loads it and solves the home configuration. Throws
  /// std::invalid_argument for a bad config and std::runtime_error if the home pose cannot be
  /// reached (a config whose home lies out of the arm's reach).
  explicit ArmWorld(const ArmWorldConfig& config);
  ~ArmWorld();
  ArmWorld(ArmWorld&&) noexcept;
  ArmWorld& operator=(ArmWorld&&) noexcept;

  /// Starts an episode: SampleScenario(config, seed), the arm at home, zero velocities.
  void Reset(uint64_t seed);
  /// Starts an episode with a given scenario (tests, replays).
  void Reset(const NbvScenario& scenario);
  /// Applies one action (see the file comment). Throws std::invalid_argument for a
  /// non-finite value; values beyond [-1, 1] are clipped.
  ArmStep Step(const Eigen::Matrix<double, 6, 1>& action);

  /// Renders the wrist camera (config's size): RGB, depth and, when asked, segmentation.
  sim::RenderResult RenderWrist(const sim::RenderOptions& options = {});
  /// Renders the scene from a fixed camera behind the table, facing the robot.
  cv::Mat RenderScene(int width_px = 320, int height_px = 240);
  /// The wrist camera's view (intrinsics and X_WC) at the current pose.
  sim::CameraView WristView() const;

  /// The tool (wrist camera) pose X_WT.
  geometry::RigidTransform X_WT() const;
  /// Joint positions (rad) and velocities (rad/s: the last step's change over the control
  /// period), base to tool.
  Eigen::Matrix<double, 6, 1> joint_positions() const;
  Eigen::Matrix<double, 6, 1> joint_velocities() const { return joint_velocities_; }
  /// The joints' ranges (rad).
  const Eigen::Matrix<double, 6, 1>& lower_limits() const { return lower_; }
  const Eigen::Matrix<double, 6, 1>& upper_limits() const { return upper_; }
  /// The home configuration (camera looking down).
  const Eigen::Matrix<double, 6, 1>& home() const { return home_; }
  /// Sets the joints directly (tests, baselines placing the camera), zero velocities. Throws
  /// std::invalid_argument outside the limits.
  void SetJoints(const Eigen::Matrix<double, 6, 1>& q);
  /// Solves IK for the tool pose `X_WT_goal` from the current joints by iterating the DLS step
  /// (at most `iterations`); returns the joints (within limits) without moving the arm, and
  /// whether the pose was reached within 1 mm and 0.1 deg.
  std::pair<Eigen::Matrix<double, 6, 1>, bool> SolveIk(const geometry::RigidTransform& X_WT_goal,
                                                       int iterations = 200);

  /// How PlaceTool fared.
  enum class Placement { kPlaced, kUnreachable, kColliding };
  /// Puts the tool at `X_WT_goal` directly (views set up without stepping: the view sets and
  /// the baselines): SolveIk from the current joints, then the joints set (zero velocities)
  /// unless the pose is not reached (kUnreachable) or the arm would penetrate something there
  /// (kColliding); in both cases the arm stays where it was.
  Placement PlaceTool(const geometry::RigidTransform& X_WT_goal, int iterations = 300);

  /// The episode's objects and steps taken.
  const NbvScenario& scenario() const { return scenario_; }
  int steps() const { return steps_; }
  /// Whether the horizon is reached.
  bool done() const { return steps_ >= config_.horizon; }
  const ArmWorldConfig& config() const { return config_; }
  /// The MuJoCo world (rendering, geom ids, contacts).
  sim::World& world() { return world_; }
  const sim::World& world() const { return world_; }
  /// The moving bodies of the arm (ids; not the static base), of the cube and of the occluders.
  const std::vector<int>& arm_body_ids() const { return arm_bodies_; }
  int target_body_id() const { return target_body_; }
  const std::vector<int>& occluder_body_ids() const { return occluder_bodies_; }

  /// The current configuration's contacts between an arm geom (geom1) and anything else
  /// (geom2): penetrations (distance < 0), touches and, for the cube and the occluders, any
  /// within object_margin_m. Valid after Reset, Step and SetJoints.
  std::vector<sim::Contact> ArmContacts() const;

 private:
  Eigen::Matrix<double, 6, 1> DlsStep(const Eigen::Matrix<double, 6, 1>& twist) const;
  void ApplyJoints(const Eigen::Matrix<double, 6, 1>& q);

  ArmWorldConfig config_;
  sim::World world_;
  std::unique_ptr<sim::Renderer> wrist_renderer_;
  std::unique_ptr<sim::Renderer> scene_renderer_;
  NbvScenario scenario_;
  std::vector<int> arm_bodies_;
  std::vector<int> arm_dofs_;
  int tool_body_ = -1;
  int target_body_ = -1;
  std::vector<int> occluder_bodies_;
  Eigen::Matrix<double, 6, 1> lower_, upper_, home_;
  Eigen::Matrix<double, 6, 1> joint_velocities_ = Eigen::Matrix<double, 6, 1>::Zero();
  int steps_ = 0;
};

/// The tool pose at `p_W` looking at `target_W`, image "up" towards +z where possible (the
/// wrist camera's pose for a viewpoint).
geometry::RigidTransform ViewPose(const Eigen::Vector3d& p_W, const Eigen::Vector3d& target_W);

/// The action (in [-1, 1]^6) that moves the tool from X_WT towards X_WT_goal as far as one
/// step allows, keeping the direction of both the translation and the rotation error.
Eigen::Matrix<double, 6, 1> PoseServo(const geometry::RigidTransform& X_WT,
                                      const geometry::RigidTransform& X_WT_goal,
                                      const ArmWorldConfig& config);

}  // namespace graspose::nbv
