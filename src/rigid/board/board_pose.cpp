#include "graspose/rigid/board/board_pose.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "board_internal.h"
#include "graspose/camera/opencv_camera.h"
#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace {

constexpr double kRadPerDeg = core::kPi / 180.0;
// PnP needs at least 4 points (one marker's corners).
constexpr int kMinPnPPoints = 4;
// LM stops when the update is below this (rad / m scale of OpenCV's criterion).
constexpr double kRefineEpsilon = 1e-10;

// The image as 8-bit grey (no copy when it already is).
cv::Mat ToGrey(const cv::Mat& image) {
  GRASPOSE_CHECK_ARG(!image.empty(), "the image is empty");
  cv::Mat grey;
  switch (image.type()) {
    case CV_8UC1:
      return image;
    case CV_8UC3:
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      return grey;
    case CV_8UC4:
      cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
      return grey;
    default:
      GRASPOSE_THROW_ARG("the image has OpenCV type " << image.type() << " (" << image.channels()
                                                      << " channels, depth " << image.depth()
                                                      << "); expected 8-bit grey, BGR or BGRA");
  }
}

cv::Ptr<cv::aruco::DetectorParameters> MakeDetectorParameters() {
  cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  // Corners are refined afterwards, marker by marker, at the marker's own scale (see
  // SubpixelHalfWindow() and RefineCornersByEdges()).
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  return parameters;
}

// Probes which pixel convention cv::aruco::interpolateCornersCharuco returns: OpenCV 4.5.4 and
// later 4.x add 0.5 px to both coordinates after cornerSubPix (opencv_contrib PR 3024, undone
// by opencv PR 28380), i.e. report the top-left pixel's corner as (0, 0) instead of its centre.
// A 3 x 3 ChArUco board drawn with its chessboard corners exactly on pixel edges tells which
// convention this OpenCV uses; the result is a multiple of 0.5 px.
Eigen::Vector2d MeasureCharucoCornerOffset() {
  BoardConfig probe;
  probe.type = BoardType::kCharuco;
  probe.squares_x = 3;
  probe.squares_y = 3;
  probe.square_length_m = 0.04;
  probe.marker_length_m = 0.03;
  probe.dictionary = "DICT_4X4_50";
  constexpr double kPxPerM = 1000.0;  // 40 px squares: every edge on a pixel edge
  constexpr double kMarginM = 0.01;
  const cv::Mat image = BoardTexture(probe, kPxPerM, kMarginM);
  const cv::Ptr<cv::aruco::Dictionary> dictionary = internal::LoadDictionary(probe);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(image, dictionary, corners, ids, MakeDetectorParameters());
  std::vector<cv::Point2f> charuco_corners;
  std::vector<int> charuco_ids;
  cv::aruco::interpolateCornersCharuco(corners, ids, image,
                                       internal::MakeCharucoBoard(probe, dictionary),
                                       charuco_corners, charuco_ids);
  GRASPOSE_CHECK_INTERNAL(charuco_ids.size() == 4u,
                          "the ChArUco probe found " << charuco_ids.size() << " of its 4 corners");
  const std::vector<Eigen::Vector3d> truth_B = BoardCharucoCorners(probe);
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < charuco_ids.size(); ++i) {
    const Eigen::Vector3d& p_B = truth_B[charuco_ids[i]];
    const Eigen::Vector2d truth_px((p_B.x() + kMarginM) * kPxPerM - 0.5,
                                   (p_B.y() + kMarginM) * kPxPerM - 0.5);
    mean += Eigen::Vector2d(charuco_corners[i].x, charuco_corners[i].y) - truth_px;
  }
  mean /= static_cast<double>(charuco_ids.size());
  const Eigen::Vector2d offset = (2.0 * mean).array().round() / 2.0;
  GRASPOSE_LOG(kDebug) << "OpenCV ChArUco corners are offset by (" << mean.transpose()
                       << ") px; correcting by (" << offset.transpose() << ")";
  return offset;
}

const Eigen::Vector2d& CharucoCornerOffset() {
  static const Eigen::Vector2d offset = MeasureCharucoCornerOffset();
  return offset;
}

// Bilinear grey level at pixel coordinates (x, y) (pixel centres at integers); NaN where the
// 2 x 2 neighbourhood leaves the image.
double SampleGrey(const cv::Mat& grey, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x));
  const int y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= grey.cols || y0 + 1 >= grey.rows) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double fx = x - x0;
  const double fy = y - y0;
  const uchar* row0 = grey.ptr<uchar>(y0);
  const uchar* row1 = grey.ptr<uchar>(y0 + 1);
  return (1.0 - fy) * ((1.0 - fx) * row0[x0] + fx * row0[x0 + 1]) +
         fy * ((1.0 - fx) * row1[x0] + fx * row1[x0 + 1]);
}

// Where marker edges are straight lines: undistorted pixel coordinates (K applied to the
// undistorted normalised coordinates) when the camera is known, else the image itself.
class StraightSpace {
 public:
  explicit StraightSpace(const camera::PinholeCamera* camera) : camera_(camera) {}

  Eigen::Vector2d FromImage(const Eigen::Vector2d& pixel) const {
    if (camera_ == nullptr) return pixel;
    const Eigen::Vector3d ray = camera_->Unproject(pixel);
    const camera::Intrinsics& in = camera_->intrinsics();
    return {in.fx * ray.x() + in.cx, in.fy * ray.y() + in.cy};
  }

  std::optional<Eigen::Vector2d> ToImage(const Eigen::Vector2d& straight) const {
    if (camera_ == nullptr) return straight;
    const camera::Intrinsics& in = camera_->intrinsics();
    return camera_->Project(
        Eigen::Vector3d((straight.x() - in.cx) / in.fx, (straight.y() - in.cy) / in.fy, 1.0));
  }

