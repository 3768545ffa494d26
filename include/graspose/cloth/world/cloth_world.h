// The cloth world (thesis 4.2, Fig. 4.9): a rectangular cloth hanging from a gripper in front
// of an RGB-D camera, with a second, free gripper that grasps by closing on the nearest cloth
// particle. MuJoCo 2.2 stands in for the Baxter robot and the Kinect One.
//
// Frames and units (docs/notation.md): W is the world, z up; metres, seconds, kilograms.
//  - The cloth is a composite grid of nx x ny particles particle_spacing_m apart (nx - 1 =
//    width / spacing, ny - 1 = height / spacing, rounded), particle (i, j) at column i (along
//    the cloth's width) and row j (along its height); its four corners are (0, 0),
//    (nx - 1, 0), (nx - 1, ny - 1), (0, ny - 1). It is drawn as a skin with the hem texture
//    (cloth_texture.h): a band of the hem colour along the whole border. MuJoCo 2.2's grid has
//    no bending stiffness; springs on the grid's discrete Laplacian (ClothSpec::
//    bending_length_m, applied through sim::World::SetJointSprings) give it some. Measured
//    (cloth_world_test): a 27 cm cloth in the thesis's initial position is 0.217 m wide limp and
//    0.308 m with the default 0.04 m bending length.
//  - The holding gripper "holder" and the free gripper "free" are mocap spheres. A grasp is a
//    connect constraint from the gripper to a particle and to the particle's grid neighbours
//    (a pinch, so that turning the gripper about z turns the cloth).
//  - The camera C looks along +y at the hanging cloth from `camera_distance_m` (Kinect One:
//    512 x 424 px, fx = fy = 365 px); its depth image is z in C.
//
// Deterministic: the same config and the same calls give the same states, bit for bit.
// Real-time factor and step cost: docs/BENCHMARKS.md ("Cloth world").
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/world.h"

namespace graspose::cloth {

/// One cloth: size, particles, physics and texture.
struct ClothSpec {
  /// Name in files and messages ("training", "A"), non-empty.
  std::string name = "training";
  /// Size (m) along the grid's columns (width) and rows (height), each in [0.1, 1.5].
  double width_m = 0.42;
  double height_m = 0.42;
  /// Distance between neighbouring particles (m), in [0.01, 0.1]; the sizes must give 4 to 40
  /// particles along each side.
  double particle_spacing_m = 0.03;
  /// Mass of the whole cloth (kg), in [0.005, 2].
  double mass_kg = 0.08;
  /// Particle radius (m), the cloth's thickness for collisions, in [0.001, 0.03].
  double particle_radius_m = 0.006;
  /// Time constant of the length constraints (s), in [0.002, 0.1]: larger is more elastic.
  double stretch_timeconst_s = 0.004;
  /// Damping of the particles' motion (N s / m), in [0, 1]: larger settles faster, swings less.
  double damping = 0.002;
  /// Bending stiffness as the cantilever bending length (m) of textile testing (ASTM D1388:
  /// the cube root of flexural rigidity over weight per area), in [0, 0.15]. Cotton sheeting
  /// is about 0.02, a towel 0.03, denim 0.05. 0 is MuJoCo's limp particle grid, which hangs
  /// narrow with its corners curled. Modelled as springs on the grid's discrete Laplacian
  /// (cloth_world.cpp, BendingSprings).
  double bending_length_m = 0.04;
  /// Base colour (r, g, b in [0, 1]) and pattern ("plain", "stripes" or "checker") of the
  /// texture, and the hem band's colour and width (m along the cloth), width in (0, 0.2].
  std::array<double, 3> base_rgb = {0.25, 0.35, 0.75};
  std::string pattern = "plain";
  std::array<double, 3> hem_rgb = {0.1, 0.85, 0.2};
  double hem_width_m = 0.02;

