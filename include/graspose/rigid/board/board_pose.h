// Marker detection and board pose estimation (thesis 3.3.1, eq. 3.1): every frame of a capture
// video is labelled with X_CO = X_CB * X_BO from the pose X_CB of the board the object sits on.
//
// Frames and conventions: C is the camera (OpenCV: x right, y down, z forward), B the board, O
// the object, M a marker (see board.h). Pixel coordinates are camera/pinhole_camera.h's (centre
// of the top-left pixel at (0, 0)), the same as OpenCV's corner positions. Lens distortion of
// the camera is honoured everywhere (detections stay in distorted pixels; the PnP solvers model
// the distortion).
//
// Two estimators of X_CB:
//  - kMarkerAverage (thesis eq. 3.1): each visible marker gives X_CM_i by solvePnP
//    (SOLVEPNP_IPPE_SQUARE, which returns both solutions of the planar-square ambiguity), then
//    the pose of the board centre X_CK_i = X_CM_i * X_M_iK (K: board centre, axes of B, the
//    "marker to board centre" transform of eq. 3.1); the board pose is the SO(3)-aware average
//    geometry::AverageTransforms() of the X_CK_i, moved back to the board origin. With
//    reject_outlier_markers, the reference pose is the candidate (over both IPPE solutions of
//    every marker) that agrees best with the other markers; each marker takes its solution
//    nearest to it, and markers still further than the thresholds from it (rotation, or
//    distance from the median position) are left out. Uses marker corners only.
//  - kJointPnP: one PnP over every detected marker corner and ChArUco corner in B: IPPE on
//    all points plus Levenberg-Marquardt (cv::solvePnPRefineLM); if some points then lie
//    beyond reprojection_threshold_px, cv::solvePnPRansac proposes a start instead when it
//    keeps more points. Either way the inlier set is regrown over all points under the refined
//    pose until it stops changing (RANSAC's minimal-set poses alone kept as few as 5 of 23
//    markers on simulated frames, costing up to 4.7 deg).
// No markers, too few markers, or a failed solve give std::nullopt (not an exception): the
// caller counts such frames.
//
// Measured (tests/rigid/board_pose_test.cpp): on a synthetic sweep (640x480, f = 600 px, boards
// ~0.2 m wide at 0.4-0.85 m, tilts up to 60 deg, noise 2 grey levels, edge-line corners) the
// object pose error of kJointPnP was at most 0.13 deg / 0.6 mm (mean 0.02 deg / 0.07 mm), of
// kMarkerAverage at most 0.43 deg / 2.1 mm (mean 0.06 deg / 0.2 mm). On the OpenCV ChArUco
// photos kJointPnP reprojects with 0.31-0.55 px RMS, kMarkerAverage with 1.9-2.4 px: each small
// marker alone looks ~1.5% too small on real prints (paper white blooms into the black border),
// which only the joint fit over the whole board is immune to.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/board/board.h"

