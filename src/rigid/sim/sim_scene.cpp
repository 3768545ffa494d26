#include "graspose/rigid/sim/sim_scene.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/core/random.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/mjcf_text.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/scene_builder.h"
#include "graspose/sim/studio.h"
#include "graspose/sim/world.h"

namespace graspose::rigid {
namespace fs = std::filesystem;

namespace {

using core::kPi;
constexpr double kDegToRad = kPi / 180.0;
// The largest texture side MuJoCo is given (px).
constexpr int kMaxTextureSide = 8192;

// The table: top half extents (m), centred over the world origin.
constexpr double kTableHalfX_m = 0.8;
constexpr double kTableHalfY_m = 0.5;
constexpr double kTableHalfThickness_m = 0.02;
// The printed plane floats this far above the foam board's top face (m), so the two never
// fight over depth: ~30 depth-buffer steps at 1 m with the near clip below.
constexpr double kPrintGap_m = 2e-4;
// The camera stays this far above the table top (m) and this far outside the object's
// bounding sphere (m).
constexpr double kMinCameraHeightAboveTable_m = 0.02;
constexpr double kCameraClearance_m = 0.05;
// Clip distances of every view (m): nothing of interest is nearer than the clearance, and the
// far clip takes in the floor and the sky.
constexpr double kNear_m = 0.01;
constexpr double kFar_m = 30.0;
// Speed variation of the hand-held orbit (rad) and the wander / roll frequencies (Hz): slow
// drifts of a hand, much slower than the shake.
constexpr double kAzimuthVariation_rad = 0.2;
constexpr double kSlowDriftMinHz = 0.05;
constexpr double kSlowDriftMaxHz = 0.3;
// A glance away lasts this long (s), a raised-cosine pan there and back.
constexpr double kGlanceDuration_s = 1.5;
// The fill light's intensity relative to the key light.
constexpr double kFillLightRatio = 0.3;
// Geom group of the object (drawn alone for the full silhouette).
constexpr int kObjectGeomGroup = 3;
// Random streams (core::Rng::Fork).
constexpr uint64_t kAppearanceStream = 1;
constexpr uint64_t kPathStream = 2;
constexpr uint64_t kNoiseStream = 3;
constexpr uint64_t kClutterStream = 4;

constexpr const char* kBoardTextureFile = "board_texture.png";
constexpr const char* kMeshFile = "object_mesh.stl";
constexpr const char* kBoardBody = "board";
constexpr const char* kBoardPlaneGeom = "board_plane";

// ---------------------------------------------------------------------------------------------
// Small helpers

geometry::RigidTransform RotationZ(double angle_rad, const Eigen::Vector3d& p) {
  return geometry::RigidTransform::FromRvecTvec(Eigen::Vector3d(0.0, 0.0, angle_rad), p);
}

double Lerp(const std::array<double, 2>& range, double fraction) {
  return range[0] + (range[1] - range[0]) * fraction;
}

// A smooth random signal in [-1, 1]: a normalised sum of sines.
class SmoothSignal {
 public:
  SmoothSignal() = default;
  // Components at base_frequency times the given ratios (each jittered by +-15%), with the
  // given weights and random phases.
  static SmoothSignal Harmonics(core::Rng& rng, double base_frequency,
                                std::initializer_list<double> ratios,
                                std::initializer_list<double> weights) {
    SmoothSignal signal;
    auto weight = weights.begin();
    for (double ratio : ratios) {
      signal.AddWave(rng, *weight++, base_frequency * ratio * rng.Uniform(0.85, 1.15));
    }
    return signal;
  }
  // `count` equal components at frequencies uniform in [low, high].
  static SmoothSignal Band(core::Rng& rng, int count, double low, double high) {
    SmoothSignal signal;
    for (int i = 0; i < count; ++i) signal.AddWave(rng, 1.0, rng.Uniform(low, high));
    return signal;
  }
  double operator()(double x) const {
    double value = 0.0;
    for (const Wave& wave : waves_) {
      value += wave.amplitude * std::sin(2.0 * kPi * wave.frequency * x + wave.phase);
    }
    return total_amplitude_ > 0.0 ? value / total_amplitude_ : 0.0;
  }

