// World: a MuJoCo model and its state, loaded from MJCF. The only owner of mjModel/mjData in
// graspose; the MuJoCo headers stay inside src/sim.
//
// Conventions (docs/notation.md):
//  - W is MuJoCo's world frame (z up in our MJCF). Poses are X_WB = (R_WB, p_WB), metres.
//  - MuJoCo's quaternions (xquat, qpos of free joints, mocap_quat) are (w, x, y, z); they are
//    converted to geometry::RigidTransform here and never leave this module raw.
//  - Camera poses returned here are in OpenCV's camera convention (x right, y down, z forward);
//    see camera_view.h for the conversion from MuJoCo's (-z forward, +y up).
//  - Ids are MuJoCo's indices (body 0 is the world body); names are the MJCF names.
//
// Kinematics: every setter (SetBodyPose, SetJointPosition, Reset, ...) updates the poses of
// bodies, geoms, cameras and lights (mj_kinematics + mj_camlight), so that X_WB() and rendering
// see the change at once. Contacts, forces and sensors are updated by Step() and Forward().
//
// Warnings: MuJoCo's warnings (a full contact buffer, unstable simulation, ...) raised while
// this World is loaded or stepped are logged at kWarning with the model's name and counted in
// warning_count(); a test can demand warning_count() == 0.
//
// Thread safety: a World is not thread-safe; distinct Worlds may be used from distinct threads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::sim {

namespace internal {
struct WorldState;
}  // namespace internal

class Renderer;

/// The virtual file name under which FromXmlString() serves the XML text to MuJoCo; it may
/// not be used as a key of WorldOptions::files or WorldOptions::images.
inline constexpr const char* kReservedModelFileName = "__graspose_model__.xml";

/// Options for loading a World.
struct WorldOptions {
  /// Name of the model in messages ("MJCF \"<name>\": ...") when it is loaded from a string.
  /// FromXmlFile() uses the file's path instead.
  std::string source_name = "model.xml";
  /// Folder against which MJCF file references that are not in `files` or `images` are
  /// resolved for a model loaded from a string (meshes, textures, <include>). Empty: the
  /// current working directory. Ignored by FromXmlFile(), which uses the file's own folder.
  std::filesystem::path base_dir;
  /// Files served from memory through MuJoCo's virtual file system, keyed by file name (no
  /// folder). MuJoCo matches an MJCF `file="..."` attribute by its last path component, so
  /// `file="meshes/part.stl"` finds the key "part.stl". Any asset MuJoCo reads (mesh files,
  /// PNG textures, included XML) can be served this way.
  std::map<std::string, std::vector<unsigned char>> files;
  /// Images served as PNG textures, keyed by the file name the MJCF uses (it must end in
  /// ".png"): `<texture name="board" type="2d" file="board.png"/>`. Each image is CV_8UC3 in
  /// OpenCV's BGR order or CV_8UC1 grey, non-empty. Orientation on a plane geom with a
  /// material texrepeat="1 1": image row 0 lies along the plane's +y edge and column 0 along
  /// its -x edge, so seen from +z with +y pointing up the image appears upright
  /// (renderer_test.cpp checks it).
  std::map<std::string, cv::Mat> images;

  /// Throws std::invalid_argument naming the field and value: empty source_name, an empty,
  /// path-like (contains '/' or '\\') or over-long (> 900 characters) key, an image key that
  /// does not end in ".png", an empty image or one of another type, a key in both maps, the
  /// reserved key kReservedModelFileName, or more than 1900 entries in all.
  void ValidateOrThrow() const;
};

/// A linear spring on a combination of 1-DoF joints (hinge or slide): a fixed tendon computed
/// sparsely. Its length is s = sum_k coef_k (q_k - q0_k), q0 the model's qpos0, and it pulls
/// with -stiffness s - damping ds/dt along s, i.e. coef_k times that on joint k. Cloth bending
/// uses it: MuJoCo 2.2 keeps tendon Jacobians dense (n_tendons x n_dofs), far slower for the
/// ~1000 springs of a 15 x 15 cloth.
struct JointSpring {
  /// (joint id, coefficient) pairs, at least one; coefficients finite.
  std::vector<std::pair<int, double>> joints;
  /// N/m (slide) or N m/rad (hinge), >= 0; damping in N s/m or N m s/rad, >= 0.
  double stiffness = 0.0;
  double damping = 0.0;
};

/// A contact MuJoCo found in the last Step() or Forward(): two geoms within their margins.
struct Contact {
  int geom1 = -1;
  int geom2 = -1;
  /// Signed distance between the geoms (m): negative when they penetrate, positive up to the
  /// margin when they are near.
  double distance_m = 0.0;
  /// The contact point in the world (m).
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
};