 private:
  const camera::PinholeCamera* camera_;
};

// A line through `point` along the unit vector `direction`.
struct Line2 {
  Eigen::Vector2d point;
  Eigen::Vector2d direction;
};

// Edge sampling (px): profiles across the edge in steps of kProfileStepPx, one profile every
// kAlongStepPx along it; a profile whose dark-to-bright rise is below kMinEdgeContrast grey
// levels (noise, or a corner of the image) is skipped, and gradient steps below
// kGradientFloor of the profile's steepest step do not pull the edge position.
constexpr double kProfileStepPx = 0.25;
constexpr double kAlongStepPx = 0.5;
constexpr double kMinEdgeContrast = 10.0;
constexpr double kGradientFloor = 0.1;
constexpr int kMinEdgeSamples = 4;

// Fits the outer edge of a marker side from image corner `a` to `b` (the marker's inside is on
// the side of `centre`): dark (border) to bright (outside) along the outward normal. Profiles
// reach `reach_px` to both sides and stay `end_margin_px` away from the corners, where the
// neighbouring side's edge would enter them. The line is in `space`.
std::optional<Line2> FitMarkerEdge(const cv::Mat& grey, const Eigen::Vector2d& a,
                                   const Eigen::Vector2d& b, const Eigen::Vector2d& centre,
                                   double reach_px, double end_margin_px,
                                   const StraightSpace& space) {
  const double length = (b - a).norm();
  if (length <= 2.0 * end_margin_px) return std::nullopt;
  const Eigen::Vector2d along = (b - a) / length;
  Eigen::Vector2d outward(along.y(), -along.x());
  if (outward.dot((a + b) / 2.0 - centre) < 0.0) outward = -outward;

  const int steps = static_cast<int>(std::floor(2.0 * reach_px / kProfileStepPx));
  std::vector<double> rises(steps);
  std::vector<Eigen::Vector2d> points;
  std::vector<double> weights;
  for (double t = end_margin_px; t <= length - end_margin_px; t += kAlongStepPx) {
    const Eigen::Vector2d base = a + t * along;
    bool inside = true;
    double previous =
        SampleGrey(grey, base.x() - reach_px * outward.x(), base.y() - reach_px * outward.y());
    double steepest = 0.0;
    for (int j = 0; j < steps && inside; ++j) {
      const double offset = -reach_px + (j + 1) * kProfileStepPx;
      const double current =
          SampleGrey(grey, base.x() + offset * outward.x(), base.y() + offset * outward.y());
      inside = std::isfinite(previous) && std::isfinite(current);
      rises[j] = current - previous;
      steepest = std::max(steepest, rises[j]);
      previous = current;
    }
    if (!inside) continue;
    // The edge is the centroid of the rising gradient: unbiased for any symmetric blur, and
    // blind to the falling edges of the marker's inner bits and of neighbouring markers.
    double contrast = 0.0, weight = 0.0, moment = 0.0;
    for (int j = 0; j < steps; ++j) {
      if (rises[j] <= 0.0) continue;
      contrast += rises[j];
      const double w = rises[j] - kGradientFloor * steepest;
      if (w <= 0.0) continue;
      weight += w;
      moment += w * (-reach_px + (j + 0.5) * kProfileStepPx);
    }
    if (contrast < kMinEdgeContrast || weight <= 0.0) continue;
    points.push_back(space.FromImage(base + (moment / weight) * outward));
    weights.push_back(contrast);
  }
  if (static_cast<int>(points.size()) < kMinEdgeSamples) return std::nullopt;
  // Weighted total least squares: the line through the centroid along the principal axis.
  double total = 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    total += weights[i];
    mean += weights[i] * points[i];
  }
  mean /= total;
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d d = points[i] - mean;
    scatter += weights[i] * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  return Line2{mean, solver.eigenvectors().col(1)};
}

std::optional<Eigen::Vector2d> Intersect(const Line2& first, const Line2& second) {
  Eigen::Matrix2d A;
  A << first.direction, -second.direction;
  // Neighbouring sides of a marker seen at a grazing angle can be nearly parallel.
  if (std::abs(A.determinant()) < 1e-3) return std::nullopt;
  const Eigen::Vector2d t = A.inverse() * (second.point - first.point);
  return first.point + t.x() * first.direction;
}

// The scale of one marker in the image: its shortest side (px) over its length (m), which is
// the smallest scale under foreshortening.
double MarkerPxPerM(const std::vector<cv::Point2f>& corners, double marker_length_m) {
  double shortest_side = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k) {
    shortest_side = std::min(shortest_side, cv::norm(corners[(k + 1) % 4] - corners[k]));
  }
  return shortest_side / marker_length_m;
}

// The board's narrowest feature next to a marker corner (m): one cell of the black border, or
// the white gap to the next marker (grid) or to the square's edge (ChArUco).
double NarrowestFeatureM(const BoardConfig& board, int marker_bits) {
  const double cell_m = board.marker_length_m / (marker_bits + 2);
  const double gap_m = board.type == BoardType::kGrid
                           ? board.marker_separation_m
                           : (board.square_length_m - board.marker_length_m) / 2.0;
  return std::min(cell_m, gap_m);
}

