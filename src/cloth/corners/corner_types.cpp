#include "graspose/cloth/corners/corner_types.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"

namespace graspose::cloth {

namespace {

constexpr uint8_t kFold = 1;
constexpr uint8_t kPhysical = 2;

// The largest 8-connected part of a non-zero mask, as 255/0.
cv::Mat LargestComponent(const cv::Mat& band) {
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(band != 0, labels, stats, centroids, 8);
  int best = 0, best_area = 0;
  for (int k = 1; k < count; ++k) {
    const int area = stats.at<int>(k, cv::CC_STAT_AREA);
    if (area > best_area) best = k, best_area = area;
  }
  GRASPOSE_CHECK_ARG(best > 0, "TypeLateralCorners: the band is empty (no cloth in view)");
  return labels == best;
}

std::array<cv::Point, 2> Extremes(const cv::Mat& cloth) {
  std::vector<cv::Point> points;
  cv::findNonZero(cloth, points);
  int min_x = cloth.cols, max_x = -1;
  for (const cv::Point& p : points) min_x = std::min(min_x, p.x), max_x = std::max(max_x, p.x);
  std::array<cv::Point, 2> out;
  for (int s = 0; s < 2; ++s) {
    const int x = s == 0 ? min_x : max_x;
    std::vector<int> rows;
    for (const cv::Point& p : points)
      if (p.x == x) rows.push_back(p.y);
    std::sort(rows.begin(), rows.end());
    out[s] = cv::Point(x, rows[rows.size() / 2]);
  }
  return out;
}

double Norm(const cv::Point2d& v) { return std::hypot(v.x, v.y); }

// Follows physical pixels from `start`, continuing the current direction; at most `limit`
// pixels, bridging one-pixel gaps.
std::vector<cv::Point> TraceHem(const cv::Mat& labels, cv::Point start, cv::Point2d direction,
                                int limit, cv::Mat& visited) {
  std::vector<cv::Point> path{start};
  visited.at<uint8_t>(start) = 1;
  cv::Point current = start;
  while (static_cast<int>(path.size()) < limit) {
    if (path.size() >= 4) {
      const cv::Point2d d(current - path[path.size() - 4]);
      if (Norm(d) > 0) direction = d / Norm(d);
    }
    double best_score = -2.0;
    cv::Point best(-1, -1);
    for (int radius = 1; radius <= 2 && best.x < 0; ++radius) {
      for (int dy = -radius; dy <= radius; ++dy) {
        for (int dx = -radius; dx <= radius; ++dx) {
          if (std::max(std::abs(dx), std::abs(dy)) != radius) continue;
          const cv::Point q = current + cv::Point(dx, dy);
          if (q.x < 0 || q.y < 0 || q.x >= labels.cols || q.y >= labels.rows) continue;
          if (labels.at<uint8_t>(q) != kPhysical || visited.at<uint8_t>(q)) continue;
          const cv::Point2d step(dx, dy);
          const double score = step.dot(direction) / Norm(step);
          // Never turn back on itself.
          if (score > -0.2 && score > best_score) best_score = score, best = q;
        }
      }
    }
    if (best.x < 0) break;
    // Mark the pixels beside the step as visited so that a 2-px-wide edge is one path.
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const cv::Point q = current + cv::Point(dx, dy);
        if (q.x >= 0 && q.y >= 0 && q.x < labels.cols && q.y < labels.rows)
          visited.at<uint8_t>(q) = 1;
      }
    }
    current = best;
    visited.at<uint8_t>(current) = 1;
    path.push_back(current);
  }
  return path;
}

// The first point of `path` where it turns by more than `turn_deg` over `span` pixels each
// side, at or after `from`.
std::optional<cv::Point> FindTurn(const std::vector<cv::Point>& path, size_t from, int span,
                                  double turn_deg) {
  const double cos_limit = std::cos(turn_deg * M_PI / 180.0);
  const size_t s = static_cast<size_t>(span);
  for (size_t k = std::max(from, s); k + s < path.size(); ++k) {
    const cv::Point2d a(path[k] - path[k - s]), b(path[k + s] - path[k]);
    if (Norm(a) == 0 || Norm(b) == 0) continue;
    if (a.dot(b) / (Norm(a) * Norm(b)) < cos_limit) return path[k];
  }
  return std::nullopt;
}

