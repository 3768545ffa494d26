// The simulated capture (sim_config.h, sim_scene.h, sim_capture.h): the config and its JSON,
// the scene and its camera path, the rendered board and object against their ground truth, and
// the session folder it writes.
#include "graspose/rigid/sim/sim_capture.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/ply.h"
#include "graspose/rigid/board/board_pose.h"
#include "graspose/rigid/eval/label_eval.h"
#include "graspose/sim/camera_view.h"
#include "support/common/temp_dir.h"
#include "support/rigid/sim_meshes.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::WedgeMesh;

using core::kPi;

// Poses are computed in double and written with round-trip exact decimals; composing the same
// transforms in another order differs by rounding only.
constexpr double kPoseAngleTolerance_rad = 1e-9;
constexpr double kPoseTranslationTolerance_m = 1e-9;
// A silhouette's pixel box against the box of its projected corners: the pixels whose centres
// fall inside the projected outline, so each edge lies within half a pixel of the projected
// extreme; one pixel allows for rasterisation rounding at the extreme vertex.
constexpr double kSilhouetteEdgeTolerancePx = 1.0;
// The L-shaped drill fills its box's projection only partly (its rounded body leaves the box
// corners empty), but its geoms touch every face of the box: its silhouette's box covers much
// of the projected box (measured IoU 0.59-0.84 on the 8 test frames).
constexpr double kMinSilhouetteBoxIoU = 0.5;
// Marker cells on a 640x480 top-down view at 0.45 m are ~6.4 px wide: a cell centre sampled
// bilinearly is far from any cell edge, so every cell must read as the texture says.
// Oblique path frames blur small cells (mipmapped texture, anti-aliasing, shadows, noise):
// cells at least kMinCellSizePx wide must agree at least kMinCellAgreement of the time
// (measured: all 11374 cells of the 8 test frames agree); a board turned by 90 degrees or
// mirrored agrees on ~70% (the black borders always agree, the bits at random).
constexpr double kMinCellSizePx = 3.0;
constexpr double kMinCellAgreement = 0.99;
// Detected marker corners against the ground truth projection. OpenCV's corners refined by
// fitting the border edges (board_pose.h) land within a few tenths of a pixel of the truth
// (measured: mean 0.1 px, max 0.3 px without shadows); a half-pixel convention error or a 1 mm
// texture offset (~1.2 px at 0.5 m) would exceed the mean bound. With shadows, a shadow edge
// across a marker biases its edge fit by up to ~2 px (measured), so the default-look frame is
// held to the median only.
constexpr double kMaxMeanCornerErrorPx = 0.25;
constexpr double kMaxCornerErrorPx = 0.6;
constexpr double kMaxMedianCornerErrorPx = 0.3;

BoardConfig DefaultBoard() { return BoardConfig{}; }

// No progress output from test sessions.
core::ProgressOptions Quiet() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

// A small, fast session: 8 frames of 320x240 (a coarser board texture still has 4 texels per
// image pixel at the closest distance, and builds 4x faster).
SimCaptureConfig SmallConfig() {
  SimCaptureConfig config;
  config.frames = 8;
  config.width_px = 320;
  config.height_px = 240;
  config.board_texture_px_per_m = 2500;
  config.seed = 7;
  return config;
}

// A clean view for pixel-level checks: no noise, no shadows over the cells.
SimCaptureConfig CleanConfig(int width_px, int height_px) {
  SimCaptureConfig config;
  config.frames = 4;
  config.width_px = width_px;
  config.height_px = height_px;
  config.noise_stddev = 0.0;
  config.shadows = false;
  config.seed = 3;
  return config;
}

// A camera straight above the board centre at `height_m` above its surface, looking down, with
// the board's -y (its top edge as printed) up in the image.
SimFramePose TopDownPose(const SimCaptureScene& scene, double height_m) {
  const geometry::RigidTransform X_WB = scene.X_WB(0.0);
  const Eigen::Vector2d size = BoardSize(scene.board());
  const Eigen::Vector3d centre_W = X_WB * Eigen::Vector3d(0.5 * size.x(), 0.5 * size.y(), 0.0);
  const Eigen::Vector3d up_W = X_WB.rotation() * Eigen::Vector3d(0.0, -1.0, 0.0);
  SimFramePose pose;
  pose.X_WC = sim::LookAt(centre_W + Eigen::Vector3d(0.0, 0.0, height_m), centre_W, up_W);
  return pose;
}

// Bilinear grey level of a BGR image at a sub-pixel position.
double GreyAt(const cv::Mat& bgr, const Eigen::Vector2d& pixel) {
  cv::Mat patch;
  cv::getRectSubPix(bgr, cv::Size(1, 1), cv::Point2f(pixel.x(), pixel.y()), patch);
  const cv::Vec3b value = patch.at<cv::Vec3b>(0, 0);
  return (value[0] + value[1] + value[2]) / 3.0;
}

struct CellCheck {
  int checked = 0;
  int agreed = 0;
};

