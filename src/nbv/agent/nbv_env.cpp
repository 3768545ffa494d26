#include "graspose/nbv/agent/nbv_env.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/config_archive.h"
#include "graspose/nbv/policy/baselines.h"

namespace graspose::nbv {
namespace {

// Joint changes per step are scaled by this (rad) in the observation.
constexpr double kJointStepScale = 0.1;
// The estimate's values in the observation: R_CO's first two columns.
constexpr int kEstimateValues = 6;

nlohmann::json MatrixJson(const Eigen::Matrix3d& R) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({R(r, 0), R(r, 1), R(r, 2)});
  return rows;
}

}  // namespace

void NbvEnvConfig::ValidateOrThrow() const {
  world.ValidateOrThrow();
  reward.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(reward_estimates >= 1 && reward_estimates <= 100,
                     "nbv env reward_estimates must be in [1, 100], got " << reward_estimates);
}

template <typename Archive>
void Serialize(Archive& a, NbvEnvConfig& c) {
  a.Object("world", c.world);
  a.Object("reward", c.reward);
  a.Field("observe_estimate", c.observe_estimate);
  a.Field("reward_estimates", c.reward_estimates);
}
GRASPOSE_INSTANTIATE_SERIALIZE(NbvEnvConfig);

nlohmann::json ToJson(const NbvEnvConfig& config) { return io::WriteConfig(config); }

NbvEnvConfig NbvEnvConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<NbvEnvConfig>(json, source);
}

nlohmann::json ToJson(const NbvViewRecord& record) {
  return {{"step", record.step},
          {"R_WO_estimate", MatrixJson(record.R_WO_estimate)},
          {"error_deg", core::Degrees(record.error_rad)},
          {"reward_error_deg", core::Degrees(record.reward_error_rad)},
          {"visible_fraction", record.visibility.fraction},
          {"red_fraction", record.visibility.red_fraction},
          {"reward", record.reward.total},
          {"r_re", record.reward.re},
          {"r_ig", record.reward.ig},
          {"r_d", record.reward.d},
          {"collided", record.collided},
          {"arm_contacts", record.near_objects},
          {"camera_W", {record.camera_W.x(), record.camera_W.y(), record.camera_W.z()}}};
}

nlohmann::json ToJson(const NbvEnvTiming& timing) {
  const double views = timing.views > 0 ? static_cast<double>(timing.views) : 1.0;
  return {{"views", timing.views},
          {"render_ms", 1e3 * timing.render_s / views},
          {"networks_ms", 1e3 * timing.networks_s / views},
          {"reward_ms", 1e3 * timing.reward_s / views},
          {"ik_ms", 1e3 * timing.ik_s / views},
          {"physics_ms", 1e3 * timing.physics_s / views}};
}

NbvEnv::NbvEnv(const NbvEnvConfig& config, std::shared_ptr<CubePoseEstimator> estimator,
               std::shared_ptr<ViewEncoder> encoder)
    : config_(config),
      estimator_(std::move(estimator)),
      encoder_(std::move(encoder)),
      world_((config.ValidateOrThrow(), config.world)) {
  GRASPOSE_CHECK_ARG(estimator_ != nullptr, "NbvEnv: no pose estimator");
  GRASPOSE_CHECK_ARG(encoder_ != nullptr, "NbvEnv: no view encoder");
}

rl::BoxSpec NbvEnv::observation_spec() const {
  const int size = encoder_->latent() + 12 + (config_.observe_estimate ? kEstimateValues : 0) +
                   (config_.reward_estimates > 1 ? kEstimateValues : 0) + 1;
  const float inf = std::numeric_limits<float>::infinity();
  return {std::vector<float>(static_cast<size_t>(size), -inf),
          std::vector<float>(static_cast<size_t>(size), inf)};
}

rl::BoxSpec NbvEnv::action_spec() const {
  return {std::vector<float>(6, -1.0f), std::vector<float>(6, 1.0f)};
}

std::vector<float> NbvEnv::Reset(uint64_t seed) {
  return Reset(SampleScenario(config_.world, seed));
}

std::vector<float> NbvEnv::Reset(const NbvScenario& scenario) {
  world_.Reset(scenario);
  views_.clear();
  return Observe(nullptr);
}

rl::StepResult NbvEnv::Step(const std::vector<float>& action) {
  GRASPOSE_CHECK_ARG(!views_.empty(), "NbvEnv::Step before Reset");
  const std::vector<float> clipped = rl::ClipAction(action_spec(), action, "nbv action");
  Eigen::Matrix<double, 6, 1> twist;
  for (int i = 0; i < 6; ++i) twist[i] = clipped[static_cast<size_t>(i)];
  const ArmStep step = world_.Step(twist);
  timing_.ik_s += step.ik_s;
  timing_.physics_s += step.physics_s;
  rl::StepResult result;
  result.observation = Observe(&step);
  result.reward = views_.back().reward.total;
  result.truncated = world_.done();
  return result;
}

