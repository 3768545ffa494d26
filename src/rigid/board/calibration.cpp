#include "graspose/rigid/board/calibration.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/io/config_archive.h"

namespace graspose::rigid {
namespace {

constexpr core::EnumName<LensModel> kLensModelNames[] = {{LensModel::kStandard, "standard"},
                                                         {LensModel::kRadial, "radial"},
                                                         {LensModel::kK1K2, "k1k2"},
                                                         {LensModel::kRational, "rational"}};

// Every status a frame can end with, in the order of the steps.
const std::vector<std::string>& Statuses() {
  static const std::vector<std::string> kStatuses = {
      "used", "no_board", "few_points", "blurred", "duplicate", "not_selected", "outlier"};
  return kStatuses;
}

int CalibrationFlags(LensModel model) {
  switch (model) {
    case LensModel::kStandard:
      return 0;
    case LensModel::kRadial:
      return cv::CALIB_ZERO_TANGENT_DIST;
    case LensModel::kK1K2:
      return cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3;
    case LensModel::kRational:
      return cv::CALIB_RATIONAL_MODEL;
  }
  return 0;
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(middle),
                   values.end());
  return values[middle];
}

// Variance of the Laplacian of `grey` inside the convex hull of `points`. The Laplacian is taken
// over the hull's bounding box only (a view into `grey`, so OpenCV reads the pixels around it
// as the whole image's filter would).
double Sharpness(const cv::Mat& grey, const std::vector<Eigen::Vector2d>& points) {
  std::vector<cv::Point> pixels;
  pixels.reserve(points.size());
  for (const Eigen::Vector2d& p : points) {
    pixels.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  }
  std::vector<cv::Point> hull;
  cv::convexHull(pixels, hull);
  const cv::Rect box = cv::boundingRect(hull) & cv::Rect(0, 0, grey.cols, grey.rows);
  if (box.empty()) return 0.0;
  for (cv::Point& corner : hull) corner -= box.tl();
  cv::Mat mask(box.size(), CV_8UC1, cv::Scalar(0));
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  cv::Mat laplacian;
  cv::Laplacian(grey(box), laplacian, CV_64F);
  cv::Scalar mean, deviation;
  cv::meanStdDev(laplacian, mean, deviation, mask);
  return deviation[0] * deviation[0];
}

// The index of the coverage-grid cell (row-major) that pixel `p` of a `size` image falls in.
int CoverageCell(const Eigen::Vector2d& p, const cv::Size& size, const CalibrationConfig& config) {
  const int cx = std::clamp(static_cast<int>(p.x() / size.width * config.coverage_cells_x), 0,
                            config.coverage_cells_x - 1);
  const int cy = std::clamp(static_cast<int>(p.y() / size.height * config.coverage_cells_y), 0,
                            config.coverage_cells_y - 1);
  return cy * config.coverage_cells_x + cx;
}

// The mean distance (px) between the points two views share, or infinity when they share
// fewer than half of the smaller view's points.
double SharedPointDistance(const CalibrationView& a, const CalibrationView& b) {
  std::map<int, size_t> index_of;
  for (size_t i = 0; i < b.point_ids.size(); ++i) index_of[b.point_ids[i]] = i;
  double sum = 0.0;
  size_t shared = 0;
  for (size_t i = 0; i < a.point_ids.size(); ++i) {
    const auto it = index_of.find(a.point_ids[i]);
    if (it == index_of.end()) continue;
    sum += (a.points_px[i] - b.points_px[it->second]).norm();
    ++shared;
  }
  const size_t smaller = std::min(a.point_ids.size(), b.point_ids.size());
  if (shared == 0 || 2 * shared < smaller) return std::numeric_limits<double>::infinity();
  return sum / static_cast<double>(shared);
}

struct Solution {
  camera::Intrinsics intrinsics;
  double rms_px = 0.0;
  std::vector<double> view_rms_px;
  std::vector<double> view_max_px;
  cv::Mat std_intrinsics;
};

Solution SolveCamera(const std::vector<const CalibrationView*>& views, const cv::Size& size,
                     LensModel model) {
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  for (const CalibrationView* view : views) {
    std::vector<cv::Point3f> object;
    std::vector<cv::Point2f> image;
    for (size_t i = 0; i < view->points_B.size(); ++i) {
      object.emplace_back(static_cast<float>(view->points_B[i].x()),
                          static_cast<float>(view->points_B[i].y()),
                          static_cast<float>(view->points_B[i].z()));
      image.emplace_back(static_cast<float>(view->points_px[i].x()),
                         static_cast<float>(view->points_px[i].y()));
    }
    object_points.push_back(std::move(object));
    image_points.push_back(std::move(image));
  }
  cv::Mat K, D, std_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  Solution solution;
  solution.rms_px = cv::calibrateCamera(
      object_points, image_points, size, K, D, rvecs, tvecs, solution.std_intrinsics,
      std_extrinsics, per_view, CalibrationFlags(model),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  solution.intrinsics.width_px = size.width;
  solution.intrinsics.height_px = size.height;
  solution.intrinsics.fx = K.at<double>(0, 0);
  solution.intrinsics.fy = K.at<double>(1, 1);
  solution.intrinsics.cx = K.at<double>(0, 2);
  solution.intrinsics.cy = K.at<double>(1, 2);
  const int count = static_cast<int>(D.total());
  const int used = count >= 8 ? 8 : 5;
  solution.intrinsics.distortion = camera::Distortion::FromVector(D.ptr<double>(), used);
  for (size_t v = 0; v < views.size(); ++v) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[v], rvecs[v], tvecs[v], K, D, projected);
    double sum = 0.0, largest = 0.0;
    for (size_t i = 0; i < projected.size(); ++i) {
      const double error = cv::norm(projected[i] - image_points[v][i]);
      sum += error * error;
      largest = std::max(largest, error);
    }
    solution.view_rms_px.push_back(std::sqrt(sum / static_cast<double>(projected.size())));
    solution.view_max_px.push_back(largest);
  }
  return solution;
}

}  // namespace

