// The next-best-view environment (observation, reward per step, horizon, determinism), the
// episodes of every policy (the baselines' viewpoints, a learned rollout repeated for a seed,
// the last-5 score) and the policy checks (another environment or observation size refused).
// The networks are tiny and barely trained: the tests check the plumbing, not accuracy.
#include <ATen/Parallel.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/nbv/agent/nbv_env.h"
#include "graspose/nbv/agent/nbv_episode.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/rl/pendulum.h"
#include "graspose/rl/sac_trainer.h"
#include "support/common/temp_dir.h"

namespace graspose::nbv {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// 64 x 64 wrist images (the networks' input size) keep rendering cheap.
ArmWorldConfig SmallWorld(int occluders = 0) {
  ArmWorldConfig config;
  config.image_width_px = 64;
  config.image_height_px = 64;
  config.horizon = 8;
  config.occluders = occluders;
  return config;
}

// A tiny estimator and autoencoder, trained once for the whole suite.
class NbvAgentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    at::set_num_threads(1);
    temp_ = new graspose::testing::TempDir();
    core::ProgressOptions quiet;
    quiet.quiet = true;
    CubeViewsConfig views;
    views.views = 12;
    views.shard_size = 12;
    views.world = SmallWorld();
    GenerateCubeViews(views, *temp_ / "views", quiet);
    CubeEstimatorConfig estimator;
    estimator.net.base_width = 4;
    estimator.training.epochs = 1;
    estimator.training.batch_size = 4;
    estimator.training.val_fraction = 0.25;
    TrainCubeEstimator(estimator, *temp_ / "views", *temp_ / "estimator", quiet);
    ViewAutoencoderConfig autoencoder;
    autoencoder.latent = 8;
    autoencoder.base_channels = 4;
    autoencoder.training.epochs = 1;
    autoencoder.training.batch_size = 4;
    autoencoder.training.val_fraction = 0.25;
    TrainViewAutoencoder(autoencoder, *temp_ / "views", *temp_ / "ae", quiet);
  }
  static void TearDownTestSuite() {
    delete temp_;
    temp_ = nullptr;
  }

  static std::unique_ptr<NbvEnv> MakeEnv(const NbvEnvConfig& config) {
    return std::make_unique<NbvEnv>(
        config, std::shared_ptr<CubePoseEstimator>(CubePoseEstimator::Load(*temp_ / "estimator")),
        std::shared_ptr<ViewEncoder>(ViewEncoder::Load(*temp_ / "ae")));
  }
  static NbvEnvConfig SmallEnv(int occluders = 0) {
    NbvEnvConfig config;
    config.world = SmallWorld(occluders);
    return config;
  }

  static graspose::testing::TempDir* temp_;
};

graspose::testing::TempDir* NbvAgentTest::temp_ = nullptr;

TEST_F(NbvAgentTest, TheObservationIsTheLatentJointsEstimateAndTime) {
  NbvEnvConfig config = SmallEnv();
  const std::unique_ptr<NbvEnv> env = MakeEnv(config);
  EXPECT_EQ(env->name(), "nbv_arm");
  EXPECT_EQ(env->observation_spec().size(), 8 + 12 + 6 + 1);
  EXPECT_EQ(env->action_spec().size(), 6);
  const std::vector<float> observation = env->Reset(5);
  ASSERT_EQ(observation.size(), 27u);
  const Eigen::Matrix<double, 6, 1> q = env->world().joint_positions();
  for (int j = 0; j < 6; ++j) EXPECT_NEAR(observation[8 + j], q[j] / core::kPi, 1e-6);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(observation[14 + j], 0.0f);  // no step yet
  // The estimate's two columns are unit vectors, at right angles.
  Eigen::Vector3d x(observation[20], observation[21], observation[22]);
  Eigen::Vector3d y(observation[23], observation[24], observation[25]);
  EXPECT_NEAR(x.norm(), 1.0, 1e-4);
  EXPECT_NEAR(y.norm(), 1.0, 1e-4);
  EXPECT_NEAR(x.dot(y), 0.0, 1e-4);
  EXPECT_EQ(observation.back(), 0.0f);
  ASSERT_EQ(env->views().size(), 1u);
  EXPECT_EQ(env->views().front().step, 0);
  // Without the estimate: 6 values fewer.
  config.observe_estimate = false;
  EXPECT_EQ(MakeEnv(config)->observation_spec().size(), 8 + 12 + 1);
}