  /// Particles along the width and the height.
  int ParticlesX() const;
  int ParticlesY() const;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ClothSpec& config);
/// Every field of `spec`.
nlohmann::json ToJson(const ClothSpec& spec);
/// Reads a ClothSpec over the defaults. Throws std::invalid_argument naming `source` and field.
ClothSpec ClothSpecFromJson(const nlohmann::json& json, const std::string& source);

/// The world around the cloth.
struct ClothWorldConfig {
  /// The cloth.
  ClothSpec cloth;
  /// Where the holding gripper holds the cloth (W, m).
  std::array<double, 3> hold_position_m = {0.0, 0.0, 1.35};
  /// Camera distance in front of the holding point (m), in [0.5, 3], and its height below
  /// the holding point (m), in [-0.5, 1]: the camera looks at the middle of the hanging cloth.
  double camera_distance_m = 1.0;
  double camera_drop_m = 0.25;
  /// Camera image (Kinect One depth: 512 x 424, fx = fy = 365 px), each side in [32, 2048].
  int image_width_px = 512;
  int image_height_px = 424;
  double focal_px = 365.0;
  /// Simulation time step (s), in [0.0005, 0.005].
  double timestep_s = 0.002;
  /// Gripper speed when moving (m/s), in (0, 2], and turning speed (deg/s), in (0, 720].
  double gripper_speed_m_per_s = 0.5;
  double gripper_turn_deg_per_s = 90.0;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, ClothWorldConfig& config);
nlohmann::json ToJson(const ClothWorldConfig& config);
ClothWorldConfig ClothWorldConfigFromJson(const nlohmann::json& json, const std::string& source);

/// The two grippers.
enum class Gripper { kHolder, kFree };

/// A rendered RGB-D frame of the cloth world, before any sensor model.
struct ClothFrame {
  /// CV_8UC3 BGR colour (labels only: never a network input).
  cv::Mat rgb;
  /// CV_32FC1 exact depth z in C (m); 0 where nothing is seen.
  cv::Mat depth_m;
  /// CV_8UC1 255 where the cloth is seen (its skin), 0 elsewhere.
  cv::Mat cloth_mask;
};

/// The cloth world: build it once, then move the grippers, step and render.
class ClothWorld {
 public:
  /// Builds the world with the cloth lying flat in the horizontal plane through the holding
  /// point, particle (0, 0) under the holder, nothing grasped. Throws std::invalid_argument for
  /// an invalid config.
  explicit ClothWorld(const ClothWorldConfig& config);
  ClothWorld(ClothWorld&&) noexcept;
  ClothWorld& operator=(ClothWorld&&) noexcept;
  ~ClothWorld();

  const ClothWorldConfig& config() const;
  /// The camera's intrinsics and pose.
  const camera::PinholeCamera& camera() const;
  const geometry::RigidTransform& X_WC() const;

  /// Number of particles and the body id of particle (i, j).
  int particle_count() const;
  int ParticleIndex(int i, int j) const;
  /// Particle positions in W, a 3 x N matrix, column ParticleIndex(i, j).
  Eigen::Matrix3Xd ParticlePositions() const;
  /// The four corner particles' indices, in the order (0,0), (nx-1,0), (nx-1,ny-1), (0,ny-1).
  std::array<int, 4> CornerIndices() const;
  /// The border particles' indices in order around the cloth (a closed loop).
  std::vector<int> BorderLoop() const;

  /// Closes `gripper` on particle `index`: the gripper jumps to the particle and holds it and
  /// its grid neighbours where they are. Releases what it held before.
  void Grasp(Gripper gripper, int index);
  /// Opens `gripper`.
  void Release(Gripper gripper);
  /// The particle `gripper` holds, if any.
  std::optional<int> Held(Gripper gripper) const;
  /// The gripper's pose in W.
  geometry::RigidTransform X_WG(Gripper gripper) const;
  /// Moves `gripper` to X_WG at the configured speeds, stepping the simulation meanwhile.
  void MoveGripper(Gripper gripper, const geometry::RigidTransform& X_WG);
  /// Moves both grippers at once, each along its straight line, arriving together at the
  /// slower one's pace (a two-handed shake).
  void MoveGrippers(const geometry::RigidTransform& X_WHolder,
                    const geometry::RigidTransform& X_WFree);
  /// Turns `gripper` by `angle_rad` about the vertical through it (what it holds turns with
  /// it), at the configured turning speed.
  void TurnGripper(Gripper gripper, double angle_rad);
  /// Steps the simulation for `seconds` (>= 0) with the grippers still.
  void Settle(double seconds);
  /// Simulated time (s).
  double time_s() const;

  /// Renders the camera's view.
  ClothFrame Render();
  /// MuJoCo warnings since the world was built (0 in a healthy run).
  int64_t warning_count() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// The thesis's initial state (4.2.1): grasp a random particle with the holder (drawn from
/// `seed`), let the cloth hang, grasp the lowest particle with the free gripper, open the
/// holder, bring the free gripper to the holding point and let the cloth hang again; the
/// grippers then swap roles so that the holder holds the regrasped particle.
struct InitialState {
  /// The particle first grasped and the lowest one regrasped.
  int first_particle = 0;
  int regrasped_particle = 0;
  /// Whether the regrasped particle is a corner, or within one particle of one.
  bool is_corner = false;
  bool near_corner = false;
};
InitialState MakeInitialState(ClothWorld& world, uint64_t seed, double settle_s = 3.0);

}  // namespace graspose::cloth