// Compares the rendered image with the board texture at every marker cell centre that
// projects into the image, is at least `min_cell_px` wide and is not near the object. Each
// marker is classified with the midpoint of its own darkest and brightest cell as threshold,
// so that lighting across the board does not matter.
CellCheck CheckMarkerCells(const SimCaptureScene& scene, const cv::Mat& rgb,
                           const cv::Mat& object_mask, const geometry::RigidTransform& X_CB,
                           double min_cell_px) {
  const BoardConfig& board = scene.board();
  const SimCaptureConfig& config = scene.config();
  const cv::Mat texture = BoardTexture(board, config.board_texture_px_per_m, config.board_margin_m);
  const Eigen::Vector2d size = BoardSize(board);
  const double scale_x = texture.cols / (size.x() + 2.0 * config.board_margin_m);
  const double scale_y = texture.rows / (size.y() + 2.0 * config.board_margin_m);
  const int cells = LoadBoardDictionaryInfo(board).marker_bits + 2;
  const double cell_m = board.marker_length_m / cells;
  const camera::PinholeCamera camera(scene.intrinsics());
  cv::Mat near_object;
  cv::dilate(object_mask, near_object, cv::Mat(), cv::Point(-1, -1), 3);

  CellCheck check;
  for (const auto& [id, corners] : BoardMarkerCorners(board)) {
    std::vector<double> rendered;
    std::vector<bool> texture_dark;
    for (int j = 0; j < cells; ++j) {
      for (int i = 0; i < cells; ++i) {
        const Eigen::Vector3d centre_B =
            corners[0] + Eigen::Vector3d((i + 0.5) * cell_m, (j + 0.5) * cell_m, 0.0);
        const Eigen::Vector3d p_C = X_CB * centre_B;
        const Eigen::Vector3d q_C = X_CB * (centre_B + Eigen::Vector3d(cell_m, 0.0, 0.0));
        const Eigen::Vector3d r_C = X_CB * (centre_B + Eigen::Vector3d(0.0, cell_m, 0.0));
        if (p_C.z() <= 0.05 || q_C.z() <= 0.05 || r_C.z() <= 0.05) continue;
        const Eigen::Vector2d p = *camera.Project(p_C);
        const double cell_px =
            std::min((*camera.Project(q_C) - p).norm(), (*camera.Project(r_C) - p).norm());
        if (cell_px < min_cell_px || p.x() < 2 || p.y() < 2 || p.x() > rgb.cols - 3 ||
            p.y() > rgb.rows - 3) {
          continue;
        }
        if (near_object.at<unsigned char>(static_cast<int>(std::lround(p.y())),
                                          static_cast<int>(std::lround(p.x()))) != 0) {
          continue;
        }
        const int u =
            static_cast<int>(std::lround((centre_B.x() + config.board_margin_m) * scale_x - 0.5));
        const int v =
            static_cast<int>(std::lround((centre_B.y() + config.board_margin_m) * scale_y - 0.5));
        texture_dark.push_back(texture.at<unsigned char>(v, u) < 128);
        rendered.push_back(GreyAt(rgb, p));
      }
    }
    // A marker with all its usable cells of one colour gives no threshold.
    if (rendered.size() < 4 || std::count(texture_dark.begin(), texture_dark.end(), true) == 0 ||
        std::count(texture_dark.begin(), texture_dark.end(), false) == 0) {
      continue;
    }
    const auto [low, high] = std::minmax_element(rendered.begin(), rendered.end());
    const double threshold = 0.5 * (*low + *high);
    for (size_t k = 0; k < rendered.size(); ++k) {
      ++check.checked;
      if ((rendered[k] < threshold) == texture_dark[k]) ++check.agreed;
    }
  }
  return check;
}

geometry::Box2 ProjectedBox(const SimCaptureScene& scene, const geometry::RigidTransform& X_CO,
                            const geometry::Box3& box_O) {
  const camera::PinholeCamera camera(scene.intrinsics());
  const Eigen::Matrix2Xd pixels = camera.ProjectPoints(X_CO.TransformPoints(box_O.Corners()));
  // Pixel coordinates (centres at integers) to the continuous box convention of Box2.
  return geometry::Box2::Bound(pixels.colwise() + Eigen::Vector2d(0.5, 0.5));
}

geometry::Box2 ToBox2(const io::BopBoxPx& box) {
  return geometry::Box2{static_cast<double>(box.x), static_cast<double>(box.y),
                        static_cast<double>(box.x + box.width),
                        static_cast<double>(box.y + box.height)};
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(file), std::istreambuf_iterator<char>());
}

// ---------------------------------------------------------------------------------------------
// Config

TEST(SimCaptureConfig, JsonRoundTripKeepsEveryField) {
  SimCaptureConfig config;
  config.frames = 123;
  config.seed = 99;
  config.mode = SimCaptureMode::kTurntable;
  config.distance_range_m = {0.4, 0.6};
  config.shadows = false;
  config.frame_format = SimFrameFormat::kJpg;
  config.video_file = "session.mp4";
  config.noise_stddev = 2.5;
  const nlohmann::json json = ToJson(config);
  const SimCaptureConfig back = SimCaptureConfigFromJson(json, "config.json");
  EXPECT_EQ(ToJson(back), json);
  EXPECT_EQ(back.mode, SimCaptureMode::kTurntable);
  EXPECT_EQ(back.frame_format, SimFrameFormat::kJpg);
  EXPECT_EQ(back.distance_range_m[1], 0.6);
  // Absent fields keep their defaults.
  const SimCaptureConfig defaults = SimCaptureConfigFromJson(nlohmann::json::object(), "empty");
  EXPECT_EQ(ToJson(defaults), ToJson(SimCaptureConfig{}));
  EXPECT_EQ(defaults.frames, 600);
  EXPECT_EQ(ParseSimCaptureMode(SimCaptureModeName(SimCaptureMode::kHandheld)),
            SimCaptureMode::kHandheld);
  EXPECT_EQ(ParseSimFrameFormat("none"), SimFrameFormat::kNone);
}