TEST_F(NbvAgentTest, EveryStepIsScoredByEquation51AndTheHorizonTruncates) {
  const std::unique_ptr<NbvEnv> env = MakeEnv(SmallEnv());
  env->Reset(5);
  const std::vector<float> down = {0.0f, 0.0f, -1.0f, 0.0f, 0.0f, 0.0f};
  for (int step = 1; step <= 8; ++step) {
    const rl::StepResult result = env->Step(down);
    const NbvViewRecord& view = env->views().back();
    EXPECT_EQ(view.step, step);
    EXPECT_FALSE(result.terminated);
    EXPECT_EQ(result.truncated, step == 8);
    // r = k_RE r_RE + k_IG r_IG - k_D r_D with r_RE = -error, r_IG the visible gain.
    const RewardConfig& weights = env->config().reward;
    EXPECT_NEAR(view.reward.re, -view.error_rad, 1e-12);
    EXPECT_NEAR(
        view.reward.ig,
        view.visibility.fraction - env->views()[static_cast<size_t>(step - 1)].visibility.fraction,
        1e-12);
    EXPECT_NEAR(
        result.reward,
        weights.k_re * view.reward.re + weights.k_ig * view.reward.ig - weights.k_d * view.reward.d,
        1e-9);
    EXPECT_NEAR(result.observation.back(), step / 8.0f, 1e-6);
  }
  // The camera went down: 8 steps of 2 cm.
  EXPECT_NEAR(env->views().front().camera_W.z() - env->views().back().camera_W.z(), 0.16, 0.01);
  EXPECT_GT(env->timing().views, 0);
  EXPECT_GT(env->timing().render_s, 0.0);
  // The score is the last-5 one of the recorded estimates.
  std::vector<Eigen::Matrix3d> estimates;
  for (const NbvViewRecord& view : env->views()) estimates.push_back(view.R_WO_estimate);
  EXPECT_DOUBLE_EQ(env->LastEstimatesScore(),
                   LastEstimatesError(estimates, env->world().scenario().X_WO.rotation(), 5));
  EXPECT_THROW(env->Step({0.0f, 0.0f}), std::invalid_argument);
}

TEST_F(NbvAgentTest, TheRewardCanScoreTheMeanOfTheLastEstimates) {
  NbvEnvConfig config = SmallEnv();
  config.reward_estimates = 3;
  const std::unique_ptr<NbvEnv> env = MakeEnv(config);
  EXPECT_EQ(env->observation_spec().size(), 8 + 12 + 6 + 6 + 1);
  env->Reset(6);
  const std::vector<float> turn = {0.5f, 0.0f, 0.0f, 0.0f, 0.0f, 0.4f};
  for (int step = 1; step <= 5; ++step) {
    const rl::StepResult result = env->Step(turn);
    ASSERT_EQ(result.observation.size(), 33u);
    const std::vector<NbvViewRecord>& views = env->views();
    std::vector<Eigen::Matrix3d> estimates;
    for (const NbvViewRecord& view : views) estimates.push_back(view.R_WO_estimate);
    const double expected =
        LastEstimatesError(estimates, env->world().scenario().X_WO.rotation(), 3);
    EXPECT_NEAR(views.back().reward_error_rad, expected, 1e-9);
    EXPECT_NEAR(views.back().reward.re, -expected, 1e-9);
    // The running mean in the camera frame is a rotation's two columns.
    const Eigen::Vector3d x(result.observation[26], result.observation[27], result.observation[28]);
    EXPECT_NEAR(x.norm(), 1.0, 1e-4);
  }
  config.reward_estimates = 0;
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);
}