/// A loaded MuJoCo model with its simulation state. Movable, not copyable; a moved-from World
/// may only be assigned to or destroyed.
class World {
 public:
  /// Compiles MJCF text. Throws std::invalid_argument with MuJoCo's message and the model
  /// name ("MJCF \"model.xml\": XML Error: Schema violation: unrecognized element; Element
  /// 'bogus', line 3") if the XML does not parse or compile, or if `options` are invalid.
  static World FromXmlString(const std::string& xml, const WorldOptions& options = {});
  /// Loads an MJCF (or URDF) file; relative asset paths resolve against its folder, and
  /// `options.files` / `options.images` are served first. Throws std::invalid_argument naming
  /// the path if the file does not exist or does not compile (MuJoCo's message included).
  static World FromXmlFile(const std::filesystem::path& path, const WorldOptions& options = {});

  World(World&& other) noexcept;
  World& operator=(World&& other) noexcept;
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World();

  /// The model's name in messages: the file path or WorldOptions::source_name.
  const std::string& source_name() const;
  /// A number unique to this World in the process (Renderer uses it to know when to upload a
  /// model's meshes and textures again).
  uint64_t unique_id() const;

  /// Advances the simulation by `steps` (>= 0) time steps of timestep_s(). Throws
  /// std::invalid_argument for a negative count.
  void Step(int steps = 1);
  /// Recomputes everything that depends on the state (mj_forward) without advancing time.
  void Forward();
  /// Resets the state to the model's initial one (qpos0, time 0, zero velocities, mocap
  /// bodies at their MJCF poses) and updates the kinematics.
  void Reset();
  /// Simulated time (s).
  double time_s() const;
  /// The integrator's time step (s), from <option timestep>.
  double timestep_s() const;

  /// Number of bodies, including the world body 0.
  int body_count() const;
  /// Number of geoms.
  int geom_count() const;
  /// The id of the body called `name`. Throws std::invalid_argument naming the unknown name,
  /// the model and a few bodies that exist.
  int BodyId(const std::string& name) const;
  /// The id of the geom called `name`. Throws like BodyId().
  int GeomId(const std::string& name) const;
  /// The id of the joint called `name`. Throws like BodyId().
  int JointId(const std::string& name) const;
  /// The id of the actuator called `name`. Throws like BodyId().
  int ActuatorId(const std::string& name) const;
  /// The name of body `body_id` ("" if unnamed). Throws std::invalid_argument if out of range.
  std::string BodyName(int body_id) const;
  /// The name of geom `geom_id` ("" if unnamed). Throws std::invalid_argument if out of range.
  std::string GeomName(int geom_id) const;
  /// The body that geom `geom_id` belongs to. Throws std::invalid_argument if out of range.
  int GeomBodyId(int geom_id) const;

  /// The pose of body `name` in the world, X_WB (from xpos / xquat).
  geometry::RigidTransform X_WB(const std::string& body_name) const;
  /// The pose of body `body_id` in the world. Throws std::invalid_argument if out of range.
  geometry::RigidTransform X_WB(int body_id) const;
  /// The pose of geom `name` in the world (the geom's own frame, e.g. a box's centre and axes).
  geometry::RigidTransform X_WGeom(const std::string& geom_name) const;
  /// The positions p_WB (m) of the given bodies as a [3,N] matrix, column i for body_ids[i]
  /// (cloth particles are bodies). Throws std::invalid_argument naming a bad id.
  Eigen::Matrix3Xd BodyPositions(const std::vector<int>& body_ids) const;

  /// Places body `name` at X_WB. The body must be a mocap body, or have a free joint as its
  /// only joint, and its parent must be the world body (so that qpos is X_WB); its velocity is
  /// set to zero. Throws std::invalid_argument naming the body otherwise.
  void SetBodyPose(const std::string& body_name, const geometry::RigidTransform& X_WB);
  /// The position of a 1-DoF joint (hinge: rad, slide: m). Throws std::invalid_argument for
  /// an unknown name or a ball/free joint.
  double JointPosition(const std::string& joint_name) const;
  /// Sets the position of a 1-DoF joint (hinge: rad, slide: m) and zeroes its velocity.
  /// Throws std::invalid_argument for an unknown name, a ball/free joint or a non-finite value.
  void SetJointPosition(const std::string& joint_name, double position);
  /// Sets an actuator's control input (its unit depends on the actuator: a position servo
  /// takes rad or m). Out-of-range values are clamped by MuJoCo if the actuator is
  /// ctrllimited. Throws std::invalid_argument for an unknown name or a non-finite value.
  void SetControl(const std::string& actuator_name, double value);