LateralCorner TypeOne(Side side, cv::Point e, const cv::Mat& labels,
                      const cv::Mat& outline_distance, const CornerTypingConfig& config) {
  LateralCorner corner;
  corner.side = side;
  corner.pixel = e;
  const int r = config.outer_radius_px;
  const cv::Rect roi =
      cv::Rect(e.x - r, e.y - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, labels.cols, labels.rows);
  // The edge pixels of the annulus, near the cloth.
  cv::Mat annulus = cv::Mat::zeros(roi.size(), CV_8UC1);
  for (int y = roi.y; y < roi.br().y; ++y) {
    for (int x = roi.x; x < roi.br().x; ++x) {
      if (labels.at<uint8_t>(y, x) == 0) continue;
      const double d = std::hypot(x - e.x, y - e.y);
      if (d < config.inner_radius_px || d > config.outer_radius_px) continue;
      annulus.at<uint8_t>(y - roi.y, x - roi.x) = 255;
    }
  }
  cv::Mat parts;
  const int count = cv::connectedComponents(annulus, parts, 8, CV_32S);
  struct Part {
    std::vector<cv::Point> pixels;
  };
  std::vector<Part> found(static_cast<size_t>(std::max(0, count - 1)));
  for (int y = 0; y < parts.rows; ++y) {
    for (int x = 0; x < parts.cols; ++x) {
      const int k = parts.at<int>(y, x);
      if (k > 0) found[static_cast<size_t>(k - 1)].pixels.emplace_back(x + roi.x, y + roi.y);
    }
  }
  std::vector<std::vector<cv::Point>> edge_pixels;
  for (const Part& part : found) {
    if (static_cast<int>(part.pixels.size()) < config.min_edge_px) continue;
    CornerEdge edge;
    edge.pixels = static_cast<int>(part.pixels.size());
    int physical = 0, outline = 0;
    cv::Point2d sum(0, 0);
    for (const cv::Point& p : part.pixels) {
      physical += labels.at<uint8_t>(p) == kPhysical;
      outline += outline_distance.at<float>(p) <= config.outline_px;
      const cv::Point2d v(p - e);
      sum += v / std::max(1e-9, Norm(v));
    }
    edge.physical_fraction = static_cast<double>(physical) / edge.pixels;
    edge.physical = edge.physical_fraction >= config.physical_fraction;
    edge.on_outline = 2 * outline >= edge.pixels;
    edge.direction = Norm(sum) > 0 ? sum / Norm(sum) : cv::Point2d(0, 0);
    corner.edges.push_back(edge);
    edge_pixels.push_back(part.pixels);
  }

  int outline_edges = 0, physical_outline = 0;
  int inner_physical = -1;
  for (size_t k = 0; k < corner.edges.size(); ++k) {
    const CornerEdge& edge = corner.edges[k];
    if (edge.on_outline) {
      ++outline_edges;
      physical_outline += edge.physical;
    } else if (edge.physical &&
               (inner_physical < 0 || edge.pixels > corner.edges[inner_physical].pixels)) {
      inner_physical = static_cast<int>(k);
    }
  }
  // Traces the hem from the annulus pixel of edge `index` farthest from e.
  const auto trace = [&](int index) {
    const std::vector<cv::Point>& pixels = edge_pixels[static_cast<size_t>(index)];
    cv::Point start = pixels.front();
    for (const cv::Point& p : pixels)
      if (Norm(p - e) > Norm(start - e)) start = p;
    cv::Mat visited = cv::Mat::zeros(labels.size(), CV_8UC1);
    for (const cv::Point& p : pixels) visited.at<uint8_t>(p) = 1;
    const cv::Point2d direction = corner.edges[static_cast<size_t>(index)].direction;
    const std::vector<cv::Point> traced =
        TraceHem(labels, start, direction, config.trace_px, visited);
    corner.hem_path.push_back(e);
    corner.hem_path.insert(corner.hem_path.end(), traced.begin(), traced.end());
  };
  if (inner_physical >= 0 && outline_edges >= 1) {
    // Folded forward: the flap's hem lies inside the silhouette.
    trace(inner_physical);
    corner.corner_pixel = FindTurn(corner.hem_path, 2, config.turn_span_px, config.corner_turn_deg);
    corner.type = corner.corner_pixel ? CornerType::kForwardVisible : CornerType::kForwardHidden;
  } else if (outline_edges >= 2 && physical_outline == outline_edges) {
    // Two physical edges: a corner when they meet at an angle, else the hem.
    int first = -1, second = -1;
    for (size_t k = 0; k < corner.edges.size(); ++k) {
      if (!corner.edges[k].on_outline) continue;
      const int i = static_cast<int>(k);
      if (first < 0 || corner.edges[k].pixels > corner.edges[first].pixels) {
        second = first;
        first = i;
      } else if (second < 0 || corner.edges[k].pixels > corner.edges[second].pixels) {
        second = i;
      }
    }
    const cv::Point2d a = corner.edges[first].direction, b = corner.edges[second].direction;
    const double angle = std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI;
    if (angle <= config.max_corner_angle_deg) {
      corner.type = CornerType::kReal;
    } else {
      corner.type = CornerType::kHem;
      trace(a.y >= b.y ? first : second);
    }
  } else if (outline_edges >= 2) {
    corner.type = CornerType::kFoldedBackward;
  } else {
    corner.type = CornerType::kUnknown;
  }
  return corner;
}