ArmWorld::Placement NbvEnv::PlaceCamera(const geometry::RigidTransform& X_WT) {
  GRASPOSE_CHECK_ARG(!views_.empty(), "NbvEnv::PlaceCamera before Reset");
  const auto start = std::chrono::steady_clock::now();
  const ArmWorld::Placement placement = world_.PlaceTool(X_WT);
  timing_.ik_s += core::SecondsSince(start);
  if (placement == ArmWorld::Placement::kPlaced) Observe(nullptr);
  return placement;
}

double NbvEnv::LastEstimatesScore(int last, size_t first) const {
  GRASPOSE_CHECK_ARG(!views_.empty(), "NbvEnv::LastEstimatesScore before Reset");
  if (first >= views_.size()) first = 0;
  std::vector<Eigen::Matrix3d> estimates;
  for (size_t i = first; i < views_.size(); ++i) estimates.push_back(views_[i].R_WO_estimate);
  return LastEstimatesError(estimates, world_.scenario().X_WO.rotation(), last);
}

void NbvEnv::SetEstimator(std::shared_ptr<CubePoseEstimator> estimator) {
  GRASPOSE_CHECK_ARG(estimator != nullptr, "NbvEnv::SetEstimator: no pose estimator");
  estimator_ = std::move(estimator);
}

std::vector<float> NbvEnv::Observe(const ArmStep* step) {
  auto start = std::chrono::steady_clock::now();
  const sim::RenderResult image = world_.RenderWrist();
  const sim::CameraView view = world_.WristView();
  timing_.render_s += core::SecondsSince(start);

  start = std::chrono::steady_clock::now();
  // The network's rotation is float32: projected in double so that estimates average.
  const Eigen::Matrix3d R_CO_estimate =
      geometry::ProjectToSO3(estimator_->EstimateRotations({image.rgb}).front());
  const std::vector<float> latent = encoder_->Encode({image.rgb}).front();
  timing_.networks_s += core::SecondsSince(start);

  start = std::chrono::steady_clock::now();
  const NbvScenario& scenario = world_.scenario();
  const Eigen::Matrix3d R_CO_true = view.X_WC.rotation().transpose() * scenario.X_WO.rotation();
  NbvViewRecord record;
  record.step = static_cast<int>(views_.size());
  record.R_WO_estimate = view.X_WC.rotation() * R_CO_estimate;
  record.error_rad = CubeRotationError(R_CO_estimate, R_CO_true);
  record.reward_error_rad = record.error_rad;
  Eigen::Matrix3d R_WO_mean = record.R_WO_estimate;
  if (config_.reward_estimates > 1) {
    std::vector<Eigen::Matrix3d> estimates;
    const size_t earlier =
        std::min(views_.size(), static_cast<size_t>(config_.reward_estimates - 1));
    for (size_t i = views_.size() - earlier; i < views_.size(); ++i) {
      estimates.push_back(views_[i].R_WO_estimate);
    }
    estimates.push_back(record.R_WO_estimate);
    R_WO_mean = LastEstimatesMean(estimates, config_.reward_estimates);
    record.reward_error_rad = CubeRotationError(R_WO_mean, scenario.X_WO.rotation());
  }
  record.visibility = MeasureVisibility(scenario, view, image.depth_m, config_.reward);
  record.camera_W = view.X_WC.translation();
  if (step != nullptr) {
    record.collided = step->collided;
    record.near_objects = static_cast<int>(step->contacts.size());
    record.reward = CombineReward(record.reward_error_rad, record.visibility.fraction,
                                  views_.back().visibility.fraction,
                                  ProximityPenalty(world_, *step, config_.reward), config_.reward);
  } else {
    record.near_objects = static_cast<int>(world_.ArmContacts().size());
  }
  views_.push_back(record);
  last_image_ = image.rgb;
  timing_.reward_s += core::SecondsSince(start);
  ++timing_.views;

  std::vector<float> observation = latent;
  const Eigen::Matrix<double, 6, 1> q = world_.joint_positions();
  const Eigen::Matrix<double, 6, 1> dq = world_.joint_velocities();
  for (int j = 0; j < 6; ++j) observation.push_back(static_cast<float>(q[j] / core::kPi));
  for (int j = 0; j < 6; ++j) {
    observation.push_back(
        static_cast<float>(dq[j] * config_.world.control_period_s / kJointStepScale));
  }
  const auto push_columns = [&](const Eigen::Matrix3d& R) {
    for (int c = 0; c < 2; ++c) {
      for (int r = 0; r < 3; ++r) observation.push_back(static_cast<float>(R(r, c)));
    }
  };
  if (config_.observe_estimate) push_columns(R_CO_estimate);
  if (config_.reward_estimates > 1) push_columns(view.X_WC.rotation().transpose() * R_WO_mean);
  observation.push_back(static_cast<float>(world_.steps()) /
                        static_cast<float>(config_.world.horizon));
  return observation;
}

}  // namespace graspose::nbv
