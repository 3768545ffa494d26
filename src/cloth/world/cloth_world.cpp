#include "graspose/cloth/world/cloth_world.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "graspose/cloth/world/cloth_texture.h"
#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/config_archive.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/scene_builder.h"
#include "graspose/sim/studio.h"

namespace graspose::cloth {

namespace {

constexpr const char* kTextureFile = "cloth_texture.png";
constexpr const char* kPrefix = "C";
constexpr const char* kGripperNames[] = {"holder", "free"};
constexpr double kGripperRadius_m = 0.015;
// Solver settings that hold a 15 x 15 cloth's length constraints to ~1% (Newton converges
// where CG leaves a hanging cloth 25% longer).
constexpr int kSolverIterations = 50;
constexpr double kSolverTolerance = 1e-10;

void CheckRange(bool ok, const char* type, const char* field, double value, const char* range) {
  GRASPOSE_CHECK_ARG(ok, type << ": " << field << " (" << value << ") must be in " << range);
}

int ParticlesAlong(double size_m, double spacing_m) {
  return static_cast<int>(std::lround(size_m / spacing_m)) + 1;
}

std::string ParticleBody(int i, int j) {
  return std::string(kPrefix) + "B" + std::to_string(i) + "_" + std::to_string(j);
}

// Slide joint `axis` (0: x, 1: y, 2: z of W) of particle (i, j), as MuJoCo 2.2's grid composite
// names it; its position is the particle's displacement from the flat grid.
std::string ParticleJoint(int axis, int i, int j) {
  return std::string(kPrefix) + "J" + std::to_string(axis) + "_" + std::to_string(i) + "_" +
         std::to_string(j);
}

// Bending (ClothSpec::bending_length_m): for each particle with a neighbour on either side
// along a row or a column, a spring per axis of W on L = d_mid - (d_before + d_after) / 2, the
// grid's discrete Laplacian of the particles' displacements d. The flat grid's positions have
// L = 0, so L is also the Laplacian of the positions: zero on any straight, evenly spaced line,
// and |L| = s^2 kappa / 2 on a curve of curvature kappa. The energy k |L|^2 / 2 per triple is then
// B kappa^2 / 2 per area s^2 with B = k s^2 / 4, and the cantilever bending length c = (B /
// w)^(1/3) (w the cloth's weight per area) gives k = 4 w c^3 / s^2.
std::vector<sim::JointSpring> BendingSprings(const sim::World& world, const ClothSpec& cloth,
                                             int nx, int ny) {
  std::vector<sim::JointSpring> springs;
  if (cloth.bending_length_m <= 0.0) return springs;
  const double s = cloth.particle_spacing_m;
  const double weight_per_area = cloth.mass_kg * 9.81 / (cloth.width_m * cloth.height_m);
  const double k = 4.0 * weight_per_area * std::pow(cloth.bending_length_m, 3) / (s * s);
  const auto add = [&](int i0, int j0, int i1, int j1, int i2, int j2) {
    for (int axis = 0; axis < 3; ++axis) {
      sim::JointSpring spring;
      spring.stiffness = k;
      spring.joints = {{world.JointId(ParticleJoint(axis, i0, j0)), -0.5},
                       {world.JointId(ParticleJoint(axis, i1, j1)), 1.0},
                       {world.JointId(ParticleJoint(axis, i2, j2)), -0.5}};
      springs.push_back(std::move(spring));
    }
  };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (i >= 1 && i + 1 < nx) add(i - 1, j, i, j, i + 1, j);
      if (j >= 1 && j + 1 < ny) add(i, j - 1, i, j, i, j + 1);
    }
  }
  return springs;
}

std::string ConnectName(int gripper, int index) {
  return std::string(kGripperNames[gripper]) + "_" + std::to_string(index);
}

}  // namespace

// ----- configs -----

