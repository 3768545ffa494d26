#include "graspose/nbv/world/arm_world.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/config_archive.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/mjcf_text.h"
#include "graspose/sim/scene_builder.h"
#include "graspose/sim/studio.h"

namespace graspose::nbv {
namespace {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using geometry::RigidTransform;

constexpr const char* kWristCamera = "wrist_camera";
constexpr const char* kSceneCamera = "scene_camera";
constexpr const char* kToolBody = "wrist_3_link";
constexpr const char* kTargetBody = "target";
constexpr std::array<const char*, 2> kOccluderBodies = {"occluder_0", "occluder_1"};
// Where unused occluders wait: far below the floor, out of every view.
const Eigen::Vector3d kParked(0.0, 0.0, -20.0);
// The pedestal's radius and the arm's link radii (m).
constexpr double kPedestalRadius = 0.08;
// Bounding-circle clearance between boxes on the table (m).
constexpr double kClearance = 0.01;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Arm geoms (contype 2, conaffinity 1) collide with the studio's (1, 1) and with the cube and
// the occluders (0, 2), not with each other; the objects touch nothing but the arm.
void ArmGeom(sim::MjcfElement& body, const std::string& name, const std::string& type,
             const std::string& size, const std::string& fromto_or_pos, bool fromto,
             const char* rgba = "0.62 0.66 0.72 1") {
  sim::MjcfElement& geom = body.Add("geom");
  geom.Set("name", name).Set("type", type).Set("size", size);
  geom.Set(fromto ? "fromto" : "pos", fromto_or_pos);
  geom.Set("rgba", rgba).Set("contype", 2).Set("conaffinity", 1);
}

sim::MjcfElement& ArmBody(sim::MjcfElement& parent, const std::string& name, const std::string& pos,
                          const std::string& joint, const std::string& axis, double limit) {
  sim::MjcfElement& body = parent.Add("body");
  body.Set("name", name).Set("pos", pos);
  body.Add("joint")
      .Set("name", joint)
      .Set("type", "hinge")
      .Set("axis", axis)
      .SetBool("limited", true)
      .Set("range", {-limit, limit});
  return body;
}

std::string BuildXml(const ArmWorldConfig& config) {
  sim::SceneBuilder scene("graspose_nbv_arm");
  scene.compiler().Set("angle", "radian");
  scene.Section("option").Set("gravity", "0 0 0").Set("timestep", 0.002);
  sim::StudioLook look;
  look.light_intensity = 0.7;
  look.ambient = 0.35;
  sim::StudioOptions studio;
  studio.shadows = false;
  studio.table_top_z_m = kTableTopZ;
  studio.table_half_x_m = kTableHalfX;
  studio.table_half_y_m = kTableHalfY;
  studio.centre_W = Eigen::Vector3d(0.0, -0.1, kTableTopZ);
  studio.extent_m = 1.0;
  sim::AddStudio(scene, look, studio);
  scene.visual().Add("map").Set("znear", 0.005).Set("zfar", 20.0);

  sim::MjcfElement& world = scene.worldbody();
  world.Add("camera")
      .Set("name", kSceneCamera)
      .Set("mode", "fixed")
      .Set("fovy", 50.0)
      .SetPose(sim::ToMujocoCameraFrame(
          sim::LookAt(Eigen::Vector3d(0.55, 0.75, 1.45), Eigen::Vector3d(0.0, -0.15, 0.85))));

  // The robot: a pedestal whose top is level with the table, then UR5's chain. Zero joints
  // point the arm straight up; link offsets (m) as UR5's (shoulder 0.089 up, upper arm 0.425,
  // forearm 0.392, wrists 0.093 / 0.095, flange 0.082).
  const double pi = core::kPi;
  sim::MjcfElement& base = world.Add("body");
  base.Set("name", "base_link").Set("pos", Eigen::Vector3d(0.0, config.base_y_m, kTableTopZ));
  // The pedestal collides like the studio (1, 1): the links above the shoulder cannot pass
  // through it (the shoulder, its child, is filtered by MuJoCo as parent and child).
  base.Add("geom")
      .Set("name", "pedestal")
      .Set("type", "cylinder")
      .Set("size", {kPedestalRadius, kTableTopZ / 2})
      .Set("pos", {0.0, 0.0, -kTableTopZ / 2})
      .Set("rgba", "0.3 0.3 0.32 1")
      .Set("contype", 1)
      .Set("conaffinity", 1);
  sim::MjcfElement& shoulder =
      ArmBody(base, "shoulder_link", "0 0 0.089", "shoulder_pan", "0 0 1", 2 * pi);
  ArmGeom(shoulder, "shoulder_geom", "cylinder", "0.06 0.06", "0 0 0", false);
  sim::MjcfElement& upper =
      ArmBody(shoulder, "upper_arm_link", "0 0.136 0", "shoulder_lift", "0 1 0", 2 * pi);
  ArmGeom(upper, "upper_arm_geom", "capsule", "0.05", "0 0 0.06 0 0 0.38", true);
  sim::MjcfElement& forearm = ArmBody(upper, "forearm_link", "0 -0.12 0.425", "elbow", "0 1 0", pi);
  ArmGeom(forearm, "forearm_geom", "capsule", "0.04", "0 0 0.05 0 0 0.35", true);
  sim::MjcfElement& wrist_1 =
      ArmBody(forearm, "wrist_1_link", "0 0 0.392", "wrist_1", "0 1 0", 2 * pi);
  ArmGeom(wrist_1, "wrist_1_geom", "cylinder", "0.038 0.04", "0 0.06 0", false);
  sim::MjcfElement& wrist_2 =
      ArmBody(wrist_1, "wrist_2_link", "0 0.093 0", "wrist_2", "0 0 1", 2 * pi);
  ArmGeom(wrist_2, "wrist_2_geom", "cylinder", "0.038 0.04", "0 0 0.06", false);
  sim::MjcfElement& wrist_3 = ArmBody(wrist_2, kToolBody, "0 0 0.095", "wrist_3", "0 1 0", 2 * pi);
  // The flange and the camera housing along +y (the tool axis); the camera at its front face.
  wrist_3.Add("geom")
      .Set("name", "flange_geom")
      .Set("type", "cylinder")
      .Set("size", "0.035 0.02")
      .Set("pos", "0 0.06 0")
      .Set("quat", {std::sqrt(0.5), std::sqrt(0.5), 0.0, 0.0})
      .Set("rgba", "0.62 0.66 0.72 1")
      .Set("contype", 2)
      .Set("conaffinity", 1);
  ArmGeom(wrist_3, "camera_housing", "box", "0.03 0.01 0.02", "0 0.09 0", false, "0.1 0.1 0.1 1");
  // MuJoCo's camera looks along its -z: xyaxes (1 0 0), (0 0 1) make it look along +y.
  wrist_3.Add("camera")
      .Set("name", kWristCamera)
      .Set("pos", "0 0.101 0")
      .Set("xyaxes", "1 0 0 0 0 1")
      .Set("fovy", config.camera_fov_y_deg);

  // The cube (blue, one red face: a thin slab on its +x face) and the occluders, all fixed
  // (mocap) bodies placed at reset.
  const double h = config.cube_size_m / 2;
  sim::MjcfElement& target = world.Add("body");
  target.Set("name", kTargetBody).SetBool("mocap", true).Set("pos", kParked);
  target.Add("geom")
      .Set("name", "target_box")
      .Set("type", "box")
      .Set("size", {h, h, h})
      .Set("rgba", "0.12 0.25 0.85 1")
      .Set("contype", 0)
      .Set("conaffinity", 2)
      .Set("margin", config.object_margin_m);
  target.Add("geom")
      .Set("name", "target_red_face")
      .Set("type", "box")
      .Set("size", {kRedSlabThickness / 2, 0.97 * h, 0.97 * h})
      .Set("pos", {h + kRedSlabThickness / 2, 0.0, 0.0})
      .Set("rgba", "0.9 0.1 0.08 1")
      .Set("contype", 0)
      .Set("conaffinity", 2)
      .Set("margin", config.object_margin_m);
  for (size_t i = 0; i < kOccluderBodies.size(); ++i) {
    sim::MjcfElement& occluder = world.Add("body");
    occluder.Set("name", kOccluderBodies[i]).SetBool("mocap", true).Set("pos", kParked);
    occluder.Add("geom")
        .Set("name", std::string(kOccluderBodies[i]) + "_box")
        .Set("type", "box")
        .Set("size", "0.05 0.05 0.05")
        .Set("rgba", i == 0 ? "0.72 0.62 0.45 1" : "0.5 0.62 0.5 1")
        .Set("contype", 0)
        .Set("conaffinity", 2)
        .Set("margin", config.object_margin_m);
  }
  return scene.ToXml();
}

// The rotations that rest the cube on a blue face: a turn about its local x (the red face's
// normal) by 0, 90, 180 or 270 deg. With a yaw after it the red face stays vertical.
Eigen::Matrix3d RestingRotation(int quarter_turns, double yaw) {
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(0.5 * core::kPi * quarter_turns, Eigen::Vector3d::UnitX())
          .toRotationMatrix();
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * roll;
}

bool OnTable(const Eigen::Vector2d& centre, double radius) {
  return std::abs(centre.x()) + radius <= kTableHalfX &&
         std::abs(centre.y()) + radius <= kTableHalfY;
}

}  // namespace

void ArmWorldConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(occluders >= 0 && occluders <= 2,
                     "occluders must be 0, 1 or 2, got " << occluders);
  GRASPOSE_CHECK_ARG(horizon >= 1, "horizon must be >= 1 step, got " << horizon);
  GRASPOSE_CHECK_ARG(max_translation_m > 0.0 && max_translation_m <= 0.2,
                     "max_translation_m must be in (0, 0.2] m, got " << max_translation_m);
  GRASPOSE_CHECK_ARG(max_rotation_rad > 0.0 && max_rotation_rad <= 0.5,
                     "max_rotation_rad must be in (0, 0.5] rad, got " << max_rotation_rad);
  GRASPOSE_CHECK_ARG(image_width_px >= 16 && image_width_px <= 1024 && image_height_px >= 16 &&
                         image_height_px <= 1024,
                     "the image size must be in [16, 1024] px, got " << image_width_px << " x "
                                                                     << image_height_px);
  GRASPOSE_CHECK_ARG(camera_fov_y_deg >= 10.0 && camera_fov_y_deg <= 120.0,
                     "camera_fov_y_deg must be in [10, 120], got " << camera_fov_y_deg);
  GRASPOSE_CHECK_ARG(cube_size_m >= 0.02 && cube_size_m <= 0.2,
                     "cube_size_m must be in [0.02, 0.2] m, got " << cube_size_m);
  GRASPOSE_CHECK_ARG(cube_range_x_m >= 0.0 && cube_range_x_m + cube_size_m < kTableHalfX &&
                         cube_min_y_m <= cube_max_y_m &&
                         cube_min_y_m - cube_size_m > -kTableHalfY &&
                         cube_max_y_m + cube_size_m < kTableHalfY,
                     "the cube region (x +-" << cube_range_x_m << ", y [" << cube_min_y_m << ", "
                                             << cube_max_y_m << "]) must lie on the table");
  GRASPOSE_CHECK_ARG(
      occluder_min_half_xy_m > 0.0 && occluder_min_half_xy_m <= occluder_max_half_xy_m &&
          occluder_max_half_xy_m <= 0.2 && occluder_min_half_z_m > 0.0 &&
          occluder_min_half_z_m <= occluder_max_half_z_m && occluder_max_half_z_m <= 0.3,
      "occluder half extents must satisfy 0 < min <= max (xy <= 0.2, z <= 0.3 m)");
  GRASPOSE_CHECK_ARG(occluder_min_distance_m > 0.0 &&
                         occluder_min_distance_m <= occluder_max_distance_m &&
                         occluder_max_distance_m <= 0.5,
                     "occluder distances must satisfy 0 < min <= max <= 0.5 m, got "
                         << occluder_min_distance_m << " and " << occluder_max_distance_m);
  GRASPOSE_CHECK_ARG(base_y_m < -kTableHalfY - kPedestalRadius && base_y_m > -1.5,
                     "base_y_m must be beyond the table's edge, in (-1.5, "
                         << -kTableHalfY - kPedestalRadius << "), got " << base_y_m);
  GRASPOSE_CHECK_ARG(std::abs(home_y_m) < kTableHalfY && home_height_m > 0.1 && home_height_m < 1.0,
                     "home must be over the table (|home_y_m| < "
                         << kTableHalfY << ", home_height_m in (0.1, 1))");
  GRASPOSE_CHECK_ARG(control_period_s > 0.0 && control_period_s <= 10.0,
                     "control_period_s must be in (0, 10] s, got " << control_period_s);
  GRASPOSE_CHECK_ARG(object_margin_m >= 0.0 && object_margin_m <= 0.2,
                     "object_margin_m must be in [0, 0.2] m, got " << object_margin_m);
  GRASPOSE_CHECK_ARG(ik_damping >= 1e-4 && ik_damping <= 1.0,
                     "ik_damping must be in [1e-4, 1], got " << ik_damping);
}

