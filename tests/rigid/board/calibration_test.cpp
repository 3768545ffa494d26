#include "graspose/rigid/board/calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/io/image_io.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"
#include "support/rigid/rigid_synthetic.h"

namespace graspose::rigid {
namespace {

using graspose::testing::MessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::filesystem::path TutorialImage(int i) {
  return testing::TestDataDir() / "aruco_tutorial" / "images" /
         ("img_0" + std::to_string(i) + ".jpg");
}

// OpenCV's own pipeline, as its tutorial runs it: detectMarkers with default parameters,
// interpolateCornersCharuco, calibrateCameraCharuco with flags 0.
double OpenCvCharucoRms(const BoardConfig& board, const std::vector<cv::Mat>& images) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      board.squares_x, board.squares_y, static_cast<float>(board.square_length_m),
      static_cast<float>(board.marker_length_m), dictionary);
  std::vector<cv::Mat> all_corners, all_ids;
  for (const cv::Mat& image : images) {
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(image, dictionary, corners, ids);
    cv::Mat charuco_corners, charuco_ids;
    cv::aruco::interpolateCornersCharuco(corners, ids, image, charuco, charuco_corners,
                                         charuco_ids);
    if (charuco_ids.total() >= 4) {
      all_corners.push_back(charuco_corners);
      all_ids.push_back(charuco_ids);
    }
  }
  cv::Mat K, D;
  return cv::aruco::calibrateCameraCharuco(all_corners, all_ids, charuco, images[0].size(), K, D);
}

TEST(CameraCalibrator, MatchesOpenCvOnTheTutorialCharucoPhotos) {
  const BoardConfig board = testing::TutorialCharucoBoard();
  std::vector<cv::Mat> images;
  CalibrationConfig config;
  CameraCalibrator calibrator(board, config);
  for (int i = 0; i < 4; ++i) {
    images.push_back(io::ReadColorImage(TutorialImage(i)));
    calibrator.AddFrame(images.back(), TutorialImage(i).filename().string(), i);
  }
  const CalibrationResult result = calibrator.Solve();
  const double opencv_rms = OpenCvCharucoRms(board, images);
  std::cout << "RMS graspose " << result.rms_px << " px, OpenCV calibrateCameraCharuco "
            << opencv_rms << " px; fx " << result.intrinsics.fx << " fy " << result.intrinsics.fy
            << " cx " << result.intrinsics.cx << " cy " << result.intrinsics.cy << "\n";
  // The bar of the issue: within 10% of OpenCV's own RMS on the same images (or better).
  EXPECT_LT(result.rms_px, 1.10 * opencv_rms);
  EXPECT_EQ(result.counts.at("used"), 4);
  // The tutorial's own calibration from these 4 images (tutorial_camera_charuco.yml): fx 452.5,
  // fy 456.8, cx 317.7, cy 277.8. Four views of one board pin the focal length to a few
  // percent only.
  EXPECT_NEAR(result.intrinsics.fx, 452.5, 0.05 * 452.5);
  EXPECT_NEAR(result.intrinsics.fy, 456.8, 0.05 * 456.8);
  EXPECT_NEAR(result.intrinsics.cx, 317.7, 15.0);
  EXPECT_NEAR(result.intrinsics.cy, 277.8, 15.0);
  for (const CalibrationView& view : result.views) {
    EXPECT_EQ(view.status, "used") << view.name;
    EXPECT_GT(view.rms_px, 0.0);
    EXPECT_GE(view.max_px, view.rms_px);
  }
  const cv::Mat picture = DrawCalibrationCoverage(result, config);
  EXPECT_GT(picture.cols, 640);
  EXPECT_EQ(ToJson(result).at("views").size(), 4u);
}