 private:
  struct Wave {
    double amplitude;
    double frequency;
    double phase;
  };
  void AddWave(core::Rng& rng, double amplitude, double frequency) {
    waves_.push_back({amplitude, frequency, rng.Uniform(0.0, 2.0 * kPi)});
    total_amplitude_ += amplitude;
  }
  std::vector<Wave> waves_;
  double total_amplitude_ = 0.0;
};

// One pan of the look-at point away from the object and back.
struct Glance {
  double centre_s;
  Eigen::Vector3d offset_W;
};

// Everything random about the camera path, drawn once per session.
struct PathParameters {
  double azimuth_start_rad = 0.0;
  double turntable_start_rad = 0.0;
  SmoothSignal azimuth, elevation, distance, roll;
  std::array<SmoothSignal, 3> wander, shake_position, shake_rotation;
  std::vector<Glance> glances;
};

PathParameters DrawPath(const SimCaptureConfig& config, core::Rng rng) {
  PathParameters path;
  const double duration_s = config.frames / config.fps;
  path.azimuth_start_rad = rng.Uniform(0.0, 2.0 * kPi);
  path.turntable_start_rad = rng.Uniform(0.0, 2.0 * kPi);
  const double azimuth_cycles = config.mode == SimCaptureMode::kHandheld ? config.loops : 1.5;
  path.azimuth = SmoothSignal::Harmonics(rng, azimuth_cycles, {1.0, 2.3}, {1.0, 0.4});
  path.elevation =
      SmoothSignal::Harmonics(rng, config.elevation_cycles, {1.0, 1.9, 3.3}, {1.0, 0.3, 0.12});
  path.distance =
      SmoothSignal::Harmonics(rng, config.distance_cycles, {1.0, 2.1, 3.7}, {1.0, 0.3, 0.12});
  path.roll = SmoothSignal::Band(rng, 2, kSlowDriftMinHz, kSlowDriftMaxHz);
  for (int axis = 0; axis < 3; ++axis) {
    path.wander[axis] = SmoothSignal::Band(rng, 2, kSlowDriftMinHz, kSlowDriftMaxHz);
    path.shake_position[axis] = SmoothSignal::Band(rng, 3, config.shake_frequency_range_hz[0],
                                                   config.shake_frequency_range_hz[1]);
    path.shake_rotation[axis] = SmoothSignal::Band(rng, 3, config.shake_frequency_range_hz[0],
                                                   config.shake_frequency_range_hz[1]);
  }
  const int glances =
      static_cast<int>(std::lround(config.look_away_fraction * duration_s / kGlanceDuration_s));
  for (int i = 0; i < glances; ++i) {
    const double azimuth = rng.Uniform(0.0, 2.0 * kPi);
    path.glances.push_back(
        {rng.Uniform(0.0, duration_s),
         config.look_away_distance_m * Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.0)});
  }
  return path;
}

// Raised-cosine bump: 1 at u = 0, falling smoothly to 0 at |u| = 1/2.
double Bump(double u) { return std::abs(u) >= 0.5 ? 0.0 : 0.5 * (1.0 + std::cos(2.0 * kPi * u)); }

SimSessionAppearance DrawAppearance(const SimCaptureConfig& config, core::Rng rng) {
  sim::StudioLookRanges ranges;
  ranges.light_elevation_range_deg = config.light_elevation_range_deg;
  ranges.light_intensity_range = config.light_intensity_range;
  ranges.light_temperature_range_k = config.light_temperature_range_k;
  ranges.ambient_range = config.ambient_range;
  ranges.vary_table = config.vary_table;
  return sim::DrawStudioLook(ranges, std::move(rng));
}

// Binary little-endian STL of a mesh (MuJoCo 2.2 reads STL; vertices already in metres).
std::vector<unsigned char> EncodeBinaryStl(const io::Mesh& mesh) {
  const uint32_t count = static_cast<uint32_t>(mesh.triangles.cols());
  std::vector<unsigned char> bytes(84 + 50 * static_cast<size_t>(count), 0);
  const char header[] = "graspose sim-capture object mesh";
  std::memcpy(bytes.data(), header, sizeof(header) - 1);
  auto put_u32 = [&bytes](size_t at, uint32_t value) {
    for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<unsigned char>(value >> (8 * i));
  };
  auto put_float = [&put_u32](size_t at, double value) {
    const float f = static_cast<float>(value);
    uint32_t bits = 0;
    std::memcpy(&bits, &f, 4);
    put_u32(at, bits);
  };
  put_u32(80, count);
  for (uint32_t t = 0; t < count; ++t) {
    const size_t at = 84 + 50 * static_cast<size_t>(t);
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t));
    const Eigen::Vector3d b = mesh.vertices.col(mesh.triangles(1, t));
    const Eigen::Vector3d c = mesh.vertices.col(mesh.triangles(2, t));
    Eigen::Vector3d normal = (b - a).cross(c - a);
    if (normal.norm() > 0.0) normal.normalize();
    for (int i = 0; i < 3; ++i) put_float(at + 4 * i, normal[i]);
    for (int i = 0; i < 3; ++i) put_float(at + 12 + 4 * i, a[i]);
    for (int i = 0; i < 3; ++i) put_float(at + 24 + 4 * i, b[i]);
    for (int i = 0; i < 3; ++i) put_float(at + 36 + 4 * i, c[i]);
  }
  return bytes;
}

