#include "graspose/sim/world.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/sim/camera_view.h"
#include "mujoco_glue_internal.h"
#include "world_internal.h"

namespace graspose::sim {
namespace internal {

WorldState::~WorldState() {
  if (data != nullptr) mj_deleteData(data);
  if (model != nullptr) mj_deleteModel(model);
}

void WorldState::OnMujocoWarning(const std::string& message) {
  ++messages_in_call;
  RecordWarning(message);
}

void WorldState::RecordWarning(const std::string& message) {
  GRASPOSE_LOG(kWarning) << "MuJoCo warning in MJCF " << core::Quote(source_name) << ": "
                         << message;
  if (recent_warnings.size() == kMaxRecentWarnings) recent_warnings.erase(recent_warnings.begin());
  recent_warnings.push_back(message);
}

int64_t WorldState::RuntimeWarningTotal() const {
  int64_t total = 0;
  for (int i = 0; i < mjNWARNING; ++i) total += data->warning[i].number;
  return total;
}

}  // namespace internal

namespace {

// Limits from mjmodel.h (mjMAXVFS files of at most mjMAXVFSNAME characters), with room for
// the XML itself; WorldOptions documents the rounded values.
constexpr size_t kMaxVfsKeyLength = 900;
constexpr size_t kMaxVfsEntries = 1900;
static_assert(kMaxVfsKeyLength < mjMAXVFSNAME && kMaxVfsEntries < mjMAXVFS,
              "WorldOptions' limits must fit MuJoCo's virtual file system");
// MuJoCo's error buffer; its XML messages are a few lines long.
constexpr int kErrorBufferSize = 2048;
// Names listed in an "unknown name" error.
constexpr int kNamesListed = 8;

std::atomic<uint64_t> next_unique_id{1};

// Routes warnings to `state` during one call into MuJoCo and counts them. The simulation
// warnings that MuJoCo counts in mjData::warning but prints only once per kind are counted
// from those counters; other messages (compiler, visualiser) from the handler.
class CallScope {
 public:
  explicit CallScope(internal::WorldState& state)
      : state_(state), scope_(&state), runtime_before_(state.RuntimeWarningTotal()) {
    state_.messages_in_call = 0;
  }
  CallScope(const CallScope&) = delete;
  CallScope& operator=(const CallScope&) = delete;
  ~CallScope() {
    // A reset zeroes MuJoCo's counters; nothing new was counted then.
    const int64_t runtime_new =
        std::max<int64_t>(0, state_.RuntimeWarningTotal() - runtime_before_);
    state_.warning_count += std::max(runtime_new, state_.messages_in_call);
    state_.messages_in_call = 0;
  }

