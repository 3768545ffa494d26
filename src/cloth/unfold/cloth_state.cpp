#include "graspose/cloth/unfold/cloth_state.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "graspose/cloth/edges/depth_edges.h"
#include "graspose/core/error.h"

namespace graspose::cloth {

namespace {

double GridDistance(int a, int b, int nx) { return std::hypot(a % nx - b % nx, a / nx - b / nx); }

int NearestParticle(const Eigen::Matrix3Xd& particles, const Eigen::Vector3d& p_W) {
  Eigen::Index best = 0;
  (particles.colwise() - p_W).colwise().squaredNorm().minCoeff(&best);
  return static_cast<int>(best);
}

}  // namespace

void ClothStateConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(corner_radius_particles >= 0.0 && corner_radius_particles <= 5.0,
                     "ClothStateConfig: corner_radius_particles (" << corner_radius_particles
                                                                   << ") must be in [0, 5]");
  GRASPOSE_CHECK_ARG(
      visible_tolerance_m > 0.0 && visible_tolerance_m <= 0.1,
      "ClothStateConfig: visible_tolerance_m (" << visible_tolerance_m << ") must be in (0, 0.1]");
  GRASPOSE_CHECK_ARG(
      min_area_ratio > 0.0 && min_area_ratio <= 1.0,
      "ClothStateConfig: min_area_ratio (" << min_area_ratio << ") must be in (0, 1]");
}

std::optional<int> NearCorner(const ClothWorld& world, int index, double radius_particles) {
  const int nx = world.config().cloth.ParticlesX();
  const std::array<int, 4> corners = world.CornerIndices();
  for (int c = 0; c < 4; ++c)
    if (GridDistance(index, corners[c], nx) <= radius_particles + 1e-9) return c;
  return std::nullopt;
}

std::array<TrueCorner, 2> TrueLateralCorners(const ClothWorld& world, const ClothFrame& frame,
                                             const ClothStateConfig& config) {
  config.ValidateOrThrow();
  const std::array<cv::Point, 2> extremes = LateralExtremes(frame.cloth_mask);
  std::array<TrueCorner, 2> out;
  out[0].side = Side::kLeft;
  out[1].side = Side::kRight;
  const int nx = world.config().cloth.ParticlesX();
  const std::array<int, 4> corners = world.CornerIndices();
  const std::optional<int> held = world.Held(Gripper::kHolder);
  const int held_corner =
      held ? NearCorner(world, *held, config.corner_radius_particles).value_or(-1) : -1;
  const Eigen::Matrix3Xd particles = world.ParticlePositions();
  const geometry::RigidTransform X_CW = world.X_WC().inverse();
  const camera::PinholeCamera& camera = world.camera();
  for (int s = 0; s < 2; ++s) {
    TrueCorner& truth = out[s];
    truth.pixel = extremes[s];
    const double depth = DepthAt(frame.depth_m, extremes[s], 3).value_or(0.0);
    if (held_corner < 0 || depth <= 0.0) continue;
    const Eigen::Vector3d p_W =
        world.X_WC() * camera.BackProject(Eigen::Vector2d(extremes[s].x, extremes[s].y), depth);
    truth.extreme_particle = NearestParticle(particles, p_W);
    // The two corners next to the held one: positions (c + 1) % 4 and (c + 3) % 4.
    const int a1 = corners[(held_corner + 1) % 4], a2 = corners[(held_corner + 3) % 4];
    const double d1 = GridDistance(truth.extreme_particle, a1, nx);
    const double d2 = GridDistance(truth.extreme_particle, a2, nx);
    const int a = d1 <= d2 ? a1 : a2;
    const double d_extreme = std::min(d1, d2);
    truth.corner_particle = a;
    if (d_extreme <= config.corner_radius_particles + 1e-9) {
      truth.type = CornerType::kReal;
      continue;
    }
    const int i = truth.extreme_particle % nx, j = truth.extreme_particle / nx;
    const int ny = world.config().cloth.ParticlesY();
    const bool on_border = std::min({i, j, nx - 1 - i, ny - 1 - j}) <= 1;
    const Eigen::Vector3d p_CA = X_CW * Eigen::Vector3d(particles.col(a));
    const std::optional<Eigen::Vector2d> uv = camera.Project(p_CA);
    if (!uv) continue;
    const cv::Point pixel(static_cast<int>(std::lround((*uv)(0))),
                          static_cast<int>(std::lround((*uv)(1))));
    const double rendered = DepthAt(frame.depth_m, pixel, 3).value_or(0.0);
    if (rendered <= 0.0 || p_CA.z() <= rendered + config.visible_tolerance_m) {
      truth.type = on_border ? CornerType::kHem : CornerType::kForwardVisible;
      continue;
    }
    const Eigen::Vector3d q_W =
        world.X_WC() * camera.BackProject(Eigen::Vector2d(pixel.x, pixel.y), rendered);
    const int occluder = NearestParticle(particles, q_W);
    truth.type = GridDistance(occluder, a, nx) < d_extreme ? CornerType::kForwardHidden
                                                           : CornerType::kFoldedBackward;
  }
  return out;
}

SpreadState EvaluateSpread(const ClothWorld& world, const ClothStateConfig& config) {
  config.ValidateOrThrow();
  SpreadState state;
  if (const std::optional<int> held = world.Held(Gripper::kHolder))
    state.holder_corner = NearCorner(world, *held, config.corner_radius_particles);
  if (const std::optional<int> held = world.Held(Gripper::kFree))
    state.free_corner = NearCorner(world, *held, config.corner_radius_particles);
  if (state.holder_corner && state.free_corner) {
    const int gap = std::abs(*state.holder_corner - *state.free_corner);
    state.consecutive = gap == 1 || gap == 3;
  }
  // The particles' convex hull on the camera's image plane.
  const Eigen::Matrix3Xd particles = world.ParticlePositions();
  const geometry::RigidTransform X_CW = world.X_WC().inverse();
  std::vector<cv::Point2f> projected;
  for (Eigen::Index k = 0; k < particles.cols(); ++k) {
    const Eigen::Vector3d p_C = X_CW * Eigen::Vector3d(particles.col(k));
    projected.emplace_back(static_cast<float>(p_C.x()), static_cast<float>(p_C.y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(projected, hull);
  const double area = cv::contourArea(hull);
  const ClothSpec& cloth = world.config().cloth;
  const double rest = (cloth.ParticlesX() - 1) * (cloth.ParticlesY() - 1) *
                      cloth.particle_spacing_m * cloth.particle_spacing_m;
  state.area_ratio = area / rest;
  state.spread = state.consecutive && state.area_ratio >= config.min_area_ratio;
  return state;
}

nlohmann::json ToJson(const SpreadState& state) {
  auto corner = [](const std::optional<int>& c) {
    return c ? nlohmann::json(*c) : nlohmann::json(nullptr);
  };
  return {{"holder_corner", corner(state.holder_corner)},
          {"free_corner", corner(state.free_corner)},
          {"consecutive", state.consecutive},
          {"area_ratio", state.area_ratio},
          {"spread", state.spread}};
}

}  // namespace graspose::cloth