int ClothSpec::ParticlesX() const { return ParticlesAlong(width_m, particle_spacing_m); }
int ClothSpec::ParticlesY() const { return ParticlesAlong(height_m, particle_spacing_m); }

void ClothSpec::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(!name.empty(), "ClothSpec: name must not be empty");
  CheckRange(width_m >= 0.1 && width_m <= 1.5, "ClothSpec", "width_m", width_m, "[0.1, 1.5]");
  CheckRange(height_m >= 0.1 && height_m <= 1.5, "ClothSpec", "height_m", height_m, "[0.1, 1.5]");
  CheckRange(particle_spacing_m >= 0.01 && particle_spacing_m <= 0.1, "ClothSpec",
             "particle_spacing_m", particle_spacing_m, "[0.01, 0.1]");
  GRASPOSE_CHECK_ARG(
      ParticlesX() >= 4 && ParticlesX() <= 40 && ParticlesY() >= 4 && ParticlesY() <= 40,
      "ClothSpec: " << width_m << " x " << height_m << " m at a spacing of " << particle_spacing_m
                    << " m gives " << ParticlesX() << " x " << ParticlesY()
                    << " particles; each side needs 4 to 40");
  CheckRange(mass_kg >= 0.005 && mass_kg <= 2.0, "ClothSpec", "mass_kg", mass_kg, "[0.005, 2]");
  CheckRange(particle_radius_m >= 0.001 && particle_radius_m <= 0.03, "ClothSpec",
             "particle_radius_m", particle_radius_m, "[0.001, 0.03]");
  CheckRange(stretch_timeconst_s >= 0.002 && stretch_timeconst_s <= 0.1, "ClothSpec",
             "stretch_timeconst_s", stretch_timeconst_s, "[0.002, 0.1]");
  CheckRange(damping >= 0.0 && damping <= 1.0, "ClothSpec", "damping", damping, "[0, 1]");
  CheckRange(bending_length_m >= 0.0 && bending_length_m <= 0.15, "ClothSpec", "bending_length_m",
             bending_length_m, "[0, 0.15]");
  for (int k = 0; k < 3; ++k) {
    CheckRange(base_rgb[k] >= 0.0 && base_rgb[k] <= 1.0, "ClothSpec", "base_rgb", base_rgb[k],
               "[0, 1]");
    CheckRange(hem_rgb[k] >= 0.0 && hem_rgb[k] <= 1.0, "ClothSpec", "hem_rgb", hem_rgb[k],
               "[0, 1]");
  }
  GRASPOSE_CHECK_ARG(pattern == "plain" || pattern == "stripes" || pattern == "checker",
                     "ClothSpec: pattern \"" << pattern
                                             << "\" is not known; expected \"plain\", "
                                                "\"stripes\" or \"checker\"");
  CheckRange(hem_width_m > 0.0 && hem_width_m <= 0.2, "ClothSpec", "hem_width_m", hem_width_m,
             "(0, 0.2]");
}

template <typename Archive>
void Serialize(Archive& a, ClothSpec& c) {
  a.Field("name", c.name);
  a.Field("width_m", c.width_m);
  a.Field("height_m", c.height_m);
  a.Field("particle_spacing_m", c.particle_spacing_m);
  a.Field("mass_kg", c.mass_kg);
  a.Field("particle_radius_m", c.particle_radius_m);
  a.Field("stretch_timeconst_s", c.stretch_timeconst_s);
  a.Field("damping", c.damping);
  a.Field("bending_length_m", c.bending_length_m);
  a.Field("base_rgb", c.base_rgb);
  a.Field("pattern", c.pattern);
  a.Field("hem_rgb", c.hem_rgb);
  a.Field("hem_width_m", c.hem_width_m);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ClothSpec);

nlohmann::json ToJson(const ClothSpec& spec) { return io::WriteConfig(spec); }
ClothSpec ClothSpecFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<ClothSpec>(json, source);
}