TEST(SimCaptureConfig, RejectsUnknownKeysAndBadValuesNamingTheField) {
  auto message = [](const nlohmann::json& json) -> std::string {
    try {
      SimCaptureConfigFromJson(json, "cfg.json");
    } catch (const std::invalid_argument& error) {
      return error.what();
    }
    return "no exception";
  };
  EXPECT_THAT(message({{"frame", 10}}), HasSubstr("unknown field \"frame\""));
  EXPECT_THAT(message({{"fps", -3}}), HasSubstr("fps (-3)"));
  EXPECT_THAT(message({{"fps", -3}}), HasSubstr("cfg.json"));
  EXPECT_THAT(message({{"frames", 0}}), HasSubstr("frames (0)"));
  EXPECT_THAT(message({{"mode", "orbit"}}), HasSubstr("\"orbit\""));
  EXPECT_THAT(message({{"distance_range_m", {0.8, 0.4}}}), HasSubstr("distance_range_m"));
  EXPECT_THAT(message({{"elevation_range_deg", {0.0, 40.0}}}), HasSubstr("elevation_range_deg"));
  EXPECT_THAT(message({{"elevation_range_deg", {20.0, 90.0}}}), HasSubstr("elevation_range_deg"));
  EXPECT_THAT(message({{"shake_frequency_range_hz", {1.0, 20.0}}}),
              HasSubstr("shake_frequency_range_hz"));
  EXPECT_THAT(message({{"video_file", "out.gif"}}), HasSubstr("video_file"));
  EXPECT_THAT(message({{"frame_format", "none"}}), HasSubstr("no images"));
  EXPECT_THAT(message({{"frames", "ten"}}), HasSubstr("expected an integer"));
  EXPECT_THAT(message({{"frame_format", "none"}, {"video_file", "a.avi"}}),
              HasSubstr("no exception"));
}

// ---------------------------------------------------------------------------------------------
// Scene

TEST(SimCaptureScene, RejectsACameraDistanceInsideTheObject) {
  SimCaptureConfig config = SmallConfig();
  config.distance_range_m = {0.15, 0.5};
  try {
    SimCaptureScene(DefaultBoard(), BuiltinSimObject("drill"), config);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("distance_range_m[0] (0.15 m)"));
    EXPECT_THAT(error.what(), HasSubstr("\"drill\""));
  }
  config.distance_range_m = {0.35, 0.5};
  EXPECT_NO_THROW(SimCaptureScene(DefaultBoard(), BuiltinSimObject("pliers"), config));
  // 0.34 m + 2 x 15 mm margins at 20000 px/m = 7400 px: allowed; 9 rows (0.44 m): 9400 px.
  config.board_texture_px_per_m = 20000;
  BoardConfig big_board;
  big_board.markers_y = 9;
  try {
    SimCaptureScene(big_board, BuiltinSimObject("pliers"), config);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("board_texture_px_per_m (20000)"));
    EXPECT_THAT(error.what(), HasSubstr("8192"));
  }
}

TEST(SimCaptureScene, PathStaysAboveTheTableOutsideTheObjectAndSmooth) {
  const SimCaptureConfig config;  // The default 600-frame session (poses only: no rendering).
  const SimObject object = BuiltinSimObject("drill");
  const SimCaptureScene scene(DefaultBoard(), object, config);
  const double radius = 0.5 * object.config.BoxDiameter();
  const double shake_m = std::sqrt(3.0) * config.shake_position_mm * 1e-3;
  int looking_at_object = 0;
  double azimuth_travel = 0.0;
  Eigen::Vector3d previous = Eigen::Vector3d::Zero();
  double previous_azimuth = 0.0;
  double min_elevation = 90.0, max_elevation = 0.0, min_distance = 10.0, max_distance = 0.0;
  for (int f = 0; f < config.frames; ++f) {
    const SimFramePose pose = scene.FramePose(f);
    EXPECT_DOUBLE_EQ(pose.time_s, f / config.fps);
    EXPECT_EQ(pose.turntable_angle_rad, 0.0);
    const Eigen::Vector3d& p = pose.X_WC.translation();
    const Eigen::Vector3d centre = scene.ObjectCentreInWorld();
    const Eigen::Vector3d offset = p - centre;
    const double distance = offset.norm();
    const double elevation = std::asin(offset.z() / distance) * 180.0 / kPi;
    min_distance = std::min(min_distance, distance);
    max_distance = std::max(max_distance, distance);
    min_elevation = std::min(min_elevation, elevation);
    max_elevation = std::max(max_elevation, elevation);
    EXPECT_GE(p.z(), kSimTableTopZ_m + 0.02) << "frame " << f;
    EXPECT_GT(distance, radius + 0.05) << "frame " << f;
    EXPECT_GE(distance, config.distance_range_m[0] - shake_m) << "frame " << f;
    EXPECT_LE(distance, config.distance_range_m[1] + shake_m) << "frame " << f;
    const Eigen::Vector3d axis = pose.X_WC.rotation().col(2);
    if (std::acos(axis.dot(-offset.normalized())) < 20.0 * kPi / 180.0) ++looking_at_object;
    const double azimuth = std::atan2(offset.y(), offset.x());
    if (f > 0) {
      // Smooth: at 30 fps a hand moves the camera by centimetres per frame, not decimetres.
      EXPECT_LT((p - previous).norm(), 0.05) << "frame " << f;
      azimuth_travel += std::remainder(azimuth - previous_azimuth, 2.0 * kPi);
    }
    previous = p;
    previous_azimuth = azimuth;
  }
  // Two loops around the object, elevation and distance sweeping most of their ranges.
  EXPECT_NEAR(std::abs(azimuth_travel), 2.0 * kPi * config.loops * (599.0 / 600.0), 0.5);
  EXPECT_LT(min_elevation, 30.0);
  EXPECT_GT(max_elevation, 60.0);
  EXPECT_LT(min_distance, 0.45);
  EXPECT_GT(max_distance, 0.7);
  // Mostly looking at the object; the glances (5% of the time) look away.
  EXPECT_GT(looking_at_object, 0.85 * config.frames);
  EXPECT_LT(looking_at_object, config.frames);
  EXPECT_THROW(scene.FramePose(600), std::invalid_argument);
  EXPECT_THROW(scene.FramePose(-1), std::invalid_argument);
}