template <typename Archive>
void Serialize(Archive& a, ArmWorldConfig& c) {
  a.Field("occluders", c.occluders);
  a.Field("horizon", c.horizon);
  a.Field("max_translation_m", c.max_translation_m);
  a.Field("max_rotation_rad", c.max_rotation_rad);
  a.Field("image_width_px", c.image_width_px);
  a.Field("image_height_px", c.image_height_px);
  a.Field("camera_fov_y_deg", c.camera_fov_y_deg);
  a.Field("cube_size_m", c.cube_size_m);
  a.Field("cube_range_x_m", c.cube_range_x_m);
  a.Field("cube_min_y_m", c.cube_min_y_m);
  a.Field("cube_max_y_m", c.cube_max_y_m);
  a.Field("occluder_min_half_xy_m", c.occluder_min_half_xy_m);
  a.Field("occluder_max_half_xy_m", c.occluder_max_half_xy_m);
  a.Field("occluder_min_half_z_m", c.occluder_min_half_z_m);
  a.Field("occluder_max_half_z_m", c.occluder_max_half_z_m);
  a.Field("occluder_min_distance_m", c.occluder_min_distance_m);
  a.Field("occluder_max_distance_m", c.occluder_max_distance_m);
  a.Field("base_y_m", c.base_y_m);
  a.Field("home_y_m", c.home_y_m);
  a.Field("home_height_m", c.home_height_m);
  a.Field("control_period_s", c.control_period_s);
  a.Field("ik_damping", c.ik_damping);
  a.Field("object_margin_m", c.object_margin_m);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ArmWorldConfig);

