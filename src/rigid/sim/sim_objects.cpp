// The simulator's objects: the built-in drill, pliers and yellow tool (primitives in O), plain
// boxes, user meshes, and their bounds and BOP model information.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/io/ply.h"
#include "graspose/rigid/sim/sim_capture.h"

namespace graspose::rigid {
namespace {

constexpr core::EnumName<SimGeomShape> kSimGeomShapeNames[] = {
    {SimGeomShape::kBox, "box"},
    {SimGeomShape::kCylinder, "cylinder"},
    {SimGeomShape::kCapsule, "capsule"},
    {SimGeomShape::kSphere, "sphere"}};

using core::kPi;
// A mesh may dip this far below the board (m) before it is taken to be in another frame.
constexpr double kMeshBelowBoardTolerance_m = 1e-3;
// Mesh bounds that differ from dimensions_m by more than this (m) are reported.
constexpr double kMeshBoundsWarning_m = 1e-3;
// Meshes up to this many vertices get the exact O(N^2) diameter.
constexpr int kExactDiameterMaxVertices = 10000;
// Directions for the extreme-vertex diameter of larger meshes (Fibonacci sphere).
constexpr int kDiameterDirections = 2000;
// Samples per circle and per sphere when measuring primitives (1e-4 relative accuracy: a
// chord of a 720-gon deviates from the circle by r (1 - cos(pi / 720)) ~ 1e-5 r).
constexpr int kCircleSamples = 720;
constexpr int kSphereSamples = 2000;

geometry::RigidTransform Pose(const Eigen::Matrix3d& R, double x, double y, double z) {
  return geometry::RigidTransform(R, Eigen::Vector3d(x, y, z));
}

geometry::RigidTransform Translation(double x, double y, double z) {
  return Pose(Eigen::Matrix3d::Identity(), x, y, z);
}

// A rotation taking the geom's z axis onto `axis_O`.
Eigen::Matrix3d AxisAlong(const Eigen::Vector3d& axis_O) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis_O.normalized())
      .toRotationMatrix();
}

SimGeom Geom(SimGeomShape shape, const Eigen::Vector3d& size_m,
             const geometry::RigidTransform& X_OG, const Eigen::Vector4d& rgba) {
  SimGeom geom;
  geom.shape = shape;
  geom.size_m = size_m;
  geom.X_OG = X_OG;
  geom.rgba = rgba;
  return geom;
}

GraspSpec Grasp(const std::string& name, const Eigen::Vector3d& p_OG,
                const Eigen::Vector3d& approach_O, double pregrasp_distance_m) {
  GraspSpec grasp;
  grasp.name = name;
  grasp.p_OG = p_OG;
  grasp.approach_O = approach_O.normalized();
  grasp.pregrasp_distance_m = pregrasp_distance_m;
  return grasp;
}

// The half extents of a geom's axis-aligned box in O, about the geom's centre.
Eigen::Vector3d GeomHalfExtents_O(const SimGeom& geom) {
  const Eigen::Matrix3d& R = geom.X_OG.rotation();
  const Eigen::Vector3d axis = R.col(2);
  Eigen::Vector3d half;
  for (int i = 0; i < 3; ++i) {
    switch (geom.shape) {
      case SimGeomShape::kBox:
        half[i] = R.row(i).cwiseAbs().dot(geom.size_m);
        break;
      case SimGeomShape::kCylinder:
        half[i] = std::abs(axis[i]) * geom.size_m[1] +
                  geom.size_m[0] * std::sqrt(std::max(0.0, 1.0 - axis[i] * axis[i]));
        break;
      case SimGeomShape::kCapsule:
        half[i] = std::abs(axis[i]) * geom.size_m[1] + geom.size_m[0];
        break;
      case SimGeomShape::kSphere:
        half[i] = geom.size_m[0];
        break;
    }
  }
  return half;
}

// Points on a unit sphere, nearly uniform (Fibonacci lattice).
std::vector<Eigen::Vector3d> FibonacciSphere(int count) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(count);
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    points.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return points;
}