TEST(SimCaptureScene, TopDownViewShowsEveryMarkerCellAsTheTextureSays) {
  SimCaptureScene scene(DefaultBoard(), BuiltinSimObject("pliers"), CleanConfig(640, 480));
  const SimFrame frame = scene.Render(TopDownPose(scene, 0.45));
  EXPECT_TRUE(frame.X_CB.IsNearlyEqualTo(frame.X_CW * scene.X_WB(0.0), kPoseAngleTolerance_rad,
                                         kPoseTranslationTolerance_m));
  const CellCheck check = CheckMarkerCells(scene, frame.rgb, frame.mask, frame.X_CB, 0.0);
  // 35 markers of 8 x 8 cells, less those under or beside the pliers.
  EXPECT_GT(check.checked, 25 * 64);
  EXPECT_EQ(check.agreed, check.checked);
}

TEST(SimCaptureScene, StraightDownSeesAllMarkersLookingAwaySeesNone) {
  // A 5 mm cube standing in the gap between four markers, so that nothing hides a marker.
  ObjectConfig cube;
  cube.name = "cube";
  cube.dimensions_m = Eigen::Vector3d::Constant(0.005);
  BoardConfig board = DefaultBoard();
  // Board centre (0.12, 0.17) in B; the gap crossing at (0.145, 0.195); O's y is -B's y.
  board.object_offset_m = Eigen::Vector3d(0.025, -0.025, 0.0);
  SimCaptureScene scene(board, SimObjectFromConfig(cube), CleanConfig(640, 480));
  const SimFrame down = scene.Render(TopDownPose(scene, 0.5));
  EXPECT_EQ(down.visible_marker_ids.size(), static_cast<size_t>(board.MarkerCount()));
  EXPECT_GT(down.gt_info.px_count_visib, 0);

  // The same spot, looking level across the room: no marker.
  SimFramePose away = TopDownPose(scene, 0.5);
  const Eigen::Vector3d p = away.X_WC.translation();
  away.X_WC = sim::LookAt(p, p + Eigen::Vector3d(1.0, 0.0, 0.0));
  const SimFrame level = scene.Render(away);
  EXPECT_TRUE(level.visible_marker_ids.empty());
  EXPECT_EQ(level.gt_info.px_count_all, 0);
  EXPECT_EQ(level.gt_info.bbox_obj, io::BopBoxPx{});

  // Tilted so that the board fills only part of the image: some markers, not all.
  SimFramePose tilted = TopDownPose(scene, 0.5);
  tilted.X_WC =
      sim::LookAt(p, scene.X_WO() * Eigen::Vector3d(0.2, 0.0, 0.0), Eigen::Vector3d::UnitX());
  const SimFrame partial = scene.Render(tilted);
  EXPECT_GT(partial.visible_marker_ids.size(), 0u);
  EXPECT_LT(partial.visible_marker_ids.size(), static_cast<size_t>(board.MarkerCount()));
}

TEST(SimCaptureScene, WithoutTheBoardTheObjectStandsOnTheTableAmongClutter) {
  SimCaptureConfig config = CleanConfig(320, 240);
  config.board = false;
  config.clutter_objects = 10;
  SimCaptureScene scene(DefaultBoard(), BuiltinSimObject("drill"), config);
  // No board in the world: the object's bottom rests on the table top.
  EXPECT_EQ(scene.mjcf().find("board_plane"), std::string::npos);
  EXPECT_EQ(scene.mjcf().find("board_foam"), std::string::npos);
  EXPECT_NEAR(scene.X_WO().translation().z(), kSimTableTopZ_m, 1e-12);
  size_t clutter = 0;
  for (size_t at = scene.mjcf().find("clutter_"); at != std::string::npos;
       at = scene.mjcf().find("clutter_", at + 1)) {
    ++clutter;
  }
  EXPECT_GE(clutter, 5u);
  EXPECT_LE(clutter, 10u);
  // Seen from above the object is in view and no marker is reported.
  const SimFrame down = scene.Render(TopDownPose(scene, 0.6));
  EXPECT_TRUE(down.visible_marker_ids.empty());
  EXPECT_GT(down.gt_info.px_count_visib, 0);
  // The same seed draws the same clutter; the board's session draws none.
  EXPECT_EQ(SimCaptureScene(DefaultBoard(), BuiltinSimObject("drill"), config).mjcf(),
            scene.mjcf());
  EXPECT_EQ(SimCaptureScene(DefaultBoard(), BuiltinSimObject("drill"), CleanConfig(320, 240))
                .mjcf()
                .find("clutter_"),
            std::string::npos);
}