void ClothWorldConfig::ValidateOrThrow() const {
  cloth.ValidateOrThrow();
  for (double v : hold_position_m) {
    GRASPOSE_CHECK_ARG(std::isfinite(v), "ClothWorldConfig: hold_position_m must be finite");
  }
  GRASPOSE_CHECK_ARG(hold_position_m[2] > cloth.width_m + cloth.height_m,
                     "ClothWorldConfig: hold_position_m z (" << hold_position_m[2]
                                                             << ") must lie above the cloth's "
                                                                "hanging length");
  CheckRange(camera_distance_m >= 0.5 && camera_distance_m <= 3.0, "ClothWorldConfig",
             "camera_distance_m", camera_distance_m, "[0.5, 3]");
  CheckRange(camera_drop_m >= -0.5 && camera_drop_m <= 1.0, "ClothWorldConfig", "camera_drop_m",
             camera_drop_m, "[-0.5, 1]");
  CheckRange(image_width_px >= 32 && image_width_px <= 2048, "ClothWorldConfig", "image_width_px",
             image_width_px, "[32, 2048]");
  CheckRange(image_height_px >= 32 && image_height_px <= 2048, "ClothWorldConfig",
             "image_height_px", image_height_px, "[32, 2048]");
  CheckRange(focal_px >= 10.0 && focal_px <= 10000.0, "ClothWorldConfig", "focal_px", focal_px,
             "[10, 10000]");
  CheckRange(timestep_s >= 0.0005 && timestep_s <= 0.005, "ClothWorldConfig", "timestep_s",
             timestep_s, "[0.0005, 0.005]");
  CheckRange(gripper_speed_m_per_s > 0.0 && gripper_speed_m_per_s <= 2.0, "ClothWorldConfig",
             "gripper_speed_m_per_s", gripper_speed_m_per_s, "(0, 2]");
  CheckRange(gripper_turn_deg_per_s > 0.0 && gripper_turn_deg_per_s <= 720.0, "ClothWorldConfig",
             "gripper_turn_deg_per_s", gripper_turn_deg_per_s, "(0, 720]");
}

template <typename Archive>
void Serialize(Archive& a, ClothWorldConfig& c) {
  a.Object("cloth", c.cloth);
  a.Field("hold_position_m", c.hold_position_m);
  a.Field("camera_distance_m", c.camera_distance_m);
  a.Field("camera_drop_m", c.camera_drop_m);
  a.Field("image_width_px", c.image_width_px);
  a.Field("image_height_px", c.image_height_px);
  a.Field("focal_px", c.focal_px);
  a.Field("timestep_s", c.timestep_s);
  a.Field("gripper_speed_m_per_s", c.gripper_speed_m_per_s);
  a.Field("gripper_turn_deg_per_s", c.gripper_turn_deg_per_s);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ClothWorldConfig);

nlohmann::json ToJson(const ClothWorldConfig& config) { return io::WriteConfig(config); }
ClothWorldConfig ClothWorldConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<ClothWorldConfig>(json, source);
}

// ----- the world -----

struct ClothWorld::State {
  ClothWorldConfig config;
  int nx = 0;
  int ny = 0;
  std::optional<sim::World> world;
  std::optional<sim::Renderer> renderer;
  std::optional<camera::PinholeCamera> camera;
  geometry::RigidTransform X_WC;
  std::vector<int> particle_bodies;
  // connects[g][k]: the connect constraint from gripper g to particle k.
  std::array<std::vector<int>, 2> connects;
  std::array<std::vector<int>, 2> active;
  std::array<std::optional<int>, 2> held;

  Eigen::Vector3d Hold() const {
    return Eigen::Vector3d(config.hold_position_m[0], config.hold_position_m[1],
                           config.hold_position_m[2]);
  }
};

