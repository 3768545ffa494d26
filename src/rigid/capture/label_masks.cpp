#include "label_masks_internal.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <set>

#include "graspose/core/math.h"
#include "graspose/geometry/pose_metrics.h"

namespace graspose::rigid::internal {
namespace {

// Box corners or mesh vertices closer to the camera plane than this (m) make a frame unusable
// (the object reaches behind the camera) or are left out of a mesh mask: their projections
// would explode. Real captures keep the object tens of centimetres away.
constexpr double kMinDepthM = 0.01;
// Fixed-point bits of the polygon vertices given to cv::fillConvexPoly (1/16 px).
constexpr int kPolygonShiftBits = 4;
// The mask canvas extends at most this many image sizes beyond each image border, so that
// px_count_all counts the silhouette outside the image too (as bop_toolkit does).
constexpr int kCanvasBorderImages = 2;
// Meshes with more vertices get their diameter from extreme vertices only (see MeshDiameter).
constexpr Eigen::Index kExactDiameterMaxVertices = 20000;

// The largest distance between mesh vertices (m). Exact up to kExactDiameterMaxVertices
// vertices; beyond, over the vertices that are extreme along 2000 directions spread over the
// sphere (a lower bound that is within a fraction of a percent for real object meshes).
double MeshDiameter(const Eigen::Matrix3Xd& vertices) {
  if (vertices.cols() <= kExactDiameterMaxVertices) return geometry::PointSetDiameter(vertices);
  constexpr int kDirections = 2000;
  std::set<Eigen::Index> extreme;
  const double golden = core::kPi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < kDirections; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / kDirections;
    const double r = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d direction(r * std::cos(golden * k), r * std::sin(golden * k), z);
    Eigen::Index best = 0;
    (direction.transpose() * vertices).maxCoeff(&best);
    extreme.insert(best);
  }
  Eigen::Matrix3Xd points(3, static_cast<Eigen::Index>(extreme.size()));
  Eigen::Index column = 0;
  for (Eigen::Index index : extreme) points.col(column++) = vertices.col(index);
  return geometry::PointSetDiameter(points);
}

// Projects with the written images' pinhole camera (no distortion).
Eigen::Vector2d ProjectPinhole(const camera::Intrinsics& k, const Eigen::Vector3d& p_C) {
  return {k.fx * p_C.x() / p_C.z() + k.cx, k.fy * p_C.y() / p_C.z() + k.cy};
}

cv::Point FixedPoint(const Eigen::Vector2d& pixel, const cv::Point& origin) {
  constexpr double kScale = 1 << kPolygonShiftBits;
  return cv::Point(static_cast<int>(std::lround((pixel.x() - origin.x) * kScale)),
                   static_cast<int>(std::lround((pixel.y() - origin.y) * kScale)));
}

// Pixel column (or row) whose pixel contains the continuous coordinate (pixel centres at
// integers, a pixel covering [c - 0.5, c + 0.5)).
int PixelOf(double coordinate) { return static_cast<int>(std::floor(coordinate + 0.5)); }

}  // namespace

io::BopObjectInfo ObjectInfo(const ObjectConfig& object, const std::optional<io::Mesh>& mesh,
                             int obj_id) {
  io::BopObjectInfo info;
  info.obj_id = obj_id;
  if (mesh.has_value()) {
    const Eigen::Vector3d min_m = mesh->vertices.rowwise().minCoeff();
    const Eigen::Vector3d max_m = mesh->vertices.rowwise().maxCoeff();
    info.min_m = min_m;
    info.size_m = max_m - min_m;
    info.diameter_m = MeshDiameter(mesh->vertices);
  } else {
    const geometry::Box3 box = object.Box();
    info.min_m = box.min_O;
    info.size_m = box.Size();
    info.diameter_m = box.Diameter();
  }
  return info;
}

