#include "graspose/rigid/board/board_pose.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/board/board.h"
#include "support/common/temp_dir.h"
#include "support/rigid/rigid_synthetic.h"

namespace graspose::rigid {
namespace {

using testing::AddNoise;
using ::testing::AllOf;
using testing::CameraLookingAtBoard;
using ::testing::HasSubstr;
using testing::MakeBoardTexture;
using testing::RenderBoard;
using testing::RenderBoardDistorted;
using testing::SyntheticBoardTexture;
using testing::SyntheticIntrinsics;
using testing::TutorialCharucoBoard;

constexpr double kRadToDeg = 180.0 / M_PI;

// Synthetic sweep (640x480, f = 600 px, boards 0.19-0.2 m wide at 0.4-0.85 m, tilts 0-60 deg,
// sensor noise 2 grey levels; default edge-line corner refinement). Bounds on the error of X_CO
// (the board centre, the label that matters), about 2-3x the worst case measured here (numbers
// printed as "[ sweep ]"; see the report): room for other OpenCV builds, still "tenths of a
// degree and a few mm", 10x inside the thesis' 5 cm / 5 deg metric.
// Joint PnP measured: max 0.13 deg / 0.6 mm, mean 0.021 deg / 0.07 mm.
constexpr double kJointMaxAngleDeg = 0.3;
constexpr double kJointMaxTranslationM = 0.0015;
constexpr double kJointMeanAngleDeg = 0.05;
constexpr double kJointMeanTranslationM = 0.0002;
// Marker average measured: max 0.43 deg / 2.1 mm, mean 0.063 deg / 0.18 mm. Small markers give
// noisy single-marker rotations, and each board pose hangs off its marker by a lever arm.
constexpr double kAverageMaxAngleDeg = 1.0;
constexpr double kAverageMaxTranslationM = 0.005;
constexpr double kAverageMeanAngleDeg = 0.15;
constexpr double kAverageMeanTranslationM = 0.0005;
// Reprojection RMS of a correct pose on the synthetic images (measured max 0.27 px): the corner
// error left after refinement.
constexpr double kSweepMaxRmsPx = 0.5;
// The brief's bar for real photos: reprojection RMS under 1 px.
constexpr double kRealMaxRmsPx = 1.0;
// Marker average on the ChArUco photos, measured 1.86-2.37 px: every 2 cm marker appears about
// 1.5% smaller than printed (white paper blooms into the black border by ~0.2 px), so every
// single-marker pose sits ~5 mm too far and the averaged board reprojects ~2 px inside the
// chessboard. Joint PnP is dominated by the chessboard (saddle) corners, which blooming does
// not move. 3 px keeps a margin and still catches a wrong frame or marker layout (> 10 px).
constexpr double kAverageRealMaxRmsPx = 3.0;
// The grid photo does not match its stated camera and board: no pose reprojects all 140
// corners within 2.2 px (a homography, which needs no intrinsics, fits them to 0.38 px with a
// 8.4 mm separation instead of 10 mm, and calibrating f on the image gives ~800 px instead of
// 628 px). Joint PnP keeps the corners within its 3 px threshold (measured 110 of 140 inliers
// after inlier regrowth, RMS 1.52 px; plain RANSAC kept 93 at 1.23 px but lost accuracy on
// consistent data); the marker average lands at 6.5 px. These bounds test what the data allows,
// also for gbocclusion.png, which shares the mismatched calibration (measured 1.14 px).
constexpr double kGridPhotoJointMaxRmsPx = 1.7;
constexpr double kGridPhotoMinInlierFraction = 0.5;
constexpr double kGridPhotoAverageMaxRmsPx = 10.0;
// OpenCV's tutorial test compares each coordinate with a 1 px tolerance; its gold values are
// OpenCV's unrefined corners, rounded.
constexpr double kGoldCornerTolerancePx = 1.0;
// Refinement moves a corner away from OpenCV's contour vertex (a whole pixel inside the blurred
// border) by up to 1.5 px on these photos (measured 1.03-1.71 px per coordinate).
constexpr double kRefinedVsGoldTolerancePx = 2.0;
// The two estimators on the same ChArUco photo differ by the marker average's bias above:
// measured under 2 deg and 1 cm; a wrong convention would differ by tens of degrees.
constexpr double kEstimatorAgreementDeg = 2.0;
constexpr double kEstimatorAgreementM = 0.01;

std::filesystem::path TutorialDir() { return testing::TestDataDir() / "aruco_tutorial"; }

camera::PinholeCamera SyntheticCamera() { return camera::PinholeCamera(SyntheticIntrinsics()); }

BoardConfig SweepGridBoard() {
  BoardConfig board;
  board.type = BoardType::kGrid;
  board.markers_x = 4;  // 0.19 x 0.14 m
  board.markers_y = 3;
  board.marker_length_m = 0.04;
  board.marker_separation_m = 0.01;
  board.dictionary = "DICT_6X6_250";
  return board;
}

BoardConfig SweepCharucoBoard() {
  BoardConfig board;
  board.type = BoardType::kCharuco;
  board.squares_x = 5;  // 0.2 x 0.16 m
  board.squares_y = 4;
  board.square_length_m = 0.04;
  board.marker_length_m = 0.03;
  board.dictionary = "DICT_6X6_250";
  // Not 0: checks that ChArUco corner interpolation follows shifted ids.
  board.first_marker_id = 5;
  return board;
}

// The tutorial's grid board with the custom dictionary its photos were printed from.
BoardConfig TutorialGridBoard() {
  BoardConfig board = testing::TutorialGridBoard();
  board.dictionary.clear();
  board.dictionary_file = TutorialDir() / "camera" / "tutorial_dict.yml";
  return board;
}

bool BoardInsideImage(const BoardConfig& board, const camera::PinholeCamera& camera,
                      const geometry::RigidTransform& X_CB, double margin_px) {
  const Eigen::Vector2d size = BoardSize(board);
  for (const Eigen::Vector3d& corner_B :
       {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(size.x(), 0, 0),
        Eigen::Vector3d(size.x(), size.y(), 0), Eigen::Vector3d(0, size.y(), 0)}) {
    const std::optional<Eigen::Vector2d> pixel = camera.Project(X_CB * corner_B);
    if (!pixel.has_value()) return false;
    if (pixel->x() < margin_px || pixel->y() < margin_px ||
        pixel->x() > camera.width_px() - 1 - margin_px ||
        pixel->y() > camera.height_px() - 1 - margin_px) {
      return false;
    }
  }
  return true;
}

struct PoseError {
  double angle_deg;
  double translation_m;
};

PoseError ErrorOf(const geometry::RigidTransform& estimate, const geometry::RigidTransform& truth) {
  return {geometry::GeodesicAngle(estimate.rotation(), truth.rotation()) * kRadToDeg,
          (estimate.translation() - truth.translation()).norm()};
}

// Error statistics of one estimator over a sweep.
struct SweepStats {
  int poses = 0;
  int failures = 0;
  double max_angle_deg = 0, sum_angle_deg = 0;
  double max_translation_m = 0, sum_translation_m = 0;
  double max_rms_px = 0;
  // Of X_CB: the board origin (a corner) moves by the rotation error times its lever arm.
  double max_origin_translation_m = 0;