nlohmann::json ToJson(const ArmWorldConfig& config) { return io::WriteConfig(config); }

ArmWorldConfig ArmWorldConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<ArmWorldConfig>(json, source);
}

nlohmann::json ToJson(const NbvScenario& scenario) {
  const auto pose = [](const RigidTransform& X) {
    const Eigen::Vector4d q = X.ToQuaternionWxyz();
    return nlohmann::json{{"p_m", {X.translation().x(), X.translation().y(), X.translation().z()}},
                          {"quat_wxyz", {q[0], q[1], q[2], q[3]}}};
  };
  nlohmann::json occluders = nlohmann::json::array();
  for (const PlacedBox& box : scenario.occluders) {
    occluders.push_back(
        {{"pose", pose(box.X_WB)},
         {"half_extents_m", {box.half_extents.x(), box.half_extents.y(), box.half_extents.z()}}});
  }
  const Eigen::Vector3d red = scenario.red_normal_W();
  return {{"seed", scenario.seed},
          {"cube", {{"pose", pose(scenario.X_WO)}, {"size_m", scenario.cube_size_m}}},
          {"red_normal_W", {red.x(), red.y(), red.z()}},
          {"occluders", occluders}};
}

NbvScenario SampleScenario(const ArmWorldConfig& config, uint64_t seed) {
  config.ValidateOrThrow();
  core::Rng rng(core::MixSeed(seed ^ 0x4E42560000000000ULL));
  NbvScenario scenario;
  scenario.seed = seed;
  scenario.cube_size_m = config.cube_size_m;
  const double h = config.cube_size_m / 2;
  const Eigen::Vector2d cube(rng.Uniform(-config.cube_range_x_m, config.cube_range_x_m),
                             rng.Uniform(config.cube_min_y_m, config.cube_max_y_m));
  const int quarter_turns = static_cast<int>(rng.UniformInt(0, 3));
  const double yaw = rng.Uniform(0.0, 2.0 * core::kPi);
  scenario.X_WO = RigidTransform(RestingRotation(quarter_turns, yaw),
                                 Eigen::Vector3d(cube.x(), cube.y(), kTableTopZ + h));
  const double cube_radius = std::sqrt(2.0) * h;
  const Eigen::Vector2d towards_robot = (Eigen::Vector2d(0.0, config.base_y_m) - cube).normalized();
  std::vector<std::pair<Eigen::Vector2d, double>> circles = {{cube, cube_radius}};
  for (int k = 0; k < config.occluders; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed; ++attempt) {
      PlacedBox box;
      box.half_extents =
          Eigen::Vector3d(rng.Uniform(config.occluder_min_half_xy_m, config.occluder_max_half_xy_m),
                          rng.Uniform(config.occluder_min_half_xy_m, config.occluder_max_half_xy_m),
                          rng.Uniform(config.occluder_min_half_z_m, config.occluder_max_half_z_m));
      const double box_yaw = rng.Uniform(0.0, 2.0 * core::kPi);
      const double distance =
          rng.Uniform(config.occluder_min_distance_m, config.occluder_max_distance_m);
      Eigen::Vector2d direction = towards_robot;
      if (k == 1) {
        const double angle = rng.Uniform(0.0, 2.0 * core::kPi);
        direction = Eigen::Vector2d(std::cos(angle), std::sin(angle));
      }
      const Eigen::Vector2d centre = cube + distance * direction;
      const double radius = box.half_extents.head<2>().norm();
      bool free = OnTable(centre, radius);
      for (const auto& [other, other_radius] : circles) {
        free = free && (centre - other).norm() >= radius + other_radius + kClearance;
      }
      if (!free) continue;
      box.X_WB = RigidTransform(
          Eigen::AngleAxisd(box_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
          Eigen::Vector3d(centre.x(), centre.y(), kTableTopZ + box.half_extents.z()));
      scenario.occluders.push_back(box);
      circles.push_back({centre, radius});
      placed = true;
    }
    GRASPOSE_CHECK_RUNTIME(placed, "SampleScenario: no place for occluder "
                                       << k << " around the cube of seed " << seed
                                       << " (the occluder ranges leave no room on the table)");
  }
  return scenario;
}