namespace graspose::rigid {

/// One detected marker of the board.
struct MarkerDetection {
  /// Marker id (one of the board's ids).
  int id = -1;
  /// Image positions (px) of the marker's outer corners in OpenCV's order: top-left, top-right,
  /// bottom-right, bottom-left as printed (BoardMarkerCorners() gives the same corners in B).
  std::array<Eigen::Vector2d, 4> corners_px{};
};

/// One interpolated ChArUco chessboard corner.
struct CharucoCornerDetection {
  /// ChArUco corner id: index into BoardCharucoCorners().
  int id = -1;
  /// Image position (px), refined to subpixel accuracy by OpenCV.
  Eigen::Vector2d position_px = Eigen::Vector2d::Zero();
};

/// Everything detected of one board in one image.
struct BoardDetection {
  /// The board's markers seen, sorted by id, each id at most once.
  std::vector<MarkerDetection> markers;
  /// ChArUco boards only: the chessboard corners interpolated from the markers, sorted by id.
  std::vector<CharucoCornerDetection> charuco_corners;
  /// Detected markers whose id is not on this board (another board, or a false detection).
  int foreign_markers = 0;
  /// Board ids detected more than once in the image; all their detections were dropped
  /// (at most one of them can be right, and which one is unknown).
  std::vector<int> duplicate_ids;
};

/// How the marker corners found by cv::aruco::detectMarkers (pixel positions of the contour's
/// polygon, biased by up to about a pixel) are refined.
enum class CornerRefinement {
  /// Keep OpenCV's corners ("none").
  kNone,
  /// cv::cornerSubPix on each corner, OpenCV's CORNER_REFINE_SUBPIX ("subpixel"). The window
  /// is shrunk per marker to stay inside the black border and away from the neighbouring
  /// corners; even so, cornerSubPix on an L-shaped (not X-shaped) corner is biased towards the
  /// inside of the blurred corner, by about 0.2 px (measured on the synthetic sweep).
  kSubpixel,
  /// Fit a straight line to each of the four outer edges of the marker's black border, from
  /// subpixel edge positions (the centroid of the intensity gradient across the edge) sampled
  /// along it, and intersect neighbouring lines ("edge_lines"). With a camera, the edge points
  /// are undistorted before the fit, so the lines are straight under lens distortion too. On
  /// the synthetic sweep this put corners within ~0.05 px (RMS) of the truth where cornerSubPix
  /// was 0.2-0.8 px off. A marker whose fit fails keeps its OpenCV corners.
  kEdgeLines,
};

/// "none", "subpixel" or "edge_lines".
std::string CornerRefinementName(CornerRefinement refinement);
/// Parses "none", "subpixel" or "edge_lines"; throws std::invalid_argument naming the text.
CornerRefinement ParseCornerRefinement(const std::string& text);

/// How markers are detected. OpenCV's detector defaults, plus corner refinement.
struct DetectionOptions {
  /// How marker corners are refined (see CornerRefinement; kEdgeLines was the most accurate).
  CornerRefinement corner_refinement = CornerRefinement::kEdgeLines;
  /// kSubpixel: the largest half-size of the cornerSubPix window (px; the window is 2 * value
  /// + 1 wide), in [1, 50]. Each marker uses at most one cell of its border and one separation
  /// (grid) or square margin (ChArUco) in the image, so small markers get smaller windows.
  int subpixel_window_px = 5;
  /// kSubpixel: maximum cornerSubPix iterations, in [1, 1000].
  int subpixel_max_iterations = 30;
  /// kSubpixel: cornerSubPix stops when a corner moves less than this (px); finite, > 0.
  double subpixel_min_accuracy_px = 0.01;
  /// kEdgeLines: refinement passes, each re-sampling the edges around the previous corners, in
  /// [1, 10]. The second pass recovers markers whose OpenCV corners were more than a pixel off.
  int edge_iterations = 2;
  /// ChArUco boards: also find the chessboard corners (cv::aruco::interpolateCornersCharuco,
  /// with the camera's intrinsics when given, then cv::cornerSubPix: X-shaped corners are what
  /// cornerSubPix is unbiased for).
  bool interpolate_charuco_corners = true;
  /// ChArUco boards: a chessboard corner is kept only when at least this many of its
  /// neighbouring markers were detected (1 or 2; OpenCV's default 2 rejects more mistakes).
  int charuco_min_adjacent_markers = 2;