 private:
  internal::WorldState& state_;
  internal::WarningScope scope_;
  int64_t runtime_before_;
};

// Poses of bodies, geoms, cameras and lights from qpos and mocap (no dynamics).
void UpdateKinematics(const mjModel* m, mjData* d) {
  mj_kinematics(m, d);
  mj_comPos(m, d);
  mj_camlight(m, d);
}

struct VfsDeleter {
  void operator()(mjVFS* vfs) const {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};
using VfsPtr = std::unique_ptr<mjVFS, VfsDeleter>;

void AddToVfs(mjVFS* vfs, const std::string& name, const void* bytes, size_t size) {
  GRASPOSE_CHECK_ARG(size <= static_cast<size_t>(std::numeric_limits<int>::max()),
                     "WorldOptions: file " << core::Quote(name) << " (" << size
                                           << " bytes) is too large for MuJoCo");
  const int status = mj_makeEmptyFileVFS(vfs, name.c_str(), static_cast<int>(size));
  GRASPOSE_CHECK_ARG(status == 0, "WorldOptions: cannot add "
                                      << core::Quote(name) << " to MuJoCo's virtual file system ("
                                      << (status == 2 ? "repeated name" : "full") << ")");
  const int index = mj_findFileVFS(vfs, name.c_str());
  GRASPOSE_CHECK_INTERNAL(index >= 0, "file " << name << " vanished from the VFS");
  if (size > 0) std::memcpy(vfs->filedata[index], bytes, size);
}

// A VFS holding the options' files and images (PNG-encoded), or null when there are none.
VfsPtr MakeVfs(const WorldOptions& options, const std::string* xml) {
  if (options.files.empty() && options.images.empty() && xml == nullptr) return nullptr;
  VfsPtr vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  if (xml != nullptr) AddToVfs(vfs.get(), kReservedModelFileName, xml->data(), xml->size());
  for (const auto& [name, bytes] : options.files) {
    AddToVfs(vfs.get(), name, bytes.data(), bytes.size());
  }
  for (const auto& [name, image] : options.images) {
    std::vector<unsigned char> png;
    GRASPOSE_CHECK_RUNTIME(cv::imencode(".png", image, png),
                           "WorldOptions: cannot encode image " << core::Quote(name) << " as PNG");
    AddToVfs(vfs.get(), name, png.data(), png.size());
  }
  return vfs;
}

// Loads and compiles; `asset_hint` (may be empty) is appended to errors about files.
std::unique_ptr<internal::WorldState> Load(const std::string& load_path, const mjVFS* vfs,
                                           const std::string& source_name,
                                           const std::string& asset_hint) {
  internal::InstallMujocoHandlers();
  auto state = std::make_unique<internal::WorldState>();
  state->source_name = source_name;
  state->unique_id = next_unique_id.fetch_add(1);

  // No mjData exists yet: collect the compiler's warnings and replay them into the state.
  internal::CollectingWarningSink compile_warnings;
  char error[kErrorBufferSize] = "";
  {
    internal::WarningScope scope(&compile_warnings);
    state->model = mj_loadXML(load_path.c_str(), vfs, error, kErrorBufferSize);
  }
  if (state->model == nullptr) {
    const std::string text =
        error[0] != '\0' ? internal::OneLine(error) : std::string("MuJoCo could not load it");
    const bool about_files = text.find("file") != std::string::npos;
    GRASPOSE_THROW_ARG(
        "MJCF " << core::Quote(source_name) << ": " << text
                << (about_files && !asset_hint.empty() ? " (" + asset_hint + ")" : std::string()));
  }
  for (const std::string& message : compile_warnings.messages) state->RecordWarning(message);
  state->warning_count = static_cast<int64_t>(compile_warnings.messages.size());
  // With a model, MuJoCo's error buffer holds its compiler warning, if any.
  if (error[0] != '\0') {
    state->RecordWarning(internal::OneLine(error));
    ++state->warning_count;
  }

  state->data = mj_makeData(state->model);
  GRASPOSE_CHECK_RUNTIME(state->data != nullptr, "MJCF " << core::Quote(source_name)
                                                         << ": MuJoCo could not allocate its data");
  CallScope scope(*state);
  mj_forward(state->model, state->data);
  return state;
}

// "unknown body \"x\" in MJCF \"m.xml\" (it has 3 bodies: \"world\", \"a\", \"b\")".
[[noreturn]] void ThrowUnknownName(const internal::WorldState& state, int object_type,
                                   const char* kind, const char* kinds, const std::string& name,
                                   int count) {
  std::ostringstream message;
  message << "unknown " << kind << " " << core::Quote(name) << " in MJCF "
          << core::Quote(state.source_name) << " (it has " << count << " "
          << (count == 1 ? kind : kinds);
  int listed = 0;
  for (int id = 0; id < count && listed < kNamesListed; ++id) {
    const char* existing = mj_id2name(state.model, object_type, id);
    if (existing == nullptr || existing[0] == '\0') continue;
    message << (listed == 0 ? ": " : ", ") << core::Quote(existing);
    ++listed;
  }
  if (count > listed && listed > 0) message << ", ...";
  message << ")";
  core::ThrowInvalidArgument(message.str());
}

// Looks up a named object of `object_type` ("body"/"bodies" in messages).
int LookUp(const internal::WorldState& state, int object_type, const char* kind, const char* kinds,
           const std::string& name, int count) {
  const int id = mj_name2id(state.model, object_type, name.c_str());
  if (id < 0) ThrowUnknownName(state, object_type, kind, kinds, name, count);
  return id;
}

void CheckId(int id, int count, const char* kind) {
  GRASPOSE_CHECK_ARG(id >= 0 && id < count,
                     kind << " id (" << id << ") must lie in [0, " << count << ")");
}

geometry::RigidTransform FromPosAndRowMajorMat(const mjtNum* pos, const mjtNum* mat) {
  const Eigen::Matrix3d R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(mat);
  // MuJoCo's frames come from unit quaternions; re-projection only removes rounding.
  return geometry::RigidTransform::FromProjectedRotation(R,
                                                         Eigen::Vector3d(pos[0], pos[1], pos[2]));
}

// qpos address of a hinge or slide joint.
int OneDofJointQposAddress(const internal::WorldState& state, const std::string& joint_name,
                           int joint_id) {
  const int type = state.model->jnt_type[joint_id];
  GRASPOSE_CHECK_ARG(type == mjJNT_HINGE || type == mjJNT_SLIDE,
                     "joint " << core::Quote(joint_name) << " in MJCF "
                              << core::Quote(state.source_name)
                              << " is a ball or free joint; only hinge and slide joints have one "
                                 "position");
  return state.model->jnt_qposadr[joint_id];
}

}  // namespace

void WorldOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(!source_name.empty(), "WorldOptions: source_name must not be empty");
  GRASPOSE_CHECK_ARG(files.size() + images.size() <= kMaxVfsEntries,
                     "WorldOptions: " << files.size() + images.size()
                                      << " files and images exceed MuJoCo's limit of "
                                      << kMaxVfsEntries);
  auto check_key = [](const std::string& key, const char* field) {
    GRASPOSE_CHECK_ARG(!key.empty(), "WorldOptions: " << field << " has an empty file name");
    GRASPOSE_CHECK_ARG(key.find('/') == std::string::npos && key.find('\\') == std::string::npos,
                       "WorldOptions: " << field << " key " << core::Quote(key)
                                        << " must be a file name without a folder (MuJoCo "
                                           "matches file references by their last component)");
    GRASPOSE_CHECK_ARG(key.size() <= kMaxVfsKeyLength,
                       "WorldOptions: " << field << " key of " << key.size()
                                        << " characters exceeds " << kMaxVfsKeyLength);
    GRASPOSE_CHECK_ARG(key != kReservedModelFileName,
                       "WorldOptions: " << field << " key " << core::Quote(key)
                                        << " is reserved for the model's own XML");
  };
  for (const auto& [name, bytes] : files) check_key(name, "files");
  for (const auto& [name, image] : images) {
    check_key(name, "images");
    GRASPOSE_CHECK_ARG(name.size() > 4 && name.compare(name.size() - 4, 4, ".png") == 0,
                       "WorldOptions: images key " << core::Quote(name) << " must end in \".png\"");
    GRASPOSE_CHECK_ARG(!image.empty(), "WorldOptions: image " << core::Quote(name) << " is empty");
    GRASPOSE_CHECK_ARG(image.type() == CV_8UC3 || image.type() == CV_8UC1,
                       "WorldOptions: image " << core::Quote(name) << " has OpenCV type "
                                              << image.type()
                                              << "; expected CV_8UC3 (BGR) or CV_8UC1");
    GRASPOSE_CHECK_ARG(files.count(name) == 0,
                       "WorldOptions: " << core::Quote(name) << " is both in files and images");
  }
}

World::World(std::unique_ptr<internal::WorldState> state) : state_(std::move(state)) {}
World::World(World&& other) noexcept = default;
World& World::operator=(World&& other) noexcept = default;
World::~World() = default;

World World::FromXmlString(const std::string& xml, const WorldOptions& options) {
  options.ValidateOrThrow();
  VfsPtr vfs = MakeVfs(options, &xml);
  // MuJoCo finds the XML in the VFS by its file name and resolves disk assets against the
  // folder of the path it is given.
  const std::filesystem::path load_path = options.base_dir / kReservedModelFileName;
  const std::string asset_hint =
      "files not in WorldOptions files or images are read relative to " +
      core::Quote(options.base_dir.empty() ? std::filesystem::current_path().string()
                                           : options.base_dir.string());
  return World(Load(load_path.string(), vfs.get(), options.source_name, asset_hint));
}

World World::FromXmlFile(const std::filesystem::path& path, const WorldOptions& options) {
  options.ValidateOrThrow();
  std::error_code error;
  GRASPOSE_CHECK_ARG(std::filesystem::is_regular_file(path, error),
                     "MJCF " << core::Quote(path.string()) << ": no such file");
  VfsPtr vfs = MakeVfs(options, nullptr);
  return World(Load(path.string(), vfs.get(), path.string(), ""));
}

const std::string& World::source_name() const { return state_->source_name; }
uint64_t World::unique_id() const { return state_->unique_id; }

namespace {

// qfrc_applied = the joint springs' forces at the current state.
void ApplyJointSprings(const internal::WorldState& state) {
  const mjModel* m = state.model;
  mjData* d = state.data;
  mju_zero(d->qfrc_applied, m->nv);
  for (const internal::WorldState::Spring& spring : state.springs) {
    double length = 0.0, speed = 0.0;
    for (const auto& term : spring.terms) {
      length += term.coef * (d->qpos[term.qpos] - m->qpos0[term.qpos]);
      speed += term.coef * d->qvel[term.dof];
    }
    const double force = -spring.stiffness * length - spring.damping * speed;
    for (const auto& term : spring.terms) d->qfrc_applied[term.dof] += term.coef * force;
  }
}

}  // namespace

void World::Step(int steps) {
  GRASPOSE_CHECK_ARG(steps >= 0, "Step: steps (" << steps << ") must be >= 0");
  CallScope scope(*state_);
  for (int i = 0; i < steps; ++i) {
    if (!state_->springs.empty()) ApplyJointSprings(*state_);
    mj_step(state_->model, state_->data);
  }
}

void World::SetJointSprings(const std::vector<JointSpring>& springs) {
  const mjModel* m = state_->model;
  std::vector<internal::WorldState::Spring> resolved;
  resolved.reserve(springs.size());
  for (size_t k = 0; k < springs.size(); ++k) {
    const JointSpring& spring = springs[k];
    GRASPOSE_CHECK_ARG(!spring.joints.empty(), "SetJointSprings: spring " << k << " has no joints");
    GRASPOSE_CHECK_ARG(std::isfinite(spring.stiffness) && spring.stiffness >= 0.0 &&
                           std::isfinite(spring.damping) && spring.damping >= 0.0,
                       "SetJointSprings: spring " << k << " has stiffness " << spring.stiffness
                                                  << " and damping " << spring.damping
                                                  << "; both must be finite and >= 0");
    internal::WorldState::Spring out;
    out.stiffness = spring.stiffness;
    out.damping = spring.damping;
    for (const auto& [joint, coef] : spring.joints) {
      GRASPOSE_CHECK_ARG(joint >= 0 && joint < m->njnt, "SetJointSprings: spring "
                                                            << k << " names joint id " << joint
                                                            << ", not in [0, " << m->njnt << ")");
      GRASPOSE_CHECK_ARG(m->jnt_type[joint] == mjJNT_HINGE || m->jnt_type[joint] == mjJNT_SLIDE,
                         "SetJointSprings: spring " << k << ": joint id " << joint
                                                    << " is a ball or free joint; only hinge and "
                                                       "slide joints have one position");
      GRASPOSE_CHECK_ARG(std::isfinite(coef), "SetJointSprings: spring "
                                                  << k << ": the coefficient of joint id " << joint
                                                  << " (" << coef << ") must be finite");
      out.terms.push_back({m->jnt_qposadr[joint], m->jnt_dofadr[joint], coef});
    }
    resolved.push_back(std::move(out));
  }
  state_->springs = std::move(resolved);
  if (state_->springs.empty()) mju_zero(state_->data->qfrc_applied, m->nv);
}

void World::Forward() {
  CallScope scope(*state_);
  mj_forward(state_->model, state_->data);
}

void World::Reset() {
  CallScope scope(*state_);
  mj_resetData(state_->model, state_->data);
  UpdateKinematics(state_->model, state_->data);
}

double World::time_s() const { return state_->data->time; }
double World::timestep_s() const { return state_->model->opt.timestep; }
int World::body_count() const { return state_->model->nbody; }
int World::geom_count() const { return state_->model->ngeom; }

int World::BodyId(const std::string& name) const {
  return LookUp(*state_, mjOBJ_BODY, "body", "bodies", name, state_->model->nbody);
}
int World::GeomId(const std::string& name) const {
  return LookUp(*state_, mjOBJ_GEOM, "geom", "geoms", name, state_->model->ngeom);
}
int World::JointId(const std::string& name) const {
  return LookUp(*state_, mjOBJ_JOINT, "joint", "joints", name, state_->model->njnt);
}
int World::ActuatorId(const std::string& name) const {
  return LookUp(*state_, mjOBJ_ACTUATOR, "actuator", "actuators", name, state_->model->nu);
}

int World::EqualityId(const std::string& name) const {
  return LookUp(*state_, mjOBJ_EQUALITY, "equality constraint", "equality constraints", name,
                state_->model->neq);
}

void World::SetEqualityActive(int id, bool active) {
  CheckId(id, state_->model->neq, "equality constraint");
  state_->model->eq_active[id] = active ? 1 : 0;
}

bool World::EqualityActive(int id) const {
  CheckId(id, state_->model->neq, "equality constraint");
  return state_->model->eq_active[id] != 0;
}

void World::SetConnectAnchors(int id, const Eigen::Vector3d& anchor_1,
                              const Eigen::Vector3d& anchor_2) {
  CheckId(id, state_->model->neq, "equality constraint");
  GRASPOSE_CHECK_ARG(state_->model->eq_type[id] == mjEQ_CONNECT,
                     "SetConnectAnchors: equality constraint " << id << " of MJCF "
                                                               << core::Quote(state_->source_name)
                                                               << " is not a connect constraint");
  GRASPOSE_CHECK_ARG(anchor_1.allFinite() && anchor_2.allFinite(),
                     "SetConnectAnchors: anchors must be finite");
  mjtNum* data = state_->model->eq_data + mjNEQDATA * id;
  for (int i = 0; i < 3; ++i) {
    data[i] = anchor_1[i];
    data[3 + i] = anchor_2[i];
  }
}

std::pair<int, int> World::EqualityBodies(int id) const {
  CheckId(id, state_->model->neq, "equality constraint");
  return {state_->model->eq_obj1id[id], state_->model->eq_obj2id[id]};
}

void World::ZeroVelocities() {
  for (int i = 0; i < state_->model->nv; ++i) state_->data->qvel[i] = 0.0;
}

std::string World::BodyName(int body_id) const {
  CheckId(body_id, state_->model->nbody, "body");
  const char* name = mj_id2name(state_->model, mjOBJ_BODY, body_id);
  return name != nullptr ? name : "";
}

std::string World::GeomName(int geom_id) const {
  CheckId(geom_id, state_->model->ngeom, "geom");
  const char* name = mj_id2name(state_->model, mjOBJ_GEOM, geom_id);
  return name != nullptr ? name : "";
}

int World::GeomBodyId(int geom_id) const {
  CheckId(geom_id, state_->model->ngeom, "geom");
  return state_->model->geom_bodyid[geom_id];
}

geometry::RigidTransform World::X_WB(const std::string& body_name) const {
  return X_WB(BodyId(body_name));
}

geometry::RigidTransform World::X_WB(int body_id) const {
  CheckId(body_id, state_->model->nbody, "body");
  const mjtNum* p = state_->data->xpos + 3 * body_id;
  const mjtNum* q = state_->data->xquat + 4 * body_id;
  return geometry::RigidTransform::FromQuaternionWxyz(Eigen::Vector4d(q[0], q[1], q[2], q[3]),
                                                      Eigen::Vector3d(p[0], p[1], p[2]));
}

geometry::RigidTransform World::X_WGeom(const std::string& geom_name) const {
  const int id = GeomId(geom_name);
  return FromPosAndRowMajorMat(state_->data->geom_xpos + 3 * id, state_->data->geom_xmat + 9 * id);
}

Eigen::Matrix3Xd World::BodyPositions(const std::vector<int>& body_ids) const {
  Eigen::Matrix3Xd positions(3, static_cast<Eigen::Index>(body_ids.size()));
  for (size_t i = 0; i < body_ids.size(); ++i) {
    CheckId(body_ids[i], state_->model->nbody, "body");
    const mjtNum* p = state_->data->xpos + 3 * body_ids[i];
    positions.col(static_cast<Eigen::Index>(i)) = Eigen::Vector3d(p[0], p[1], p[2]);
  }
  return positions;
}

void World::SetBodyPose(const std::string& body_name, const geometry::RigidTransform& X_WB) {
  const int id = BodyId(body_name);
  const mjModel* m = state_->model;
  mjData* d = state_->data;
  const Eigen::Vector4d q = X_WB.ToQuaternionWxyz();
  const Eigen::Vector3d& p = X_WB.translation();
  const int mocap_id = m->body_mocapid[id];
  if (mocap_id >= 0) {
    for (int i = 0; i < 3; ++i) d->mocap_pos[3 * mocap_id + i] = p[i];
    for (int i = 0; i < 4; ++i) d->mocap_quat[4 * mocap_id + i] = q[i];
  } else {
    const int joint = m->body_jntadr[id];
    GRASPOSE_CHECK_ARG(m->body_jntnum[id] == 1 && m->jnt_type[joint] == mjJNT_FREE,
                       "SetBodyPose: body " << core::Quote(body_name) << " in MJCF "
                                            << core::Quote(state_->source_name)
                                            << " is neither a mocap body nor moved by a single "
                                               "free joint (it has "
                                            << m->body_jntnum[id] << " joints)");
    mjtNum* qpos = d->qpos + m->jnt_qposadr[joint];
    for (int i = 0; i < 3; ++i) qpos[i] = p[i];
    for (int i = 0; i < 4; ++i) qpos[3 + i] = q[i];
    mjtNum* qvel = d->qvel + m->jnt_dofadr[joint];
    for (int i = 0; i < 6; ++i) qvel[i] = 0.0;
  }
  CallScope scope(*state_);
  UpdateKinematics(m, d);
}

double World::JointPosition(const std::string& joint_name) const {
  const int id = JointId(joint_name);
  return state_->data->qpos[OneDofJointQposAddress(*state_, joint_name, id)];
}

void World::SetJointPosition(const std::string& joint_name, double position) {
  const int id = JointId(joint_name);
  const int address = OneDofJointQposAddress(*state_, joint_name, id);
  GRASPOSE_CHECK_ARG(std::isfinite(position), "SetJointPosition: position ("
                                                  << position << ") of joint "
                                                  << core::Quote(joint_name) << " must be finite");
  state_->data->qpos[address] = position;
  state_->data->qvel[state_->model->jnt_dofadr[id]] = 0.0;
  CallScope scope(*state_);
  UpdateKinematics(state_->model, state_->data);
}

void World::SetControl(const std::string& actuator_name, double value) {
  const int id = ActuatorId(actuator_name);
  GRASPOSE_CHECK_ARG(std::isfinite(value), "SetControl: value (" << value << ") of actuator "
                                                                 << core::Quote(actuator_name)
                                                                 << " must be finite");
  state_->data->ctrl[id] = value;
}

double World::JointVelocity(const std::string& joint_name) const {
  return state_->data->qvel[JointDof(joint_name)];
}

std::pair<double, double> World::JointRange(const std::string& joint_name) const {
  const int id = JointId(joint_name);
  OneDofJointQposAddress(*state_, joint_name, id);
  if (!state_->model->jnt_limited[id]) {
    return {-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  }
  return {state_->model->jnt_range[2 * id], state_->model->jnt_range[2 * id + 1]};
}

int World::JointDof(const std::string& joint_name) const {
  const int id = JointId(joint_name);
  OneDofJointQposAddress(*state_, joint_name, id);
  return state_->model->jnt_dofadr[id];
}

int World::dof_count() const { return state_->model->nv; }

Eigen::MatrixXd World::BodyJacobian(int body_id, const Eigen::Vector3d& p_W) const {
  GRASPOSE_CHECK_ARG(
      body_id >= 0 && body_id < state_->model->nbody,
      "BodyJacobian: body id " << body_id << " is outside [0, " << state_->model->nbody << ")");
  const int nv = state_->model->nv;
  std::vector<mjtNum> linear(3 * static_cast<size_t>(nv)), angular(3 * static_cast<size_t>(nv));
  const mjtNum point[3] = {p_W.x(), p_W.y(), p_W.z()};
  mj_jac(state_->model, state_->data, linear.data(), angular.data(), point, body_id);
  Eigen::MatrixXd jacobian(6, nv);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < nv; ++c) {
      jacobian(r, c) = linear[r * nv + c];
      jacobian(r + 3, c) = angular[r * nv + c];
    }
  }
  return jacobian;
}

