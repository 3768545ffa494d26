// Camera calibration from views of a marker board (`graspose calibrate`): the intrinsics and
// lens distortion that `capture`, `predict` and `eval` read, from photos, a video or a live
// camera of the same board files `capture` uses.
//
// What a view gives: the board's points with their image positions. ChArUco boards give their
// chessboard corners (X-shaped, refined by cornerSubPix: the most accurate points, and the ones
// OpenCV's calibrateCameraCharuco uses); grid boards give the four corners of every marker
// (refined by DetectionOptions::corner_refinement). Points are in board frame B (m, z = 0) and
// in pixels with camera/pinhole_camera.h's convention (centre of the top-left pixel at 0, 0).
//
// The steps, each frame counted under one reason when it is left out:
//  1. detect the board (no board: "no_board"; fewer than min_points_per_view points:
//     "few_points");
//  2. sharpness: the variance of the Laplacian inside the detected points' hull; a frame below
//     blur_fraction x the median of the detected frames is left out ("blurred") — relative, so
//     that it works for any camera and scene;
//  3. duplicates: a frame whose shared points lie within duplicate_px (mean) of those of a kept
//     view, in the same order, is the same view ("duplicate");
//  4. view selection: at most max_views views, picked greedily for coverage of a grid of
//     coverage_cells_x x coverage_cells_y image cells (each new view's worth is the sum over the
//     cells its points fall in of 1 / (1 + the points already there)), so a video's hundreds of
//     similar frames become a few dozen spread views ("not_selected");
//  5. cv::calibrateCamera on the selected views (flags from `model`); a view whose RMS
//     reprojection error exceeds outlier_factor x the median of the views' (and 1 px) is left
//     out ("outlier") and the camera is solved again once.
//
// Measured (tests/rigid/board/calibration_test.cpp): on the 4 OpenCV tutorial ChArUco photos
// (640 x 480) the RMS is within 10% of OpenCV's own calibrateCameraCharuco on the same images.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/board/board_pose.h"

namespace graspose::rigid {

/// Which lens model the calibration solves for.
enum class LensModel {
  kStandard,  ///< k1 k2 p1 p2 k3, OpenCV's default ("standard").
  kRadial,    ///< k1 k2 k3, no tangential terms ("radial").
  kK1K2,      ///< k1 k2 only: fewest parameters, for few or central views ("k1k2").
  kRational,  ///< k1 k2 p1 p2 k3 k4 k5 k6, for wide-angle lenses ("rational").
};

/// "standard", "radial", "k1k2" or "rational".
std::string LensModelName(LensModel model);
/// Parses a LensModelName(); throws std::invalid_argument naming the text and the choices.
LensModel ParseLensModel(const std::string& text);

/// How `calibrate` picks views and solves. Every field has a working default.
struct CalibrationConfig {
  /// Marker detection (corner refinement, ChArUco interpolation).
  DetectionOptions detection;
  /// Fewest board points a view must show, in [4, 10000].
  int min_points_per_view = 8;
  /// Fewest views the solve needs, in [2, 1000]; fewer is an error naming the counts.
  int min_views = 3;
  /// Most views the solve uses (picked for coverage), in [min_views, 1000].
  int max_views = 40;
  /// A frame sharper than blur_fraction x the median sharpness of the frames with a board is
  /// kept, in [0, 1]; 0 keeps every frame.
  double blur_fraction = 0.4;
  /// Two views are the same when their shared points lie this close on average (px), >= 0
  /// (0 keeps every frame).
  double duplicate_px = 4.0;
  /// The coverage grid's cells across and down, in [1, 100].
  int coverage_cells_x = 8;
  int coverage_cells_y = 6;
  /// A view reprojecting worse than this times the median view (and 1 px) is dropped before a
  /// second solve, > 1.
  double outlier_factor = 3.0;
  /// The lens model.
  LensModel model = LensModel::kStandard;