void CheckImages(const cv::Mat& band, const cv::Mat& labels) {
  GRASPOSE_CHECK_ARG(!band.empty() && band.type() == CV_8UC1,
                     "TypeLateralCorners: the band must be a non-empty CV_8UC1 mask");
  GRASPOSE_CHECK_ARG(labels.type() == CV_8UC1 && labels.size() == band.size(),
                     "TypeLateralCorners: the labels must be CV_8UC1 of the band's size ("
                         << band.cols << " x " << band.rows << "), not " << labels.cols << " x "
                         << labels.rows);
}

}  // namespace

const char* SideName(Side side) { return side == Side::kLeft ? "left" : "right"; }

const char* CornerTypeName(CornerType type) {
  switch (type) {
    case CornerType::kReal:
      return "real";
    case CornerType::kFoldedBackward:
      return "backward";
    case CornerType::kForwardVisible:
      return "forward_visible";
    case CornerType::kForwardHidden:
      return "forward_hidden";
    case CornerType::kHem:
      return "hem";
    case CornerType::kUnknown:
      break;
  }
  return "unknown";
}

void CornerTypingConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      inner_radius_px >= 0 && inner_radius_px < outer_radius_px && outer_radius_px <= 100,
      "CornerTypingConfig: radii (" << inner_radius_px << ", " << outer_radius_px
                                    << ") must have 0 <= inner < outer <= 100");
  GRASPOSE_CHECK_ARG(min_edge_px >= 1 && min_edge_px <= 1000, "CornerTypingConfig: min_edge_px ("
                                                                  << min_edge_px
                                                                  << ") must be in [1, 1000]");
  GRASPOSE_CHECK_ARG(outline_px >= 0.5 && outline_px <= 10.0,
                     "CornerTypingConfig: outline_px (" << outline_px << ") must be in [0.5, 10]");
  GRASPOSE_CHECK_ARG(
      physical_fraction >= 0.0 && physical_fraction <= 1.0,
      "CornerTypingConfig: physical_fraction (" << physical_fraction << ") must be in [0, 1]");
  GRASPOSE_CHECK_ARG(max_corner_angle_deg >= 30.0 && max_corner_angle_deg <= 180.0,
                     "CornerTypingConfig: max_corner_angle_deg (" << max_corner_angle_deg
                                                                  << ") must be in [30, 180]");
  GRASPOSE_CHECK_ARG(trace_px >= 10 && trace_px <= 2000,
                     "CornerTypingConfig: trace_px (" << trace_px << ") must be in [10, 2000]");
  GRASPOSE_CHECK_ARG(
      corner_turn_deg >= 10.0 && corner_turn_deg <= 170.0,
      "CornerTypingConfig: corner_turn_deg (" << corner_turn_deg << ") must be in [10, 170]");
  GRASPOSE_CHECK_ARG(turn_span_px >= 2 && turn_span_px <= 50, "CornerTypingConfig: turn_span_px ("
                                                                  << turn_span_px
                                                                  << ") must be in [2, 50]");
}

cv::Point LateralCorner::GraspPixel() const {
  if (type == CornerType::kForwardVisible && corner_pixel) return *corner_pixel;
  return pixel;
}

std::array<cv::Point, 2> LateralExtremes(const cv::Mat& band) {
  GRASPOSE_CHECK_ARG(!band.empty() && band.type() == CV_8UC1,
                     "LateralExtremes: the band must be a non-empty CV_8UC1 mask");
  return Extremes(LargestComponent(band));
}

