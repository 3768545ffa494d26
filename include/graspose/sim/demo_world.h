// The built-in demo world: a table with a few primitive objects of known sizes, a floor, a
// light and a camera, for `graspose render-demo` and as a ready scene for tests.
//
// Frames: world W has z up, the floor at z = 0 and the table top centred over the origin with
// its upper surface at kDemoTableTopZ_m. Each object O is a body with one free joint whose
// frame is the centre of its geom (the object's pose is X_WO = World::X_WB(name)).
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"

namespace graspose::sim {

/// Height of the demo table's upper surface above the floor (m).
inline constexpr double kDemoTableTopZ_m = 0.75;
/// Half extents of the demo table's top (m): x, y, thickness / 2.
inline constexpr std::array<double, 3> kDemoTableTopHalfExtents_m = {0.45, 0.30, 0.02};
/// Name of the MJCF camera of the demo world, looking at the table from the front right.
inline constexpr const char* kDemoCameraName = "overview";

/// One primitive object of the demo world.
struct DemoObject {
  /// Body and geom name (the geom is `name` + "_geom").
  std::string name;
  /// MJCF geom type: "box", "cylinder", "sphere" or "capsule".
  std::string shape;
  /// MJCF geom size (m): box half extents (x, y, z); cylinder and capsule (radius, half
  /// length of the axis along the object's z, 0); sphere (radius, 0, 0).
  Eigen::Vector3d size_m;
  /// Colour (r, g, b, a) in [0, 1].
  Eigen::Vector4d rgba;
  /// Initial pose, resting on the table top.
  geometry::RigidTransform X_WO;
};

/// The objects of the demo world, in the order of their bodies.
std::vector<DemoObject> DemoWorldObjects();

/// The demo world's MJCF (self-contained: builtin textures only).
std::string DemoWorldXml();

/// Settings of RenderDemoWorld().
struct DemoRenderConfig {
  /// Image width (px), in [16, 4096].
  int width_px = 640;
  /// Image height (px), in [16, 4096].
  int height_px = 480;
  /// Vertical field of view (deg), in (0, 180); fx = fy = H / (2 tan(fov / 2)).
  double fov_y_deg = 45.0;
  /// Camera position in the world (m).
  std::array<double, 3> camera_position_m = {0.9, -0.9, 1.45};
  /// Point the camera looks at (m); the world's +z points up in the image.
  std::array<double, 3> camera_target_m = {0.0, 0.0, 0.78};
  /// Simulated time before rendering (s), >= 0 and <= 60, so objects settle on the table.
  double settle_time_s = 0.2;

  /// Throws std::invalid_argument naming the field and value if out of range, or if the
  /// camera position equals the target or looks straight down/up.
  void ValidateOrThrow() const;
};

/// Names every field of a DemoRenderConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, DemoRenderConfig& config);
/// Every field of `config` (SI units, field names as in the struct).
nlohmann::json ToJson(const DemoRenderConfig& config);
/// Reads a DemoRenderConfig; absent fields keep their defaults. Throws std::invalid_argument
/// naming `source` and the field for a wrong type, an unknown field or an invalid value.
DemoRenderConfig DemoRenderConfigFromJson(const nlohmann::json& json, const std::string& source);

/// What RenderDemoWorld() wrote.
struct DemoRenderSummary {
  /// The files written, in writing order.
  std::vector<std::filesystem::path> files;
  /// The camera's intrinsics.
  camera::Intrinsics intrinsics;
  /// The camera's pose X_WC (OpenCV convention).
  geometry::RigidTransform X_WC;
  /// Visible pixels of each object, by name (0 if hidden or out of view).
  std::map<std::string, int> visible_pixels;
  /// MuJoCo warnings raised while loading and settling.
  int64_t warning_count = 0;
};

/// Loads the demo world, simulates `settle_time_s`, renders one view and writes into
/// `out_dir` (created if needed; every write atomic): rgb.png (BGR), depth.png (16-bit,
/// millimetres, 0 = no surface), mask_<object>.png (CV_8UC1 visible mask per object) and
/// scene.json (config, intrinsics, X_WC with the row-major rotation and translation in
/// metres, clip distances, each object's size, pose and visible pixel count). Throws
/// std::invalid_argument for a bad config and std::runtime_error if a write fails.
DemoRenderSummary RenderDemoWorld(const std::filesystem::path& out_dir,
                                  const DemoRenderConfig& config = {});

}  // namespace graspose::sim