ArmWorld::ArmWorld(const ArmWorldConfig& config)
    : config_(config), world_([&] {
        config.ValidateOrThrow();
        sim::WorldOptions options;
        options.source_name = "nbv_arm.xml";
        return sim::World::FromXmlString(BuildXml(config), options);
      }()) {
  sim::RendererConfig wrist;
  wrist.multisamples = 0;
  wrist_renderer_ = std::make_unique<sim::Renderer>(wrist);
  scene_renderer_ = std::make_unique<sim::Renderer>();
  for (size_t j = 0; j < kArmJoints.size(); ++j) {
    const auto [low, high] = world_.JointRange(kArmJoints[j]);
    lower_[static_cast<int>(j)] = low;
    upper_[static_cast<int>(j)] = high;
    arm_dofs_.push_back(world_.JointDof(kArmJoints[j]));
  }
  // The moving links (the base and its pedestal are static, like the table).
  for (const char* body : {"shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
                           "wrist_2_link", kToolBody}) {
    arm_bodies_.push_back(world_.BodyId(body));
  }
  tool_body_ = world_.BodyId(kToolBody);
  target_body_ = world_.BodyId(kTargetBody);
  for (const char* body : kOccluderBodies) occluder_bodies_.push_back(world_.BodyId(body));

  // Home: the camera looking straight down over (0, home_y), image up towards +y (the table's
  // far side). The seed is the best of 60 random IK starts for the default home (elbow up,
  // wrist over the table; from it the servo reached 27 of 30 test views around 6 cubes).
  Vector6d seed;
  seed << 1.2541, -0.3586, 1.7653, 0.1641, -0.5 * core::kPi, -0.3167;
  SetJoints(seed);
  const Eigen::Vector3d p_home(0.0, config_.home_y_m, kTableTopZ + config_.home_height_m);
  Eigen::Matrix3d R_down;
  R_down.col(0) = Eigen::Vector3d(1, 0, 0);   // image right: +x
  R_down.col(1) = Eigen::Vector3d(0, -1, 0);  // image down: -y
  R_down.col(2) = Eigen::Vector3d(0, 0, -1);  // looking down
  const auto [home, reached] = SolveIk(RigidTransform(R_down, p_home), 500);
  GRASPOSE_CHECK_RUNTIME(reached, "ArmWorld: the home pose (camera "
                                      << config_.home_height_m << " m over (0, " << config_.home_y_m
                                      << ")) is out of the arm's reach");
  // Joints with a +-2 pi range wrap into (-pi, pi]: the same pose, the most room either way.
  home_ = home;
  for (int j = 0; j < 6; ++j) {
    if (upper_[j] > core::kPi + 1e-9) home_[j] = std::atan2(std::sin(home[j]), std::cos(home[j]));
  }
  Reset(uint64_t{0});
}