std::vector<Contact> World::Contacts() const {
  std::vector<Contact> contacts;
  const mjData* d = state_->data;
  contacts.reserve(static_cast<size_t>(d->ncon));
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    contacts.push_back({c.geom1, c.geom2, c.dist, Eigen::Vector3d(c.pos[0], c.pos[1], c.pos[2])});
  }
  return contacts;
}

void World::SetGeomSize(const std::string& geom_name, const Eigen::Vector3d& size) {
  const int id = GeomId(geom_name);
  GRASPOSE_CHECK_ARG(size.allFinite() && size.minCoeff() > 0.0,
                     "SetGeomSize: size (" << size.transpose() << ") of geom "
                                           << core::Quote(geom_name)
                                           << " must be finite and positive");
  mjModel* m = state_->model;
  // The bounding radius MuJoCo 2.2's broadphase and narrowphase filter use (geom_rbound; 2.2
  // has no geom_aabb), as its compiler computes it.
  double rbound = 0.0;
  switch (m->geom_type[id]) {
    case mjGEOM_BOX:
      rbound = size.norm();
      break;
    case mjGEOM_SPHERE:
      rbound = size[0];
      break;
    case mjGEOM_CAPSULE:
      rbound = size[0] + size[1];
      break;
    case mjGEOM_CYLINDER:
      rbound = std::hypot(size[0], size[1]);
      break;
    default:
      GRASPOSE_THROW_ARG("SetGeomSize: geom " << core::Quote(geom_name)
                                              << " is not a box, sphere, capsule or cylinder");
  }
  for (int i = 0; i < 3; ++i) m->geom_size[3 * id + i] = size[i];
  m->geom_rbound[id] = rbound;
}