// The mask and gt info of the object at X_CO in the written image, or nullopt when the object
// is out of view (nothing of it inside the image, or its box reaches behind the camera).
std::optional<std::pair<cv::Mat, io::BopGtInfo>> RenderMask(const camera::Intrinsics& k,
                                                            const ObjectShape& shape,
                                                            const geometry::RigidTransform& X_CO) {
  const Eigen::Matrix<double, 3, 8> corners_C = X_CO.TransformPoints(shape.corners_O);
  if (corners_C.row(2).minCoeff() < kMinDepthM) return std::nullopt;
  Eigen::Matrix<double, 2, 8> corners_px;
  for (int i = 0; i < 8; ++i) corners_px.col(i) = ProjectPinhole(k, corners_C.col(i));

  io::BopGtInfo info;
  // Thesis: the 2D box is the bounds of the projected 3D box.
  const int x0 = PixelOf(corners_px.row(0).minCoeff());
  const int x1 = PixelOf(corners_px.row(0).maxCoeff());
  const int y0 = PixelOf(corners_px.row(1).minCoeff());
  const int y1 = PixelOf(corners_px.row(1).maxCoeff());
  info.bbox_obj = {x0, y0, x1 - x0 + 1, y1 - y0 + 1};

  // The silhouette's extent: the box's, or the mesh's (which may stick out of the box).
  Eigen::Matrix2Xd mesh_px;
  std::vector<bool> mesh_vertex_ok;
  double u_min = corners_px.row(0).minCoeff(), u_max = corners_px.row(0).maxCoeff();
  double v_min = corners_px.row(1).minCoeff(), v_max = corners_px.row(1).maxCoeff();
  if (shape.mesh.has_value()) {
    const Eigen::Matrix3Xd vertices_C = X_CO.TransformPoints(shape.mesh->vertices);
    mesh_px.resize(2, vertices_C.cols());
    mesh_vertex_ok.assign(static_cast<size_t>(vertices_C.cols()), false);
    for (Eigen::Index i = 0; i < vertices_C.cols(); ++i) {
      if (vertices_C(2, i) < kMinDepthM) continue;
      mesh_vertex_ok[static_cast<size_t>(i)] = true;
      mesh_px.col(i) = ProjectPinhole(k, vertices_C.col(i));
      u_min = std::min(u_min, mesh_px(0, i));
      u_max = std::max(u_max, mesh_px(0, i));
      v_min = std::min(v_min, mesh_px(1, i));
      v_max = std::max(v_max, mesh_px(1, i));
    }
  }
  // Canvas: the image plus the silhouette's extent, at most kCanvasBorderImages beyond.
  const int border_x = kCanvasBorderImages * k.width_px;
  const int border_y = kCanvasBorderImages * k.height_px;
  const auto clamp = [](double value, int low, int high) {
    return static_cast<int>(std::clamp(value, static_cast<double>(low), static_cast<double>(high)));
  };
  const int canvas_x0 = std::min(0, clamp(std::floor(u_min), -border_x, 0));
  const int canvas_y0 = std::min(0, clamp(std::floor(v_min), -border_y, 0));
  const int canvas_x1 =
      std::max(k.width_px, clamp(std::ceil(u_max) + 1, k.width_px, k.width_px + border_x));
  const int canvas_y1 =
      std::max(k.height_px, clamp(std::ceil(v_max) + 1, k.height_px, k.height_px + border_y));
  cv::Mat canvas = cv::Mat::zeros(canvas_y1 - canvas_y0, canvas_x1 - canvas_x0, CV_8UC1);
  const cv::Point origin(canvas_x0, canvas_y0);

  if (shape.mesh.has_value()) {
    const Eigen::Matrix3Xi& triangles = shape.mesh->triangles;
    for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
      cv::Point points[3];
      bool ok = true;
      for (int j = 0; j < 3; ++j) {
        const int vertex = triangles(j, t);
        if (!mesh_vertex_ok[static_cast<size_t>(vertex)]) {
          ok = false;
          break;
        }
        points[j] = FixedPoint(mesh_px.col(vertex), origin);
      }
      if (ok) cv::fillConvexPoly(canvas, points, 3, cv::Scalar(255), cv::LINE_8, kPolygonShiftBits);
    }
  } else {
    std::vector<cv::Point> points;
    for (int i = 0; i < 8; ++i) points.push_back(FixedPoint(corners_px.col(i), origin));
    std::vector<cv::Point> hull;
    cv::convexHull(points, hull);
    cv::fillConvexPoly(canvas, hull, cv::Scalar(255), cv::LINE_8, kPolygonShiftBits);
  }

  info.px_count_all = cv::countNonZero(canvas);
  cv::Mat mask = canvas(cv::Rect(-canvas_x0, -canvas_y0, k.width_px, k.height_px)).clone();
  info.px_count_visib = cv::countNonZero(mask);
  if (info.px_count_visib == 0) return std::nullopt;
  // No depth: no pixel has a valid depth measurement, and occlusion is unknown.
  info.px_count_valid = 0;
  const cv::Rect visible = cv::boundingRect(mask);
  info.bbox_visib = {visible.x, visible.y, visible.width, visible.height};
  info.visib_fract = static_cast<double>(info.px_count_visib) / info.px_count_all;
  return std::make_pair(std::move(mask), info);
}

}  // namespace graspose::rigid::internal