// A synthetic ChArUco board seen by a known camera from many poses, some frames blurred and
// some repeated: the calibration recovers the camera, and each frame left out is counted.
TEST(CameraCalibrator, RecoversASyntheticCameraAndCountsEveryFrameLeftOut) {
  BoardConfig board;
  board.type = BoardType::kCharuco;
  board.squares_x = 7;
  board.squares_y = 5;
  board.square_length_m = 0.03;
  board.marker_length_m = 0.022;
  camera::Intrinsics truth;
  truth.width_px = 640;
  truth.height_px = 480;
  truth.fx = 600.0;
  truth.fy = 605.0;
  truth.cx = 322.0;
  truth.cy = 236.0;
  const camera::PinholeCamera camera(truth);
  CalibrationConfig config;
  config.max_views = 8;
  config.model = LensModel::kK1K2;
  CameraCalibrator calibrator(board, config);
  int index = 0;
  const Eigen::Vector2d size = BoardSize(board);
  const testing::SyntheticBoardTexture texture = testing::MakeBoardTexture(board);
  for (int view = 0; view < 12; ++view) {
    // Tilted views from around the board, aimed at different points of it, rolled.
    const Eigen::Vector3d target_B(size.x() * (0.3 + 0.4 * (view % 3) / 2.0),
                                   size.y() * (0.35 + 0.3 * (view % 2)), 0.0);
    const geometry::RigidTransform X_CB = testing::CameraLookingAtBoard(
        target_B, 0.38 + 0.04 * (view % 4), 15.0 + 25.0 * ((view * 7) % 5) / 4.0, 30.0 * view,
        -20.0 + 8.0 * (view % 6));
    const cv::Mat image = testing::RenderBoard(texture, camera, X_CB);
    calibrator.AddFrame(image, "view_" + std::to_string(view), index++);
    if (view == 3) {
      calibrator.AddFrame(image, "same_as_3", index++);
      cv::Mat blurred;
      cv::GaussianBlur(image, blurred, cv::Size(0, 0), 1.5);
      calibrator.AddFrame(blurred, "blurred_3", index++);
    }
  }
  calibrator.AddFrame(cv::Mat(480, 640, CV_8UC1, cv::Scalar::all(128)), "grey", index++);
  const CalibrationResult result = calibrator.Solve();
  std::cout << "synthetic: RMS " << result.rms_px << " px, fx " << result.intrinsics.fx << " fy "
            << result.intrinsics.fy << " cx " << result.intrinsics.cx << " cy "
            << result.intrinsics.cy << "\n";
  EXPECT_EQ(result.counts.at("no_board"), 1);
  EXPECT_EQ(result.counts.at("duplicate"), 1);
  EXPECT_EQ(result.counts.at("blurred"), 1);
  EXPECT_EQ(
      result.counts.at("used") + result.counts.at("not_selected") + result.counts.at("outlier"),
      12);
  EXPECT_EQ(result.counts.at("used") + result.counts.at("outlier"), 8);
  EXPECT_LT(result.rms_px, 0.3);
  EXPECT_NEAR(result.intrinsics.fx, truth.fx, 0.01 * truth.fx);
  EXPECT_NEAR(result.intrinsics.fy, truth.fy, 0.01 * truth.fy);
  EXPECT_NEAR(result.intrinsics.cx, truth.cx, 3.0);
  EXPECT_NEAR(result.intrinsics.cy, truth.cy, 3.0);
}

TEST(CameraCalibrator, BadInputIsOneLineNamingTheProblem) {
  const BoardConfig board = testing::TutorialCharucoBoard();
  CameraCalibrator calibrator(board, CalibrationConfig());
  const cv::Mat photo = io::ReadColorImage(TutorialImage(0));
  calibrator.AddFrame(photo, "img_00.jpg", 0);
  // Mixed sizes.
  cv::Mat smaller;
  cv::resize(photo, smaller, cv::Size(320, 240));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { calibrator.AddFrame(smaller, "small.jpg", 1); }),
      AllOf(HasSubstr("small.jpg is 320 x 240 px but img_00.jpg is 640 x 480 px"),
            HasSubstr("mixed image sizes")));
  // Too few views.
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { calibrator.Solve(); }),
              AllOf(HasSubstr("only 1 usable view (1 frame)"), HasSubstr("needs at least 3")));
  // No board at all (a board file that is not the printed one: another dictionary).
  BoardConfig other = board;
  other.dictionary = "DICT_4X4_50";
  CameraCalibrator wrong(other, CalibrationConfig());
  wrong.AddFrame(photo, "img_00.jpg", 0);
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { wrong.Solve(); }),
              HasSubstr("board not found in any of the 1 frames"));
  CalibrationConfig bad;
  bad.max_views = 1;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { CameraCalibrator(board, bad); }),
              HasSubstr("max_views (1)"));
}

}  // namespace
}  // namespace graspose::rigid