// The tight pixel box of a mask (cv::boundingRect: width counts the pixels), shifted by
// `offset`, or BOP's [-1, -1, -1, -1] for an empty mask.
io::BopBoxPx MaskBox(const cv::Mat& mask, const cv::Point& offset) {
  const cv::Rect box = cv::boundingRect(mask);
  if (box.empty()) return io::BopBoxPx{};
  return io::BopBoxPx{box.x + offset.x, box.y + offset.y, box.width, box.height};
}

}  // namespace
// ---------------------------------------------------------------------------------------------
// The scene

namespace internal {

struct SimCaptureSceneState {
  BoardConfig board;
  SimObject object;
  SimCaptureConfig config;
  camera::Intrinsics intrinsics;
  // The silhouette view: the image grown by margin_px on each side.
  camera::Intrinsics wide_intrinsics;
  cv::Point margin_px;
  SimSessionAppearance appearance;
  PathParameters path;
  geometry::Box3 bounds_O;
  geometry::RigidTransform X_BO;
  // Board body P: at the board centre on its printed surface, z up, turning with the table.
  geometry::RigidTransform X_PB;
  double surface_z_m = 0.0;
  double marker_half_cell_m = 0.0;
  std::map<int, std::array<Eigen::Vector3d, 4>> marker_corners_B;
  std::string mjcf;
  std::optional<sim::World> world;
  // The wide silhouette pass gets its own renderer (made when first needed, no multisampling),
  // so that the multisampled offscreen buffer stays the image's size: a Renderer's buffer
  // only grows, and every later frame would pay for clearing the larger one.
  std::optional<sim::Renderer> renderer;
  std::optional<sim::Renderer> wide_renderer;
  int board_plane_geom = -1;
  std::vector<int> object_geoms;  // sorted
  // Clutter on the table (drawn per session): MJCF geoms in W.
  struct Clutter {
    std::string type;  // "box" or "cylinder"
    Eigen::Vector3d size = Eigen::Vector3d::Zero();
    Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
    double yaw = 0.0;
    Eigen::Vector4d rgba = Eigen::Vector4d::Ones();
  };
  std::vector<Clutter> clutter;

  geometry::RigidTransform X_WP(double angle_rad) const {
    return RotationZ(angle_rad, Eigen::Vector3d(0.0, 0.0, surface_z_m));
  }
  bool IsObjectGeom(int geom) const {
    return std::binary_search(object_geoms.begin(), object_geoms.end(), geom);
  }
};

}  // namespace internal