// CornerRefinement::kEdgeLines for one marker. Leaves `corners` unchanged (and returns false)
// when an edge cannot be fitted or a corner would move further than the narrowest feature
// (then the fit latched onto something else).
bool RefineCornersByEdges(const cv::Mat& grey, const BoardConfig& board, int marker_bits,
                          int iterations, const StraightSpace& space,
                          std::vector<cv::Point2f>* corners) {
  // Profiles must cover the blur and the detector's error (about a pixel) but stay within one
  // feature of the edge; 1.5..4 px.
  constexpr double kMinReachPx = 1.5;
  constexpr double kMaxReachPx = 4.0;
  const std::vector<cv::Point2f> original = *corners;
  const double feature_px =
      NarrowestFeatureM(board, marker_bits) * MarkerPxPerM(original, board.marker_length_m);
  const double max_move_px = std::max(2.0, feature_px);
  std::array<Eigen::Vector2d, 4> current;
  for (int k = 0; k < 4; ++k) current[k] = Eigen::Vector2d(original[k].x, original[k].y);
  for (int pass = 0; pass < iterations; ++pass) {
    const double side_px = [&] {
      double shortest = std::numeric_limits<double>::infinity();
      for (int k = 0; k < 4; ++k)
        shortest = std::min(shortest, (current[(k + 1) % 4] - current[k]).norm());
      return shortest;
    }();
    const double reach = std::clamp(feature_px, kMinReachPx, kMaxReachPx);
    const double end_margin = std::max(reach + 1.0, 0.1 * side_px);
    const Eigen::Vector2d centre = (current[0] + current[1] + current[2] + current[3]) / 4.0;
    std::array<Line2, 4> edges;
    for (int k = 0; k < 4; ++k) {
      const std::optional<Line2> edge =
          FitMarkerEdge(grey, current[k], current[(k + 1) % 4], centre, reach, end_margin, space);
      if (!edge.has_value()) return false;
      edges[k] = *edge;
    }
    for (int k = 0; k < 4; ++k) {
      // Corner k joins the side ending at it (k - 1) and the side starting at it (k).
      const std::optional<Eigen::Vector2d> straight = Intersect(edges[(k + 3) % 4], edges[k]);
      if (!straight.has_value()) return false;
      const std::optional<Eigen::Vector2d> pixel = space.ToImage(*straight);
      if (!pixel.has_value() || !pixel->allFinite()) return false;
      if ((*pixel - Eigen::Vector2d(original[k].x, original[k].y)).norm() > max_move_px) {
        return false;
      }
      current[k] = *pixel;
    }
  }
  for (int k = 0; k < 4; ++k) {
    (*corners)[k] =
        cv::Point2f(static_cast<float>(current[k].x()), static_cast<float>(current[k].y()));
  }
  return true;
}

// CornerRefinement::kSubpixel's half-window for one marker (px): cornerSubPix is pulled by every
// edge inside its window that does not pass through the corner, and the nearest ones are one
// narrowest feature away (NarrowestFeatureM()).
int SubpixelHalfWindow(const std::vector<cv::Point2f>& corners, const BoardConfig& board,
                       int marker_bits, int max_half_window) {
  const double feature_px =
      NarrowestFeatureM(board, marker_bits) * MarkerPxPerM(corners, board.marker_length_m);
  return std::clamp(static_cast<int>(std::floor(feature_px)), 1, max_half_window);
}

// Everything needed to detect one board, prepared once.
struct Detector {
  BoardConfig board;
  DetectionOptions options;
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  // Set for a ChArUco board only.
  cv::Ptr<cv::aruco::CharucoBoard> charuco_board;
  cv::Ptr<cv::aruco::DetectorParameters> parameters;
  int marker_bits = 0;

  // The camera (optional) is used for ChArUco interpolation and to undistort marker edges.
  std::optional<camera::PinholeCamera> camera;
  cv::Mat K;
  cv::Mat dist;

  Detector(const BoardConfig& board_in, const DetectionOptions& options_in,
           const camera::PinholeCamera* camera_in)
      : board(board_in), options(options_in) {
    if (camera_in != nullptr) {
      camera = *camera_in;
      K = camera::CvCameraMatrix(camera->intrinsics());
      dist = camera::CvDistortion(camera->intrinsics().distortion);
    }
    board.ValidateOrThrow();
    options.ValidateOrThrow();
    dictionary = internal::LoadDictionary(board);
    if (board.type == BoardType::kCharuco) {
      charuco_board = internal::MakeCharucoBoard(board, dictionary);
    }
    parameters = MakeDetectorParameters();
    marker_bits = dictionary->markerSize;
  }

  BoardDetection Detect(const cv::Mat& image) const {
    const cv::Mat grey = ToGrey(image);
    if (camera.has_value()) {
      io::CheckImageSize(camera->intrinsics(), image.cols, image.rows, "the image");
    }
    std::vector<std::vector<cv::Point2f>> corners, rejected;
    std::vector<int> ids;
    cv::aruco::detectMarkers(grey, dictionary, corners, ids, parameters, rejected);

    BoardDetection detection;
    const int first = board.first_marker_id;
    const int last = board.first_marker_id + board.MarkerCount() - 1;
    std::map<int, int> count_per_id;
    for (int id : ids) ++count_per_id[id];
    std::vector<std::vector<cv::Point2f>> kept_corners;
    std::vector<int> kept_ids;
    for (size_t i = 0; i < ids.size(); ++i) {
      const int id = ids[i];
      if (id < first || id > last) {
        ++detection.foreign_markers;
        continue;
      }
      if (count_per_id[id] > 1) continue;
      kept_ids.push_back(id);
      kept_corners.push_back(corners[i]);
    }
    for (const auto& [id, count] : count_per_id) {
      if (count > 1 && id >= first && id <= last) detection.duplicate_ids.push_back(id);
    }
    if (options.corner_refinement == CornerRefinement::kSubpixel) {
      const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                      options.subpixel_max_iterations,
                                      options.subpixel_min_accuracy_px);
      for (std::vector<cv::Point2f>& marker_corners : kept_corners) {
        const int half_window =
            SubpixelHalfWindow(marker_corners, board, marker_bits, options.subpixel_window_px);
        cv::cornerSubPix(grey, marker_corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                         criteria);
      }
    } else if (options.corner_refinement == CornerRefinement::kEdgeLines) {
      const StraightSpace space(camera.has_value() ? &*camera : nullptr);
      for (size_t i = 0; i < kept_corners.size(); ++i) {
        if (!RefineCornersByEdges(grey, board, marker_bits, options.edge_iterations, space,
                                  &kept_corners[i])) {
          GRASPOSE_LOG(kDebug) << "marker " << kept_ids[i]
                               << ": edge refinement failed; keeping OpenCV's corners";
        }
      }
    }
    for (size_t i = 0; i < kept_ids.size(); ++i) {
      MarkerDetection marker;
      marker.id = kept_ids[i];
      for (int k = 0; k < 4; ++k) {
        marker.corners_px[k] = Eigen::Vector2d(kept_corners[i][k].x, kept_corners[i][k].y);
      }
      detection.markers.push_back(marker);
    }
    std::sort(detection.markers.begin(), detection.markers.end(),
              [](const MarkerDetection& a, const MarkerDetection& b) { return a.id < b.id; });