TEST(SimCaptureScene, AHiddenObjectLeavesAPictureOfTheWorkspace) {
  SimCaptureConfig config = CleanConfig(320, 240);
  config.board = false;
  config.clutter_objects = 6;
  SimCaptureScene scene(DefaultBoard(), BuiltinSimObject("drill"), config);
  config.draw_object = false;
  SimCaptureScene empty(DefaultBoard(), BuiltinSimObject("drill"), config);
  const SimFramePose pose = TopDownPose(scene, 0.6);
  const SimFrame with = scene.Render(pose);
  const SimFrame without = empty.Render(pose);
  ASSERT_GT(with.gt_info.px_count_visib, 100);
  // Nothing of the object is visible, though its silhouette (where it would be) is the same.
  EXPECT_EQ(without.gt_info.px_count_visib, 0);
  EXPECT_EQ(without.gt_info.px_count_all, with.gt_info.px_count_all);
  // The images differ where the object stood and agree elsewhere (the table, the clutter).
  cv::Mat difference;
  cv::absdiff(with.rgb, without.rgb, difference);
  cv::Mat changed;
  cv::cvtColor(difference, changed, cv::COLOR_BGR2GRAY);
  changed = changed > 30;
  const int inside = cv::countNonZero(changed & with.mask);
  const int outside = cv::countNonZero(changed & ~with.mask);
  EXPECT_GT(inside, with.gt_info.px_count_visib / 2);
  // Outside: a few anti-aliased edge pixels (CleanConfig casts no shadows).
  EXPECT_LT(outside, with.gt_info.px_count_visib / 20);
}