namespace {

// Boxes and cylinders on the table around the object: each clear of the object's footprint
// (its box's circumscribed circle plus 3 cm) and of the others, inside the table, drawn from
// `rng` alone.
std::vector<internal::SimCaptureSceneState::Clutter> DrawClutter(
    const SimCaptureConfig& config, const geometry::Box3& bounds_O,
    const geometry::RigidTransform& X_WO, core::Rng rng) {
  std::vector<internal::SimCaptureSceneState::Clutter> clutter;
  std::vector<std::pair<Eigen::Vector2d, double>> footprints;  // centre in W (x, y), radius
  const Eigen::Vector3d centre_W = X_WO * bounds_O.Centre();
  const Eigen::Vector2d size_xy = bounds_O.Size().head<2>();
  footprints.emplace_back(centre_W.head<2>(), 0.5 * size_xy.norm() + 0.03);
  constexpr int kTries = 200;
  for (int i = 0; i < config.clutter_objects; ++i) {
    for (int attempt = 0; attempt < kTries; ++attempt) {
      internal::SimCaptureSceneState::Clutter c;
      c.type = rng.Bernoulli(0.5) ? "box" : "cylinder";
      const double half_height = rng.Uniform(0.015, 0.09);
      if (c.type == "box") {
        c.size = Eigen::Vector3d(rng.Uniform(0.015, 0.07), rng.Uniform(0.015, 0.07), half_height);
      } else {
        const double radius = rng.Uniform(0.015, 0.045);
        c.size = Eigen::Vector3d(radius, radius, half_height);
      }
      const double footprint = c.size.head<2>().norm();
      const double angle = rng.Uniform(0.0, 2.0 * core::kPi);
      const double distance = rng.Uniform(footprints[0].second + footprint, 0.45);
      const Eigen::Vector2d xy =
          centre_W.head<2>() + distance * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      if (std::abs(xy.x()) + footprint > kTableHalfX_m ||
          std::abs(xy.y()) + footprint > kTableHalfY_m) {
        continue;
      }
      bool clear = true;
      for (const auto& [other, radius] : footprints)
        clear = clear && (xy - other).norm() > radius + footprint;
      if (!clear) continue;
      c.p_W = Eigen::Vector3d(xy.x(), xy.y(), kSimTableTopZ_m + half_height);
      c.yaw = rng.Uniform(0.0, core::kPi);
      c.rgba = Eigen::Vector4d(rng.Uniform(0.05, 0.95), rng.Uniform(0.05, 0.95),
                               rng.Uniform(0.05, 0.95), 1.0);
      footprints.emplace_back(xy, footprint);
      clutter.push_back(c);
      break;
    }
  }
  return clutter;
}

std::string BuildMjcf(const internal::SimCaptureSceneState& s, const Eigen::Vector2d& plane_half) {
  const bool turntable = s.config.mode == SimCaptureMode::kTurntable;
  sim::SceneBuilder scene("graspose_sim_capture");
  scene.compiler().Set("angle", "radian");
  sim::StudioOptions studio;
  studio.centre_W = Eigen::Vector3d(0.0, 0.0, s.surface_z_m);
  studio.shadows = s.config.shadows;
  studio.table_top_z_m = kSimTableTopZ_m;
  studio.table_half_x_m = kTableHalfX_m;
  studio.table_half_y_m = kTableHalfY_m;
  studio.table_half_thickness_m = kTableHalfThickness_m;
  studio.fill_ratio = kFillLightRatio;
  sim::AddStudio(scene, s.appearance, studio);
  // Nothing collides: the camera path is scripted and the board is a mocap body.
  scene.defaults().Add("geom").Set("contype", "0").Set("conaffinity", "0");

  sim::MjcfElement& asset = scene.asset();
  if (s.config.board) {
    asset.Add("texture").Set("name", "board").Set("type", "2d").Set("file", kBoardTextureFile);
    asset.Add("material")
        .Set("name", "board")
        .Set("texture", "board")
        .Set("texrepeat", "1 1")
        .Set("specular", s.config.board_specular)
        .Set("shininess", "0.2");
  }
  asset.Add("material").Set("name", "foam").Set("rgba", "0.95 0.95 0.94 1").Set("specular", "0.02");
  if (s.object.mesh) asset.Add("mesh").Set("name", "object_mesh").Set("file", kMeshFile);

  // The board body: turntable plate (turntable mode), foam board, printed plane, object.
  sim::MjcfElement& board = scene.worldbody()
                                .Add("body")
                                .Set("name", kBoardBody)
                                .SetBool("mocap", true)
                                .SetPose(s.X_WP(0.0));
  if (turntable) {
    const double radius = 0.4 * 2.0 * plane_half.norm();
    board.Add("geom")
        .Set("name", "turntable")
        .Set("type", "cylinder")
        .Set("rgba", "0.25 0.25 0.27 1")
        .Set("pos", {0.0, 0.0, -kSimBoardThickness_m - 0.5 * kSimTurntableHeight_m})
        .Set("size", {radius, 0.5 * kSimTurntableHeight_m});
  }
  if (s.config.board) {
    const double foam_half = 0.5 * (kSimBoardThickness_m - kPrintGap_m);
    board.Add("geom")
        .Set("name", "board_foam")
        .Set("type", "box")
        .Set("material", "foam")
        .Set("pos", {0.0, 0.0, -kPrintGap_m - foam_half})
        .Set("size", {plane_half.x(), plane_half.y(), foam_half});
    board.Add("geom")
        .Set("name", kBoardPlaneGeom)
        .Set("type", "plane")
        .Set("material", "board")
        .Set("size", {plane_half.x(), plane_half.y(), 0.01});
  }
  for (size_t i = 0; i < s.clutter.size(); ++i) {
    const internal::SimCaptureSceneState::Clutter& c = s.clutter[i];
    scene.worldbody()
        .Add("geom")
        .Set("name", "clutter_" + std::to_string(i))
        .Set("type", c.type)
        .Set("size", c.type == "box" ? std::vector<double>{c.size.x(), c.size.y(), c.size.z()}
                                     : std::vector<double>{c.size.x(), c.size.z()})
        .Set("rgba", c.rgba)
        .SetPose(RotationZ(c.yaw, c.p_W));
  }
  const geometry::RigidTransform X_PO = s.X_PB * s.X_BO;
  if (s.object.mesh) {
    board.Add("geom")
        .Set("name", "object_0")
        .Set("type", "mesh")
        .Set("mesh", "object_mesh")
        .Set("group", kObjectGeomGroup)
        .Set("rgba", s.object.mesh_rgba)
        .SetPose(X_PO);
  } else {
    for (size_t i = 0; i < s.object.geoms.size(); ++i) {
      const SimGeom& geom = s.object.geoms[i];
      board.Add("geom")
          .Set("name", "object_" + std::to_string(i))
          .Set("type", SimGeomShapeName(geom.shape))
          .Set("group", kObjectGeomGroup)
          .Set("size", geom.size_m)
          .Set("rgba", geom.rgba)
          .SetPose(X_PO * geom.X_OG);
    }
  }
  return scene.ToXml();
}

}  // namespace