ArmWorld::~ArmWorld() = default;
ArmWorld::ArmWorld(ArmWorld&&) noexcept = default;
ArmWorld& ArmWorld::operator=(ArmWorld&&) noexcept = default;

void ArmWorld::Reset(uint64_t seed) { Reset(SampleScenario(config_, seed)); }

void ArmWorld::Reset(const NbvScenario& scenario) {
  scenario_ = scenario;
  world_.SetBodyPose(kTargetBody, scenario.X_WO);
  for (size_t i = 0; i < kOccluderBodies.size(); ++i) {
    const std::string name = kOccluderBodies[i];
    if (i < scenario.occluders.size()) {
      world_.SetGeomSize(name + "_box", scenario.occluders[i].half_extents);
      world_.SetBodyPose(name, scenario.occluders[i].X_WB);
    } else {
      world_.SetBodyPose(name, RigidTransform(Eigen::Matrix3d::Identity(), kParked));
    }
  }
  SetJoints(home_);
  steps_ = 0;
}

void ArmWorld::ApplyJoints(const Vector6d& q) {
  for (size_t j = 0; j < kArmJoints.size(); ++j) {
    world_.SetJointPosition(kArmJoints[j], q[static_cast<int>(j)]);
  }
  world_.Forward();
}

void ArmWorld::SetJoints(const Vector6d& q) {
  for (int j = 0; j < 6; ++j) {
    GRASPOSE_CHECK_ARG(
        std::isfinite(q[j]) && q[j] >= lower_[j] - 1e-12 && q[j] <= upper_[j] + 1e-12,
        "ArmWorld::SetJoints: joint " << kArmJoints[static_cast<size_t>(j)] << " = " << q[j]
                                      << " is outside [" << lower_[j] << ", " << upper_[j] << "]");
  }
  ApplyJoints(q);
  joint_velocities_.setZero();
}