TEST_F(NbvAgentTest, ALearnedRolloutRepeatsExactlyForASeed) {
  const std::unique_ptr<NbvEnv> env = MakeEnv(SmallEnv(1));
  rl::SacConfig sac;
  sac.hidden = {16, 16};
  const rl::SacAgent agent(sac, env->observation_spec().size(), 6, 3);
  BaselineConfig baselines;
  const NbvEpisodeResult a = RunNbvEpisode(*env, ViewPolicy::kLearned, 11, &agent, baselines);
  const std::vector<NbvViewRecord> first = env->views();
  const NbvEpisodeResult b = RunNbvEpisode(*env, ViewPolicy::kLearned, 11, &agent, baselines);
  EXPECT_EQ(a.views, 8);
  EXPECT_EQ(a.score_rad, b.score_rad);
  EXPECT_EQ(a.episode_return, b.episode_return);
  ASSERT_EQ(env->views().size(), first.size());
  for (size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(env->views()[i].camera_W, first[i].camera_W) << i;
    EXPECT_EQ(env->views()[i].error_rad, first[i].error_rad) << i;
  }
  // Another seed, another scenario.
  const NbvEpisodeResult c = RunNbvEpisode(*env, ViewPolicy::kLearned, 12, &agent, baselines);
  EXPECT_NE(c.score_rad, a.score_rad);
  EXPECT_THROW(RunNbvEpisode(*env, ViewPolicy::kLearned, 11, nullptr, baselines),
               std::invalid_argument);
}

TEST_F(NbvAgentTest, TheBaselinesPutTheCameraAtTheirViewpoints) {
  const std::unique_ptr<NbvEnv> env = MakeEnv(SmallEnv());
  BaselineConfig baselines;
  const NbvEpisodeResult top = RunNbvEpisode(*env, ViewPolicy::kTopDown, 4, nullptr, baselines);
  EXPECT_EQ(top.views, 1);
  EXPECT_EQ(top.unplaced, 0);
  const Eigen::Vector3d centre = ObjectsCentre(env->world().scenario());
  EXPECT_LT((env->views().back().camera_W - (centre + Eigen::Vector3d(0, 0, 0.35))).norm(), 2e-3);
  // Single view: its estimate is the score.
  EXPECT_NEAR(top.score_rad, env->views().back().error_rad, 1e-6);

  const NbvEpisodeResult orbit = RunNbvEpisode(*env, ViewPolicy::kOrbit, 4, nullptr, baselines);
  EXPECT_EQ(orbit.views + orbit.unplaced, 6);
  EXPECT_GE(orbit.views, 4);
  for (size_t i = 1; i < env->views().size(); ++i) {
    const Eigen::Vector3d offset = env->views()[i].camera_W - centre;
    EXPECT_NEAR(offset.norm(), 0.3, 2e-3);
    EXPECT_NEAR(core::Degrees(std::asin(offset.z() / offset.norm())), 45.0, 0.5);
  }
  const NbvEpisodeResult random = RunNbvEpisode(*env, ViewPolicy::kRandom, 4, nullptr, baselines);
  EXPECT_EQ(random.views, 1);
  const double distance = (env->views().back().camera_W - centre).norm();
  EXPECT_GE(distance, baselines.random.min_distance_m - 2e-3);
  EXPECT_LE(distance, baselines.random.max_distance_m + 2e-3);
  // The same seed draws the same random view.
  const Eigen::Vector3d drawn = env->views().back().camera_W;
  RunNbvEpisode(*env, ViewPolicy::kRandom, 4, nullptr, baselines);
  EXPECT_EQ(env->views().back().camera_W, drawn);
  EXPECT_THROW(ParseViewPolicy("spiral"), std::invalid_argument);
  EXPECT_EQ(ParseViewPolicy("top_down"), ViewPolicy::kTopDown);
}