SimCaptureScene::SimCaptureScene(const BoardConfig& board, const SimObject& object,
                                 const SimCaptureConfig& config)
    : state_(std::make_unique<internal::SimCaptureSceneState>()) {
  board.ValidateOrThrow();
  object.config.ValidateOrThrow();
  config.ValidateOrThrow();
  internal::SimCaptureSceneState& s = *state_;
  s.board = board;
  s.object = object;
  s.config = config;
  s.bounds_O = SimObjectBounds(object);

  // The camera must stay clear of the object's bounding sphere, even when shaken.
  const double radius = 0.5 * s.bounds_O.Diameter();
  const double closest_allowed =
      radius + kCameraClearance_m + std::sqrt(3.0) * config.shake_position_mm * 1e-3;
  GRASPOSE_CHECK_ARG(config.distance_range_m[0] >= closest_allowed,
                     "SimCaptureConfig: distance_range_m[0] ("
                         << config.distance_range_m[0] << " m) must be at least " << closest_allowed
                         << " m for object " << core::Quote(object.config.name)
                         << " (bounding sphere radius " << radius << " m + " << kCameraClearance_m
                         << " m clearance + hand shake)");

  s.intrinsics = sim::IntrinsicsFromFovY(config.fov_y_deg, config.width_px, config.height_px);
  s.margin_px = cv::Point(config.width_px / 2, config.height_px / 2);
  s.wide_intrinsics = s.intrinsics;
  s.wide_intrinsics.width_px += 2 * s.margin_px.x;
  s.wide_intrinsics.height_px += 2 * s.margin_px.y;
  s.wide_intrinsics.cx += s.margin_px.x;
  s.wide_intrinsics.cy += s.margin_px.y;

  const core::Rng rng(static_cast<uint64_t>(config.seed));
  s.appearance = DrawAppearance(config, rng.Fork(kAppearanceStream));
  s.path = DrawPath(config, rng.Fork(kPathStream));

  // Board geometry and texture.
  const Eigen::Vector2d size = BoardSize(board);
  const BoardDictionaryInfo dictionary = LoadBoardDictionaryInfo(board);
  s.marker_half_cell_m = 0.5 * board.marker_length_m / (dictionary.marker_bits + 2);
  s.marker_corners_B = BoardMarkerCorners(board);
  s.X_BO = BoardToObject(board);
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  s.X_PB = geometry::RigidTransform(flip, Eigen::Vector3d(-0.5 * size.x(), 0.5 * size.y(), 0.0));
  s.surface_z_m = kSimTableTopZ_m + (config.board ? kSimBoardThickness_m : 0.0) +
                  (config.mode == SimCaptureMode::kTurntable ? kSimTurntableHeight_m : 0.0);
  const Eigen::Vector2d textured = size + Eigen::Vector2d::Constant(2.0 * config.board_margin_m);
  const double longest_px = textured.maxCoeff() * config.board_texture_px_per_m;
  GRASPOSE_CHECK_ARG(longest_px <= kMaxTextureSide,
                     "SimCaptureConfig: board_texture_px_per_m ("
                         << config.board_texture_px_per_m << ") makes a board texture of "
                         << std::lround(longest_px) << " px on its longer side for a board of "
                         << textured.x() << " x " << textured.y() << " m with margins; at most "
                         << kMaxTextureSide << " px are allowed: lower board_texture_px_per_m");
  const cv::Mat texture = BoardTexture(board, config.board_texture_px_per_m, config.board_margin_m);

  // The object must rest on the board, not sink into it.
  GRASPOSE_CHECK_ARG(s.bounds_O.min_O.z() >= -1e-3,
                     "object " << core::Quote(object.config.name)
                               << " reaches z = " << s.bounds_O.min_O.z() << " m below the board");

  s.clutter =
      DrawClutter(config, s.bounds_O, s.X_WP(0.0) * s.X_PB * s.X_BO, rng.Fork(kClutterStream));
  s.mjcf = BuildMjcf(s, 0.5 * textured);
  sim::WorldOptions options;
  options.source_name = "sim_capture_" + object.config.name + ".xml";
  if (config.board) options.images[kBoardTextureFile] = texture;
  if (object.mesh) options.files[kMeshFile] = EncodeBinaryStl(*object.mesh);
  s.world.emplace(sim::World::FromXmlString(s.mjcf, options));
  sim::RendererConfig renderer_config;
  renderer_config.multisamples = config.multisamples;
  s.renderer.emplace(renderer_config);
  if (config.board) s.board_plane_geom = s.world->GeomId(kBoardPlaneGeom);
  const size_t object_geom_count = object.mesh ? 1 : object.geoms.size();
  for (size_t i = 0; i < object_geom_count; ++i) {
    s.object_geoms.push_back(s.world->GeomId("object_" + std::to_string(i)));
  }
  std::sort(s.object_geoms.begin(), s.object_geoms.end());
}