// Points of a geom's surface in O that include its extreme points (up to the sampling): box
// corners, cylinder rims, capsule and sphere surfaces.
void AppendGeomSurfacePoints(const SimGeom& geom, std::vector<Eigen::Vector3d>* points) {
  const geometry::RigidTransform& X = geom.X_OG;
  const Eigen::Vector3d& s = geom.size_m;
  switch (geom.shape) {
    case SimGeomShape::kBox:
      for (int corner = 0; corner < 8; ++corner) {
        points->push_back(X * Eigen::Vector3d((corner & 1) ? s.x() : -s.x(),
                                              (corner & 2) ? s.y() : -s.y(),
                                              (corner & 4) ? s.z() : -s.z()));
      }
      break;
    case SimGeomShape::kCylinder:
      for (int i = 0; i < kCircleSamples; ++i) {
        const double angle = 2.0 * kPi * i / kCircleSamples;
        for (double end : {-1.0, 1.0}) {
          points->push_back(
              X * Eigen::Vector3d(s[0] * std::cos(angle), s[0] * std::sin(angle), end * s[1]));
        }
      }
      break;
    case SimGeomShape::kCapsule:
      for (const Eigen::Vector3d& unit : FibonacciSphere(kSphereSamples)) {
        const double end = unit.z() >= 0.0 ? s[1] : -s[1];
        points->push_back(X * (s[0] * unit + Eigen::Vector3d(0.0, 0.0, end)));
      }
      break;
    case SimGeomShape::kSphere:
      for (const Eigen::Vector3d& unit : FibonacciSphere(kSphereSamples)) {
        points->push_back(X * (s[0] * unit));
      }
      break;
  }
}

double ExactDiameter(const std::vector<Eigen::Vector3d>& points) {
  double best_squared = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    for (size_t j = i + 1; j < points.size(); ++j) {
      best_squared = std::max(best_squared, (points[i] - points[j]).squaredNorm());
    }
  }
  return std::sqrt(best_squared);
}

// The diameter of a point set: exact for small sets; for large ones over the extreme points
// along many directions (the two points realising the diameter are both extreme along the
// line joining them, so the estimate misses only by the directions' spacing).
double Diameter(const std::vector<Eigen::Vector3d>& points) {
  if (static_cast<int>(points.size()) <= kExactDiameterMaxVertices) return ExactDiameter(points);
  std::vector<size_t> extremes;
  for (const Eigen::Vector3d& direction : FibonacciSphere(kDiameterDirections)) {
    size_t low = 0, high = 0;
    double low_value = points[0].dot(direction), high_value = low_value;
    for (size_t i = 1; i < points.size(); ++i) {
      const double value = points[i].dot(direction);
      if (value < low_value) low_value = value, low = i;
      if (value > high_value) high_value = value, high = i;
    }
    extremes.push_back(low);
    extremes.push_back(high);
  }
  std::sort(extremes.begin(), extremes.end());
  extremes.erase(std::unique(extremes.begin(), extremes.end()), extremes.end());
  std::vector<Eigen::Vector3d> candidates;
  candidates.reserve(extremes.size());
  for (size_t index : extremes) candidates.push_back(points[index]);
  return ExactDiameter(candidates);
}

void CheckGeom(const SimGeom& geom, size_t index, const std::string& object_name) {
  const int used = geom.shape == SimGeomShape::kBox      ? 3
                   : geom.shape == SimGeomShape::kSphere ? 1
                                                         : 2;
  for (int i = 0; i < used; ++i) {
    GRASPOSE_CHECK_ARG(std::isfinite(geom.size_m[i]) && geom.size_m[i] > 0.0,
                       "object " << core::Quote(object_name) << ": geoms[" << index << "] ("
                                 << SimGeomShapeName(geom.shape) << ") size_m ("
                                 << geom.size_m.transpose()
                                 << ") must have finite, positive used entries");
  }
  GRASPOSE_CHECK_ARG(
      geom.rgba.allFinite() && geom.rgba.minCoeff() >= 0.0 && geom.rgba.maxCoeff() <= 1.0,
      "object " << core::Quote(object_name) << ": geoms[" << index << "] rgba ("
                << geom.rgba.transpose() << ") must lie in [0, 1]");
}