std::string LensModelName(LensModel model) {
  return core::EnumNameOf(kLensModelNames, model, "LensModel");
}

LensModel ParseLensModel(const std::string& text) {
  return core::ParseEnumName(kLensModelNames, text, "lens model");
}

void CalibrationConfig::ValidateOrThrow() const {
  detection.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(min_points_per_view >= 4 && min_points_per_view <= 10000,
                     "min_points_per_view (" << min_points_per_view << ") must be in [4, 10000]");
  GRASPOSE_CHECK_ARG(min_views >= 2 && min_views <= 1000,
                     "min_views (" << min_views << ") must be in [2, 1000]");
  GRASPOSE_CHECK_ARG(
      max_views >= min_views && max_views <= 1000,
      "max_views (" << max_views << ") must be in [min_views = " << min_views << ", 1000]");
  GRASPOSE_CHECK_ARG(std::isfinite(blur_fraction) && blur_fraction >= 0 && blur_fraction <= 1,
                     "blur_fraction (" << blur_fraction << ") must be in [0, 1]");
  GRASPOSE_CHECK_ARG(std::isfinite(duplicate_px) && duplicate_px >= 0,
                     "duplicate_px (" << duplicate_px << ") must be finite and >= 0");
  GRASPOSE_CHECK_ARG(coverage_cells_x >= 1 && coverage_cells_x <= 100 && coverage_cells_y >= 1 &&
                         coverage_cells_y <= 100,
                     "coverage_cells_x, coverage_cells_y (" << coverage_cells_x << ", "
                                                            << coverage_cells_y
                                                            << ") must be in [1, 100]");
  GRASPOSE_CHECK_ARG(std::isfinite(outlier_factor) && outlier_factor > 1,
                     "outlier_factor (" << outlier_factor << ") must be finite and > 1");
  LensModelName(model);  // Throws for a value outside the enum.
}