    if (board.type == BoardType::kCharuco && options.interpolate_charuco_corners &&
        !kept_ids.empty()) {
      std::vector<cv::Point2f> charuco_corners;
      std::vector<int> charuco_ids;
      cv::aruco::interpolateCornersCharuco(kept_corners, kept_ids, grey, charuco_board,
                                           charuco_corners, charuco_ids, K, dist,
                                           options.charuco_min_adjacent_markers);
      const Eigen::Vector2d& offset = CharucoCornerOffset();
      for (size_t i = 0; i < charuco_ids.size(); ++i) {
        detection.charuco_corners.push_back(
            {charuco_ids[i], Eigen::Vector2d(charuco_corners[i].x, charuco_corners[i].y) - offset});
      }
      std::sort(detection.charuco_corners.begin(), detection.charuco_corners.end(),
                [](const CharucoCornerDetection& a, const CharucoCornerDetection& b) {
                  return a.id < b.id;
                });
    }
    return detection;
  }
};

// The pose of an OpenCV solver's rvec, tvec; nullopt when the solver returned non-finite values
// (degenerate input) or a pose with the board behind the camera.
std::optional<geometry::RigidTransform> FromCvPose(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r, t;
  rvec.convertTo(r, CV_64F);
  tvec.convertTo(t, CV_64F);
  const Eigen::Vector3d rvec_e(r.at<double>(0), r.at<double>(1), r.at<double>(2));
  const Eigen::Vector3d tvec_e(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  if (!rvec_e.allFinite() || !tvec_e.allFinite() || tvec_e.z() <= 0.0) return std::nullopt;
  return geometry::RigidTransform::FromRvecTvec(rvec_e, tvec_e);
}

void ToCvPose(const geometry::RigidTransform& X, cv::Mat* rvec, cv::Mat* tvec) {
  const Eigen::Vector3d r = X.ToRvec();
  const Eigen::Vector3d& t = X.translation();
  *rvec = (cv::Mat_<double>(3, 1) << r.x(), r.y(), r.z());
  *tvec = (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
}

// Reprojection residual norms (px) of points in B under X_CB, with distortion.
std::vector<double> ReprojectionErrors(const std::vector<cv::Point3d>& points_B,
                                       const std::vector<cv::Point2d>& pixels,
                                       const geometry::RigidTransform& X_CB, const cv::Mat& K,
                                       const cv::Mat& dist) {
  cv::Mat rvec, tvec;
  ToCvPose(X_CB, &rvec, &tvec);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(points_B, rvec, tvec, K, dist, projected);
  std::vector<double> errors(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) errors[i] = cv::norm(projected[i] - pixels[i]);
  return errors;
}

void SetReprojectionStats(const std::vector<double>& errors, BoardPoseEstimate* estimate) {
  double sum_squares = 0.0;
  double max_error = 0.0;
  for (double e : errors) {
    sum_squares += e * e;
    max_error = std::max(max_error, e);
  }
  estimate->reprojection_rms_px = errors.empty() ? 0.0 : std::sqrt(sum_squares / errors.size());
  estimate->reprojection_max_px = max_error;
}

cv::Point3d ToCv(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }
cv::Point2d ToCv(const Eigen::Vector2d& p) { return {p.x(), p.y()}; }

double Median(std::vector<double> values) {
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  double median = values[middle];
  if (values.size() % 2 == 0) {
    median = (median + *std::max_element(values.begin(), values.begin() + middle)) / 2.0;
  }
  return median;
}

// One IPPE solution for one marker, expressed as the pose of the board centre frame K (origin at
// the board centre, axes of B).
struct MarkerCandidate {
  geometry::RigidTransform X_CK;
  double reprojection_rms_px = 0.0;
};

constexpr core::EnumName<CornerRefinement> kCornerRefinementNames[] = {
    {CornerRefinement::kNone, "none"},
    {CornerRefinement::kSubpixel, "subpixel"},
    {CornerRefinement::kEdgeLines, "edge_lines"}};
constexpr core::EnumName<BoardPoseMethod> kBoardPoseMethodNames[] = {
    {BoardPoseMethod::kMarkerAverage, "marker_average"}, {BoardPoseMethod::kJointPnP, "joint_pnp"}};
}  // namespace

std::string CornerRefinementName(CornerRefinement refinement) {
  return core::EnumNameOf(kCornerRefinementNames, refinement, "CornerRefinement");
}

CornerRefinement ParseCornerRefinement(const std::string& text) {
  return core::ParseEnumName(kCornerRefinementNames, text, "corner refinement");
}

void DetectionOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(corner_refinement == CornerRefinement::kNone ||
                         corner_refinement == CornerRefinement::kSubpixel ||
                         corner_refinement == CornerRefinement::kEdgeLines,
                     "corner_refinement (" << static_cast<int>(corner_refinement)
                                           << ") is not a CornerRefinement");
  GRASPOSE_CHECK_ARG(subpixel_window_px >= 1 && subpixel_window_px <= 50,
                     "subpixel_window_px (" << subpixel_window_px << ") must be in [1, 50]");
  GRASPOSE_CHECK_ARG(
      subpixel_max_iterations >= 1 && subpixel_max_iterations <= 1000,
      "subpixel_max_iterations (" << subpixel_max_iterations << ") must be in [1, 1000]");
  GRASPOSE_CHECK_ARG(std::isfinite(subpixel_min_accuracy_px) && subpixel_min_accuracy_px > 0.0,
                     "subpixel_min_accuracy_px (" << subpixel_min_accuracy_px
                                                  << ") must be a finite, positive value");
  GRASPOSE_CHECK_ARG(edge_iterations >= 1 && edge_iterations <= 10,
                     "edge_iterations (" << edge_iterations << ") must be in [1, 10]");
  GRASPOSE_CHECK_ARG(
      charuco_min_adjacent_markers == 1 || charuco_min_adjacent_markers == 2,
      "charuco_min_adjacent_markers (" << charuco_min_adjacent_markers << ") must be 1 or 2");
}