  /// Throws std::invalid_argument naming the field and value.
  void ValidateOrThrow() const;
};

/// Names every field of a DetectionOptions for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, DetectionOptions& config);
/// Every field of `options`.
nlohmann::json ToJson(const DetectionOptions& options);
/// Reads DetectionOptions from JSON (absent fields keep their defaults; unknown fields are
/// rejected); `source` starts every message. Throws std::invalid_argument.
DetectionOptions DetectionOptionsFromJson(const nlohmann::json& json, const std::string& source);

/// Which estimator computes X_CB (see the top of this file).
enum class BoardPoseMethod {
  kMarkerAverage,  ///< Per-marker IPPE poses averaged on SE(3) (thesis eq. 3.1): "marker_average".
  kJointPnP,       ///< One RANSAC + LM PnP over all corners: "joint_pnp".
};

/// "marker_average" or "joint_pnp".
std::string BoardPoseMethodName(BoardPoseMethod method);
/// Parses "marker_average" or "joint_pnp"; throws std::invalid_argument naming the text.
BoardPoseMethod ParseBoardPoseMethod(const std::string& text);

/// Board pose estimation settings.
struct BoardPoseOptions {
  /// The estimator. kJointPnP by default: it was 3-10x more accurate than kMarkerAverage on
  /// the synthetic sweep and on the real photos (numbers at the top of this file); it uses the
  /// whole board's extent at once and the ChArUco chessboard corners, and RANSAC drops wrong
  /// corners.
  BoardPoseMethod method = BoardPoseMethod::kJointPnP;
  /// How markers are found.
  DetectionOptions detection;
  /// Fewest board markers that must be seen for a pose, >= 1. One small marker alone is
  /// prone to the planar flip ambiguity, hence 2.
  int min_markers = 2;
  /// kMarkerAverage: leave out markers whose pose disagrees with the others (see top of file).
  bool reject_outlier_markers = true;
  /// kMarkerAverage: largest rotation difference (deg) between a marker's board pose and the
  /// reference; finite, in (0, 180].
  double max_marker_angle_deviation_deg = 10.0;
  /// kMarkerAverage: largest distance between a marker's board position and the reference,
  /// relative to the reference's distance from the camera; finite, > 0 (0.03 = 3 cm at 1 m;
  /// single-marker depth errors reach ~1.5% on real photos).
  double max_marker_translation_deviation_ratio = 0.03;
  /// kJointPnP: RANSAC inlier threshold (px) on the reprojection error. kMarkerAverage: the
  /// largest RMS reprojection error (px) of a marker's second IPPE solution for the marker to
  /// switch to it. Finite, > 0.
  double reprojection_threshold_px = 3.0;
  /// kJointPnP: RANSAC iterations, >= 1.
  int ransac_iterations = 200;
  /// kJointPnP: RANSAC confidence, in (0, 1).
  double ransac_confidence = 0.999;
  /// kJointPnP: Levenberg-Marquardt iterations on the inliers, >= 1.
  int refine_max_iterations = 30;