  /// The id of the equality constraint called `name`. Throws like BodyId().
  int EqualityId(const std::string& name) const;
  /// Switches equality constraint `id` on or off (a gripper closing on a cloth particle); it
  /// acts from the next Step(). Throws std::invalid_argument if `id` is out of range.
  void SetEqualityActive(int id, bool active);
  /// Whether equality constraint `id` is on.
  bool EqualityActive(int id) const;
  /// Sets the anchors of connect constraint `id`: the point `anchor_1` in body1's frame is held
  /// at the point `anchor_2` in body2's frame (m). MuJoCo computes anchor_2 once, from the
  /// initial state; a gripper that grasps at run time sets both. Throws std::invalid_argument
  /// if `id` is out of range, not a connect constraint, or an anchor is not finite.
  void SetConnectAnchors(int id, const Eigen::Vector3d& anchor_1, const Eigen::Vector3d& anchor_2);
  /// The two bodies of equality constraint `id` (body1, body2).
  std::pair<int, int> EqualityBodies(int id) const;
  /// Replaces the world's joint springs (none at first). They act in every later Step() as an
  /// applied force, computed from the state before each step; while any are set the world owns
  /// mjData's qfrc_applied. Throws std::invalid_argument naming the spring and the bad joint id,
  /// joint type, coefficient or gain.
  void SetJointSprings(const std::vector<JointSpring>& springs);
  /// Zeroes every joint velocity (after moving things by hand).
  void ZeroVelocities();

  /// The velocity of a 1-DoF joint (rad/s or m/s). Throws like JointPosition().
  double JointVelocity(const std::string& joint_name) const;
  /// The range [min, max] of a 1-DoF joint (rad or m), or (-inf, inf) when it is not limited.
  /// Throws like JointPosition().
  std::pair<double, double> JointRange(const std::string& joint_name) const;
  /// The index of a 1-DoF joint's degree of freedom: its column in BodyJacobian(). Throws like
  /// JointPosition().
  int JointDof(const std::string& joint_name) const;
  /// Degrees of freedom of the model (MuJoCo's nv).
  int dof_count() const;
  /// The Jacobian of the point p_W (m) moving with body `body_id`: rows 0-2 its linear
  /// velocity, rows 3-5 the body's angular velocity, both in the world frame, per unit velocity
  /// of each degree of freedom (6 x dof_count()). Throws std::invalid_argument for a bad id.
  Eigen::MatrixXd BodyJacobian(int body_id, const Eigen::Vector3d& p_W) const;
  /// The contacts of the last Step() or Forward() (empty before either).
  std::vector<Contact> Contacts() const;
  /// Sets the size of geom `name` (MuJoCo's geom_size: a box's half extents, a sphere's radius,
  /// ...) and its bounding radius for collisions. Takes effect at once for rendering and at the
  /// next Step() or Forward() for contacts. Throws std::invalid_argument for an unknown name or
  /// a size that is not finite and positive.
  void SetGeomSize(const std::string& geom_name, const Eigen::Vector3d& size);

  /// Sets the colour of geom `name`: (r, g, b, a), each in [0, 1]. Takes effect at the next
  /// render. Throws std::invalid_argument for an unknown name or a value outside [0, 1].
  void SetGeomRgba(const std::string& geom_name, const Eigen::Vector4d& rgba);

  /// The pose X_WC of the MJCF camera `name` in OpenCV's camera convention (x right, y down,
  /// z forward). Throws std::invalid_argument for an unknown name.
  geometry::RigidTransform X_WCamera(const std::string& camera_name) const;
  /// The vertical field of view of MJCF camera `name` (deg), from its fovy attribute.
  double CameraFovYDeg(const std::string& camera_name) const;

  /// The default near clipping distance (m): <visual><map znear> times the model's extent.
  double default_near_m() const;
  /// The default far clipping distance (m): <visual><map zfar> times the model's extent.
  double default_far_m() const;

  /// Number of MuJoCo warnings raised for this World since it was loaded: those delivered
  /// while compiling, plus every occurrence of a simulation warning (MuJoCo prints each kind
  /// once per reset but counts all of them).
  int64_t warning_count() const;
  /// The most recent warning messages (at most 32), oldest first.
  const std::vector<std::string>& recent_warnings() const;

 private:
  friend class Renderer;  // draws the MuJoCo state directly
  explicit World(std::unique_ptr<internal::WorldState> state);
  internal::WorldState& internal_state() const { return *state_; }
  std::unique_ptr<internal::WorldState> state_;
};

}  // namespace graspose::sim