template <typename Archive>
void Serialize(Archive& a, CalibrationConfig& c) {
  a.Object("detection", c.detection);
  a.Field("min_points_per_view", c.min_points_per_view);
  a.Field("min_views", c.min_views);
  a.Field("max_views", c.max_views);
  a.Field("blur_fraction", c.blur_fraction);
  a.Field("duplicate_px", c.duplicate_px);
  a.Field("coverage_cells_x", c.coverage_cells_x);
  a.Field("coverage_cells_y", c.coverage_cells_y);
  a.Field("outlier_factor", c.outlier_factor);
  a.Enum("model", c.model, kLensModelNames, "lens model");
}
GRASPOSE_INSTANTIATE_SERIALIZE(CalibrationConfig);

nlohmann::json ToJson(const CalibrationConfig& config) { return io::WriteConfig(config); }

CalibrationConfig CalibrationConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<CalibrationConfig>(json, source);
}

struct CameraCalibrator::State {
  BoardConfig board;
  CalibrationConfig config;
  std::vector<Eigen::Vector3d> charuco_corners_B;
  std::map<int, std::array<Eigen::Vector3d, 4>> marker_corners_B;
  std::vector<CalibrationView> views;
  cv::Size size;
  std::string first_name;
  int64_t with_board = 0;
};

CameraCalibrator::CameraCalibrator(const BoardConfig& board, const CalibrationConfig& config)
    : state_(std::make_unique<State>()) {
  board.ValidateOrThrow();
  config.ValidateOrThrow();
  LoadBoardDictionaryInfo(board);
  state_->board = board;
  state_->config = config;
  state_->charuco_corners_B = BoardCharucoCorners(board);
  state_->marker_corners_B = BoardMarkerCorners(board);
}

CameraCalibrator::~CameraCalibrator() = default;

int64_t CameraCalibrator::frames() const { return static_cast<int64_t>(state_->views.size()); }
int64_t CameraCalibrator::frames_with_board() const { return state_->with_board; }

void CameraCalibrator::AddFrame(const cv::Mat& image, const std::string& name, int64_t index) {
  GRASPOSE_CHECK_ARG(!image.empty(), name << ": the image is empty");
  if (state_->views.empty()) {
    state_->size = image.size();
    state_->first_name = name;
  }
  GRASPOSE_CHECK_ARG(image.size() == state_->size,
                     name << " is " << image.cols << " x " << image.rows << " px but "
                          << state_->first_name << " is " << state_->size.width << " x "
                          << state_->size.height
                          << " px: mixed image sizes; calibrate one camera at one resolution");
  CalibrationView view;
  view.name = name;
  view.index = index;
  const BoardDetection detection = DetectBoard(image, state_->board, state_->config.detection);
  if (state_->board.type == BoardType::kCharuco) {
    for (const CharucoCornerDetection& corner : detection.charuco_corners) {
      view.point_ids.push_back(corner.id);
      view.points_B.push_back(state_->charuco_corners_B[static_cast<size_t>(corner.id)]);
      view.points_px.push_back(corner.position_px);
    }
  } else {
    for (const MarkerDetection& marker : detection.markers) {
      const auto& corners_B = state_->marker_corners_B.at(marker.id);
      for (int k = 0; k < 4; ++k) {
        view.point_ids.push_back(marker.id * 4 + k);
        view.points_B.push_back(corners_B[static_cast<size_t>(k)]);
        view.points_px.push_back(marker.corners_px[static_cast<size_t>(k)]);
      }
    }
  }
  if (detection.markers.empty()) {
    view.status = "no_board";
  } else if (static_cast<int>(view.point_ids.size()) < state_->config.min_points_per_view) {
    view.status = "few_points";
  } else {
    cv::Mat grey;
    if (image.channels() == 1) {
      grey = image;
    } else {
      cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
    }
    view.sharpness = Sharpness(grey, view.points_px);
    view.status = "candidate";
    ++state_->with_board;
  }
  if (view.status != "candidate") {
    view.point_ids.clear();
    view.points_B.clear();
    view.points_px.clear();
  }
  state_->views.push_back(std::move(view));
}