namespace {

std::string BuildXml(const ClothWorldConfig& config, int nx, int ny) {
  const ClothSpec& cloth = config.cloth;
  sim::SceneBuilder scene("graspose_cloth_" + cloth.name);
  scene.compiler().Set("angle", "radian");
  scene.Section("option")
      .Set("timestep", config.timestep_s)
      .Set("solver", "Newton")
      .Set("iterations", kSolverIterations)
      .Set("tolerance", kSolverTolerance);
  // MuJoCo 2.2 sizes its stack from njmax and nv unless told: 8000 rows would reserve 4 GB.
  scene.Section("size").Set("nconmax", 500).Set("njmax", 3000).Set("nstack", 5000000);
  sim::StudioLook look;
  look.light_intensity = 0.7;
  look.ambient = 0.3;
  sim::StudioOptions studio;
  studio.table = false;
  studio.shadows = false;
  studio.centre_W = Eigen::Vector3d(config.hold_position_m[0], config.hold_position_m[1],
                                    config.hold_position_m[2] - 0.3);
  sim::AddStudio(scene, look, studio);

  scene.asset().Add("texture").Set("name", "cloth").Set("type", "2d").Set("file", kTextureFile);
  scene.asset().Add("material").Set("name", "cloth").Set("texture", "cloth").Set("specular", 0.05);

  const Eigen::Vector3d hold(config.hold_position_m[0], config.hold_position_m[1],
                             config.hold_position_m[2]);
  sim::MjcfElement& world = scene.worldbody();
  for (const char* name : kGripperNames) {
    world.Add("body")
        .Set("name", name)
        .SetBool("mocap", true)
        .Set("pos",
             name == kGripperNames[0] ? hold : Eigen::Vector3d(hold + Eigen::Vector3d(0.6, 0, 0)))
        .Add("geom")
        .Set("name", std::string(name) + "_geom")
        .Set("type", "sphere")
        .Set("size", kGripperRadius_m)
        .Set("rgba", "0.2 0.2 0.22 1")
        .Set("contype", 0)
        .Set("conaffinity", 0);
  }
  // The grid lies flat around `offset`: MuJoCo 2.2 puts particle (i, j) at offset +
  // spacing (i - nx / 2, j - ny / 2, 0) (measured); particle (0, 0) starts under the holder.
  const double s = cloth.particle_spacing_m;
  const Eigen::Vector3d offset = hold + Eigen::Vector3d(0.5 * s * nx, 0.5 * s * ny, 0);
  sim::MjcfElement& composite =
      world.Add("composite")
          .Set("prefix", kPrefix)
          .Set("type", "grid")
          .Set("count", std::to_string(nx) + " " + std::to_string(ny) + " 1")
          .Set("spacing", s)
          .Set("offset", offset);
  composite.Add("skin")
      .Set("material", "cloth")
      .SetBool("texcoord", true)
      .Set("inflate", 0.002)
      .Set("subgrid", 2);
  composite.Add("geom")
      .Set("size", cloth.particle_radius_m)
      .Set("mass", cloth.mass_kg / (nx * ny))
      .Set("rgba", "0.8 0.2 0.2 1");
  composite.Add("joint").Set("kind", "main").Set("damping", cloth.damping);
  for (const char* kind : {"main", "shear"}) {
    composite.Add("tendon")
        .Set("kind", kind)
        .Set("solreffix", {cloth.stretch_timeconst_s, 1.0})
        .Set("solimpfix", "0.99 0.999 0.001")
        .Set("width", 0.001);
  }
  sim::MjcfElement& equality = scene.Section("equality");
  for (int g = 0; g < 2; ++g) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        equality.Add("connect")
            .Set("name", ConnectName(g, j * nx + i))
            .Set("body1", kGripperNames[g])
            .Set("body2", ParticleBody(i, j))
            .Set("anchor", "0 0 0")
            .SetBool("active", false)
            .Set("solref", "0.004 1");
      }
    }
  }
  return scene.ToXml();
}

}  // namespace