template <typename Archive>
void Serialize(Archive& a, DetectionOptions& c) {
  a.Enum("corner_refinement", c.corner_refinement, kCornerRefinementNames, "corner refinement");
  a.Field("subpixel_window_px", c.subpixel_window_px);
  a.Field("subpixel_max_iterations", c.subpixel_max_iterations);
  a.Field("subpixel_min_accuracy_px", c.subpixel_min_accuracy_px);
  a.Field("edge_iterations", c.edge_iterations);
  a.Field("interpolate_charuco_corners", c.interpolate_charuco_corners);
  a.Field("charuco_min_adjacent_markers", c.charuco_min_adjacent_markers);
}
GRASPOSE_INSTANTIATE_SERIALIZE(DetectionOptions);

nlohmann::json ToJson(const DetectionOptions& options) { return io::WriteConfig(options); }

namespace {}  // namespace

DetectionOptions DetectionOptionsFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<DetectionOptions>(json, source);
}

std::string BoardPoseMethodName(BoardPoseMethod method) {
  return core::EnumNameOf(kBoardPoseMethodNames, method, "BoardPoseMethod");
}

BoardPoseMethod ParseBoardPoseMethod(const std::string& text) {
  return core::ParseEnumName(kBoardPoseMethodNames, text, "board pose method");
}

void BoardPoseOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      method == BoardPoseMethod::kMarkerAverage || method == BoardPoseMethod::kJointPnP,
      "method (" << static_cast<int>(method) << ") is not a BoardPoseMethod");
  detection.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(min_markers >= 1, "min_markers (" << min_markers << ") must be >= 1");
  GRASPOSE_CHECK_ARG(std::isfinite(max_marker_angle_deviation_deg) &&
                         max_marker_angle_deviation_deg > 0.0 &&
                         max_marker_angle_deviation_deg <= 180.0,
                     "max_marker_angle_deviation_deg (" << max_marker_angle_deviation_deg
                                                        << ") must be in (0, 180]");
  GRASPOSE_CHECK_ARG(std::isfinite(max_marker_translation_deviation_ratio) &&
                         max_marker_translation_deviation_ratio > 0.0,
                     "max_marker_translation_deviation_ratio ("
                         << max_marker_translation_deviation_ratio
                         << ") must be a finite, positive value");
  GRASPOSE_CHECK_ARG(std::isfinite(reprojection_threshold_px) && reprojection_threshold_px > 0.0,
                     "reprojection_threshold_px (" << reprojection_threshold_px
                                                   << ") must be a finite, positive value");
  GRASPOSE_CHECK_ARG(ransac_iterations >= 1,
                     "ransac_iterations (" << ransac_iterations << ") must be >= 1");
  GRASPOSE_CHECK_ARG(
      std::isfinite(ransac_confidence) && ransac_confidence > 0.0 && ransac_confidence < 1.0,
      "ransac_confidence (" << ransac_confidence << ") must be in (0, 1)");
  GRASPOSE_CHECK_ARG(refine_max_iterations >= 1,
                     "refine_max_iterations (" << refine_max_iterations << ") must be >= 1");
}

template <typename Archive>
void Serialize(Archive& a, BoardPoseOptions& c) {
  a.Enum("method", c.method, kBoardPoseMethodNames, "board pose method");
  a.Object("detection", c.detection);
  a.Field("min_markers", c.min_markers);
  a.Field("reject_outlier_markers", c.reject_outlier_markers);
  a.Field("max_marker_angle_deviation_deg", c.max_marker_angle_deviation_deg);
  a.Field("max_marker_translation_deviation_ratio", c.max_marker_translation_deviation_ratio);
  a.Field("reprojection_threshold_px", c.reprojection_threshold_px);
  a.Field("ransac_iterations", c.ransac_iterations);
  a.Field("ransac_confidence", c.ransac_confidence);
  a.Field("refine_max_iterations", c.refine_max_iterations);
}
GRASPOSE_INSTANTIATE_SERIALIZE(BoardPoseOptions);

nlohmann::json ToJson(const BoardPoseOptions& options) { return io::WriteConfig(options); }

BoardPoseOptions BoardPoseOptionsFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<BoardPoseOptions>(json, source);
}

std::vector<MarkerDetection> DetectMarkers(const cv::Mat& image, const BoardConfig& board,
                                           const DetectionOptions& options) {
  DetectionOptions markers_only = options;
  markers_only.interpolate_charuco_corners = false;
  return Detector(board, markers_only, nullptr).Detect(image).markers;
}