SimCaptureScene::SimCaptureScene(SimCaptureScene&& other) noexcept = default;
SimCaptureScene& SimCaptureScene::operator=(SimCaptureScene&& other) noexcept = default;
SimCaptureScene::~SimCaptureScene() = default;

const camera::Intrinsics& SimCaptureScene::intrinsics() const { return state_->intrinsics; }
const SimSessionAppearance& SimCaptureScene::appearance() const { return state_->appearance; }
const BoardConfig& SimCaptureScene::board() const { return state_->board; }
const SimObject& SimCaptureScene::object() const { return state_->object; }
const SimCaptureConfig& SimCaptureScene::config() const { return state_->config; }
const std::string& SimCaptureScene::mjcf() const { return state_->mjcf; }
int64_t SimCaptureScene::warning_count() const { return state_->world->warning_count(); }

geometry::RigidTransform SimCaptureScene::X_WB(double turntable_angle_rad) const {
  return state_->X_WP(turntable_angle_rad) * state_->X_PB;
}

geometry::RigidTransform SimCaptureScene::X_WO(double turntable_angle_rad) const {
  return X_WB(turntable_angle_rad) * state_->X_BO;
}

Eigen::Vector3d SimCaptureScene::ObjectCentreInWorld(double turntable_angle_rad) const {
  return X_WO(turntable_angle_rad) * state_->bounds_O.Centre();
}