// Sets dimensions_m to the geoms' tight box, which must be centred on O in x and y and start
// at z = 0 (the object frame's definition); a built-in object that violates it is a bug.
void SetDimensionsFromGeoms(SimObject* object) {
  const geometry::Box3 bounds = SimObjectBounds(*object);
  constexpr double kDesignTolerance_m = 1e-9;
  GRASPOSE_CHECK_INTERNAL(std::abs(bounds.min_O.x() + bounds.max_O.x()) < kDesignTolerance_m &&
                              std::abs(bounds.min_O.y() + bounds.max_O.y()) < kDesignTolerance_m &&
                              std::abs(bounds.min_O.z()) < kDesignTolerance_m,
                          "built-in object " << object->config.name
                                             << " is not centred on O: " << bounds.min_O.transpose()
                                             << " .. " << bounds.max_O.transpose());
  object->config.dimensions_m = bounds.Size();
}

SimObject MakeDrill() {
  SimObject drill;
  drill.config.name = "drill";
  drill.config.obj_id = 1;
  const Eigen::Vector4d orange(0.88, 0.38, 0.08, 1.0);
  const Eigen::Vector4d black(0.08, 0.08, 0.09, 1.0);
  const Eigen::Vector4d dark_grey(0.22, 0.23, 0.25, 1.0);
  const Eigen::Vector4d steel(0.72, 0.73, 0.75, 1.0);
  const Eigen::Matrix3d along_y = AxisAlong(Eigen::Vector3d::UnitY());
  using S = SimGeomShape;
  drill.geoms = {
      // Battery pack: the foot it stands on.
      Geom(S::kBox, {0.03, 0.045, 0.0175}, Translation(0.0, -0.035, 0.0175), dark_grey),
      // Handle (grip) rising from the battery to the motor body.
      Geom(S::kBox, {0.016, 0.022, 0.0575}, Translation(0.0, -0.035, 0.0925), black),
      // Trigger on the front of the handle.
      Geom(S::kBox, {0.006, 0.008, 0.012}, Translation(0.0, -0.008, 0.125), black),
      // Motor body along +y: the top bar of the L.
      Geom(S::kCylinder, {0.03, 0.07, 0.0}, Pose(along_y, 0.0, -0.02, 0.17), orange),
      // Chuck and bit.
      Geom(S::kCylinder, {0.016, 0.015, 0.0}, Pose(along_y, 0.0, 0.065, 0.17), black),
      Geom(S::kCylinder, {0.004, 0.005, 0.0}, Pose(along_y, 0.0, 0.085, 0.17), steel),
  };
  SetDimensionsFromGeoms(&drill);
  drill.config.grasps = {
      Grasp("handle", {0.0, -0.035, 0.09}, {1.0, 0.0, 0.0}, 0.10),
      Grasp("body_top", {0.0, -0.02, 0.20}, {0.0, 0.0, -1.0}, 0.10),
  };
  return drill;
}

SimObject MakePliers() {
  SimObject pliers;
  pliers.config.name = "pliers";
  pliers.config.obj_id = 2;
  const Eigen::Vector4d blue(0.10, 0.25, 0.80, 1.0);
  const Eigen::Vector4d steel(0.58, 0.60, 0.63, 1.0);
  using S = SimGeomShape;
  pliers.geoms = {
      // Pivot: the only part as thick as the whole (0.02 m).
      Geom(S::kCylinder, {0.012, 0.01, 0.0}, Translation(0.0, 0.03, 0.01), steel),
      // Closed jaws towards +y and their tip.
      Geom(S::kBox, {0.007, 0.03, 0.006}, Translation(0.0, 0.06, 0.008), steel),
      Geom(S::kBox, {0.004, 0.005, 0.004}, Translation(0.0, 0.095, 0.006), steel),
  };
  // Handles: capsules of radius 7 mm lying on the board, from beside the pivot (x = +-6 mm,
  // y = 20 mm) to their spread ends (x = +-23 mm, y = -93 mm), so the tight box is exactly
  // x in [-0.03, 0.03], y in [-0.1, ...].
  for (double side : {-1.0, 1.0}) {
    const Eigen::Vector3d start(side * 0.006, 0.02, 0.007);
    const Eigen::Vector3d end(side * 0.023, -0.093, 0.007);
    const Eigen::Vector3d centre = 0.5 * (start + end);
    pliers.geoms.push_back(Geom(S::kCapsule, {0.007, 0.5 * (end - start).norm(), 0.0},
                                Pose(AxisAlong(end - start), centre.x(), centre.y(), centre.z()),
                                blue));
  }
  SetDimensionsFromGeoms(&pliers);
  pliers.config.grasps = {
      Grasp("handles", {0.0, -0.05, 0.007}, {0.0, 0.0, -1.0}, 0.10),
      Grasp("pivot", {0.0, 0.03, 0.02}, {0.0, 0.0, -1.0}, 0.10),
  };
  return pliers;
}

