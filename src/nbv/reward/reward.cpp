#include "graspose/nbv/reward/reward.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/config_archive.h"

namespace graspose::nbv {
namespace {

// The red face is the cube's local +x face (arm_world.h), face 0 of the sampling below.
constexpr int kRedFace = 0;

}  // namespace

void RewardConfig::ValidateOrThrow() const {
  for (const auto& [name, value] : {std::pair<const char*, double>{"k_re", k_re},
                                    {"k_ig", k_ig},
                                    {"k_d", k_d},
                                    {"collision_penalty", collision_penalty}}) {
    GRASPOSE_CHECK_ARG(std::isfinite(value) && value >= 0.0,
                       "reward " << name << " must be finite and >= 0, got " << value);
  }
  GRASPOSE_CHECK_ARG(clearance_m > 0.0 && clearance_m <= 0.2,
                     "reward clearance_m must be in (0, 0.2] m, got " << clearance_m);
  GRASPOSE_CHECK_ARG(samples_per_edge >= 2 && samples_per_edge <= 64,
                     "reward samples_per_edge must be in [2, 64], got " << samples_per_edge);
  GRASPOSE_CHECK_ARG(depth_tolerance_m > 0.0 && depth_tolerance_m <= 0.05,
                     "reward depth_tolerance_m must be in (0, 0.05] m, got " << depth_tolerance_m);
}

template <typename Archive>
void Serialize(Archive& a, RewardConfig& c) {
  a.Field("k_re", c.k_re);
  a.Field("k_ig", c.k_ig);
  a.Field("k_d", c.k_d);
  a.Field("clearance_m", c.clearance_m);
  a.Field("collision_penalty", c.collision_penalty);
  a.Field("samples_per_edge", c.samples_per_edge);
  a.Field("depth_tolerance_m", c.depth_tolerance_m);
}
GRASPOSE_INSTANTIATE_SERIALIZE(RewardConfig);

nlohmann::json ToJson(const RewardConfig& config) { return io::WriteConfig(config); }

RewardConfig RewardConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<RewardConfig>(json, source);
}

Eigen::Matrix3d CubeTurn(int k) {
  return Eigen::AngleAxisd(0.5 * core::kPi * k, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

double CubeRotationError(const Eigen::Matrix3d& R_CO_a, const Eigen::Matrix3d& R_CO_b) {
  double best = core::kPi;
  for (int k = 0; k < 4; ++k) {
    best = std::min(best, geometry::GeodesicAngle(R_CO_a, R_CO_b * CubeTurn(k)));
  }
  return best;
}

CubeVisibility MeasureVisibility(const NbvScenario& scenario, const sim::CameraView& view,
                                 const cv::Mat& depth_m, const RewardConfig& config) {
  config.ValidateOrThrow();
  const camera::PinholeCamera& pinhole = view.camera;
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1 && depth_m.cols == pinhole.width_px() &&
                         depth_m.rows == pinhole.height_px(),
                     "MeasureVisibility: the depth must be CV_32FC1 of the view's size "
                         << pinhole.width_px() << " x " << pinhole.height_px());
  const geometry::RigidTransform X_CO = view.X_WC.inverse() * scenario.X_WO;
  const double h = scenario.cube_size_m / 2;
  const int n = config.samples_per_edge;
  int visible = 0, red_visible = 0;
  const int per_face = n * n;
  for (int face = 0; face < 6; ++face) {
    const int axis = face / 2;
    const double sign = face % 2 == 0 ? 1.0 : -1.0;
    Eigen::Vector3d normal_O = Eigen::Vector3d::Zero();
    normal_O[axis] = sign;
    const int u_axis = (axis + 1) % 3;
    const int v_axis = (axis + 2) % 3;
    const Eigen::Vector3d normal_C = X_CO.rotation() * normal_O;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        // The red face's samples lie on its slab, which stands proud of the cube's face.
        Eigen::Vector3d p_O = normal_O * (face == kRedFace ? h + kRedSlabThickness : h);
        p_O[u_axis] = (-1.0 + (2.0 * i + 1.0) / n) * h;
        p_O[v_axis] = (-1.0 + (2.0 * j + 1.0) / n) * h;
        const Eigen::Vector3d p_C = X_CO * p_O;
        const double facing = -normal_C.dot(p_C.normalized());  // cos of the incidence
        if (p_C.z() <= 0.0 || facing <= 0.0) continue;          // behind the camera, or facing away
        const std::optional<Eigen::Vector2d> pixel = pinhole.Project(p_C);
        if (!pixel) continue;
        const int c = static_cast<int>(std::lround(pixel->x()));
        const int r = static_cast<int>(std::lround(pixel->y()));
        if (c < 0 || r < 0 || c >= pinhole.width_px() || r >= pinhole.height_px()) continue;
        // The nearest pixel's centre sees the face up to half a pixel away: on an oblique face
        // the depth there differs by up to tan(incidence) times that, so the tolerance grows
        // as 1 / cos (capped at 5x).
        const float depth = depth_m.at<float>(r, c);
        const double tolerance = config.depth_tolerance_m / std::max(0.2, facing);
        if (depth <= 0.0f || std::abs(depth - p_C.z()) > tolerance) continue;
        ++visible;
        if (face == kRedFace) ++red_visible;
      }
    }
  }
  CubeVisibility visibility;
  visibility.fraction = static_cast<double>(visible) / (6 * per_face);
  visibility.red_fraction = static_cast<double>(red_visible) / per_face;
  return visibility;
}

double ProximityPenalty(const ArmWorld& world, const ArmStep& step, const RewardConfig& config) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(config.clearance_m <= world.config().object_margin_m + 1e-12,
                     "reward clearance_m ("
                         << config.clearance_m << ") must not exceed the world's object_margin_m ("
                         << world.config().object_margin_m << "): MuJoCo reports nothing farther");
  const sim::World& mujoco = world.world();
  std::vector<int> objects = world.occluder_body_ids();
  objects.push_back(world.target_body_id());
  // The nearest object per arm geom (MuJoCo gives a box pair up to 8 contacts, and the cube
  // has two geoms): each arm geom counts once.
  std::map<int, double> nearest;
  for (const sim::Contact& contact : world.ArmContacts()) {
    const int body = mujoco.GeomBodyId(contact.geom2);
    if (std::find(objects.begin(), objects.end(), body) == objects.end()) continue;
    const auto [it, inserted] = nearest.emplace(contact.geom1, contact.distance_m);
    if (!inserted) it->second = std::min(it->second, contact.distance_m);
  }
  double penalty = 0.0;
  for (const auto& [geom, distance] : nearest) {
    if (distance < config.clearance_m) {
      penalty += (config.clearance_m - std::max(0.0, distance)) / config.clearance_m;
    }
  }
  if (step.collided) penalty += config.collision_penalty;
  return penalty;
}

RewardTerms CombineReward(double rotation_error_rad, double fraction_now, double fraction_before,
                          double proximity, const RewardConfig& config) {
  RewardTerms terms;
  terms.re = -rotation_error_rad;
  terms.ig = fraction_now - fraction_before;
  terms.d = proximity;
  terms.total = config.k_re * terms.re + config.k_ig * terms.ig - config.k_d * terms.d;
  return terms;
}

}  // namespace graspose::nbv