ClothWorld::ClothWorld(const ClothWorldConfig& config) : state_(std::make_unique<State>()) {
  config.ValidateOrThrow();
  State& s = *state_;
  s.config = config;
  s.nx = config.cloth.ParticlesX();
  s.ny = config.cloth.ParticlesY();
  sim::WorldOptions options;
  options.source_name = "cloth_" + config.cloth.name + ".xml";
  options.images[kTextureFile] = ClothTexture(config.cloth);
  s.world.emplace(sim::World::FromXmlString(BuildXml(config, s.nx, s.ny), options));
  s.world->SetJointSprings(BendingSprings(*s.world, config.cloth, s.nx, s.ny));
  s.renderer.emplace(sim::RendererConfig{});
  for (int j = 0; j < s.ny; ++j) {
    for (int i = 0; i < s.nx; ++i) s.particle_bodies.push_back(s.world->BodyId(ParticleBody(i, j)));
  }
  for (int g = 0; g < 2; ++g) {
    for (int k = 0; k < s.nx * s.ny; ++k)
      s.connects[g].push_back(s.world->EqualityId(ConnectName(g, k)));
  }
  camera::Intrinsics K;
  K.width_px = config.image_width_px;
  K.height_px = config.image_height_px;
  K.fx = K.fy = config.focal_px;
  K.cx = 0.5 * (K.width_px - 1);
  K.cy = 0.5 * (K.height_px - 1);
  s.camera.emplace(K);
  // Looking along +y at the middle of the hanging cloth: x_C = x_W, y_C = -z_W, z_C = y_W.
  Eigen::Matrix3d R_WC;
  R_WC.col(0) = Eigen::Vector3d::UnitX();
  R_WC.col(1) = -Eigen::Vector3d::UnitZ();
  R_WC.col(2) = Eigen::Vector3d::UnitY();
  s.X_WC = geometry::RigidTransform(
      R_WC, s.Hold() + Eigen::Vector3d(0.0, -config.camera_distance_m, -config.camera_drop_m));
}

ClothWorld::ClothWorld(ClothWorld&&) noexcept = default;
ClothWorld& ClothWorld::operator=(ClothWorld&&) noexcept = default;
ClothWorld::~ClothWorld() = default;

const ClothWorldConfig& ClothWorld::config() const { return state_->config; }
const camera::PinholeCamera& ClothWorld::camera() const { return *state_->camera; }
const geometry::RigidTransform& ClothWorld::X_WC() const { return state_->X_WC; }
int ClothWorld::particle_count() const { return state_->nx * state_->ny; }

int ClothWorld::ParticleIndex(int i, int j) const {
  GRASPOSE_CHECK_ARG(i >= 0 && i < state_->nx && j >= 0 && j < state_->ny,
                     "ClothWorld: particle (" << i << ", " << j << ") is outside the " << state_->nx
                                              << " x " << state_->ny << " grid");
  return j * state_->nx + i;
}

Eigen::Matrix3Xd ClothWorld::ParticlePositions() const {
  return state_->world->BodyPositions(state_->particle_bodies);
}

std::array<int, 4> ClothWorld::CornerIndices() const {
  const int nx = state_->nx, ny = state_->ny;
  return {ParticleIndex(0, 0), ParticleIndex(nx - 1, 0), ParticleIndex(nx - 1, ny - 1),
          ParticleIndex(0, ny - 1)};
}

std::vector<int> ClothWorld::BorderLoop() const {
  const int nx = state_->nx, ny = state_->ny;
  std::vector<int> loop;
  for (int i = 0; i < nx - 1; ++i) loop.push_back(ParticleIndex(i, 0));
  for (int j = 0; j < ny - 1; ++j) loop.push_back(ParticleIndex(nx - 1, j));
  for (int i = nx - 1; i > 0; --i) loop.push_back(ParticleIndex(i, ny - 1));
  for (int j = ny - 1; j > 0; --j) loop.push_back(ParticleIndex(0, j));
  return loop;
}

