// The next-best-view task as a reinforcement-learning environment (thesis 5.2, Fig. 5.3): the
// arm world, the wrist camera's view read by the pose estimator and the state's autoencoder,
// and the reward of eq. 5.1 at every step.
//
// An episode: Reset(seed) draws the scenario (SampleScenario with the world's occluders) and
// puts the camera at home, looking down; each Step moves the tool by the action (arm_world.h:
// translation and rotation per axis in [-1, 1], times the world's step bounds), renders the
// wrist camera (RGB and depth at the world's image size), reads the cube's rotation with the
// estimator and the view's latent with the encoder (both on the image resized to 64 x 64), and
// scores the view (reward.h): r = k_RE r_RE + k_IG r_IG - k_D r_D, r_RE from the estimate
// against the simulator's R_CO, r_IG the visible surface fraction gained over the previous
// view, r_D the arm's closeness to the cube and the occluders (and a refused move). Episodes
// never terminate; they are truncated at the world's horizon.
//
// The observation (float, in this order):
//   latent          the encoder's latent of the view (ViewEncoder::latent() values);
//   joints          the six joint positions / pi;
//   joint steps     the last step's joint changes (rad) / 0.1;
//   estimate        (observe_estimate) the estimator's R_CO, its first two columns (6 values):
//                   where the estimator thinks the red face's normal and the cube's y axis
//                   point in the camera frame. Not in the thesis's state (latent and joints):
//                   the 32-value latent keeps the cube's place and size better than its red
//                   face, and the estimate is computed for the reward anyway;
//   running mean    (reward_estimates > 1) the mean of the last reward_estimates estimates in
//                   the camera frame (6 values, as the estimate);
//   time            steps taken / horizon (the value of a truncated episode depends on it).
// Every view the episode makes is recorded (NbvViewRecord): Table 5.1's score is the rotation
// error of the mean of the last five estimates (LastEstimatesError, baselines.h).
//
// Frames: W the world, C the wrist camera (OpenCV), O the cube (arm_world.h). Units: metres,
// radians. Deterministic given the seed and the actions (one libtorch thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/nbv/estimator/cube_estimator.h"
#include "graspose/nbv/estimator/view_autoencoder.h"
#include "graspose/nbv/reward/reward.h"
#include "graspose/nbv/world/arm_world.h"
#include "graspose/rl/env.h"

namespace graspose::nbv {

/// The environment's name in SAC checkpoints: a policy of another environment is refused.
inline constexpr const char* kNbvEnvName = "nbv_arm";

struct NbvEnvConfig {
  /// The arm world; its horizon is the episode's. Default horizon 50 (the thesis's 300 is
  /// beyond a CPU budget: ~70 steps/s with learning; 50 steps of 2 cm / 0.08 rad reach any
  /// view round the cube).
  ArmWorldConfig world = [] {
    ArmWorldConfig config;
    config.horizon = 50;
    return config;
  }();
  /// The weights of eq. 5.1 and the terms' settings.
  RewardConfig reward;
  /// Add the estimator's reading to the observation (see the file comment). Default true.
  bool observe_estimate = true;
  /// r_RE scores the mean of the last `reward_estimates` estimates (LastEstimatesMean: what the
  /// robot would report, and what Table 5.1 scores with 5) instead of the current one, in
  /// [1, 100]. Default 1 (the thesis: the current view's estimate). Above 1 the observation
  /// also carries that mean in the camera frame (the first two columns of R_WC^T R_WO_mean,
  /// 6 values after the estimate), so the state says what the views so far add up to.
  int reward_estimates = 1;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, NbvEnvConfig& config);
nlohmann::json ToJson(const NbvEnvConfig& config);
NbvEnvConfig NbvEnvConfigFromJson(const nlohmann::json& json, const std::string& source);

/// One view of an episode: what the estimator read and what it earned.
struct NbvViewRecord {
  /// The view's index in the episode (0: the start view; for a learned policy, the steps
  /// taken before it).
  int step = 0;
  /// The estimate as the cube's rotation in W (R_WC R_CO), and its error (rad) over the cube's
  /// symmetry against the truth.
  Eigen::Matrix3d R_WO_estimate = Eigen::Matrix3d::Identity();
  double error_rad = 0.0;
  /// The error r_RE scored: error_rad, or the mean of the last reward_estimates estimates'.
  double reward_error_rad = 0.0;
  /// The cube's visible surface fraction and the red face's visible fraction.
  CubeVisibility visibility;
  /// The reward of the step that led here (zero terms for the start view).
  RewardTerms reward;
  /// The move was refused (collision); arm geoms within the clearance of an object.
  bool collided = false;
  int near_objects = 0;
  /// The camera's position (m, W).
  Eigen::Vector3d camera_W = Eigen::Vector3d::Zero();
};

nlohmann::json ToJson(const NbvViewRecord& record);

/// Seconds spent per part of the environment, summed over the steps since construction.
struct NbvEnvTiming {
  int64_t views = 0;
  double render_s = 0.0;
  double networks_s = 0.0;
  double reward_s = 0.0;
  double ik_s = 0.0;
  double physics_s = 0.0;
};

nlohmann::json ToJson(const NbvEnvTiming& timing);

/// The environment. Not copyable; one per thread (the estimator and encoder may be shared
/// between environments of one thread).
class NbvEnv : public rl::Env {
 public:
  /// Throws std::invalid_argument for a bad config or a missing network.
  NbvEnv(const NbvEnvConfig& config, std::shared_ptr<CubePoseEstimator> estimator,
         std::shared_ptr<ViewEncoder> encoder);

  std::string name() const override { return kNbvEnvName; }
  rl::BoxSpec observation_spec() const override;
  /// [-1, 1]^6.
  rl::BoxSpec action_spec() const override;
  std::vector<float> Reset(uint64_t seed) override;
  rl::StepResult Step(const std::vector<float>& action) override;

  /// Starts an episode with a given scenario (tests, replays).
  std::vector<float> Reset(const NbvScenario& scenario);

  /// Puts the camera at `X_WT` directly (the baselines; ArmWorld::PlaceTool) and records the
  /// view as a step when it is placed. Returns what happened.
  ArmWorld::Placement PlaceCamera(const geometry::RigidTransform& X_WT);

  /// The episode's views so far, the start view first.
  const std::vector<NbvViewRecord>& views() const { return views_; }
  /// Table 5.1's score of the episode so far: LastEstimatesError of the last `last` views
  /// among those from index `first` on (all views when none lies there).
  double LastEstimatesScore(int last = 5, size_t first = 0) const;
  /// The last view's wrist image (BGR, the world's image size).
  const cv::Mat& last_image() const { return last_image_; }

  /// Swaps the estimator (Fig. 5.7: one policy with the estimator's checkpoints).
  void SetEstimator(std::shared_ptr<CubePoseEstimator> estimator);

  ArmWorld& world() { return world_; }
  const ArmWorld& world() const { return world_; }
  const NbvEnvConfig& config() const { return config_; }
  const NbvEnvTiming& timing() const { return timing_; }

 private:
  // Renders, reads and scores the current view; appends its record and returns the
  // observation.
  std::vector<float> Observe(const ArmStep* step);

  NbvEnvConfig config_;
  std::shared_ptr<CubePoseEstimator> estimator_;
  std::shared_ptr<ViewEncoder> encoder_;
  ArmWorld world_;
  std::vector<NbvViewRecord> views_;
  cv::Mat last_image_;
  NbvEnvTiming timing_;
};

}  // namespace graspose::nbv
