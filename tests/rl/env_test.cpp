// The Env helpers, Pendulum against Gymnasium's equations, and the configs' checks.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/rl/env.h"
#include "graspose/rl/pendulum.h"
#include "graspose/rl/sac_config.h"

namespace graspose::rl {
namespace {

using ::testing::HasSubstr;

template <typename Function>
std::string ArgumentErrorOf(Function statement) {
  try {
    statement();
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  ADD_FAILURE() << "no std::invalid_argument";
  return "";
}

TEST(BoxSpec, ScaleAndClip) {
  const BoxSpec spec{{-2.0f, 0.0f}, {2.0f, 10.0f}};
  EXPECT_EQ(ScaleAction(spec, {-1.0f, 1.0f}), (std::vector<float>{-2.0f, 10.0f}));
  EXPECT_EQ(ScaleAction(spec, {0.0f, 0.0f}), (std::vector<float>{0.0f, 5.0f}));
  EXPECT_EQ(ScaleAction(spec, {3.0f, -7.0f}), (std::vector<float>{2.0f, 0.0f}));  // clipped
  EXPECT_EQ(ClipAction(spec, {5.0f, 5.0f}, "x"), (std::vector<float>{2.0f, 5.0f}));
  EXPECT_THAT(ArgumentErrorOf([&] { ClipAction(spec, {1.0f}, "arm"); }),
              HasSubstr("arm: the action has 1 values, expected 2"));
  EXPECT_THAT(ArgumentErrorOf([&] {
                ClipAction(spec, {NAN, 1.0f}, "arm");
              }),
              HasSubstr("action value 0 is not finite"));
  EXPECT_THAT(ArgumentErrorOf([] {
                BoxSpec{{0.0f}, {0.0f}}.ValidateOrThrow("act", true);
              }),
              HasSubstr("act dimension 0"));
}

TEST(Pendulum, OneStepFollowsGymnasiumsEquations) {
  PendulumEnv env;
  env.Reset(3);
  env.SetState(0.5, -1.0);
  const StepResult step = env.Step({1.5f});
  // Gymnasium: reward of the state before, then semi-implicit Euler.
  EXPECT_NEAR(step.reward, -(0.25 + 0.1 * 1.0 + 0.001 * 2.25), 1e-12);
  const double theta_dot = -1.0 + (3.0 * 10.0 / 2.0 * std::sin(0.5) + 3.0 * 1.5) * 0.05;
  EXPECT_NEAR(env.theta_dot(), theta_dot, 1e-12);
  EXPECT_NEAR(env.theta(), 0.5 + theta_dot * 0.05, 1e-12);
  ASSERT_EQ(step.observation.size(), 3u);
  EXPECT_NEAR(step.observation[0], std::cos(env.theta()), 1e-6);
  EXPECT_NEAR(step.observation[1], std::sin(env.theta()), 1e-6);
  EXPECT_FALSE(step.terminated);
}

TEST(Pendulum, AngleNormalisedSpeedAndTorqueClipped) {
  PendulumEnv env;
  env.Reset(1);
  env.SetState(3.0 * core::kPi, 7.9);          // normalises to -pi: the worst angle
  const StepResult step = env.Step({100.0f});  // clipped to 2
  EXPECT_NEAR(step.reward, -(core::kPi * core::kPi + 0.1 * 7.9 * 7.9 + 0.001 * 4.0), 1e-9);
  EXPECT_LE(std::abs(env.theta_dot()), 8.0);
  EXPECT_GE(step.reward, -16.2736044);
}

TEST(Pendulum, ResetIsSeededAndEpisodesAreTruncatedAtTheHorizon) {
  PendulumEnv a, b;
  EXPECT_EQ(a.Reset(42), b.Reset(42));
  EXPECT_NE(a.Reset(42), b.Reset(43));
  a.Reset(7);
  EXPECT_GE(a.theta(), -core::kPi);
  EXPECT_LT(a.theta(), core::kPi);
  EXPECT_LE(std::abs(a.theta_dot()), 1.0);
  int steps = 0;
  StepResult step;
  do {
    step = a.Step({0.0f});
    ++steps;
  } while (!step.truncated && steps < 1000);
  EXPECT_EQ(steps, 200);
  EXPECT_FALSE(step.terminated);
}

TEST(Pendulum, BadConfigAndActionsAreNamed) {
  PendulumConfig config;
  config.horizon = 0;
  EXPECT_THAT(ArgumentErrorOf([&] { PendulumEnv env(config); }),
              HasSubstr("pendulum horizon must be >= 1 step, got 0"));
  EXPECT_THAT(ArgumentErrorOf([] {
                PendulumConfigFromJson(nlohmann::json{{"max_torque", -1.0}}, "p.json");
              }),
              HasSubstr("max_torque must be > 0 N m, got -1"));
  PendulumEnv env;
  env.Reset(1);
  EXPECT_THAT(ArgumentErrorOf([&] {
                env.Step({1.0f, 2.0f});
              }),
              HasSubstr("pendulum: the action has 2 values, expected 1"));
}

TEST(SacConfig, RangesAreCheckedWithTheFieldName) {
  EXPECT_THAT(ArgumentErrorOf([] {
                SacTrainingConfigFromJson(nlohmann::json{{"total_steps", 0}}, "sac.json");
              }),
              HasSubstr("total_steps must be >= 1, got 0"));
  EXPECT_THAT(ArgumentErrorOf([] {
                SacTrainingConfigFromJson(nlohmann::json{{"sac", {{"tau", 0.0}}}}, "sac.json");
              }),
              HasSubstr("sac.tau must be in (0, 1], got 0"));
  EXPECT_THAT(
      ArgumentErrorOf([] {
        SacTrainingConfigFromJson(nlohmann::json{{"sac", {{"hidden", {64, 0}}}}}, "sac.json");
      }),
      HasSubstr("sac.hidden[1] must be in [1, 4096], got 0"));
  const SacTrainingConfig config =
      SacTrainingConfigFromJson(ToJson(SacTrainingConfig{}), "round trip");
  EXPECT_EQ(ToJson(config), ToJson(SacTrainingConfig{}));
}

TEST(SacConfig, EpisodeSeedsOfTrainingAndEvaluationNeverCoincide) {
  std::vector<uint64_t> seeds;
  for (int64_t episode = 0; episode < 200; ++episode) {
    seeds.push_back(TrainingEpisodeSeed(1, episode));
    seeds.push_back(EvaluationEpisodeSeed(1, episode));
  }
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::adjacent_find(seeds.begin(), seeds.end()), seeds.end());
  EXPECT_EQ(TrainingEpisodeSeed(1, 5), TrainingEpisodeSeed(1, 5));
  EXPECT_NE(TrainingEpisodeSeed(1, 5), TrainingEpisodeSeed(2, 5));
}

}  // namespace
}  // namespace graspose::rl