ArmWorld::Placement ArmWorld::PlaceTool(const geometry::RigidTransform& X_WT_goal, int iterations) {
  const auto [q, reached] = SolveIk(X_WT_goal, iterations);
  if (!reached) return Placement::kUnreachable;
  const Vector6d before = joint_positions();
  SetJoints(q);
  for (const sim::Contact& contact : ArmContacts()) {
    if (contact.distance_m < 0.0) {
      SetJoints(before);
      return Placement::kColliding;
    }
  }
  return Placement::kPlaced;
}

Vector6d ArmWorld::joint_positions() const {
  Vector6d q;
  for (size_t j = 0; j < kArmJoints.size(); ++j) {
    q[static_cast<int>(j)] = world_.JointPosition(kArmJoints[j]);
  }
  return q;
}

geometry::RigidTransform ArmWorld::X_WT() const { return world_.X_WCamera(kWristCamera); }

sim::CameraView ArmWorld::WristView() const {
  return sim::ModelCameraView(world_, kWristCamera, config_.image_width_px,
                              config_.image_height_px);
}

Vector6d ArmWorld::DlsStep(const Vector6d& twist) const {
  const Eigen::MatrixXd full = world_.BodyJacobian(tool_body_, X_WT().translation());
  Eigen::Matrix<double, 6, 6> J;
  for (int j = 0; j < 6; ++j) J.col(j) = full.col(arm_dofs_[static_cast<size_t>(j)]);
  const double lambda2 = config_.ik_damping * config_.ik_damping;
  const Eigen::Matrix<double, 6, 6> JJt =
      J * J.transpose() + lambda2 * Eigen::Matrix<double, 6, 6>::Identity();
  return J.transpose() * JJt.ldlt().solve(twist);
}