CalibrationResult CameraCalibrator::Solve() const {
  const CalibrationConfig& config = state_->config;
  CalibrationResult result;
  result.model = config.model;
  result.views = state_->views;
  std::vector<CalibrationView>& views = result.views;
  const auto count_of = [&](const std::string& status) {
    return std::count_if(views.begin(), views.end(),
                         [&](const CalibrationView& v) { return v.status == status; });
  };
  const auto describe_counts = [&] {
    std::ostringstream text;
    text << views.size() << (views.size() == 1 ? " frame" : " frames");
    for (const std::string& status : Statuses()) {
      if (status == "used") continue;
      const int64_t n = count_of(status);
      if (n > 0) text << ", " << n << " " << status;
    }
    return text.str();
  };
  GRASPOSE_CHECK_RUNTIME(!views.empty(), "calibration: no frames were given");
  GRASPOSE_CHECK_RUNTIME(count_of("no_board") < static_cast<int64_t>(views.size()),
                         "board not found in any of the "
                             << views.size() << " frames: check the board file ("
                             << ToJson(state_->board).dump() << ") against the printed board");

  // 2. Blur, relative to the median frame with a board.
  std::vector<double> sharpness;
  for (const CalibrationView& view : views) {
    if (view.status == "candidate") sharpness.push_back(view.sharpness);
  }
  const double threshold = config.blur_fraction * Median(sharpness);
  for (CalibrationView& view : views) {
    if (view.status == "candidate" && view.sharpness < threshold) view.status = "blurred";
  }
  // 3. Duplicates of a view kept before.
  std::vector<size_t> kept;
  for (size_t i = 0; i < views.size(); ++i) {
    if (views[i].status != "candidate") continue;
    bool duplicate = false;
    for (const size_t k : kept) {
      if (SharedPointDistance(views[i], views[k]) < config.duplicate_px) {
        duplicate = true;
        break;
      }
    }
    if (duplicate) {
      views[i].status = "duplicate";
    } else {
      kept.push_back(i);
    }
  }
  // 4. Coverage-greedy selection.
  const cv::Size size = state_->size;
  const auto cell_of = [&](const Eigen::Vector2d& p) { return CoverageCell(p, size, config); };
  std::vector<double> coverage(
      static_cast<size_t>(config.coverage_cells_x * config.coverage_cells_y), 0.0);
  std::vector<size_t> selected;
  std::vector<bool> taken(kept.size(), false);
  while (static_cast<int>(selected.size()) < config.max_views && selected.size() < kept.size()) {
    double best_score = -1.0;
    size_t best = 0;
    for (size_t k = 0; k < kept.size(); ++k) {
      if (taken[k]) continue;
      std::map<int, int> cells;
      for (const Eigen::Vector2d& p : views[kept[k]].points_px) ++cells[cell_of(p)];
      double score = 0.0;
      for (const auto& [cell, n] : cells)
        score += 1.0 / (1.0 + coverage[static_cast<size_t>(cell)]);
      if (score > best_score) {
        best_score = score;
        best = k;
      }
    }
    taken[best] = true;
    selected.push_back(kept[best]);
    for (const Eigen::Vector2d& p : views[kept[best]].points_px) {
      coverage[static_cast<size_t>(cell_of(p))] += 1.0;
    }
  }
  for (size_t k = 0; k < kept.size(); ++k) {
    if (!taken[k]) views[kept[k]].status = "not_selected";
  }
  std::sort(selected.begin(), selected.end());
  GRASPOSE_CHECK_RUNTIME(
      static_cast<int>(selected.size()) >= config.min_views,
      "only " << selected.size() << (selected.size() == 1 ? " usable view (" : " usable views (")
              << describe_counts() << "); calibration needs at least " << config.min_views
              << ": add views of the board from other angles and distances");

  // 5. Solve, drop outlier views, solve again.
  const auto pointers = [&](const std::vector<size_t>& indices) {
    std::vector<const CalibrationView*> out;
    for (const size_t i : indices) out.push_back(&views[i]);
    return out;
  };
  Solution solution = SolveCamera(pointers(selected), size, config.model);
  const double limit = std::max(1.0, config.outlier_factor * Median(solution.view_rms_px));
  std::vector<size_t> inliers;
  for (size_t s = 0; s < selected.size(); ++s) {
    if (solution.view_rms_px[s] <= limit) inliers.push_back(selected[s]);
  }
  if (inliers.size() < selected.size() && static_cast<int>(inliers.size()) >= config.min_views) {
    for (size_t s = 0; s < selected.size(); ++s) {
      if (solution.view_rms_px[s] > limit) {
        views[selected[s]].status = "outlier";
        views[selected[s]].rms_px = solution.view_rms_px[s];
        views[selected[s]].max_px = solution.view_max_px[s];
      }
    }
    solution = SolveCamera(pointers(inliers), size, config.model);
    selected = inliers;
  }
  for (size_t s = 0; s < selected.size(); ++s) {
    CalibrationView& view = views[selected[s]];
    view.status = "used";
    view.rms_px = solution.view_rms_px[s];
    view.max_px = solution.view_max_px[s];
  }
  result.intrinsics = solution.intrinsics;
  result.rms_px = solution.rms_px;
  const auto deviation = [&](int i) {
    return solution.std_intrinsics.empty() ? 0.0 : solution.std_intrinsics.at<double>(i);
  };
  result.fx_std = deviation(0);
  result.fy_std = deviation(1);
  result.cx_std = deviation(2);
  result.cy_std = deviation(3);
  for (const std::string& status : Statuses()) result.counts[status] = count_of(status);
  return result;
}