std::array<LateralCorner, 2> TypeLateralCorners(const cv::Mat& band, const cv::Mat& labels,
                                                const CornerTypingConfig& config) {
  config.ValidateOrThrow();
  CheckImages(band, labels);
  const cv::Mat cloth = LargestComponent(band);
  const std::array<cv::Point, 2> extremes = Extremes(cloth);
  // Distance of each pixel to the background (0 outside the cloth): the silhouette test. The
  // image border counts as background.
  cv::Mat padded;
  cv::copyMakeBorder(cloth, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::Mat distance;
  cv::distanceTransform(padded, distance, cv::DIST_L2, 3);
  distance = distance(cv::Rect(1, 1, cloth.cols, cloth.rows)).clone();
  return {TypeOne(Side::kLeft, extremes[0], labels, distance, config),
          TypeOne(Side::kRight, extremes[1], labels, distance, config)};
}

cv::Mat EdgeLabelImage(const cv::Size& size, const std::vector<cv::Point>& pixels,
                       const std::vector<uint8_t>& physical) {
  GRASPOSE_CHECK_ARG(
      pixels.size() == physical.size(),
      "EdgeLabelImage: " << pixels.size() << " pixels but " << physical.size() << " decisions");
  cv::Mat labels = cv::Mat::zeros(size, CV_8UC1);
  for (size_t k = 0; k < pixels.size(); ++k)
    labels.at<uint8_t>(pixels[k]) = physical[k] ? kPhysical : kFold;
  return labels;
}

nlohmann::json ToJson(const LateralCorner& corner) {
  nlohmann::json edges = nlohmann::json::array();
  for (const CornerEdge& edge : corner.edges) {
    edges.push_back({{"pixels", edge.pixels},
                     {"physical_fraction", edge.physical_fraction},
                     {"physical", edge.physical},
                     {"on_outline", edge.on_outline}});
  }
  const cv::Point grasp = corner.GraspPixel();
  nlohmann::json out = {
      {"side", SideName(corner.side)},       {"pixel", {corner.pixel.x, corner.pixel.y}},
      {"type", CornerTypeName(corner.type)}, {"edges", edges},
      {"grasp_pixel", {grasp.x, grasp.y}},   {"hem_path_px", corner.hem_path.size()}};
  out["corner_pixel"] = corner.corner_pixel
                            ? nlohmann::json{corner.corner_pixel->x, corner.corner_pixel->y}
                            : nlohmann::json(nullptr);
  return out;
}

void DrawLateralCorners(cv::Mat& overlay_bgr, const std::array<LateralCorner, 2>& corners) {
  GRASPOSE_CHECK_ARG(overlay_bgr.type() == CV_8UC3,
                     "DrawLateralCorners: the overlay must be CV_8UC3");
  for (const LateralCorner& corner : corners) {
    cv::Scalar colour(200, 200, 200);
    switch (corner.type) {
      case CornerType::kReal:
        colour = cv::Scalar(80, 255, 80);
        break;
      case CornerType::kFoldedBackward:
        colour = cv::Scalar(255, 160, 60);
        break;
      case CornerType::kForwardVisible:
        colour = cv::Scalar(60, 220, 255);
        break;
      case CornerType::kForwardHidden:
        colour = cv::Scalar(255, 80, 255);
        break;
      case CornerType::kHem:
        colour = cv::Scalar(40, 160, 255);
        break;
      case CornerType::kUnknown:
        break;
    }
    for (size_t k = 1; k < corner.hem_path.size(); ++k)
      cv::line(overlay_bgr, corner.hem_path[k - 1], corner.hem_path[k], colour, 1, cv::LINE_AA);
    cv::circle(overlay_bgr, corner.pixel, 9, colour, 2, cv::LINE_AA);
    if (corner.corner_pixel)
      cv::drawMarker(overlay_bgr, *corner.corner_pixel, colour, cv::MARKER_CROSS, 12, 2);
    const std::string name = CornerTypeName(corner.type);
    int baseline = 0;
    const cv::Size text = cv::getTextSize(name, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &baseline);
    const int x = corner.side == Side::kLeft
                      ? std::max(0, corner.pixel.x - 12 - text.width)
                      : std::min(overlay_bgr.cols - text.width, corner.pixel.x + 12);
    cv::putText(overlay_bgr, name, cv::Point(x, corner.pixel.y + 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                colour, 1, cv::LINE_AA);
  }
}

}  // namespace graspose::cloth