SimFramePose SimCaptureScene::FramePose(int frame) const {
  const internal::SimCaptureSceneState& s = *state_;
  const SimCaptureConfig& c = s.config;
  GRASPOSE_CHECK_ARG(frame >= 0 && frame < c.frames,
                     "FramePose: frame (" << frame << ") must lie in [0, " << c.frames << ")");
  const PathParameters& path = s.path;
  SimFramePose pose;
  pose.frame = frame;
  pose.time_s = frame / c.fps;
  const double t = pose.time_s;
  const double session = static_cast<double>(frame) / c.frames;

  double azimuth = path.azimuth_start_rad;
  if (c.mode == SimCaptureMode::kHandheld) {
    azimuth += 2.0 * kPi * c.loops * session + kAzimuthVariation_rad * path.azimuth(session);
  } else {
    azimuth += 0.5 * c.turntable_azimuth_range_deg * kDegToRad * path.azimuth(session);
    pose.turntable_angle_rad = path.turntable_start_rad + 2.0 * kPi * c.loops * session;
  }
  const double elevation =
      Lerp(c.elevation_range_deg, 0.5 + 0.5 * path.elevation(session)) * kDegToRad;
  const double distance = Lerp(c.distance_range_m, 0.5 + 0.5 * path.distance(session));

  const Eigen::Vector3d centre = ObjectCentreInWorld(pose.turntable_angle_rad);
  const Eigen::Vector3d direction(std::cos(elevation) * std::cos(azimuth),
                                  std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  const double shake_m = c.shake_position_mm * 1e-3;
  Eigen::Vector3d p_WC =
      centre + distance * direction +
      shake_m * Eigen::Vector3d(path.shake_position[0](t), path.shake_position[1](t),
                                path.shake_position[2](t));
  p_WC.z() = std::max(p_WC.z(), kSimTableTopZ_m + kMinCameraHeightAboveTable_m);

  Eigen::Vector3d target =
      centre + c.target_wander_m *
                   Eigen::Vector3d(path.wander[0](t), path.wander[1](t), 0.5 * path.wander[2](t));
  for (const Glance& glance : path.glances) {
    target += Bump((t - glance.centre_s) / kGlanceDuration_s) * glance.offset_W;
  }
  // Look with the world's z up in the image; straight down, the horizontal direction of the
  // orbit serves as "up" instead.
  const Eigen::Vector3d forward = (target - p_WC).normalized();
  const Eigen::Vector3d up = forward.cross(Eigen::Vector3d::UnitZ()).norm() > 1e-3
                                 ? Eigen::Vector3d::UnitZ()
                                 : Eigen::Vector3d(-direction.x(), -direction.y(), 0.0);
  const geometry::RigidTransform X_WLook = sim::LookAt(p_WC, target, up);
  const double shake_rad = c.shake_rotation_deg * kDegToRad;
  const Eigen::Vector3d shake_rvec(
      shake_rad * path.shake_rotation[0](t), shake_rad * path.shake_rotation[1](t),
      shake_rad * path.shake_rotation[2](t) + c.roll_deg * kDegToRad * path.roll(t));
  const geometry::RigidTransform X_LookC =
      geometry::RigidTransform::FromRvecTvec(shake_rvec, Eigen::Vector3d::Zero());
  pose.X_WC = X_WLook * X_LookC;
  return pose;
}

std::vector<int> SimCaptureScene::VisibleMarkers(const geometry::RigidTransform& X_WC,
                                                 double turntable_angle_rad,
                                                 const cv::Mat& geom_id) const {
  const internal::SimCaptureSceneState& s = *state_;
  GRASPOSE_CHECK_ARG(geom_id.type() == CV_32SC1 && geom_id.cols == s.intrinsics.width_px &&
                         geom_id.rows == s.intrinsics.height_px,
                     "VisibleMarkers: geom_id must be CV_32SC1 of " << s.intrinsics.width_px << "x"
                                                                    << s.intrinsics.height_px);
  const camera::PinholeCamera camera(s.intrinsics);
  const geometry::RigidTransform X_CB = X_WC.inverse() * X_WB(turntable_angle_rad);
  std::vector<int> visible;
  if (!s.config.board) return visible;
  for (const auto& [id, corners] : s.marker_corners_B) {
    const Eigen::Vector3d centre = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
    bool all_seen = true;
    for (const Eigen::Vector3d& corner : corners) {
      const Eigen::Vector3d inward(centre.x() > corner.x() ? 1.0 : -1.0,
                                   centre.y() > corner.y() ? 1.0 : -1.0, 0.0);
      const Eigen::Vector3d p_C = X_CB * corner;
      const Eigen::Vector3d q_C = X_CB * (corner + s.marker_half_cell_m * inward);
      if (p_C.z() <= kNear_m || q_C.z() <= kNear_m) {
        all_seen = false;
        break;
      }
      const std::optional<Eigen::Vector2d> p = camera.Project(p_C);
      const std::optional<Eigen::Vector2d> q = camera.Project(q_C);
      if (!p || !q || !camera.Contains(*p) || !camera.Contains(*q)) {
        all_seen = false;
        break;
      }
      const int col = std::clamp(static_cast<int>(std::lround(q->x())), 0, geom_id.cols - 1);
      const int row = std::clamp(static_cast<int>(std::lround(q->y())), 0, geom_id.rows - 1);
      if (geom_id.at<int>(row, col) != s.board_plane_geom) {
        all_seen = false;
        break;
      }
    }
    if (all_seen) visible.push_back(id);
  }
  return visible;
}

SimFrame SimCaptureScene::Render(const SimFramePose& pose) {
  internal::SimCaptureSceneState& s = *state_;
  GRASPOSE_CHECK_ARG(std::isfinite(pose.turntable_angle_rad), "Render: turntable_angle_rad ("
                                                                  << pose.turntable_angle_rad
                                                                  << ") must be finite");
  s.world->SetBodyPose(kBoardBody, s.X_WP(pose.turntable_angle_rad));

  // The object alone: its whole silhouette. When the projection of its box leaves the image
  // (or reaches behind the camera), the silhouette may be truncated: render it over the wide
  // view then, so that bbox_obj includes what lies outside.
  const geometry::RigidTransform X_CO = pose.X_WC.inverse() * X_WO(pose.turntable_angle_rad);
  const camera::PinholeCamera camera(s.intrinsics);
  const Eigen::Matrix<double, 3, 8> corners_C = X_CO.TransformPoints(s.bounds_O.Corners());
  bool inside_image = true;
  for (int i = 0; i < 8 && inside_image; ++i) {
    const std::optional<Eigen::Vector2d> pixel = camera.Project(corners_C.col(i));
    inside_image = corners_C(2, i) > kNear_m && pixel && camera.Contains(*pixel);
  }
  const bool wide = !inside_image;
  sim::RenderOptions alone;
  alone.rgb = false;
  alone.depth = false;
  alone.segmentation = true;
  alone.geom_groups = {false, false, false, false, false, false};
  alone.geom_groups[kObjectGeomGroup] = true;
  const sim::CameraView silhouette_view{
      camera::PinholeCamera(wide ? s.wide_intrinsics : s.intrinsics), pose.X_WC, kNear_m, kFar_m};
  if (wide && !s.wide_renderer) {
    sim::RendererConfig wide_config;
    wide_config.multisamples = 0;
    s.wide_renderer.emplace(wide_config);
  }
  const sim::RenderResult silhouette =
      (wide ? *s.wide_renderer : *s.renderer).Render(*s.world, silhouette_view, alone);
  const cv::Point margin = wide ? s.margin_px : cv::Point(0, 0);

  sim::CameraView view{camera::PinholeCamera(s.intrinsics), pose.X_WC, kNear_m, kFar_m};
  sim::RenderOptions full;
  full.rgb = true;
  full.depth = false;
  full.segmentation = true;
  full.geom_groups = {true, true, true, true, false, false};
  full.geom_groups[kObjectGeomGroup] = s.config.draw_object;
  const sim::RenderResult image = s.renderer->Render(*s.world, view, full);

  SimFrame frame;
  frame.pose = pose;
  const cv::Mat silhouette_mask = silhouette.geom_id >= 0;
  frame.mask =
      silhouette_mask(cv::Rect(margin.x, margin.y, s.intrinsics.width_px, s.intrinsics.height_px))
          .clone();
  cv::Mat visible(image.geom_id.size(), CV_8UC1);
  for (int row = 0; row < visible.rows; ++row) {
    const int* ids = image.geom_id.ptr<int>(row);
    unsigned char* out = visible.ptr<unsigned char>(row);
    for (int col = 0; col < visible.cols; ++col) out[col] = s.IsObjectGeom(ids[col]) ? 255 : 0;
  }
  // Both passes rasterise the same triangles, so they agree up to rounding at edges; the
  // visible part is kept inside the silhouette by definition.
  cv::bitwise_and(visible, frame.mask, frame.mask_visib);

  io::BopGtInfo& info = frame.gt_info;
  info.bbox_obj = MaskBox(silhouette_mask, -margin);
  info.bbox_visib = MaskBox(frame.mask_visib, cv::Point(0, 0));
  info.px_count_all = cv::countNonZero(frame.mask);
  // A simulated camera measures depth on every pixel of the object.
  info.px_count_valid = info.px_count_all;
  info.px_count_visib = cv::countNonZero(frame.mask_visib);
  info.visib_fract =
      info.px_count_all > 0 ? static_cast<double>(info.px_count_visib) / info.px_count_all : 0.0;

  frame.X_CW = pose.X_WC.inverse();
  frame.X_CO = X_CO;
  frame.X_CB = frame.X_CO * s.X_BO.inverse();
  frame.visible_marker_ids = VisibleMarkers(pose.X_WC, pose.turntable_angle_rad, image.geom_id);

  frame.rgb = image.rgb;
  if (s.config.noise_stddev > 0.0) {
    core::Rng noise_rng = core::Rng(static_cast<uint64_t>(s.config.seed))
                              .Fork(kNoiseStream)
                              .Fork(static_cast<uint64_t>(pose.frame + 1));
    sim::AddImageNoise(frame.rgb, s.config.noise_stddev, noise_rng.engine()());
  }
  return frame;
}

}  // namespace graspose::rigid