std::pair<Vector6d, bool> ArmWorld::SolveIk(const RigidTransform& X_WT_goal, int iterations) {
  const Vector6d start = joint_positions();
  Vector6d q = start;
  bool reached = false;
  for (int i = 0; i <= iterations; ++i) {
    const RigidTransform X = X_WT();
    Vector6d error;
    error.head<3>() = X_WT_goal.translation() - X.translation();
    error.tail<3>() = geometry::LogSO3(X_WT_goal.rotation() * X.rotation().transpose());
    reached = error.head<3>().norm() < 1e-3 && error.tail<3>().norm() < core::Radians(0.1);
    if (reached || i == iterations) break;  // the last iterate is checked, not stepped
    // Steps of at most 5 cm / 0.2 rad keep the linearisation honest.
    const double scale =
        std::max({1.0, error.head<3>().norm() / 0.05, error.tail<3>().norm() / 0.2});
    q = (q + DlsStep(error / scale)).cwiseMax(lower_).cwiseMin(upper_);
    ApplyJoints(q);
  }
  ApplyJoints(start);
  return {q, reached};
}

std::vector<sim::Contact> ArmWorld::ArmContacts() const {
  std::vector<sim::Contact> contacts;
  for (sim::Contact contact : world_.Contacts()) {
    const int body1 = world_.GeomBodyId(contact.geom1);
    const int body2 = world_.GeomBodyId(contact.geom2);
    const bool arm1 = std::find(arm_bodies_.begin(), arm_bodies_.end(), body1) != arm_bodies_.end();
    const bool arm2 = std::find(arm_bodies_.begin(), arm_bodies_.end(), body2) != arm_bodies_.end();
    if (arm1 == arm2) continue;
    if (!arm1) std::swap(contact.geom1, contact.geom2);  // the arm's geom first
    contacts.push_back(contact);
  }
  return contacts;
}