BoardDetection DetectBoard(const cv::Mat& image, const BoardConfig& board,
                           const DetectionOptions& options, const camera::PinholeCamera* camera) {
  return Detector(board, options, camera).Detect(image);
}

struct BoardPoseEstimator::Impl {
  camera::PinholeCamera camera;
  BoardPoseOptions options;
  Detector detector;
  const cv::Mat& K;
  const cv::Mat& dist;
  geometry::RigidTransform X_BO;
  std::map<int, std::array<Eigen::Vector3d, 4>> marker_corners_B;
  std::vector<Eigen::Vector3d> charuco_corners_B;
  // The board centre frame K: origin at the board centre, axes of B. kMarkerAverage averages
  // X_CK, as eq. 3.1 does (marker to board centre): the translations averaged are then those of
  // the board centre, which the markers' rotation errors move least.
  geometry::RigidTransform X_BK;
  // X_MK per marker id.
  std::map<int, geometry::RigidTransform> X_MK;

  Impl(const camera::PinholeCamera& camera_in, const BoardConfig& board,
       const BoardPoseOptions& options_in)
      : camera(camera_in),
        options(options_in),
        detector((options_in.ValidateOrThrow(), board), options_in.detection, &camera_in),
        K(detector.K),
        dist(detector.dist),
        X_BO(BoardToObject(board)),
        marker_corners_B(BoardMarkerCorners(board)),
        charuco_corners_B(BoardCharucoCorners(board)) {
    const Eigen::Vector2d size = BoardSize(board);
    X_BK = geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                    Eigen::Vector3d(size.x() / 2.0, size.y() / 2.0, 0.0));
    for (const auto& [id, corners] : marker_corners_B) {
      X_MK[id] = BoardToMarker(board, id).inverse() * X_BK;
    }
  }

  void CheckDetection(const BoardDetection& detection) const {
    for (const MarkerDetection& marker : detection.markers) {
      GRASPOSE_CHECK_ARG(marker_corners_B.count(marker.id) == 1,
                         "detected marker id " << marker.id << " is not on the board");
      for (const Eigen::Vector2d& corner : marker.corners_px) {
        GRASPOSE_CHECK_ARG(corner.allFinite(), "marker " << marker.id << " has a corner at ("
                                                         << corner.transpose() << ")");
      }
    }
    for (const CharucoCornerDetection& corner : detection.charuco_corners) {
      GRASPOSE_CHECK_ARG(corner.id >= 0 && corner.id < static_cast<int>(charuco_corners_B.size()),
                         "ChArUco corner id " << corner.id << " is not on the board ("
                                              << charuco_corners_B.size() << " corners)");
      GRASPOSE_CHECK_ARG(
          corner.position_px.allFinite(),
          "ChArUco corner " << corner.id << " is at (" << corner.position_px.transpose() << ")");
    }
  }

  BoardPoseEstimate Finish(const geometry::RigidTransform& X_CB, BoardPoseMethod method) const {
    BoardPoseEstimate estimate;
    estimate.X_CB = X_CB;
    estimate.X_CO = X_CB * X_BO;
    estimate.estimator = method;
    return estimate;
  }

  // Both IPPE solutions (when they exist) of one marker, as board poses.
  std::vector<MarkerCandidate> MarkerCandidates(const MarkerDetection& marker) const {
    const double half = detector.board.marker_length_m / 2.0;
    // SOLVEPNP_IPPE_SQUARE's required corner order in the marker frame M (x right, y up).
    const std::vector<cv::Point3d> square = {
        {-half, half, 0.0}, {half, half, 0.0}, {half, -half, 0.0}, {-half, -half, 0.0}};
    std::vector<cv::Point2d> pixels;
    for (const Eigen::Vector2d& corner : marker.corners_px) pixels.push_back(ToCv(corner));
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat errors;
    const int solutions =
        cv::solvePnPGeneric(square, pixels, K, dist, rvecs, tvecs, false, cv::SOLVEPNP_IPPE_SQUARE,
                            cv::noArray(), cv::noArray(), errors);
    std::vector<MarkerCandidate> candidates;
    const geometry::RigidTransform& X_MK_i = X_MK.at(marker.id);
    cv::Mat errors_64;
    if (solutions > 0) errors.convertTo(errors_64, CV_64F);
    for (int k = 0; k < solutions; ++k) {
      const std::optional<geometry::RigidTransform> X_CM = FromCvPose(rvecs[k], tvecs[k]);
      const double error = errors_64.at<double>(k);
      if (!X_CM.has_value() || !std::isfinite(error)) continue;
      candidates.push_back({*X_CM * X_MK_i, error});
    }
    return candidates;
  }

  std::optional<BoardPoseEstimate> MarkerAverage(const BoardDetection& detection) const {
    std::vector<const MarkerDetection*> markers;
    std::vector<int> ids;
    std::vector<std::vector<MarkerCandidate>> candidates;
    for (const MarkerDetection& marker : detection.markers) {
      std::vector<MarkerCandidate> marker_candidates = MarkerCandidates(marker);
      if (marker_candidates.empty()) continue;
      markers.push_back(&marker);
      ids.push_back(marker.id);
      candidates.push_back(std::move(marker_candidates));
    }
    if (static_cast<int>(ids.size()) < options.min_markers || ids.empty()) return std::nullopt;
    const size_t n = ids.size();

    // Each marker starts from its best-reprojecting solution.
    std::vector<size_t> chosen(n, 0);
    std::vector<bool> kept(n, true);
    if (options.reject_outlier_markers && n >= 2) {
      // Reference: the candidate whose rotation is closest to some solution of every other
      // marker (sum of those smallest angles). A flipped marker cannot win against a majority,
      // and with two markers the mutually consistent pair wins.
      double best_score = std::numeric_limits<double>::infinity();
      geometry::RigidTransform reference;
      for (size_t i = 0; i < n; ++i) {
        for (size_t k = 0; k < candidates[i].size(); ++k) {
          const MarkerCandidate& candidate = candidates[i][k];
          if (k > 0 && candidate.reprojection_rms_px > options.reprojection_threshold_px) continue;
          double score = 0.0;
          for (size_t j = 0; j < n; ++j) {
            if (j == i) continue;
            double closest = std::numeric_limits<double>::infinity();
            for (const MarkerCandidate& other : candidates[j]) {
              closest = std::min(closest, geometry::GeodesicAngle(candidate.X_CK.rotation(),
                                                                  other.X_CK.rotation()));
            }
            score += closest;
          }
          if (score < best_score) {
            best_score = score;
            reference = candidate.X_CK;
          }
        }
      }
      // Each marker takes its solution nearest the reference, if that solution explains the
      // image well enough.
      std::vector<double> x, y, z;
      for (size_t i = 0; i < n; ++i) {
        double nearest = std::numeric_limits<double>::infinity();
        for (size_t k = 0; k < candidates[i].size(); ++k) {
          if (k > 0 && candidates[i][k].reprojection_rms_px > options.reprojection_threshold_px) {
            continue;
          }
          const double angle =
              geometry::GeodesicAngle(reference.rotation(), candidates[i][k].X_CK.rotation());
          if (angle < nearest) {
            nearest = angle;
            chosen[i] = k;
          }
        }
        const Eigen::Vector3d& p = candidates[i][chosen[i]].X_CK.translation();
        x.push_back(p.x());
        y.push_back(p.y());
        z.push_back(p.z());
      }
      // The reference position is the median over markers (robust to a few bad ones).
      const Eigen::Vector3d p_reference(Median(x), Median(y), Median(z));
      const double max_angle = options.max_marker_angle_deviation_deg * kRadPerDeg;
      const double max_distance =
          options.max_marker_translation_deviation_ratio * p_reference.norm();
      for (size_t i = 0; i < n; ++i) {
        const geometry::RigidTransform& X = candidates[i][chosen[i]].X_CK;
        const double angle = geometry::GeodesicAngle(reference.rotation(), X.rotation());
        const double distance = (X.translation() - p_reference).norm();
        kept[i] = angle <= max_angle && distance <= max_distance;
        if (!kept[i]) {
          GRASPOSE_LOG(kDebug) << "board pose: marker " << ids[i]
                               << " left out: " << angle / kRadPerDeg << " deg and " << distance
                               << " m from the reference";
        }
      }
    }

    std::vector<geometry::RigidTransform> poses;
    std::vector<int> used_ids;
    std::vector<cv::Point3d> points_B;
    std::vector<cv::Point2d> pixels;
    for (size_t i = 0; i < n; ++i) {
      if (!kept[i]) continue;
      poses.push_back(candidates[i][chosen[i]].X_CK);
      used_ids.push_back(ids[i]);
      for (int k = 0; k < 4; ++k) {
        points_B.push_back(ToCv(marker_corners_B.at(ids[i])[k]));
        pixels.push_back(ToCv(markers[i]->corners_px[k]));
      }
    }
    if (static_cast<int>(poses.size()) < options.min_markers) return std::nullopt;
    const geometry::RigidTransform X_CB = geometry::AverageTransforms(poses) * X_BK.inverse();
    if (X_CB.translation().z() <= 0.0) return std::nullopt;
    BoardPoseEstimate estimate = Finish(X_CB, BoardPoseMethod::kMarkerAverage);
    std::sort(used_ids.begin(), used_ids.end());
    estimate.marker_ids_used = used_ids;
    estimate.markers_used = static_cast<int>(used_ids.size());
    estimate.corners_used = static_cast<int>(4 * n);
    estimate.inliers = static_cast<int>(points_B.size());
    SetReprojectionStats(ReprojectionErrors(points_B, pixels, X_CB, K, dist), &estimate);
    return estimate;
  }

  std::optional<BoardPoseEstimate> JointPnP(const BoardDetection& detection) const {
    if (static_cast<int>(detection.markers.size()) < options.min_markers ||
        detection.markers.empty()) {
      return std::nullopt;
    }
    std::vector<cv::Point3d> points_B;
    std::vector<cv::Point2d> pixels;
    // The marker id of each point, or -1 for a ChArUco corner.
    std::vector<int> point_marker;
    for (const MarkerDetection& marker : detection.markers) {
      for (int k = 0; k < 4; ++k) {
        points_B.push_back(ToCv(marker_corners_B.at(marker.id)[k]));
        pixels.push_back(ToCv(marker.corners_px[k]));
        point_marker.push_back(marker.id);
      }
    }
    for (const CharucoCornerDetection& corner : detection.charuco_corners) {
      points_B.push_back(ToCv(charuco_corners_B[corner.id]));
      pixels.push_back(ToCv(corner.position_px));
      point_marker.push_back(-1);
    }
    if (static_cast<int>(points_B.size()) < kMinPnPPoints) return std::nullopt;

    // Markers are rarely misread, so start from all points (IPPE: the board is planar) and
    // fall back to RANSAC only when that leaves points beyond the threshold. RANSAC's
    // minimal-set poses are noisy and keep too few inliers on their own, so in both cases the
    // inlier set is regrown over all points under the refined pose until it stops changing.
    const cv::TermCriteria refine_criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                           options.refine_max_iterations, kRefineEpsilon);
    const double threshold = options.reprojection_threshold_px;
    auto select = [&](const std::vector<int>& indices, std::vector<cv::Point3d>* subset_B,
                      std::vector<cv::Point2d>* subset_px) {
      subset_B->clear();
      subset_px->clear();
      for (int index : indices) {
        subset_B->push_back(points_B[index]);
        subset_px->push_back(pixels[index]);
      }
    };
    auto inliers_under = [&](const cv::Mat& r, const cv::Mat& t) {
      std::vector<cv::Point2d> projected;
      cv::projectPoints(points_B, r, t, K, dist, projected);
      std::vector<int> indices;
      for (size_t i = 0; i < pixels.size(); ++i) {
        if (cv::norm(projected[i] - pixels[i]) <= threshold) indices.push_back(static_cast<int>(i));
      }
      return indices;
    };
    cv::Mat rvec, tvec;
    std::vector<int> inliers;
    try {
      if (cv::solvePnP(points_B, pixels, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
        cv::solvePnPRefineLM(points_B, pixels, K, dist, rvec, tvec, refine_criteria);
        inliers = inliers_under(rvec, tvec);
      }
      if (inliers.size() < points_B.size()) {
        std::vector<int> ransac_inliers;
        cv::Mat ransac_rvec, ransac_tvec;
        const bool solved =
            cv::solvePnPRansac(points_B, pixels, K, dist, ransac_rvec, ransac_tvec, false,
                               options.ransac_iterations, static_cast<float>(threshold),
                               options.ransac_confidence, ransac_inliers, cv::SOLVEPNP_IPPE);
        if (solved && ransac_inliers.size() > inliers.size()) {
          rvec = ransac_rvec;
          tvec = ransac_tvec;
          inliers = ransac_inliers;
        }
      }
    } catch (const cv::Exception& error) {
      // Degenerate point sets (all corners on one line) make the solvers throw: no answer.
      GRASPOSE_LOG(kDebug) << "board pose: PnP failed: " << error.what();
      return std::nullopt;
    }
    std::vector<cv::Point3d> inlier_points_B;
    std::vector<cv::Point2d> inlier_pixels;
    constexpr int kMaxRegrowRounds = 5;
    for (int round = 0; round < kMaxRegrowRounds; ++round) {
      if (static_cast<int>(inliers.size()) < kMinPnPPoints) return std::nullopt;
      select(inliers, &inlier_points_B, &inlier_pixels);
      cv::solvePnPRefineLM(inlier_points_B, inlier_pixels, K, dist, rvec, tvec, refine_criteria);
      std::vector<int> regrown = inliers_under(rvec, tvec);
      if (regrown == inliers) break;
      inliers = std::move(regrown);
    }
    if (static_cast<int>(inliers.size()) < kMinPnPPoints) return std::nullopt;
    select(inliers, &inlier_points_B, &inlier_pixels);
    std::set<int> marker_ids;
    for (int index : inliers) {
      if (point_marker[index] >= 0) marker_ids.insert(point_marker[index]);
    }
    const std::optional<geometry::RigidTransform> X_CB = FromCvPose(rvec, tvec);
    if (!X_CB.has_value()) return std::nullopt;
    BoardPoseEstimate estimate = Finish(*X_CB, BoardPoseMethod::kJointPnP);
    estimate.marker_ids_used.assign(marker_ids.begin(), marker_ids.end());
    estimate.markers_used = static_cast<int>(marker_ids.size());
    estimate.corners_used = static_cast<int>(points_B.size());
    estimate.inliers = static_cast<int>(inliers.size());
    SetReprojectionStats(ReprojectionErrors(inlier_points_B, inlier_pixels, *X_CB, K, dist),
                         &estimate);
    return estimate;
  }
};