SimObject MakeTool() {
  SimObject tool;
  tool.config.name = "tool";
  tool.config.obj_id = 3;
  const Eigen::Vector4d yellow(0.95, 0.78, 0.08, 1.0);
  const Eigen::Vector4d black(0.08, 0.08, 0.09, 1.0);
  const Eigen::Vector4d grey(0.45, 0.46, 0.48, 1.0);
  const Eigen::Vector4d steel(0.75, 0.76, 0.78, 1.0);
  using S = SimGeomShape;
  tool.geoms = {
      // Handle, collar and shaft, standing upright.
      Geom(S::kCylinder, {0.015, 0.075, 0.0}, Translation(0.0, 0.0, 0.075), yellow),
      Geom(S::kCylinder, {0.012, 0.005, 0.0}, Translation(0.0, 0.0, 0.155), black),
      Geom(S::kCylinder, {0.004, 0.02, 0.0}, Translation(0.0, 0.0, 0.18), steel),
      // Trigger (+x) and grip strip (-x), both 4 mm proud of the handle.
      Geom(S::kBox, {0.003, 0.006, 0.015}, Translation(0.016, 0.0, 0.10), black),
      Geom(S::kBox, {0.003, 0.004, 0.035}, Translation(-0.016, 0.0, 0.06), grey),
  };
  SetDimensionsFromGeoms(&tool);
  tool.config.grasps = {
      Grasp("handle", {0.0, 0.0, 0.08}, {0.0, 1.0, 0.0}, 0.10),
      Grasp("top", {0.0, 0.0, 0.20}, {0.0, 0.0, -1.0}, 0.10),
  };
  return tool;
}

std::string BuiltinNameList() {
  std::ostringstream text;
  const std::vector<std::string>& names = BuiltinObjectNames();
  for (size_t i = 0; i < names.size(); ++i) text << (i == 0 ? "" : ", ") << core::Quote(names[i]);
  return text.str();
}

}  // namespace

std::string SimGeomShapeName(SimGeomShape shape) {
  return core::EnumNameOf(kSimGeomShapeNames, shape, "SimGeomShape");
}

const std::vector<std::string>& BuiltinObjectNames() {
  static const std::vector<std::string> names = {"drill", "pliers", "tool"};
  return names;
}

SimObject BuiltinSimObject(const std::string& name) {
  if (name == "drill") return MakeDrill();
  if (name == "pliers") return MakePliers();
  if (name == "tool") return MakeTool();
  GRASPOSE_THROW_ARG("unknown built-in object " << core::Quote(name)
                                                << "; built-in objects: " << BuiltinNameList()
                                                << " (or give an object file, FILE.json)");
}

ObjectConfig BuiltinObject(const std::string& name) { return BuiltinSimObject(name).config; }

