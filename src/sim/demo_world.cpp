#include "graspose/sim/demo_world.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/mjcf_text.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/world.h"

namespace graspose::sim {
namespace {

using core::kPi;
// Image size limits of DemoRenderConfig.
constexpr int kMinImageSize = 16;
constexpr int kMaxImageSize = 4096;
constexpr double kMaxSettleTime_s = 60.0;

geometry::RigidTransform RotationAboutAxis(const Eigen::Vector3d& axis, double angle_rad,
                                           const Eigen::Vector3d& p) {
  return geometry::RigidTransform::FromRvecTvec(axis.normalized() * angle_rad, p);
}

Eigen::Vector3d ToVector(const std::array<double, 3>& values) {
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

}  // namespace

std::vector<DemoObject> DemoWorldObjects() {
  const double top = kDemoTableTopZ_m;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  return {
      {"red_box", "box", Eigen::Vector3d(0.03, 0.04, 0.05), Eigen::Vector4d(0.8, 0.1, 0.1, 1.0),
       RotationAboutAxis(z, 20.0 * kPi / 180.0, Eigen::Vector3d(-0.2, 0.05, top + 0.05))},
      {"green_cylinder", "cylinder", Eigen::Vector3d(0.03, 0.06, 0.0),
       Eigen::Vector4d(0.1, 0.7, 0.2, 1.0),
       RotationAboutAxis(z, 0.0, Eigen::Vector3d(0.0, -0.1, top + 0.06))},
      {"blue_sphere", "sphere", Eigen::Vector3d(0.035, 0.0, 0.0),
       Eigen::Vector4d(0.1, 0.2, 0.8, 1.0),
       RotationAboutAxis(z, 0.0, Eigen::Vector3d(0.15, 0.1, top + 0.035))},
      // Lying down: its axis (z) turned to the world's x.
      {"yellow_capsule", "capsule", Eigen::Vector3d(0.02, 0.05, 0.0),
       Eigen::Vector4d(0.9, 0.8, 0.1, 1.0),
       RotationAboutAxis(Eigen::Vector3d::UnitY(), 0.5 * kPi,
                         Eigen::Vector3d(0.2, -0.12, top + 0.02))},
  };
}

std::string DemoWorldXml() {
  const auto& half = kDemoTableTopHalfExtents_m;
  const double top_centre_z = kDemoTableTopZ_m - half[2];
  const double leg_radius = 0.025;
  const double leg_half_length = 0.5 * (kDemoTableTopZ_m - 2.0 * half[2]);
  const DemoRenderConfig camera_defaults;
  // The MJCF camera's x axis is OpenCV's x, its y axis OpenCV's -y.
  const geometry::RigidTransform X_WC = LookAt(ToVector(camera_defaults.camera_position_m),
                                               ToVector(camera_defaults.camera_target_m));
  const Eigen::Matrix3d& R = X_WC.rotation();

  std::ostringstream xml;
  xml << R"(<mujoco model="graspose_demo">
  <option timestep="0.002"/>
  <visual>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.4 0.4 0.4" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.6 0.7 0.9" rgb2="0.2 0.25 0.3"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.55 0.5" rgb2="0.4 0.4 0.38"
             width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="wood" rgba="0.55 0.38 0.22 1"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 4" dir="0.3 0.2 -1" diffuse="0.6 0.6 0.6"
           castshadow="true"/>
    <geom name="floor" type="plane" size="3 3 0.1" material="floor"/>
    <camera name=")"
      << kDemoCameraName << R"(" pos=")"
      << MjcfNumbers({X_WC.translation().x(), X_WC.translation().y(), X_WC.translation().z()})
      << "\" xyaxes=\"" << MjcfNumbers({R(0, 0), R(1, 0), R(2, 0), -R(0, 1), -R(1, 1), -R(2, 1)})
      << "\" fovy=\"" << MjcfNumbers({camera_defaults.fov_y_deg}) << R"("/>
    <body name="table">
      <geom name="table_top" type="box" material="wood" pos=")"
      << MjcfNumbers({0.0, 0.0, top_centre_z}) << "\" size=\""
      << MjcfNumbers({half[0], half[1], half[2]}) << "\"/>\n";
  int leg = 0;
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      xml << "      <geom name=\"table_leg_" << leg++
          << "\" type=\"cylinder\" material=\"wood\" pos=\""
          << MjcfNumbers({sx * (half[0] - 0.05), sy * (half[1] - 0.05), leg_half_length})
          << "\" size=\"" << MjcfNumbers({leg_radius, leg_half_length}) << "\"/>\n";
    }
  }
  xml << "    </body>\n";
  for (const DemoObject& object : DemoWorldObjects()) {
    xml << "    <body name=\"" << object.name << "\" " << MjcfPoseAttributes(object.X_WO) << ">\n"
        << "      <freejoint/>\n"
        << "      <geom name=\"" << object.name << "_geom\" type=\"" << object.shape << "\" size=\""
        << MjcfNumbers({object.size_m.x(), object.size_m.y(), object.size_m.z()}) << "\" rgba=\""
        << MjcfNumbers({object.rgba[0], object.rgba[1], object.rgba[2], object.rgba[3]})
        << "\" mass=\"0.2\"/>\n"
        << "    </body>\n";
  }
  xml << "  </worldbody>\n</mujoco>\n";
  return xml.str();
}

void DemoRenderConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(width_px >= kMinImageSize && width_px <= kMaxImageSize,
                     "DemoRenderConfig: width_px (" << width_px << ") must lie in ["
                                                    << kMinImageSize << ", " << kMaxImageSize
                                                    << "]");
  GRASPOSE_CHECK_ARG(height_px >= kMinImageSize && height_px <= kMaxImageSize,
                     "DemoRenderConfig: height_px (" << height_px << ") must lie in ["
                                                     << kMinImageSize << ", " << kMaxImageSize
                                                     << "]");
  GRASPOSE_CHECK_ARG(std::isfinite(fov_y_deg) && fov_y_deg > 0.0 && fov_y_deg < 180.0,
                     "DemoRenderConfig: fov_y_deg (" << fov_y_deg << ") must lie in (0, 180)");
  GRASPOSE_CHECK_ARG(
      std::isfinite(settle_time_s) && settle_time_s >= 0.0 && settle_time_s <= kMaxSettleTime_s,
      "DemoRenderConfig: settle_time_s (" << settle_time_s << ") must lie in [0, "
                                          << kMaxSettleTime_s << "]");
  // LookAt names the degenerate case (same point, looking along the up axis).
  LookAt(ToVector(camera_position_m), ToVector(camera_target_m));
}

template <typename Archive>
void Serialize(Archive& a, DemoRenderConfig& c) {
  a.Field("width_px", c.width_px);
  a.Field("height_px", c.height_px);
  a.Field("fov_y_deg", c.fov_y_deg);
  a.Field("camera_position_m", c.camera_position_m);
  a.Field("camera_target_m", c.camera_target_m);
  a.Field("settle_time_s", c.settle_time_s);
}
GRASPOSE_INSTANTIATE_SERIALIZE(DemoRenderConfig);

nlohmann::json ToJson(const DemoRenderConfig& config) { return io::WriteConfig(config); }

DemoRenderConfig DemoRenderConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<DemoRenderConfig>(json, source);
}

DemoRenderSummary RenderDemoWorld(const std::filesystem::path& out_dir,
                                  const DemoRenderConfig& config) {
  config.ValidateOrThrow();
  WorldOptions world_options;
  world_options.source_name = "graspose_demo.xml";
  World world = World::FromXmlString(DemoWorldXml(), world_options);
  world.Step(static_cast<int>(std::lround(config.settle_time_s / world.timestep_s())));

  DemoRenderSummary summary;
  summary.intrinsics = IntrinsicsFromFovY(config.fov_y_deg, config.width_px, config.height_px);
  summary.X_WC = LookAt(ToVector(config.camera_position_m), ToVector(config.camera_target_m));
  const CameraView view{camera::PinholeCamera(summary.intrinsics), summary.X_WC};
  Renderer renderer;
  RenderOptions options;
  options.segmentation = true;
  const RenderResult result = renderer.Render(world, view, options);

  auto write = [&summary](const std::filesystem::path& path, auto&& writer) {
    writer(path);
    summary.files.push_back(path);
  };
  write(out_dir / "rgb.png", [&](const auto& path) { io::WriteImage(path, result.rgb); });
  write(out_dir / "depth.png",
        [&](const auto& path) { io::WriteDepthImage(path, result.depth_m, 1.0); });

  nlohmann::json objects = nlohmann::json::array();
  for (const DemoObject& object : DemoWorldObjects()) {
    const int body = world.BodyId(object.name);
    const cv::Mat mask = result.body_id == body;
    const int visible = cv::countNonZero(mask);
    summary.visible_pixels[object.name] = visible;
    write(out_dir / ("mask_" + object.name + ".png"),
          [&](const auto& path) { io::WriteMask(path, mask); });
    objects.push_back({{"name", object.name},
                       {"shape", object.shape},
                       {"size_m", {object.size_m.x(), object.size_m.y(), object.size_m.z()}},
                       {"X_WO", io::PoseToJson(world.X_WB(body), "R_row_major")},
                       {"visible_pixels", visible}});
  }
  summary.warning_count = world.warning_count();

  const camera::Intrinsics& k = summary.intrinsics;
  const nlohmann::json scene = {{"config", ToJson(config)},
                                {"camera",
                                 {{"width_px", k.width_px},
                                  {"height_px", k.height_px},
                                  {"cam_K", {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0}},
                                  {"X_WC", io::PoseToJson(summary.X_WC, "R_row_major")},
                                  {"near_m", result.near_m},
                                  {"far_m", result.far_m}}},
                                {"depth_unit_mm", 1.0},
                                {"simulated_time_s", world.time_s()},
                                {"mujoco_warnings", summary.warning_count},
                                {"objects", objects}};
  write(out_dir / "scene.json", [&](const auto& path) { io::WriteJsonFile(path, scene); });
  return summary;
}

}  // namespace graspose::sim