  /// Throws std::invalid_argument naming the field and value.
  void ValidateOrThrow() const;
};

/// Names every field of a CalibrationConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, CalibrationConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const CalibrationConfig& config);
/// Reads a CalibrationConfig (absent fields keep their defaults; unknown ones are rejected).
/// Throws std::invalid_argument naming `source` and the field.
CalibrationConfig CalibrationConfigFromJson(const nlohmann::json& json, const std::string& source);

/// One frame offered to the calibration.
struct CalibrationView {
  /// The frame's name (file name, or frame_NNNNNN of a video) and index in its source.
  std::string name;
  int64_t index = 0;
  /// The board's points: ids (ChArUco corner id, or marker id * 4 + corner), their position
  /// in B (m) and in the image (px).
  std::vector<int> point_ids;
  std::vector<Eigen::Vector3d> points_B;
  std::vector<Eigen::Vector2d> points_px;
  /// Variance of the Laplacian inside the points' hull (grey levels^2).
  double sharpness = 0.0;
  /// "used", or why it was left out: "no_board", "few_points", "blurred", "duplicate",
  /// "not_selected", "outlier".
  std::string status;
  /// RMS and largest reprojection error (px) under the final camera, for views that reached
  /// the solve (used and outlier); 0 otherwise.
  double rms_px = 0.0;
  double max_px = 0.0;
};

/// What a calibration found.
struct CalibrationResult {
  /// The camera (image size from the frames).
  camera::Intrinsics intrinsics;
  /// RMS reprojection error over every point of the used views (px), cv::calibrateCamera's.
  double rms_px = 0.0;
  /// One standard deviation of fx, fy, cx, cy (px), from cv::calibrateCamera.
  double fx_std = 0.0, fy_std = 0.0, cx_std = 0.0, cy_std = 0.0;
  /// Every frame offered, in order, with its status.
  std::vector<CalibrationView> views;
  /// Frames per status ("used", "no_board", ...), every status listed.
  std::map<std::string, int64_t> counts;
  /// The lens model solved for.
  LensModel model = LensModel::kStandard;
};

/// Collects views frame by frame, then solves. One object per calibration.
class CameraCalibrator {
 public:
  /// Throws std::invalid_argument for an invalid board or config, and as
  /// LoadBoardDictionaryInfo() for the dictionary.
  CameraCalibrator(const BoardConfig& board, const CalibrationConfig& config);
  ~CameraCalibrator();
  CameraCalibrator(const CameraCalibrator&) = delete;
  CameraCalibrator& operator=(const CameraCalibrator&) = delete;

  /// Detects the board in `image` (CV_8UC3 BGR or CV_8UC1) and keeps the view. Throws
  /// std::invalid_argument naming `name` and both sizes when the image's size differs from
  /// the first frame's ("mixed image sizes: calibrate one camera at one resolution").
  void AddFrame(const cv::Mat& image, const std::string& name, int64_t index);
  /// Frames added so far.
  int64_t frames() const;
  /// Frames so far with enough board points (before blur and duplicate checks), for a live
  /// capture's progress.
  int64_t frames_with_board() const;

  /// Steps 2-5 of the file comment. Throws std::runtime_error with the counts when no frame
  /// showed the board ("board not found in any of the N frames: check the board file ...") or
  /// fewer than min_views views remain ("only 2 usable views (3 frames: 1 blurred, ...);
  /// calibration needs at least 3").
  CalibrationResult Solve() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// The report as JSON: intrinsics, RMS, standard deviations, counts, and every view's name,
/// status, point count, sharpness and errors.
nlohmann::json ToJson(const CalibrationResult& result);

/// A picture of where the used views' points fell in the image (one colour per view, with the
/// coverage grid shaded by points per cell) and, beside it, the per-view RMS errors as bars
/// (outliers in red), at the image's size scaled to at most `max_width_px` wide.
cv::Mat DrawCalibrationCoverage(const CalibrationResult& result, const CalibrationConfig& config,
                                int max_width_px = 1280);

}  // namespace graspose::rigid