TEST_F(NbvAgentTest, ScoresCarryABootstrapIntervalAndHeldOutSeedsAreTheirOwn) {
  std::vector<NbvEpisodeResult> results(40);
  for (size_t i = 0; i < results.size(); ++i) {
    results[i].policy = ViewPolicy::kOrbit;
    results[i].occluders = 2;
    results[i].score_rad = i < 20 ? 0.1 : 1.0;
  }
  const NbvPolicyScore score = ScoreEpisodes(results);
  EXPECT_EQ(score.episodes, 40);
  EXPECT_NEAR(score.score.mean, 0.55, 1e-12);
  EXPECT_LT(score.score.low, 0.55);
  EXPECT_GT(score.score.high, 0.55);
  EXPECT_NEAR(score.under_30deg, 0.5, 1e-12);
  EXPECT_EQ(score.policy, ViewPolicy::kOrbit);
  EXPECT_NE(HeldOutEpisodeSeed(1, 0), HeldOutEpisodeSeed(1, 1));
  for (int64_t i = 0; i < 100; ++i) {
    EXPECT_LT(HeldOutEpisodeSeed(1, i), uint64_t{1} << 63);
    EXPECT_NE(HeldOutEpisodeSeed(1, i), rl::TrainingEpisodeSeed(1, i));
    EXPECT_NE(HeldOutEpisodeSeed(1, i), rl::EvaluationEpisodeSeed(1, i));
  }
}

TEST_F(NbvAgentTest, APolicyOfAnotherEnvironmentOrObservationSizeIsNamed) {
  core::ClearInterrupt();
  core::ProgressOptions quiet;
  quiet.quiet = true;
  rl::SacTrainingConfig tiny;
  tiny.sac.hidden = {8};
  tiny.total_steps = 16;
  tiny.learning_starts = 8;
  tiny.sac.batch_size = 4;
  tiny.eval_every = 16;
  tiny.eval_episodes = 1;
  NbvEnvConfig config = SmallEnv();
  const std::unique_ptr<NbvEnv> env = MakeEnv(config);
  const std::unique_ptr<NbvEnv> eval_env = MakeEnv(config);
  rl::TrainSac(tiny, *env, *eval_env, *temp_ / "policy", quiet);
  EXPECT_NO_THROW(rl::LoadSacAgent(*temp_ / "policy", *env));
  const auto message = [](const auto& statement) -> std::string {
    try {
      statement();
    } catch (const std::runtime_error& error) {
      return error.what();
    }
    return "no std::runtime_error";
  };
  config.observe_estimate = false;
  const std::unique_ptr<NbvEnv> smaller = MakeEnv(config);
  EXPECT_THAT(message([&] { rl::LoadSacAgent(*temp_ / "policy", *smaller); }),
              HasSubstr("was trained with observation size 27 and action size 6; this "
                        "environment has 21 and 6"));
  rl::PendulumEnv pendulum;
  EXPECT_THAT(message([&] { rl::LoadSacAgent(*temp_ / "policy", pendulum); }),
              HasSubstr("was trained on environment \"nbv_arm\", not \"pendulum\""));
  EXPECT_THAT(message([&] { rl::LoadSacAgent(*temp_ / "no_policy", *env); }),
              HasSubstr("does not exist"));
}

TEST(NbvEnvConfig, ANegativeWeightOrAZeroHorizonIsNamed) {
  NbvEnvConfig config;
  config.reward.k_ig = -1.0;
  try {
    config.ValidateOrThrow();
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("k_ig"));
  }
  config = NbvEnvConfig{};
  config.world.horizon = 0;
  try {
    config.ValidateOrThrow();
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("horizon must be >= 1 step, got 0"));
  }
  EXPECT_EQ(NbvEnvConfig{}.world.horizon, 50);
}

}  // namespace
}  // namespace graspose::nbv