void ClothWorld::Release(Gripper gripper) {
  State& s = *state_;
  const int g = static_cast<int>(gripper);
  for (int id : s.active[g]) s.world->SetEqualityActive(id, false);
  s.active[g].clear();
  s.held[g].reset();
}

void ClothWorld::Grasp(Gripper gripper, int index) {
  State& s = *state_;
  GRASPOSE_CHECK_ARG(index >= 0 && index < particle_count(), "ClothWorld::Grasp: particle "
                                                                 << index << " is not in [0, "
                                                                 << particle_count() << ")");
  Release(gripper);
  const int g = static_cast<int>(gripper);
  const Eigen::Matrix3Xd p = ParticlePositions();
  const geometry::RigidTransform X_WG_old = X_WG(gripper);
  const geometry::RigidTransform X_WG_new(X_WG_old.rotation(), p.col(index));
  s.world->SetBodyPose(kGripperNames[g], X_WG_new);
  const int i0 = index % s.nx, j0 = index / s.nx;
  const std::array<std::array<int, 2>, 5> pinch = {{{0, 0}, {1, 0}, {-1, 0}, {0, 1}, {0, -1}}};
  for (const auto& [di, dj] : pinch) {
    const int i = i0 + di, j = j0 + dj;
    if (i < 0 || i >= s.nx || j < 0 || j >= s.ny) continue;
    const int k = j * s.nx + i;
    const int id = s.connects[g][k];
    const Eigen::Vector3d anchor = X_WG_new.inverse() * Eigen::Vector3d(p.col(k));
    s.world->SetConnectAnchors(id, anchor, Eigen::Vector3d::Zero());
    s.world->SetEqualityActive(id, true);
    s.active[g].push_back(id);
  }
  s.held[g] = index;
}

std::optional<int> ClothWorld::Held(Gripper gripper) const {
  return state_->held[static_cast<int>(gripper)];
}

geometry::RigidTransform ClothWorld::X_WG(Gripper gripper) const {
  return state_->world->X_WB(kGripperNames[static_cast<int>(gripper)]);
}

void ClothWorld::MoveGripper(Gripper gripper, const geometry::RigidTransform& X_WG_goal) {
  const int g = static_cast<int>(gripper);
  std::array<geometry::RigidTransform, 2> goals = {X_WG(Gripper::kHolder), X_WG(Gripper::kFree)};
  goals[static_cast<size_t>(g)] = X_WG_goal;
  MoveGrippers(goals[0], goals[1]);
}

void ClothWorld::MoveGrippers(const geometry::RigidTransform& X_WHolder,
                              const geometry::RigidTransform& X_WFree) {
  State& s = *state_;
  const std::array<geometry::RigidTransform, 2> start = {X_WG(Gripper::kHolder),
                                                         X_WG(Gripper::kFree)};
  const std::array<const geometry::RigidTransform*, 2> goal = {&X_WHolder, &X_WFree};
  double duration = 0.0;
  std::array<bool, 2> moves{};
  for (size_t g = 0; g < 2; ++g) {
    const double distance = (goal[g]->translation() - start[g].translation()).norm();
    const double angle = geometry::GeodesicAngle(start[g].rotation(), goal[g]->rotation());
    moves[g] = distance > 0.0 || angle > 0.0;
    duration = std::max({duration, distance / s.config.gripper_speed_m_per_s,
                         core::Degrees(angle) / s.config.gripper_turn_deg_per_s});
  }
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / s.config.timestep_s)));
  const std::array<Eigen::Quaterniond, 2> q0 = {Eigen::Quaterniond(start[0].rotation()),
                                                Eigen::Quaterniond(start[1].rotation())};
  const std::array<Eigen::Quaterniond, 2> q1 = {Eigen::Quaterniond(goal[0]->rotation()),
                                                Eigen::Quaterniond(goal[1]->rotation())};
  for (int k = 1; k <= steps; ++k) {
    const double t = static_cast<double>(k) / steps;
    for (size_t g = 0; g < 2; ++g) {
      if (!moves[g]) continue;
      const Eigen::Vector3d p = (1.0 - t) * start[g].translation() + t * goal[g]->translation();
      const Eigen::Matrix3d R = q0[g].slerp(t, q1[g]).normalized().toRotationMatrix();
      s.world->SetBodyPose(kGripperNames[g], geometry::RigidTransform::FromProjectedRotation(R, p));
    }
    s.world->Step(1);
  }
}