TEST(SimCaptureScene, TurntableTurnsTheObjectInTheCamera) {
  SimCaptureConfig config = SmallConfig();
  config.mode = SimCaptureMode::kTurntable;
  config.loops = 1.0;
  SimCaptureScene scene(DefaultBoard(), BuiltinSimObject("drill"), config);
  const SimFramePose first = scene.FramePose(0);
  const SimFramePose half = scene.FramePose(4);
  EXPECT_NEAR(half.turntable_angle_rad - first.turntable_angle_rad, kPi, 1e-12);
  // The object turns about the vertical through the board centre...
  const geometry::RigidTransform X_WO0 = scene.X_WO(first.turntable_angle_rad);
  const geometry::RigidTransform X_WO4 = scene.X_WO(half.turntable_angle_rad);
  EXPECT_NEAR(geometry::GeodesicAngle(X_WO0.rotation(), X_WO4.rotation()), kPi, 1e-9);
  EXPECT_NEAR((X_WO4.rotation().col(2) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((X_WO0.translation() - X_WO4.translation()).norm(), 0.0, 1e-12);
  // ...while the camera stays on one side (azimuth within the sweep), so X_CO turns too.
  const Eigen::Vector3d centre = scene.ObjectCentreInWorld(0.0);
  const Eigen::Vector3d a = first.X_WC.translation() - centre;
  const Eigen::Vector3d b = half.X_WC.translation() - centre;
  const double azimuth_change =
      std::abs(std::remainder(std::atan2(a.y(), a.x()) - std::atan2(b.y(), b.x()), 2.0 * kPi));
  EXPECT_LE(azimuth_change, config.turntable_azimuth_range_deg * kPi / 180.0 + 0.05);
  // Had the board stood still, the object would sit at X_WO0: in the camera it is turned by
  // exactly the turntable's half turn.
  const geometry::RigidTransform X_CO4 = half.X_WC.inverse() * X_WO4;
  const geometry::RigidTransform X_CO4_still = half.X_WC.inverse() * X_WO0;
  EXPECT_NEAR(geometry::GeodesicAngle(X_CO4.rotation(), X_CO4_still.rotation()), kPi, 1e-9);
  // The rendered ground truth follows the turntable.
  const SimFrame frame = scene.Render(half);
  EXPECT_TRUE(
      frame.X_CO.IsNearlyEqualTo(X_CO4, kPoseAngleTolerance_rad, kPoseTranslationTolerance_m));
  EXPECT_GT(frame.gt_info.px_count_visib, 0);
}

// Corner errors (px) of the detected markers against the ground truth projection, sorted.
// With `object_mask`, markers with a corner within 5 px of the object are left out: the edge
// fit of a marker border that touches the object's silhouette is pulled by it.
std::vector<double> CornerErrors(const std::vector<MarkerDetection>& detections,
                                 const SimCaptureScene& scene, const geometry::RigidTransform& X_CB,
                                 const cv::Mat& object_mask = cv::Mat()) {
  const camera::PinholeCamera camera(scene.intrinsics());
  const auto corners_B = BoardMarkerCorners(scene.board());
  cv::Mat near_object;
  if (!object_mask.empty()) {
    cv::dilate(object_mask, near_object, cv::Mat(), cv::Point(-1, -1), 5);
  }
  std::vector<double> errors;
  for (const MarkerDetection& detection : detections) {
    EXPECT_EQ(corners_B.count(detection.id), 1u) << detection.id;
    if (corners_B.count(detection.id) == 0) continue;
    bool beside_object = false;
    for (const Eigen::Vector2d& corner : detection.corners_px) {
      const int col =
          std::clamp(static_cast<int>(std::lround(corner.x())), 0, camera.width_px() - 1);
      const int row =
          std::clamp(static_cast<int>(std::lround(corner.y())), 0, camera.height_px() - 1);
      beside_object |= !near_object.empty() && near_object.at<unsigned char>(row, col) != 0;
    }
    if (beside_object) continue;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d truth = *camera.Project(X_CB * corners_B.at(detection.id)[k]);
      errors.push_back((detection.corners_px[k] - truth).norm());
    }
  }
  std::sort(errors.begin(), errors.end());
  return errors;
}

TEST(SimCaptureScene, ArucoDetectsTheBoardWhereTheGroundTruthProjectsIt) {
  SimCaptureConfig config;  // Default look: 640x480, sensor noise, shadows.
  config.frames = 30;
  SimCaptureScene scene(DefaultBoard(), BuiltinSimObject("drill"), config);
  // The first path frame (of every third) with at least 8 fully visible markers.
  std::optional<SimFrame> chosen;
  for (int f = 0; f < config.frames && !chosen; f += 3) {
    SimFrame frame = scene.Render(scene.FramePose(f));
    if (frame.visible_marker_ids.size() >= 8) chosen = std::move(frame);
  }
  ASSERT_TRUE(chosen.has_value());
  const std::vector<MarkerDetection> detections = DetectMarkers(chosen->rgb, scene.board());
  EXPECT_GE(detections.size(), 4u);
  // What OpenCV finds is what the ground truth calls fully visible (but for a marker or two
  // at an edge of the image or of the object).
  int detected_visible = 0;
  for (const MarkerDetection& detection : detections) {
    detected_visible += std::count(chosen->visible_marker_ids.begin(),
                                   chosen->visible_marker_ids.end(), detection.id);
  }
  EXPECT_GE(detected_visible, static_cast<int>(detections.size()) - 2);
  const std::vector<double> errors = CornerErrors(detections, scene, chosen->X_CB);
  ASSERT_FALSE(errors.empty());
  EXPECT_LT(errors[errors.size() / 2], kMaxMedianCornerErrorPx);

  // The same view without shadows and noise: every corner lands on the ground truth.
  SimCaptureConfig clean = config;
  clean.shadows = false;
  clean.noise_stddev = 0.0;
  SimCaptureScene clean_scene(DefaultBoard(), BuiltinSimObject("drill"), clean);
  const SimFrame clean_frame = clean_scene.Render(chosen->pose);
  const std::vector<double> clean_errors =
      CornerErrors(DetectMarkers(clean_frame.rgb, scene.board()), clean_scene, clean_frame.X_CB,
                   clean_frame.mask);
  ASSERT_GE(clean_errors.size(), 16u);
  double mean = 0.0;
  for (double error : clean_errors) mean += error / clean_errors.size();
  EXPECT_LT(mean, kMaxMeanCornerErrorPx);
  EXPECT_LT(clean_errors.back(), kMaxCornerErrorPx);
}

TEST(SimCaptureScene, MeshObjectSilhouetteMatchesItsProjectedVertices) {
  testing::TempDir dir;
  const io::Mesh mesh = WedgeMesh(0.05, 0.08, 0.04);
  io::WritePlyMesh(dir / "wedge.ply", mesh, 1e-3);
  ObjectConfig config;
  config.name = "wedge";
  config.obj_id = 9;
  config.dimensions_m = Eigen::Vector3d(0.05, 0.08, 0.04);
  config.mesh = dir / "wedge.ply";
  config.mesh_scale_to_m = 1e-3;
  SimCaptureScene scene(DefaultBoard(), SimObjectFromConfig(config), CleanConfig(320, 240));
  const camera::PinholeCamera camera(scene.intrinsics());
  for (int f = 0; f < scene.config().frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const SimFrame frame = scene.Render(scene.FramePose(f));
    const Eigen::Matrix2Xd pixels =
        camera.ProjectPoints(frame.X_CO.TransformPoints(scene.object().mesh->vertices));
    const geometry::Box2 expected =
        geometry::Box2::Bound(pixels.colwise() + Eigen::Vector2d(0.5, 0.5));
    const geometry::Box2 actual = ToBox2(frame.gt_info.bbox_obj);
    EXPECT_NEAR(actual.x_min, expected.x_min, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.x_max, expected.x_max, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.y_min, expected.y_min, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.y_max, expected.y_max, kSilhouetteEdgeTolerancePx);
  }
}

// ---------------------------------------------------------------------------------------------
// Whole sessions

TEST(SimCapture, WritesExactGroundTruthForEveryFrame) {
  testing::TempDir dir;
  // Full resolution, so that the marker cells are large enough to check on most frames.
  SimCaptureConfig config = SmallConfig();
  config.width_px = 640;
  config.height_px = 480;
  config.board_texture_px_per_m = SimCaptureConfig{}.board_texture_px_per_m;
  const BoardConfig board = DefaultBoard();
  const SimCaptureSummary summary =
      RunSimCapture(board, BuiltinObject("drill"), config, dir.path(), Quiet());
  EXPECT_EQ(summary.frames, config.frames);
  EXPECT_FALSE(summary.interrupted);
  EXPECT_EQ(summary.mujoco_warnings, 0);

  // The files a user needs to run `capture` on the session.
  const camera::Intrinsics intrinsics = io::ReadCameraFile(dir / "camera.yml");
  EXPECT_TRUE(intrinsics.distortion.IsZero());
  EXPECT_EQ(intrinsics.width_px, 640);
  EXPECT_DOUBLE_EQ(intrinsics.fx, summary.intrinsics.fx);
  EXPECT_EQ(ToJson(ReadBoardFile(dir / "board.json")), ToJson(board));
  EXPECT_EQ(ReadObjectFile(dir / "object.json").obj_id, 1);
  EXPECT_EQ(
      ToJson(SimCaptureConfigFromJson(io::ReadJsonFile(dir / "sim_capture_config.json"), "config")),
      ToJson(config));
  const auto models = io::ReadBopModelsInfo(dir / "ground_truth" / "models" / "models_info.json");
  ASSERT_EQ(models.count(1), 1u);
  EXPECT_NEAR(models.at(1).size_m.z(), 0.20, 1e-9);

  // The same scene again, to compare every frame with what was written.
  SimCaptureScene scene(board, BuiltinSimObject("drill"), config);
  const io::BopScene gt = io::ReadBopScene(summary.ground_truth_scene_dir);
  ASSERT_EQ(gt.size(), static_cast<size_t>(config.frames));
  const nlohmann::json visible =
      io::ReadJsonFile(summary.ground_truth_scene_dir / kVisibleMarkersFile);
  ASSERT_EQ(visible.size(), static_cast<size_t>(config.frames));
  const geometry::Box3 box = BuiltinObject("drill").Box();
  int frames_with_markers = 0;
  int cells_checked = 0;
  for (int f = 0; f < config.frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const io::BopImageEntry& entry = gt.image(f);
    ASSERT_EQ(entry.gt.size(), 1u);
    EXPECT_EQ(entry.gt[0].obj_id, 1);
    EXPECT_EQ(io::BopCamKFromIntrinsics(entry.camera.ToIntrinsics(640, 480)),
              io::BopCamKFromIntrinsics(summary.intrinsics));
    const SimFramePose pose = scene.FramePose(f);
    const geometry::RigidTransform X_CO = pose.X_WC.inverse() * scene.X_WO();
    EXPECT_TRUE(entry.gt[0].X_CO.IsNearlyEqualTo(X_CO, kPoseAngleTolerance_rad,
                                                 kPoseTranslationTolerance_m));
    ASSERT_TRUE(entry.camera.X_CW.has_value());
    EXPECT_TRUE((*entry.camera.X_CW * scene.X_WO())
                    .IsNearlyEqualTo(entry.gt[0].X_CO, kPoseAngleTolerance_rad,
                                     kPoseTranslationTolerance_m));

    // Masks: the silhouette lies inside the projected box and covers most of it; the visible
    // part lies inside the silhouette; the info agrees with the mask files.
    const cv::Mat mask = io::ReadMask(*gt.FindMask(f, 0));
    const cv::Mat mask_visib = io::ReadMask(*gt.FindMaskVisib(f, 0));
    const io::BopGtInfo& info = (*entry.gt_info)[0];
    EXPECT_EQ(info.px_count_all, cv::countNonZero(mask));
    EXPECT_EQ(info.px_count_visib, cv::countNonZero(mask_visib));
    EXPECT_EQ(cv::countNonZero(mask_visib & ~mask), 0);
    const cv::Rect visib_box = cv::boundingRect(mask_visib);
    EXPECT_EQ(info.bbox_visib,
              (io::BopBoxPx{visib_box.x, visib_box.y, visib_box.width, visib_box.height}));
    EXPECT_GT(info.px_count_visib, 0);
    const geometry::Box2 projected = ProjectedBox(scene, entry.gt[0].X_CO, box);
    const geometry::Box2 silhouette = ToBox2(info.bbox_obj);
    EXPECT_GE(silhouette.x_min, projected.x_min - kSilhouetteEdgeTolerancePx);
    EXPECT_GE(silhouette.y_min, projected.y_min - kSilhouetteEdgeTolerancePx);
    EXPECT_LE(silhouette.x_max, projected.x_max + kSilhouetteEdgeTolerancePx);
    EXPECT_LE(silhouette.y_max, projected.y_max + kSilhouetteEdgeTolerancePx);
    EXPECT_GT(silhouette.IoU(projected), kMinSilhouetteBoxIoU);

    // The frame shows the board as the texture says, where the ground truth puts it.
    const cv::Mat rgb = io::ReadColorImage(summary.frames_dir / (io::BopIdString(f) + ".png"));
    const geometry::RigidTransform X_CB = entry.gt[0].X_CO * BoardToObject(board).inverse();
    const CellCheck cells = CheckMarkerCells(scene, rgb, mask, X_CB, kMinCellSizePx);
    if (cells.checked > 0) {
      EXPECT_GE(cells.agreed, kMinCellAgreement * cells.checked) << cells.checked << " cells";
    }
    cells_checked += cells.checked;
    const int markers = visible.at(std::to_string(f)).get<int>();
    EXPECT_GE(markers, 0);
    EXPECT_LE(markers, board.MarkerCount());
    if (markers >= 4) ++frames_with_markers;
  }
  EXPECT_GE(frames_with_markers, config.frames / 2);
  EXPECT_GT(cells_checked, 5000);
  EXPECT_EQ(summary.frames_with_4_markers, frames_with_markers);
}

TEST(SimCapture, BoxObjectMaskMatchesItsProjectedBox) {
  testing::TempDir dir;
  ObjectConfig object;
  object.name = "crate";
  object.obj_id = 12;
  object.dimensions_m = Eigen::Vector3d(0.07, 0.12, 0.09);
  const SimCaptureConfig config = SmallConfig();
  const SimCaptureSummary summary =
      RunSimCapture(DefaultBoard(), object, config, dir.path(), Quiet());
  const SimCaptureScene scene(DefaultBoard(), SimObjectFromConfig(object), config);
  const io::BopScene gt = io::ReadBopScene(summary.ground_truth_scene_dir);
  for (int f = 0; f < config.frames; ++f) {
    SCOPED_TRACE("frame " + std::to_string(f));
    const io::BopImageEntry& entry = gt.image(f);
    EXPECT_EQ(entry.gt[0].obj_id, 12);
    // A box's silhouette is the hull of its projected corners: the boxes agree at every edge.
    const geometry::Box2 expected = ProjectedBox(scene, entry.gt[0].X_CO, object.Box());
    const geometry::Box2 actual = ToBox2((*entry.gt_info)[0].bbox_obj);
    EXPECT_NEAR(actual.x_min, expected.x_min, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.x_max, expected.x_max, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.y_min, expected.y_min, kSilhouetteEdgeTolerancePx);
    EXPECT_NEAR(actual.y_max, expected.y_max, kSilhouetteEdgeTolerancePx);
  }
}

TEST(SimCaptureScene, TruncatedObjectKeepsItsWholeBox) {
  ObjectConfig object;
  object.name = "crate";
  object.dimensions_m = Eigen::Vector3d(0.07, 0.12, 0.09);
  SimCaptureScene scene(DefaultBoard(), SimObjectFromConfig(object), SmallConfig());
  // The camera looks 0.3 m to the right of the object: the object sits across the left edge.
  const Eigen::Vector3d centre = scene.ObjectCentreInWorld();
  SimFramePose pose;
  pose.X_WC = sim::LookAt(centre + Eigen::Vector3d(0.0, -0.45, 0.2),
                          centre + Eigen::Vector3d(0.3, 0.0, 0.0));
  const SimFrame frame = scene.Render(pose);
  const geometry::Box2 expected = ProjectedBox(scene, frame.X_CO, object.Box());
  ASSERT_LT(expected.x_min, -10.0);  // The set-up truncates the object.
  ASSERT_GT(expected.x_max, 10.0);
  const geometry::Box2 whole = ToBox2(frame.gt_info.bbox_obj);
  EXPECT_NEAR(whole.x_min, expected.x_min, kSilhouetteEdgeTolerancePx);
  EXPECT_NEAR(whole.x_max, expected.x_max, kSilhouetteEdgeTolerancePx);
  EXPECT_NEAR(whole.y_min, expected.y_min, kSilhouetteEdgeTolerancePx);
  EXPECT_NEAR(whole.y_max, expected.y_max, kSilhouetteEdgeTolerancePx);
  // The masks and pixel counts stay inside the image.
  EXPECT_EQ(frame.gt_info.bbox_visib.x, 0);
  EXPECT_EQ(frame.gt_info.px_count_all, cv::countNonZero(frame.mask));
  EXPECT_EQ(frame.mask.cols, 320);
  EXPECT_GT(frame.gt_info.px_count_visib, 0);
  EXPECT_EQ(frame.gt_info.px_count_valid, frame.gt_info.px_count_all);
}

TEST(SimCapture, SameSeedSameFilesOtherSeedOtherPoses) {
  testing::TempDir dir;
  SimCaptureConfig config = SmallConfig();
  config.frames = 2;
  const core::ProgressOptions quiet = Quiet();
  RunSimCapture(DefaultBoard(), BuiltinObject("tool"), config, dir / "a", quiet);
  RunSimCapture(DefaultBoard(), BuiltinObject("tool"), config, dir / "b", quiet);
  config.seed = 8;
  RunSimCapture(DefaultBoard(), BuiltinObject("tool"), config, dir / "c", quiet);
  for (const std::string file :
       {"ground_truth/000000/scene_gt.json", "ground_truth/000000/scene_gt_info.json",
        "ground_truth/000000/scene_camera.json", "ground_truth/000000/visible_markers.json",
        "ground_truth/000000/mask/000001_000000.png", "frames/000000.png", "frames/000001.png",
        "session.json"}) {
    const std::string a = ReadBytes(dir / "a" / file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, ReadBytes(dir / "b" / file)) << file;
  }
  EXPECT_NE(ReadBytes(dir / "a" / "ground_truth/000000/scene_gt.json"),
            ReadBytes(dir / "c" / "ground_truth/000000/scene_gt.json"));
  EXPECT_NE(ReadBytes(dir / "a" / "session.json"), ReadBytes(dir / "c" / "session.json"));
}

TEST(SimCapture, RefusesAnExistingSceneAndInvalidInput) {
  testing::TempDir dir;
  SimCaptureConfig config = SmallConfig();
  config.frames = 1;
  config.frame_format = SimFrameFormat::kJpg;
  const core::ProgressOptions quiet = Quiet();
  RunSimCapture(DefaultBoard(), BuiltinObject("pliers"), config, dir.path(), quiet);
  EXPECT_TRUE(fs::exists(dir / "frames" / "000000.jpg"));
  try {
    RunSimCapture(DefaultBoard(), BuiltinObject("pliers"), config, dir.path(), quiet);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("already holds a ground-truth scene"));
  }
  config.fps = 0.0;
  try {
    RunSimCapture(DefaultBoard(), BuiltinObject("pliers"), config, dir / "other", quiet);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("fps (0)"));
  }
  EXPECT_FALSE(fs::exists(dir / "other"));
}

}  // namespace
}  // namespace graspose::rigid