  void Add(const PoseError& error, const PoseError& origin_error, double rms_px) {
    ++poses;
    max_origin_translation_m = std::max(max_origin_translation_m, origin_error.translation_m);
    max_angle_deg = std::max(max_angle_deg, error.angle_deg);
    sum_angle_deg += error.angle_deg;
    max_translation_m = std::max(max_translation_m, error.translation_m);
    sum_translation_m += error.translation_m;
    max_rms_px = std::max(max_rms_px, rms_px);
  }
  double mean_angle_deg() const { return poses ? sum_angle_deg / poses : 0; }
  double mean_translation_m() const { return poses ? sum_translation_m / poses : 0; }
  std::string Summary() const {
    char text[256];
    std::snprintf(text, sizeof(text),
                  "%d poses, %d failed: angle mean %.3f max %.3f deg, translation mean %.2f "
                  "max %.2f mm (board origin max %.2f mm), max RMS %.3f px",
                  poses, failures, mean_angle_deg(), max_angle_deg, 1e3 * mean_translation_m(),
                  1e3 * max_translation_m, 1e3 * max_origin_translation_m, max_rms_px);
    return text;
  }
};

struct SweepPose {
  geometry::RigidTransform X_CB;
  std::string name;
};

// Curated poses: every tilt 0..60 deg at three azimuths and three distances, plus seeded random
// poses (tilt, azimuth, roll, distance, aim point) that keep the board in the image.
std::vector<SweepPose> SweepPoses(const BoardConfig& board, const camera::PinholeCamera& camera) {
  const Eigen::Vector2d size = BoardSize(board);
  const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, 0);
  std::vector<SweepPose> poses;
  for (double distance : {0.4, 0.6, 0.85}) {
    for (double tilt : {0.0, 15.0, 30.0, 45.0, 60.0}) {
      for (double azimuth : {0.0, 90.0, 225.0}) {
        if (tilt == 0.0 && azimuth != 0.0) continue;
        poses.push_back({CameraLookingAtBoard(centre, distance, tilt, azimuth, 10.0),
                         "d=" + std::to_string(distance) + " tilt=" + std::to_string(tilt) +
                             " az=" + std::to_string(azimuth)});
      }
    }
  }
  core::Rng rng(7031);
  while (poses.size() < 60) {
    const Eigen::Vector3d target =
        centre + Eigen::Vector3d(rng.Uniform(-0.02, 0.02), rng.Uniform(-0.02, 0.02), 0.0);
    const geometry::RigidTransform X_CB =
        CameraLookingAtBoard(target, rng.Uniform(0.4, 0.85), rng.Uniform(0.0, 60.0),
                             rng.Uniform(0.0, 360.0), rng.Uniform(-180.0, 180.0));
    if (!BoardInsideImage(board, camera, X_CB, 5.0)) continue;
    poses.push_back({X_CB, "random " + std::to_string(poses.size())});
  }
  return poses;
}

// Adds seeded Gaussian noise (grey levels) to an 8-bit image: a clean render would flatter
// the corner refinements.
// Sensor noise of a decent webcam in good light (grey levels, 1 sigma).
constexpr double kSweepNoiseSigma = 2.0;

using SweepResult = std::map<std::pair<CornerRefinement, BoardPoseMethod>, SweepStats>;

// Renders every sweep pose once and runs both estimators on the detections of each corner
// refinement.
SweepResult RunSweep(const BoardConfig& board, const std::vector<CornerRefinement>& refinements) {
  const camera::PinholeCamera camera = SyntheticCamera();
  std::map<CornerRefinement, BoardPoseEstimator> estimators;
  for (CornerRefinement refinement : refinements) {
    BoardPoseOptions options;
    options.detection.corner_refinement = refinement;
    estimators.emplace(refinement, BoardPoseEstimator(camera, board, options));
  }
  const SyntheticBoardTexture texture = MakeBoardTexture(board);
  const geometry::RigidTransform X_BO = BoardToObject(board);
  SweepResult result;
  uint64_t seed = 1;
  for (const SweepPose& pose : SweepPoses(board, camera)) {
    EXPECT_TRUE(BoardInsideImage(board, camera, pose.X_CB, 2.0)) << pose.name;
    cv::Mat image = RenderBoard(texture, camera, pose.X_CB);
    AddNoise(kSweepNoiseSigma, seed++, &image);
    for (const auto& [refinement, estimator] : estimators) {
      const BoardDetection detection = estimator.Detect(image);
      for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
        SweepStats& stats = result[{refinement, method}];
        const std::optional<BoardPoseEstimate> estimate =
            estimator.EstimateFromDetection(detection, method);
        if (!estimate.has_value()) {
          ++stats.failures;
          continue;
        }
        stats.Add(ErrorOf(estimate->X_CO, pose.X_CB * X_BO), ErrorOf(estimate->X_CB, pose.X_CB),
                  estimate->reprojection_rms_px);
      }
    }
  }
  return result;
}