SimObject SimObjectFromConfig(const ObjectConfig& config) {
  config.ValidateOrThrow();
  const std::vector<std::string>& names = BuiltinObjectNames();
  if (!config.mesh && std::find(names.begin(), names.end(), config.name) != names.end()) {
    SimObject builtin = BuiltinSimObject(config.name);
    constexpr double kSameDimensions_m = 1e-9;
    if (builtin.config.obj_id == config.obj_id &&
        (builtin.config.dimensions_m - config.dimensions_m).cwiseAbs().maxCoeff() <
            kSameDimensions_m) {
      // The user's grasps and symmetry flag win: they describe the same object.
      builtin.config = config;
      return builtin;
    }
  }
  SimObject object;
  object.config = config;
  if (!config.mesh) {
    const Eigen::Vector3d& d = config.dimensions_m;
    object.geoms.push_back(Geom(SimGeomShape::kBox, 0.5 * d, Translation(0.0, 0.0, 0.5 * d.z()),
                                Eigen::Vector4d(0.80, 0.52, 0.25, 1.0)));
    return object;
  }
  io::Mesh mesh = io::ReadPlyMesh(*config.mesh, config.mesh_scale_to_m);
  GRASPOSE_CHECK_ARG(mesh.triangles.cols() > 0 && mesh.vertices.cols() >= 3,
                     "object " << core::Quote(config.name) << ": mesh "
                               << core::Quote(config.mesh->string())
                               << " has no triangles (a point cloud cannot be rendered)");
  const Eigen::Vector3d low = mesh.vertices.rowwise().minCoeff();
  const Eigen::Vector3d high = mesh.vertices.rowwise().maxCoeff();
  GRASPOSE_CHECK_ARG(low.z() >= -kMeshBelowBoardTolerance_m,
                     "object " << core::Quote(config.name) << ": mesh "
                               << core::Quote(config.mesh->string()) << " reaches z = " << low.z()
                               << " m, below the board; its vertices must be in the object frame "
                                  "O (origin at the centre of the bottom face, z up; check "
                                  "mesh_scale_to_m = "
                               << config.mesh_scale_to_m << ")");
  const geometry::Box3 box = config.Box();
  const double mismatch =
      std::max((low - box.min_O).cwiseAbs().maxCoeff(), (high - box.max_O).cwiseAbs().maxCoeff());
  if (mismatch > kMeshBoundsWarning_m) {
    GRASPOSE_LOG(kWarning) << "object " << core::Quote(config.name) << ": the mesh spans "
                           << low.transpose() << " .. " << high.transpose()
                           << " m but dimensions_m gives the box " << box.min_O.transpose()
                           << " .. " << box.max_O.transpose()
                           << " m; the ground truth uses the mesh";
  }
  object.mesh = std::move(mesh);
  return object;
}

SimObject LoadSimObject(const std::string& name_or_file) {
  const std::vector<std::string>& names = BuiltinObjectNames();
  if (std::find(names.begin(), names.end(), name_or_file) != names.end()) {
    return BuiltinSimObject(name_or_file);
  }
  std::error_code error;
  GRASPOSE_CHECK_ARG(std::filesystem::is_regular_file(name_or_file, error),
                     "object " << core::Quote(name_or_file) << " is neither a built-in object ("
                               << BuiltinNameList() << ") nor an existing object file");
  return SimObjectFromConfig(ReadObjectFile(name_or_file));
}

geometry::Box3 SimObjectBounds(const SimObject& object) {
  geometry::Box3 box;
  if (object.mesh) {
    GRASPOSE_CHECK_ARG(object.mesh->vertices.cols() > 0,
                       "object " << core::Quote(object.config.name) << ": the mesh is empty");
    box.min_O = object.mesh->vertices.rowwise().minCoeff();
    box.max_O = object.mesh->vertices.rowwise().maxCoeff();
    return box;
  }
  GRASPOSE_CHECK_ARG(!object.geoms.empty(), "object " << core::Quote(object.config.name)
                                                      << " has neither geoms nor a mesh");
  box.min_O = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  box.max_O = -box.min_O;
  for (size_t i = 0; i < object.geoms.size(); ++i) {
    const SimGeom& geom = object.geoms[i];
    CheckGeom(geom, i, object.config.name);
    const Eigen::Vector3d half = GeomHalfExtents_O(geom);
    const Eigen::Vector3d& centre = geom.X_OG.translation();
    box.min_O = box.min_O.cwiseMin(centre - half);
    box.max_O = box.max_O.cwiseMax(centre + half);
  }
  return box;
}

io::BopObjectInfo SimObjectModelInfo(const SimObject& object) {
  const geometry::Box3 bounds = SimObjectBounds(object);
  std::vector<Eigen::Vector3d> points;
  if (object.mesh) {
    points.reserve(object.mesh->vertices.cols());
    for (Eigen::Index i = 0; i < object.mesh->vertices.cols(); ++i) {
      points.push_back(object.mesh->vertices.col(i));
    }
  } else {
    for (const SimGeom& geom : object.geoms) AppendGeomSurfacePoints(geom, &points);
  }
  io::BopObjectInfo info;
  info.obj_id = object.config.obj_id;
  info.diameter_m = Diameter(points);
  info.min_m = bounds.min_O;
  info.size_m = bounds.Size();
  return info;
}

}  // namespace graspose::rigid