ArmStep ArmWorld::Step(const Eigen::Matrix<double, 6, 1>& action) {
  GRASPOSE_CHECK_ARG(action.allFinite(), "ArmWorld::Step: the action has a non-finite value ("
                                             << action.transpose() << ")");
  ArmStep step;
  auto start = std::chrono::steady_clock::now();
  const Vector6d unit = action.cwiseMax(-1.0).cwiseMin(1.0);
  Vector6d twist;
  twist.head<3>() = unit.head<3>() * config_.max_translation_m;
  twist.tail<3>() = unit.tail<3>() * config_.max_rotation_rad;
  const Vector6d q = joint_positions();
  const Vector6d unclamped = q + DlsStep(twist);
  const Vector6d target = unclamped.cwiseMax(lower_).cwiseMin(upper_);
  step.at_limit = (target - unclamped).cwiseAbs().maxCoeff() > 0.0;
  step.ik_s = Seconds(start);

  start = std::chrono::steady_clock::now();
  ApplyJoints(target);
  std::vector<sim::Contact> contacts = ArmContacts();
  for (const sim::Contact& contact : contacts)
    step.collided = step.collided || contact.distance_m < 0.0;
  const auto names = [&](const std::vector<sim::Contact>& list) {
    std::vector<std::string> out;
    for (const sim::Contact& contact : list) {
      out.push_back(world_.GeomName(contact.geom1) + "/" + world_.GeomName(contact.geom2));
    }
    return out;
  };
  step.contacts = names(contacts);
  if (step.collided) {
    ApplyJoints(q);
    joint_velocities_.setZero();
  } else {
    joint_velocities_ = (target - q) / config_.control_period_s;
  }
  step.physics_s = Seconds(start);
  ++steps_;
  return step;
}

sim::RenderResult ArmWorld::RenderWrist(const sim::RenderOptions& options) {
  return wrist_renderer_->Render(world_, WristView(), options);
}

cv::Mat ArmWorld::RenderScene(int width_px, int height_px) {
  sim::RenderOptions options;
  options.depth = false;
  return scene_renderer_
      ->Render(world_, sim::ModelCameraView(world_, kSceneCamera, width_px, height_px), options)
      .rgb;
}

geometry::RigidTransform ViewPose(const Eigen::Vector3d& p_W, const Eigen::Vector3d& target_W) {
  const Eigen::Vector3d forward = (target_W - p_W).normalized();
  // Looking (nearly) straight down or up: image up towards +y instead of +z.
  const Eigen::Vector3d up =
      std::abs(forward.z()) > 0.999 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  return sim::LookAt(p_W, target_W, up);
}

Eigen::Matrix<double, 6, 1> PoseServo(const RigidTransform& X_WT, const RigidTransform& X_WT_goal,
                                      const ArmWorldConfig& config) {
  Eigen::Matrix<double, 6, 1> action;
  Eigen::Vector3d translation =
      (X_WT_goal.translation() - X_WT.translation()) / config.max_translation_m;
  Eigen::Vector3d rotation = geometry::LogSO3(X_WT_goal.rotation() * X_WT.rotation().transpose()) /
                             config.max_rotation_rad;
  // Scale each part as a whole so that its largest component is at most 1: the direction stays.
  translation /= std::max(1.0, translation.cwiseAbs().maxCoeff());
  rotation /= std::max(1.0, rotation.cwiseAbs().maxCoeff());
  action << translation, rotation;
  return action;
}

}  // namespace graspose::nbv