void ClothWorld::TurnGripper(Gripper gripper, double angle_rad) {
  const geometry::RigidTransform X_WG_now = X_WG(gripper);
  const Eigen::Matrix3d R_turn =
      Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  MoveGripper(gripper, geometry::RigidTransform::FromProjectedRotation(R_turn * X_WG_now.rotation(),
                                                                       X_WG_now.translation()));
}

void ClothWorld::Settle(double seconds) {
  GRASPOSE_CHECK_ARG(seconds >= 0.0 && std::isfinite(seconds),
                     "ClothWorld::Settle: seconds (" << seconds << ") must be >= 0");
  state_->world->Step(static_cast<int>(std::lround(seconds / state_->config.timestep_s)));
}

double ClothWorld::time_s() const { return state_->world->time_s(); }

ClothFrame ClothWorld::Render() {
  State& s = *state_;
  sim::CameraView view{*s.camera, s.X_WC, 0.1, 10.0};
  sim::RenderOptions options;
  options.segmentation = true;
  const sim::RenderResult image = s.renderer->Render(*s.world, view, options);
  ClothFrame frame;
  frame.rgb = image.rgb;
  frame.depth_m = image.depth_m;
  frame.cloth_mask = image.skin_id >= 0;
  return frame;
}

int64_t ClothWorld::warning_count() const { return state_->world->warning_count(); }

// ----- the initial state -----

InitialState MakeInitialState(ClothWorld& world, uint64_t seed, double settle_s) {
  core::Rng rng(seed);
  InitialState state;
  const geometry::RigidTransform X_hold(
      Eigen::Matrix3d::Identity(),
      Eigen::Vector3d(world.config().hold_position_m[0], world.config().hold_position_m[1],
                      world.config().hold_position_m[2]));
  state.first_particle = static_cast<int>(rng.UniformInt(0, world.particle_count() - 1));
  world.Release(Gripper::kFree);
  world.Grasp(Gripper::kHolder, state.first_particle);
  world.MoveGripper(Gripper::kHolder, X_hold);
  world.Settle(settle_s);
  // The lowest particle, seen from the front: the lowest z.
  const Eigen::Matrix3Xd p = world.ParticlePositions();
  Eigen::Index lowest = 0;
  p.row(2).minCoeff(&lowest);
  state.regrasped_particle = static_cast<int>(lowest);
  world.Grasp(Gripper::kFree, state.regrasped_particle);
  world.Release(Gripper::kHolder);
  // Park the holder aside, bring the regrasped particle up to the holding point, then swap the
  // roles so that the holder holds it.
  world.MoveGripper(Gripper::kFree, X_hold);
  world.Settle(settle_s);
  world.Grasp(Gripper::kHolder, state.regrasped_particle);
  world.Release(Gripper::kFree);
  world.MoveGripper(Gripper::kFree,
                    geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                             X_hold.translation() + Eigen::Vector3d(0.6, 0, 0)));
  const std::array<int, 4> corners = world.CornerIndices();
  const int nx = world.config().cloth.ParticlesX();
  for (int corner : corners) {
    const int di = std::abs(corner % nx - state.regrasped_particle % nx);
    const int dj = std::abs(corner / nx - state.regrasped_particle / nx);
    if (di == 0 && dj == 0) state.is_corner = true;
    if (di <= 1 && dj <= 1) state.near_corner = true;
  }
  return state;
}

}  // namespace graspose::cloth