  /// Throws std::invalid_argument naming the field and value (detection included).
  void ValidateOrThrow() const;
};

/// Names every field of a BoardPoseOptions for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, BoardPoseOptions& config);
/// Every field of `options` ("method" as its name, "detection" as an object).
nlohmann::json ToJson(const BoardPoseOptions& options);
/// Reads BoardPoseOptions from JSON (absent fields keep their defaults; unknown fields are
/// rejected, also inside "detection"). Throws std::invalid_argument naming `source` and the
/// field.
BoardPoseOptions BoardPoseOptionsFromJson(const nlohmann::json& json, const std::string& source);

/// A board pose and how well it is supported.
struct BoardPoseEstimate {
  /// Pose of the board in the camera frame.
  geometry::RigidTransform X_CB;
  /// Pose of the object: X_CB * BoardToObject(board).
  geometry::RigidTransform X_CO;
  /// Number of markers that contributed (kMarkerAverage: kept after outlier rejection;
  /// kJointPnP: with at least one inlier corner), and their ids, sorted.
  int markers_used = 0;
  std::vector<int> marker_ids_used;
  /// Number of 2D-3D points given to the solver: 4 per marker considered, plus the ChArUco
  /// corners for kJointPnP.
  int corners_used = 0;
  /// Points consistent with the pose: RANSAC inliers (kJointPnP), or the corners of the kept
  /// markers (kMarkerAverage).
  int inliers = 0;
  /// RMS and maximum reprojection error (px) of the inlier points under X_CB, with distortion.
  double reprojection_rms_px = 0.0;
  double reprojection_max_px = 0.0;
  /// The estimator that produced this pose.
  BoardPoseMethod estimator = BoardPoseMethod::kJointPnP;
};

/// Detects the board's markers in `image` (CV_8UC1 grey, CV_8UC3 BGR or CV_8UC4 BGRA) with
/// cv::aruco::detectMarkers, keeps the board's ids (dropping duplicated ones) and sorts them by
/// id. Throws std::invalid_argument for an empty image or another type, an invalid board or
/// options, and as LoadBoardDictionaryInfo() for the dictionary. Loads the dictionary on every
/// call: for a video, use BoardPoseEstimator.
std::vector<MarkerDetection> DetectMarkers(const cv::Mat& image, const BoardConfig& board,
                                           const DetectionOptions& options = {});

/// DetectMarkers() plus, for a ChArUco board, the interpolated chessboard corners. With a
/// `camera` (not null), the interpolation uses its intrinsics and kEdgeLines fits the marker
/// edges in undistorted coordinates, both more accurate under lens distortion. OpenCV 4.5.4+
/// reports interpolated ChArUco corners shifted by +0.5 px (its pixel-corner convention, see
/// opencv_contrib PR 3024 and opencv PR 28380); that shift is measured once per process on a
/// synthetic board and removed, so all positions follow camera/pinhole_camera.h. Throws as
/// DetectMarkers(), and std::invalid_argument if the image size differs from the camera's.
BoardDetection DetectBoard(const cv::Mat& image, const BoardConfig& board,
                           const DetectionOptions& options = {},
                           const camera::PinholeCamera* camera = nullptr);

/// Estimates board poses frame after frame with one camera and one board: the dictionary, the
/// board geometry and the OpenCV camera matrices are prepared once. Const methods may be called
/// from several threads at once.
class BoardPoseEstimator {
 public:
  /// Throws std::invalid_argument if `board` or `options` is invalid, and as
  /// LoadBoardDictionaryInfo() for the dictionary.
  BoardPoseEstimator(const camera::PinholeCamera& camera, const BoardConfig& board,
                     const BoardPoseOptions& options = {});
  ~BoardPoseEstimator();
  BoardPoseEstimator(BoardPoseEstimator&&) noexcept;
  BoardPoseEstimator& operator=(BoardPoseEstimator&&) noexcept;
  BoardPoseEstimator(const BoardPoseEstimator&) = delete;
  BoardPoseEstimator& operator=(const BoardPoseEstimator&) = delete;

  /// Detects the board in `image` (see DetectBoard()). Throws std::invalid_argument for an
  /// empty image, an unsupported type, or a size other than the camera's.
  BoardDetection Detect(const cv::Mat& image) const;

  /// X_CB from a detection with options().method (see the top of this file), or nullopt when
  /// fewer than min_markers markers were detected, too few survive outlier rejection, or the
  /// solver fails. Throws std::invalid_argument if a detection names an id that is not on the
  /// board or a non-finite position.
  std::optional<BoardPoseEstimate> EstimateFromDetection(const BoardDetection& detection) const;
  /// Same with an explicit method (to compare estimators on one detection).
  std::optional<BoardPoseEstimate> EstimateFromDetection(const BoardDetection& detection,
                                                         BoardPoseMethod method) const;

  /// Detect() then EstimateFromDetection().
  std::optional<BoardPoseEstimate> Estimate(const cv::Mat& image) const;

  /// The camera, board and options given at construction.
  const camera::PinholeCamera& camera() const;
  const BoardConfig& board() const;
  const BoardPoseOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One-shot BoardPoseEstimator(camera, board, options).Estimate(image).
std::optional<BoardPoseEstimate> EstimateBoardPose(const cv::Mat& image,
                                                   const camera::PinholeCamera& camera,
                                                   const BoardConfig& board,
                                                   const BoardPoseOptions& options = {});

}  // namespace graspose::rigid