class SyntheticSweep : public ::testing::TestWithParam<BoardType> {};

TEST_P(SyntheticSweep, BothEstimatorsRecoverTheBoardPoseAndRefinementHelps) {
  const BoardConfig board = GetParam() == BoardType::kGrid ? SweepGridBoard() : SweepCharucoBoard();
  const std::vector<CornerRefinement> refinements = {
      CornerRefinement::kNone, CornerRefinement::kSubpixel, CornerRefinement::kEdgeLines};
  const SweepResult result = RunSweep(board, refinements);
  for (CornerRefinement refinement : refinements) {
    for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
      std::printf("[ sweep    ] %-7s %-14s %-10s %s\n", BoardTypeName(board.type).c_str(),
                  BoardPoseMethodName(method).c_str(), CornerRefinementName(refinement).c_str(),
                  result.at({refinement, method}).Summary().c_str());
    }
  }
  const CornerRefinement default_refinement = DetectionOptions().corner_refinement;
  for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
    const std::string name = BoardPoseMethodName(method);
    const SweepStats& stats = result.at({default_refinement, method});
    const bool joint = method == BoardPoseMethod::kJointPnP;
    EXPECT_EQ(stats.failures, 0) << name;
    EXPECT_LE(stats.max_angle_deg, joint ? kJointMaxAngleDeg : kAverageMaxAngleDeg) << name;
    EXPECT_LE(stats.max_translation_m, joint ? kJointMaxTranslationM : kAverageMaxTranslationM)
        << name;
    // X_CB itself (board origin): measured within 0.9 mm (joint) and 2.2 mm (average).
    EXPECT_LE(stats.max_origin_translation_m,
              joint ? kJointMaxTranslationM : kAverageMaxTranslationM)
        << name;
    EXPECT_LE(stats.mean_angle_deg(), joint ? kJointMeanAngleDeg : kAverageMeanAngleDeg) << name;
    EXPECT_LE(stats.mean_translation_m(), joint ? kJointMeanTranslationM : kAverageMeanTranslationM)
        << name;
    EXPECT_LE(stats.max_rms_px, kSweepMaxRmsPx) << name;
    // Each refinement step pays for itself: subpixel beats none, edge lines beat subpixel.
    const SweepStats& none = result.at({CornerRefinement::kNone, method});
    const SweepStats& subpixel = result.at({CornerRefinement::kSubpixel, method});
    const SweepStats& edges = result.at({CornerRefinement::kEdgeLines, method});
    EXPECT_LT(subpixel.mean_angle_deg(), none.mean_angle_deg()) << name;
    EXPECT_LT(subpixel.mean_translation_m(), none.mean_translation_m()) << name;
    EXPECT_LT(edges.mean_angle_deg(), subpixel.mean_angle_deg()) << name;
    EXPECT_LT(edges.mean_translation_m(), subpixel.mean_translation_m()) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Boards, SyntheticSweep,
                         ::testing::Values(BoardType::kGrid, BoardType::kCharuco),
                         [](const ::testing::TestParamInfo<BoardType>& info) {
                           return BoardTypeName(info.param);
                         });