nlohmann::json ToJson(const CalibrationResult& result) {
  const camera::Intrinsics& K = result.intrinsics;
  nlohmann::json views = nlohmann::json::array();
  for (const CalibrationView& view : result.views) {
    nlohmann::json entry = {{"name", view.name},
                            {"index", view.index},
                            {"status", view.status},
                            {"points", view.point_ids.size()},
                            {"sharpness", view.sharpness}};
    if (view.status == "used" || view.status == "outlier") {
      entry["rms_px"] = view.rms_px;
      entry["max_px"] = view.max_px;
    }
    views.push_back(entry);
  }
  const std::array<double, 8> distortion = K.distortion.ToArray();
  return {{"width_px", K.width_px},
          {"height_px", K.height_px},
          {"fx", K.fx},
          {"fy", K.fy},
          {"cx", K.cx},
          {"cy", K.cy},
          {"distortion", distortion},
          {"model", LensModelName(result.model)},
          {"rms_px", result.rms_px},
          {"std_px",
           {{"fx", result.fx_std},
            {"fy", result.fy_std},
            {"cx", result.cx_std},
            {"cy", result.cy_std}}},
          {"counts", result.counts},
          {"views", views}};
}

cv::Mat DrawCalibrationCoverage(const CalibrationResult& result, const CalibrationConfig& config,
                                int max_width_px) {
  const int width = result.intrinsics.width_px;
  const int height = result.intrinsics.height_px;
  GRASPOSE_CHECK_ARG(width > 0 && height > 0,
                     "DrawCalibrationCoverage: the result has no image size");
  const double scale = std::min(1.0, static_cast<double>(max_width_px) * 0.7 / width);
  const int w = std::max(1, static_cast<int>(std::lround(width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(height * scale)));
  const int panel = std::max(240, w * 3 / 7);
  cv::Mat canvas(h + 40, w + panel, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat image = canvas(cv::Rect(0, 40, w, h));
  // Cells shaded by their points.
  std::vector<int> cells(static_cast<size_t>(config.coverage_cells_x * config.coverage_cells_y), 0);
  int most = 1;
  std::vector<const CalibrationView*> used;
  for (const CalibrationView& view : result.views) {
    if (view.status != "used" && view.status != "outlier") continue;
    used.push_back(&view);
    if (view.status != "used") continue;
    for (const Eigen::Vector2d& p : view.points_px) {
      const int cell = CoverageCell(p, cv::Size(width, height), config);
      most = std::max(most, ++cells[static_cast<size_t>(cell)]);
    }
  }
  for (int cy = 0; cy < config.coverage_cells_y; ++cy) {
    for (int cx = 0; cx < config.coverage_cells_x; ++cx) {
      const int n = cells[static_cast<size_t>(cy * config.coverage_cells_x + cx)];
      const int grey = 255 - static_cast<int>(std::lround(110.0 * n / most));
      const cv::Rect cell(
          cx * w / config.coverage_cells_x, cy * h / config.coverage_cells_y,
          (cx + 1) * w / config.coverage_cells_x - cx * w / config.coverage_cells_x,
          (cy + 1) * h / config.coverage_cells_y - cy * h / config.coverage_cells_y);
      cv::rectangle(image, cell, n == 0 ? cv::Scalar(200, 200, 255) : cv::Scalar::all(grey),
                    cv::FILLED);
      cv::rectangle(image, cell, cv::Scalar::all(170), 1);
    }
  }
  // Points, a hue per view.
  for (size_t v = 0; v < used.size(); ++v) {
    cv::Mat hsv(
        1, 1, CV_8UC3,
        cv::Scalar(static_cast<double>(v * 180 / std::max<size_t>(1, used.size())), 230, 200));
    cv::Mat bgr;
    cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
    const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
    const bool outlier = used[v]->status == "outlier";
    for (const Eigen::Vector2d& p : used[v]->points_px) {
      const cv::Point at(static_cast<int>(std::lround(p.x() * scale)),
                         static_cast<int>(std::lround(p.y() * scale)));
      if (outlier) {
        cv::drawMarker(image, at, cv::Scalar(0, 0, 255), cv::MARKER_TILTED_CROSS, 6, 1);
      } else {
        cv::circle(image, at, 2, cv::Scalar(c[0], c[1], c[2]), cv::FILLED, cv::LINE_AA);
      }
    }
  }
  std::ostringstream title;
  title << result.counts.at("used") << " views of " << result.views.size() << " frames, RMS "
        << core::Fixed(result.rms_px, 3) << " px; light red: cells without points";
  cv::putText(canvas, title.str(), cv::Point(8, 26), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Per-view RMS bars.
  double largest = 1e-9;
  for (const CalibrationView* view : used) largest = std::max(largest, view->rms_px);
  const int x0 = w + 16;
  const int bar_width = panel - 90;
  const int row =
      std::max(3, std::min(18, (h - 20) / std::max<int>(1, static_cast<int>(used.size()))));
  cv::putText(canvas, "RMS per view (px)", cv::Point(x0, 56), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (size_t v = 0; v < used.size(); ++v) {
    const int y = 66 + static_cast<int>(v) * row;
    if (y + row > canvas.rows) break;
    const int length = static_cast<int>(std::lround(bar_width * used[v]->rms_px / largest));
    const bool outlier = used[v]->status == "outlier";
    cv::rectangle(canvas, cv::Rect(x0, y, std::max(1, length), std::max(2, row - 2)),
                  outlier ? cv::Scalar(0, 0, 230) : cv::Scalar(180, 120, 40), cv::FILLED);
    if (row >= 12) {
      cv::putText(canvas, core::Fixed(used[v]->rms_px, 2), cv::Point(x0 + length + 4, y + row - 4),
                  cv::FONT_HERSHEY_SIMPLEX, 0.35, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  return canvas;
}

}  // namespace graspose::rigid