void World::SetGeomRgba(const std::string& geom_name, const Eigen::Vector4d& rgba) {
  const int id = GeomId(geom_name);
  GRASPOSE_CHECK_ARG(rgba.allFinite() && rgba.minCoeff() >= 0.0 && rgba.maxCoeff() <= 1.0,
                     "SetGeomRgba: rgba (" << rgba.transpose() << ") of geom "
                                           << core::Quote(geom_name)
                                           << " must have every entry in [0, 1]");
  for (int i = 0; i < 4; ++i) state_->model->geom_rgba[4 * id + i] = static_cast<float>(rgba[i]);
}

geometry::RigidTransform World::X_WCamera(const std::string& camera_name) const {
  const int id =
      LookUp(*state_, mjOBJ_CAMERA, "camera", "cameras", camera_name, state_->model->ncam);
  return FromMujocoCameraFrame(
      FromPosAndRowMajorMat(state_->data->cam_xpos + 3 * id, state_->data->cam_xmat + 9 * id));
}

double World::CameraFovYDeg(const std::string& camera_name) const {
  const int id =
      LookUp(*state_, mjOBJ_CAMERA, "camera", "cameras", camera_name, state_->model->ncam);
  return state_->model->cam_fovy[id];
}

double World::default_near_m() const {
  return static_cast<double>(state_->model->vis.map.znear) * state_->model->stat.extent;
}

double World::default_far_m() const {
  return static_cast<double>(state_->model->vis.map.zfar) * state_->model->stat.extent;
}

int64_t World::warning_count() const { return state_->warning_count; }

const std::vector<std::string>& World::recent_warnings() const { return state_->recent_warnings; }

}  // namespace graspose::sim