TEST(DetectBoard, CornersLandOnTheirTrueProjections) {
  // Edge-line marker corners and ChArUco corners on synthetic views with sensor noise: measured
  // RMS 0.005-0.04 px (markers) and 0.04-0.13 px (ChArUco, worst at 0.85 m and 45 deg), max
  // 0.25 px. A convention slip (the half-pixel ChArUco shift of OpenCV 4.6, a texture off by
  // half a pixel) shows as an RMS of 0.5 px or more.
  constexpr double kMaxRmsPx = 0.25;
  constexpr double kMaxErrorPx = 0.45;
  const camera::PinholeCamera camera = SyntheticCamera();
  for (const BoardConfig& board : {SweepGridBoard(), SweepCharucoBoard()}) {
    SCOPED_TRACE(BoardTypeName(board.type));
    const SyntheticBoardTexture texture = MakeBoardTexture(board);
    const Eigen::Vector2d size = BoardSize(board);
    const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, 0);
    const auto marker_corners_B = BoardMarkerCorners(board);
    const std::vector<Eigen::Vector3d> chessboard_B = BoardCharucoCorners(board);
    for (const auto& [distance, tilt] :
         std::vector<std::pair<double, double>>{{0.4, 0.0}, {0.6, 30.0}, {0.85, 45.0}}) {
      SCOPED_TRACE("distance " + std::to_string(distance) + " tilt " + std::to_string(tilt));
      const geometry::RigidTransform X_CB = CameraLookingAtBoard(centre, distance, tilt, 70, 15);
      cv::Mat image = RenderBoard(texture, camera, X_CB);
      AddNoise(kSweepNoiseSigma, 3, &image);
      const BoardDetection detection = DetectBoard(image, board, DetectionOptions(), &camera);
      ASSERT_EQ(static_cast<int>(detection.markers.size()), board.MarkerCount());
      std::vector<double> marker_errors, charuco_errors;
      for (const MarkerDetection& marker : detection.markers) {
        for (int k = 0; k < 4; ++k) {
          marker_errors.push_back(
              (*camera.Project(X_CB * marker_corners_B.at(marker.id)[k]) - marker.corners_px[k])
                  .norm());
        }
      }
      for (const CharucoCornerDetection& corner : detection.charuco_corners) {
        charuco_errors.push_back(
            (*camera.Project(X_CB * chessboard_B[corner.id]) - corner.position_px).norm());
      }
      EXPECT_EQ(static_cast<int>(charuco_errors.size()), board.CharucoCornerCount());
      for (const std::vector<double>* errors : {&marker_errors, &charuco_errors}) {
        if (errors->empty()) continue;
        double sum_squares = 0.0;
        for (double e : *errors) sum_squares += e * e;
        const double rms = std::sqrt(sum_squares / errors->size());
        const double worst = *std::max_element(errors->begin(), errors->end());
        std::printf("[ corners  ] %-7s d=%.2f tilt=%2.0f %s: RMS %.3f max %.3f px\n",
                    BoardTypeName(board.type).c_str(), distance, tilt,
                    errors == &marker_errors ? "markers" : "ChArUco", rms, worst);
        EXPECT_LE(rms, kMaxRmsPx);
        EXPECT_LE(worst, kMaxErrorPx);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Real photos from OpenCV's aruco tutorials (see tests/data/README.md).

camera::PinholeCamera TutorialCamera(const std::string& file) {
  return camera::PinholeCamera(io::ReadCameraFile(TutorialDir() / "camera" / file, 640, 480));
}

cv::Mat TutorialImage(const std::string& name) {
  return io::ReadColorImage(TutorialDir() / "images" / name);
}

// A grid config covering a whole predefined dictionary, to detect loose markers.
BoardConfig WholeDictionary(const std::string& dictionary, int count) {
  BoardConfig board;
  board.type = BoardType::kGrid;
  board.markers_x = count;
  board.markers_y = 1;
  board.marker_length_m = 0.05;
  board.marker_separation_m = 0.01;
  board.dictionary = dictionary;
  return board;
}

TEST(DetectMarkers, MatchesOpenCvGoldCornersOnTutorialPhotos) {
  const nlohmann::json gold = io::ReadJsonFile(TutorialDir() / "gold_marker_corners.json", "gold");
  const std::map<std::string, BoardConfig> boards = {
      {"can_find_singlemarkersoriginal", WholeDictionary("DICT_6X6_250", 250)},
      {"can_find_gboriginal", TutorialGridBoard()},
      {"can_find_choriginal", TutorialCharucoBoard()},
      {"can_find_chocclusion", TutorialCharucoBoard()}};
  for (const auto& [case_name, board] : boards) {
    SCOPED_TRACE(case_name);
    ASSERT_TRUE(gold.contains(case_name));
    const nlohmann::json& expected = gold.at(case_name);
    const cv::Mat image =
        io::ReadColorImage(TutorialDir() / expected.at("local_copy").get<std::string>());
    for (CornerRefinement refinement :
         {CornerRefinement::kNone, CornerRefinement::kSubpixel, CornerRefinement::kEdgeLines}) {
      SCOPED_TRACE(CornerRefinementName(refinement));
      DetectionOptions options;
      options.corner_refinement = refinement;
      const std::vector<MarkerDetection> markers = DetectMarkers(image, board, options);
      std::map<int, const MarkerDetection*> by_id;
      for (const MarkerDetection& marker : markers) by_id[marker.id] = &marker;
      ASSERT_EQ(markers.size(), expected.at("markers").size());
      double worst = 0.0;
      for (const nlohmann::json& marker : expected.at("markers")) {
        const int id = marker.at("id").get<int>();
        ASSERT_EQ(by_id.count(id), 1u) << "marker " << id << " not detected";
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d corner(marker.at("corners")[k][0].get<double>(),
                                       marker.at("corners")[k][1].get<double>());
          const double error = (by_id[id]->corners_px[k] - corner).cwiseAbs().maxCoeff();
          worst = std::max(worst, error);
          EXPECT_LE(error, refinement == CornerRefinement::kNone ? kGoldCornerTolerancePx
                                                                 : kRefinedVsGoldTolerancePx)
              << "marker " << id << " corner " << k;
        }
      }
      std::printf("[ gold     ] %s %s: worst corner %.3f px\n", case_name.c_str(),
                  CornerRefinementName(refinement).c_str(), worst);
    }
  }
}

void PrintEstimate(const std::string& image, const BoardDetection& detection,
                   const BoardPoseEstimate& estimate) {
  std::printf(
      "[ real     ] %-24s %-14s markers %2d/%2zu corners %3d inliers %3d RMS %.3f px max "
      "%.3f px, object at %.3f m\n",
      image.c_str(), BoardPoseMethodName(estimate.estimator).c_str(), estimate.markers_used,
      detection.markers.size(), estimate.corners_used, estimate.inliers,
      estimate.reprojection_rms_px, estimate.reprojection_max_px,
      estimate.X_CO.translation().norm());
}

// Both estimators on one photo; returns their estimates (marker average first).
std::array<BoardPoseEstimate, 2> EstimateBoth(const BoardPoseEstimator& estimator,
                                              const std::string& image, BoardDetection* detection) {
  *detection = estimator.Detect(TutorialImage(image));
  std::array<BoardPoseEstimate, 2> estimates;
  int i = 0;
  for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
    const std::optional<BoardPoseEstimate> estimate =
        estimator.EstimateFromDetection(*detection, method);
    EXPECT_TRUE(estimate.has_value()) << image << " " << BoardPoseMethodName(method);
    if (!estimate.has_value()) continue;
    PrintEstimate(image, *detection, *estimate);
    EXPECT_EQ(estimate->estimator, method);
    // In front of the camera, and the object's z (out of the board) points back at it.
    EXPECT_GT(estimate->X_CB.translation().z(), 0.0);
    EXPECT_GT(estimate->X_CO.rotation().col(2).dot(-estimate->X_CO.translation()), 0.0);
    estimates[i++] = *estimate;
  }
  return estimates;
}

TEST(BoardPoseEstimator, CharucoPhotosReprojectWithinOnePixel) {
  const BoardPoseEstimator estimator(TutorialCamera("tutorial_camera_charuco.yml"),
                                     TutorialCharucoBoard());
  for (const char* image :
       {"img_00.jpg", "img_01.jpg", "img_02.jpg", "img_03.jpg", "chocclusion_original.jpg"}) {
    SCOPED_TRACE(image);
    BoardDetection detection;
    const auto [average, joint] = EstimateBoth(estimator, image, &detection);
    EXPECT_GT(detection.charuco_corners.size(), 10u);
    EXPECT_LT(joint.reprojection_rms_px, kRealMaxRmsPx);
    EXPECT_LT(average.reprojection_rms_px, kAverageRealMaxRmsPx);
    const PoseError difference = ErrorOf(average.X_CO, joint.X_CO);
    EXPECT_LE(difference.angle_deg, kEstimatorAgreementDeg);
    EXPECT_LE(difference.translation_m, kEstimatorAgreementM);
  }
}

TEST(BoardPoseEstimator, GridPhotoGivesAConsistentPoseDespiteItsMismatchedCalibration) {
  const BoardPoseEstimator estimator(TutorialCamera("tutorial_camera_params.yml"),
                                     TutorialGridBoard());
  BoardDetection detection;
  const auto [average, joint] = EstimateBoth(estimator, "gboriginal.png", &detection);
  EXPECT_EQ(detection.markers.size(), 35u);
  EXPECT_LT(joint.reprojection_rms_px, kGridPhotoJointMaxRmsPx);
  EXPECT_GE(joint.inliers, kGridPhotoMinInlierFraction * joint.corners_used);
  EXPECT_LT(average.reprojection_rms_px, kGridPhotoAverageMaxRmsPx);
}

// The chessboard corners of a ChArUco photo give a pose that does not depend on the marker
// corners; refined marker corners must agree with it better than OpenCV's raw ones.
TEST(DetectBoard, RefinedMarkerCornersAgreeWithTheChessboardOnRealPhotos) {
  const camera::PinholeCamera camera = TutorialCamera("tutorial_camera_charuco.yml");
  const BoardConfig board = TutorialCharucoBoard();
  const std::vector<Eigen::Vector3d> chessboard_B = BoardCharucoCorners(board);
  const auto marker_corners_B = BoardMarkerCorners(board);
  for (const char* image : {"img_00.jpg", "img_01.jpg", "img_02.jpg", "img_03.jpg"}) {
    SCOPED_TRACE(image);
    std::map<CornerRefinement, double> rms;
    for (CornerRefinement refinement :
         {CornerRefinement::kNone, CornerRefinement::kSubpixel, CornerRefinement::kEdgeLines}) {
      DetectionOptions options;
      options.corner_refinement = refinement;
      const BoardDetection detection = DetectBoard(TutorialImage(image), board, options, &camera);
      // Chessboard-only pose through OpenCV, with the camera's distortion.
      std::vector<cv::Point3d> object;
      std::vector<cv::Point2d> pixels;
      for (const CharucoCornerDetection& corner : detection.charuco_corners) {
        const Eigen::Vector3d& p = chessboard_B[corner.id];
        object.emplace_back(p.x(), p.y(), p.z());
        pixels.emplace_back(corner.position_px.x(), corner.position_px.y());
      }
      ASSERT_GE(object.size(), 10u);
      const camera::Intrinsics& in = camera.intrinsics();
      const cv::Mat K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
      const std::array<double, 8> d = in.distortion.ToArray();
      const cv::Mat dist(1, 8, CV_64F, const_cast<double*>(d.data()));
      cv::Mat rvec, tvec;
      ASSERT_TRUE(cv::solvePnP(object, pixels, K, dist, rvec, tvec));
      const geometry::RigidTransform X_CB = geometry::RigidTransform::FromRvecTvec(
          Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
          Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
      double sum_squares = 0.0;
      int count = 0;
      for (const MarkerDetection& marker : detection.markers) {
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector2d predicted =
              *camera.Project(X_CB * marker_corners_B.at(marker.id)[k]);
          sum_squares += (predicted - marker.corners_px[k]).squaredNorm();
          ++count;
        }
      }
      rms[refinement] = std::sqrt(sum_squares / count);
      std::printf("[ real     ] %s marker corners vs chessboard pose, %s: RMS %.3f px\n", image,
                  CornerRefinementName(refinement).c_str(), rms[refinement]);
    }
    EXPECT_LT(rms[CornerRefinement::kSubpixel], rms[CornerRefinement::kNone]);
    EXPECT_LT(rms[CornerRefinement::kEdgeLines], rms[CornerRefinement::kSubpixel]);
  }
}

TEST(BoardPoseEstimator, WrongDictionaryFindsNoMarkersAndNoPose) {
  // The grid board photo is printed with the custom tutorial dictionary, not DICT_6X6_250.
  BoardConfig board = TutorialGridBoard();
  board.dictionary_file.clear();
  board.dictionary = "DICT_6X6_250";
  const BoardPoseEstimator estimator(TutorialCamera("tutorial_camera_params.yml"), board);
  const cv::Mat image = TutorialImage("gboriginal.png");
  const BoardDetection detection = estimator.Detect(image);
  EXPECT_TRUE(detection.markers.empty());
  EXPECT_FALSE(estimator.Estimate(image).has_value());
  EXPECT_TRUE(DetectMarkers(image, board).empty());
}

TEST(BoardPoseEstimator, OccludedBoardsStillGiveAPoseWithFewerMarkers) {
  struct Occluded {
    std::string occluded, original, camera;
    BoardConfig board;
    // The marker average too: on gbocclusion.png (a screenshot with detections drawn over most
    // markers) only 3 markers remain, and under its mismatched calibration (see the grid photo
    // test) they disagree by more than max_marker_translation_deviation_ratio, so the marker
    // average rightly declines; the default estimator must still answer.
    bool marker_average_too;
    // Joint PnP's RMS bound: the brief's 1 px, or the grid photo's (its calibration mismatch).
    double joint_max_rms_px;
  };
  const std::vector<Occluded> cases = {
      {"chocclusion_original.jpg", "img_01.jpg", "tutorial_camera_charuco.yml",
       TutorialCharucoBoard(), true, kRealMaxRmsPx},
      {"gbocclusion.png", "gboriginal.png", "tutorial_camera_params.yml", TutorialGridBoard(),
       false, kGridPhotoJointMaxRmsPx}};
  for (const Occluded& occluded : cases) {
    SCOPED_TRACE(occluded.occluded);
    const BoardPoseEstimator estimator(TutorialCamera(occluded.camera), occluded.board);
    const BoardDetection full = estimator.Detect(TutorialImage(occluded.original));
    const BoardDetection partial = estimator.Detect(TutorialImage(occluded.occluded));
    EXPECT_LT(partial.markers.size(), full.markers.size());
    EXPECT_GE(partial.markers.size(), 2u);
    const std::optional<BoardPoseEstimate> joint =
        estimator.EstimateFromDetection(partial, BoardPoseMethod::kJointPnP);
    ASSERT_TRUE(joint.has_value());
    PrintEstimate(occluded.occluded, partial, *joint);
    EXPECT_LT(joint->markers_used, static_cast<int>(full.markers.size()));
    EXPECT_LT(joint->reprojection_rms_px, occluded.joint_max_rms_px);
    if (occluded.marker_average_too) {
      const std::optional<BoardPoseEstimate> average =
          estimator.EstimateFromDetection(partial, BoardPoseMethod::kMarkerAverage);
      ASSERT_TRUE(average.has_value());
      PrintEstimate(occluded.occluded, partial, *average);
      EXPECT_LT(average->markers_used, static_cast<int>(full.markers.size()));
      EXPECT_LT(average->reprojection_rms_px, kAverageRealMaxRmsPx);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Lens distortion, outliers, edge cases and bad input.

// A typical webcam lens: barrel distortion of about 2.5% at 0.3 (normalised radius), which
// moves a point 190 px from the centre by ~5 px.
camera::PinholeCamera DistortedCamera() {
  camera::Intrinsics intrinsics = SyntheticCamera().intrinsics();
  intrinsics.distortion.k1 = -0.28;
  intrinsics.distortion.k2 = 0.09;
  intrinsics.distortion.p1 = 0.001;
  intrinsics.distortion.p2 = -0.0008;
  return camera::PinholeCamera(intrinsics);
}

TEST(BoardPoseEstimator, HonoursLensDistortion) {
  // Modelling the lens keeps the sweep's accuracy (measured 0.01-0.08 deg, 0.02-0.42 mm);
  // ignoring it costs 0.3-1.6 deg and 4.3-5.3 mm. Requiring 3 mm and 3x the modelled error
  // leaves margin on both sides and still tells the two apart.
  constexpr double kWithoutDistortionMinErrorM = 0.003;
  constexpr double kWithoutDistortionMinErrorRatio = 3.0;
  const camera::PinholeCamera distorted = DistortedCamera();
  const camera::PinholeCamera ignorant = SyntheticCamera();
  for (const BoardConfig& board : {SweepGridBoard(), SweepCharucoBoard()}) {
    SCOPED_TRACE(BoardTypeName(board.type));
    const SyntheticBoardTexture texture = MakeBoardTexture(board);
    const Eigen::Vector2d size = BoardSize(board);
    const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, 0);
    // Off-centre views put the board where the distortion is strongest.
    const std::vector<geometry::RigidTransform> poses = {
        CameraLookingAtBoard(centre + Eigen::Vector3d(0.06, 0.04, 0), 0.45, 20, 30, 5),
        CameraLookingAtBoard(centre - Eigen::Vector3d(0.07, 0.03, 0), 0.5, 35, 200, -15)};
    for (const geometry::RigidTransform& X_CB : poses) {
      ASSERT_TRUE(BoardInsideImage(board, distorted, X_CB, 2.0));
      cv::Mat image = RenderBoardDistorted(texture, distorted, X_CB);
      AddNoise(kSweepNoiseSigma, 99, &image);
      const geometry::RigidTransform X_CO = X_CB * BoardToObject(board);
      for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
        BoardPoseOptions options;
        options.method = method;
        const std::optional<BoardPoseEstimate> good =
            EstimateBoardPose(image, distorted, board, options);
        ASSERT_TRUE(good.has_value()) << BoardPoseMethodName(method);
        const bool joint = method == BoardPoseMethod::kJointPnP;
        const PoseError error = ErrorOf(good->X_CO, X_CO);
        EXPECT_LE(error.angle_deg, joint ? kJointMaxAngleDeg : kAverageMaxAngleDeg)
            << BoardPoseMethodName(method);
        EXPECT_LE(error.translation_m, joint ? kJointMaxTranslationM : kAverageMaxTranslationM)
            << BoardPoseMethodName(method);
        const std::optional<BoardPoseEstimate> bad =
            EstimateBoardPose(image, ignorant, board, options);
        if (!bad.has_value()) continue;  // no pose at all is also a visible failure
        const PoseError bad_error = ErrorOf(bad->X_CO, X_CO);
        std::printf(
            "[ distort  ] %-7s %-14s with lens %.3f deg %.2f mm, without %.3f deg %.2f mm\n",
            BoardTypeName(board.type).c_str(), BoardPoseMethodName(method).c_str(), error.angle_deg,
            1e3 * error.translation_m, bad_error.angle_deg, 1e3 * bad_error.translation_m);
        EXPECT_GE(bad_error.translation_m, kWithoutDistortionMinErrorM)
            << BoardPoseMethodName(method);
        EXPECT_GE(bad_error.translation_m, kWithoutDistortionMinErrorRatio * error.translation_m)
            << BoardPoseMethodName(method);
      }
    }
  }
}

// A synthetic view of the sweep grid board (12 markers) and its true pose.
struct SyntheticView {
  BoardConfig board = SweepGridBoard();
  camera::PinholeCamera camera = SyntheticCamera();
  geometry::RigidTransform X_CB;
  cv::Mat image;
};

SyntheticView MakeView() {
  SyntheticView view;
  const Eigen::Vector2d size = BoardSize(view.board);
  view.X_CB = CameraLookingAtBoard(Eigen::Vector3d(size.x() / 2, size.y() / 2, 0), 0.5, 25, 60, 10);
  view.image = RenderBoard(MakeBoardTexture(view.board), view.camera, view.X_CB);
  AddNoise(kSweepNoiseSigma, 7, &view.image);
  return view;
}

TEST(BoardPoseEstimator, RejectsMarkersWithWrongCorners) {
  // Two of 12 markers corrupted; both estimators must stay within the sweep bounds.
  constexpr double kShiftPx = 40.0;  // 3.3 cm at 0.5 m: 6.7% of the distance
  const SyntheticView view = MakeView();
  const BoardPoseEstimator estimator(view.camera, view.board);
  BoardDetection detection = estimator.Detect(view.image);
  ASSERT_EQ(detection.markers.size(), 12u);
  // Marker 5 read in the wrong orientation (corners rolled by one: 90 deg off), marker 7
  // displaced (as if another marker had been given its id).
  std::rotate(detection.markers[5].corners_px.begin(), detection.markers[5].corners_px.begin() + 1,
              detection.markers[5].corners_px.end());
  for (Eigen::Vector2d& corner : detection.markers[7].corners_px) {
    corner += Eigen::Vector2d(kShiftPx, -kShiftPx);
  }
  const geometry::RigidTransform X_CO = view.X_CB * BoardToObject(view.board);
  const std::optional<BoardPoseEstimate> average =
      estimator.EstimateFromDetection(detection, BoardPoseMethod::kMarkerAverage);
  ASSERT_TRUE(average.has_value());
  EXPECT_EQ(average->markers_used, 10);
  EXPECT_THAT(average->marker_ids_used, ::testing::Not(::testing::Contains(5)));
  EXPECT_THAT(average->marker_ids_used, ::testing::Not(::testing::Contains(7)));
  EXPECT_LE(ErrorOf(average->X_CO, X_CO).angle_deg, kAverageMaxAngleDeg);
  EXPECT_LE(ErrorOf(average->X_CO, X_CO).translation_m, kAverageMaxTranslationM);
  const std::optional<BoardPoseEstimate> joint =
      estimator.EstimateFromDetection(detection, BoardPoseMethod::kJointPnP);
  ASSERT_TRUE(joint.has_value());
  EXPECT_EQ(joint->corners_used, 48);
  EXPECT_EQ(joint->inliers, 40);
  EXPECT_EQ(joint->markers_used, 10);
  EXPECT_LE(ErrorOf(joint->X_CO, X_CO).angle_deg, kJointMaxAngleDeg);
  EXPECT_LE(ErrorOf(joint->X_CO, X_CO).translation_m, kJointMaxTranslationM);
  // Without rejection the marker average is pulled off by the bad markers.
  BoardPoseOptions no_rejection;
  no_rejection.reject_outlier_markers = false;
  const std::optional<BoardPoseEstimate> pulled =
      BoardPoseEstimator(view.camera, view.board, no_rejection)
          .EstimateFromDetection(detection, BoardPoseMethod::kMarkerAverage);
  ASSERT_TRUE(pulled.has_value());
  EXPECT_EQ(pulled->markers_used, 12);
  EXPECT_GT(ErrorOf(pulled->X_CO, X_CO).angle_deg, kAverageMaxAngleDeg);
}

TEST(BoardPoseEstimator, TooFewMarkersGiveNoPose) {
  const SyntheticView view = MakeView();
  const BoardPoseEstimator estimator(view.camera, view.board);  // min_markers = 2
  const BoardDetection full = estimator.Detect(view.image);
  ASSERT_EQ(full.markers.size(), 12u);
  BoardDetection one = full;
  one.markers.resize(1);
  BoardPoseOptions single;
  single.min_markers = 1;
  const BoardPoseEstimator accepting(view.camera, view.board, single);
  for (BoardPoseMethod method : {BoardPoseMethod::kMarkerAverage, BoardPoseMethod::kJointPnP}) {
    EXPECT_FALSE(estimator.EstimateFromDetection(BoardDetection(), method).has_value());
    EXPECT_FALSE(estimator.EstimateFromDetection(one, method).has_value());
    const std::optional<BoardPoseEstimate> from_one = accepting.EstimateFromDetection(one, method);
    ASSERT_TRUE(from_one.has_value()) << BoardPoseMethodName(method);
    EXPECT_EQ(from_one->markers_used, 1);
  }
  // A blank image: nothing detected, no pose, no exception.
  const cv::Mat blank(480, 640, CV_8UC3, cv::Scalar(200, 200, 200));
  EXPECT_TRUE(estimator.Detect(blank).markers.empty());
  EXPECT_FALSE(estimator.Estimate(blank).has_value());
}

TEST(BoardPoseEstimator, EstimateMatchesItsParts) {
  const SyntheticView view = MakeView();
  const BoardPoseEstimator estimator(view.camera, view.board);
  const std::optional<BoardPoseEstimate> direct = estimator.Estimate(view.image);
  const std::optional<BoardPoseEstimate> parts =
      estimator.EstimateFromDetection(estimator.Detect(view.image));
  const std::optional<BoardPoseEstimate> one_shot =
      EstimateBoardPose(view.image, view.camera, view.board);
  ASSERT_TRUE(direct && parts && one_shot);
  EXPECT_EQ(direct->estimator, BoardPoseOptions().method);
  EXPECT_TRUE(direct->X_CB.IsNearlyEqualTo(parts->X_CB, 0.0, 0.0));
  EXPECT_TRUE(direct->X_CB.IsNearlyEqualTo(one_shot->X_CB, 0.0, 0.0));
  EXPECT_TRUE(direct->X_CO.IsNearlyEqualTo(direct->X_CB * BoardToObject(view.board), 1e-12, 1e-12));
  // The same picture as BGR and BGRA gives the same answer as grey.
  cv::Mat bgr, bgra;
  cv::cvtColor(view.image, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(view.image, bgra, cv::COLOR_GRAY2BGRA);
  for (const cv::Mat& colour : {bgr, bgra}) {
    const std::optional<BoardPoseEstimate> from_colour = estimator.Estimate(colour);
    ASSERT_TRUE(from_colour.has_value());
    EXPECT_TRUE(direct->X_CB.IsNearlyEqualTo(from_colour->X_CB, 0.0, 0.0));
  }
}

TEST(DetectBoard, ReportsDuplicateAndForeignIds) {
  // Two copies of a 2-marker board side by side: both ids appear twice.
  BoardConfig board = SweepGridBoard();
  board.markers_x = 2;
  board.markers_y = 1;
  const cv::Mat texture = BoardTexture(board, 2000.0, 0.02);
  cv::Mat twice;
  cv::hconcat(texture, texture, twice);
  const BoardDetection duplicated = DetectBoard(twice, board);
  EXPECT_TRUE(duplicated.markers.empty());
  EXPECT_THAT(duplicated.duplicate_ids, ::testing::ElementsAre(0, 1));
  // The same picture read as a board with ids 2, 3: ids 0 and 1 are not on it.
  BoardConfig shifted = board;
  shifted.first_marker_id = 2;
  const BoardDetection foreign = DetectBoard(texture, shifted);
  EXPECT_TRUE(foreign.markers.empty());
  EXPECT_EQ(foreign.foreign_markers, 2);
  const BoardDetection once = DetectBoard(texture, board);
  ASSERT_EQ(once.markers.size(), 2u);
  EXPECT_EQ(once.markers[0].id, 0);
  EXPECT_EQ(once.markers[1].id, 1);
}

TEST(BoardPoseEstimator, BadInputThrows) {
  const SyntheticView view = MakeView();
  const BoardPoseEstimator estimator(view.camera, view.board);
  EXPECT_THAT([&] { estimator.Detect(cv::Mat()); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("empty")));
  const cv::Mat float_image(480, 640, CV_32FC1, cv::Scalar(0.5));
  EXPECT_THAT([&] { estimator.Detect(float_image); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("8-bit")));
  const cv::Mat small(240, 320, CV_8UC1, cv::Scalar(128));
  EXPECT_THAT([&] { estimator.Detect(small); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("640x480"), HasSubstr("320x240"))));
  BoardDetection foreign;
  foreign.markers.push_back(MarkerDetection{99, {}});
  EXPECT_THAT([&] { estimator.EstimateFromDetection(foreign); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("99")));
  BoardPoseOptions options;
  options.min_markers = 0;
  EXPECT_THAT([&] { BoardPoseEstimator(view.camera, view.board, options); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("min_markers (0)")));
  BoardConfig board = view.board;
  board.marker_length_m = 0;
  EXPECT_THROW(BoardPoseEstimator(view.camera, board), std::invalid_argument);
}

TEST(BoardPoseOptions, JsonRoundTripAndErrors) {
  BoardPoseOptions options;
  options.method = BoardPoseMethod::kMarkerAverage;
  options.min_markers = 3;
  options.reject_outlier_markers = false;
  options.max_marker_angle_deviation_deg = 7.5;
  options.max_marker_translation_deviation_ratio = 0.2;
  options.reprojection_threshold_px = 1.5;
  options.ransac_iterations = 50;
  options.ransac_confidence = 0.9;
  options.refine_max_iterations = 12;
  options.detection.corner_refinement = CornerRefinement::kSubpixel;
  options.detection.subpixel_window_px = 3;
  options.detection.subpixel_max_iterations = 40;
  options.detection.subpixel_min_accuracy_px = 0.05;
  options.detection.edge_iterations = 3;
  options.detection.interpolate_charuco_corners = false;
  options.detection.charuco_min_adjacent_markers = 1;
  const BoardPoseOptions read = BoardPoseOptionsFromJson(ToJson(options), "test");
  EXPECT_EQ(ToJson(read), ToJson(options));
  EXPECT_EQ(read.method, BoardPoseMethod::kMarkerAverage);
  EXPECT_EQ(read.detection.corner_refinement, CornerRefinement::kSubpixel);
  EXPECT_EQ(read.detection.charuco_min_adjacent_markers, 1);
  // Absent fields keep their defaults.
  EXPECT_EQ(ToJson(BoardPoseOptionsFromJson(nlohmann::json::object(), "test")),
            ToJson(BoardPoseOptions()));

  nlohmann::json json = ToJson(options);
  json["detection"]["subpixel_windw_px"] = 3;
  EXPECT_THAT([&] { BoardPoseOptionsFromJson(json, "pose.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("pose.json"), HasSubstr("detection.subpixel_windw_px"))));
  json = ToJson(options);
  json["method"] = "average";
  EXPECT_THAT([&] { BoardPoseOptionsFromJson(json, "pose.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("\"method\""), HasSubstr("joint_pnp"))));
  json = ToJson(options);
  json["detection"]["corner_refinement"] = "contour";
  EXPECT_THAT([&] { BoardPoseOptionsFromJson(json, "pose.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("edge_lines")));
  json = ToJson(options);
  json["ransac_confidence"] = 1.0;
  EXPECT_THAT([&] { BoardPoseOptionsFromJson(json, "pose.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("pose.json"), HasSubstr("ransac_confidence (1)"))));
  json = ToJson(options);
  json["detection"]["edge_iterations"] = 0;
  EXPECT_THAT([&] { BoardPoseOptionsFromJson(json, "pose.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("detection"), HasSubstr("edge_iterations (0)"))));
}

TEST(DetectionOptions, InvalidValuesNameFieldAndValue) {
  DetectionOptions options;
  options.subpixel_window_px = 0;
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("subpixel_window_px (0)")));
  options = DetectionOptions();
  options.subpixel_min_accuracy_px = -1;
  EXPECT_THAT([&] { options.ValidateOrThrow(); }, ::testing::ThrowsMessage<std::invalid_argument>(
                                                      HasSubstr("subpixel_min_accuracy_px (-1)")));
  options = DetectionOptions();
  options.charuco_min_adjacent_markers = 3;
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  HasSubstr("charuco_min_adjacent_markers (3)")));
  EXPECT_EQ(ParseCornerRefinement(CornerRefinementName(CornerRefinement::kEdgeLines)),
            CornerRefinement::kEdgeLines);
  EXPECT_EQ(ParseBoardPoseMethod(BoardPoseMethodName(BoardPoseMethod::kJointPnP)),
            BoardPoseMethod::kJointPnP);
}

}  // namespace
}  // namespace graspose::rigid