BoardPoseEstimator::BoardPoseEstimator(const camera::PinholeCamera& camera,
                                       const BoardConfig& board, const BoardPoseOptions& options)
    : impl_(std::make_unique<Impl>(camera, board, options)) {}

BoardPoseEstimator::~BoardPoseEstimator() = default;
BoardPoseEstimator::BoardPoseEstimator(BoardPoseEstimator&&) noexcept = default;
BoardPoseEstimator& BoardPoseEstimator::operator=(BoardPoseEstimator&&) noexcept = default;

BoardDetection BoardPoseEstimator::Detect(const cv::Mat& image) const {
  return impl_->detector.Detect(image);
}

std::optional<BoardPoseEstimate> BoardPoseEstimator::EstimateFromDetection(
    const BoardDetection& detection) const {
  return EstimateFromDetection(detection, impl_->options.method);
}

std::optional<BoardPoseEstimate> BoardPoseEstimator::EstimateFromDetection(
    const BoardDetection& detection, BoardPoseMethod method) const {
  impl_->CheckDetection(detection);
  switch (method) {
    case BoardPoseMethod::kMarkerAverage:
      return impl_->MarkerAverage(detection);
    case BoardPoseMethod::kJointPnP:
      return impl_->JointPnP(detection);
  }
  GRASPOSE_THROW_ARG("method (" << static_cast<int>(method) << ") is not a BoardPoseMethod");
}

std::optional<BoardPoseEstimate> BoardPoseEstimator::Estimate(const cv::Mat& image) const {
  return EstimateFromDetection(Detect(image));
}

const camera::PinholeCamera& BoardPoseEstimator::camera() const { return impl_->camera; }
const BoardConfig& BoardPoseEstimator::board() const { return impl_->detector.board; }
const BoardPoseOptions& BoardPoseEstimator::options() const { return impl_->options; }

std::optional<BoardPoseEstimate> EstimateBoardPose(const cv::Mat& image,
                                                   const camera::PinholeCamera& camera,
                                                   const BoardConfig& board,
                                                   const BoardPoseOptions& options) {
  return BoardPoseEstimator(camera, board, options).Estimate(image);
}

}  // namespace graspose::rigid
