// The SAC training run: a resumed run equals one run; checkpoints that do not fit are named.
#include "graspose/rl/sac_trainer.h"

#include <ATen/Parallel.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/process.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/rl/pendulum.h"
#include "support/common/temp_dir.h"

namespace graspose::rl {
namespace {

namespace fs = std::filesystem;
using graspose::testing::TempDir;
using ::testing::HasSubstr;

SacTrainingConfig TinyRun() {
  SacTrainingConfig config;
  config.sac.hidden = {16, 16};
  config.sac.batch_size = 32;
  config.sac.learning_rate = 1e-3;
  config.total_steps = 500;
  config.learning_starts = 50;
  config.eval_every = 200;
  config.eval_episodes = 2;
  config.checkpoint_every = 100;
  config.seed = 3;
  return config;
}

PendulumConfig ShortPendulum() {
  PendulumConfig config;
  config.horizon = 50;
  return config;
}

// Pendulum that asks for an interrupt (as Ctrl-C would) at its `at`-th step.
class InterruptingPendulum : public PendulumEnv {
 public:
  InterruptingPendulum(const PendulumConfig& config, int at) : PendulumEnv(config), at_(at) {}
  StepResult Step(const std::vector<float>& action) override {
    if (++steps_ == at_) core::RequestInterrupt();
    return PendulumEnv::Step(action);
  }

 private:
  int at_;
  int steps_ = 0;
};

std::vector<torch::Tensor> Parameters(const SacAgent& agent) {
  std::vector<torch::Tensor> tensors;
  for (const torch::Tensor& p : agent.networks()->parameters()) tensors.push_back(p.detach());
  return tensors;
}

TEST(SacTrainer, AResumedRunEqualsOneRun) {
  at::set_num_threads(1);
  core::ClearInterrupt();
  TempDir temp;
  core::ProgressOptions quiet;
  quiet.quiet = true;
  PendulumEnv env(ShortPendulum()), eval_env(ShortPendulum());
  const SacTrainingResult whole = TrainSac(TinyRun(), env, eval_env, temp / "whole", quiet);
  EXPECT_EQ(whole.steps, 500);
  EXPECT_EQ(whole.updates, 450);
  EXPECT_EQ(whole.stop_reason, "completed");
  ASSERT_EQ(whole.evaluations.size(), 3u);  // at 200, 400 and 500
  EXPECT_EQ(whole.evaluations.back().step, 500);

  // Interrupted at step 230: the episode under way ends (step 250) with a checkpoint.
  InterruptingPendulum interrupting(ShortPendulum(), 230);
  const SacTrainingResult first =
      TrainSac(TinyRun(), interrupting, eval_env, temp / "split", quiet);
  EXPECT_EQ(first.stop_reason, "interrupted");
  EXPECT_EQ(first.steps, 250);
  core::ClearInterrupt();
  PendulumEnv resumed_env(ShortPendulum());
  const SacTrainingResult second =
      TrainSac(TinyRun(), resumed_env, eval_env, temp / "split", quiet);
  EXPECT_EQ(second.first_step, 250);
  EXPECT_EQ(second.steps, 500);
  EXPECT_EQ(second.updates, 450);
  ASSERT_EQ(second.evaluations.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(second.evaluations[i].returns, whole.evaluations[i].returns) << "evaluation " << i;
  }
  const SacAgent a = LoadSacAgent(temp / "whole", env);
  const SacAgent b = LoadSacAgent(temp / "split", env);
  const std::vector<torch::Tensor> pa = Parameters(a), pb = Parameters(b);
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << i;
  // The metrics logs agree line by line.
  const std::vector<learn::MetricsEntry> log_a =
      learn::ReadMetricsLog(temp / "whole" / "metrics.jsonl");
  const std::vector<learn::MetricsEntry> log_b =
      learn::ReadMetricsLog(temp / "split" / "metrics.jsonl");
  ASSERT_EQ(log_a.size(), log_b.size());
  for (size_t i = 0; i < log_a.size(); ++i) EXPECT_EQ(log_a[i].values, log_b[i].values) << i;
}

class TwoActionEnv : public PendulumEnv {
 public:
  std::string name() const override { return "other"; }
  BoxSpec action_spec() const override { return {{-1.0f, -1.0f}, {1.0f, 1.0f}}; }
};

TEST(SacTrainer, ACheckpointOfAnotherEnvironmentOrSizeOrNoneIsNamed) {
  at::set_num_threads(1);
  core::ClearInterrupt();
  TempDir temp;
  core::ProgressOptions quiet;
  quiet.quiet = true;
  SacTrainingConfig config = TinyRun();
  config.total_steps = 60;
  PendulumEnv env(ShortPendulum()), eval_env(ShortPendulum());
  TrainSac(config, env, eval_env, temp / "run", quiet);
  const auto runtime_message = [](const auto& statement) -> std::string {
    try {
      statement();
    } catch (const std::runtime_error& error) {
      return error.what();
    }
    return "no std::runtime_error";
  };
  TwoActionEnv other;
  EXPECT_THAT(runtime_message([&] { LoadSacAgent(temp / "run", other); }),
              HasSubstr("was trained on environment \"pendulum\", not \"other\""));
  EXPECT_THAT(runtime_message([&] { LoadSacAgent(temp / "missing", env); }),
              HasSubstr("does not exist"));
  EXPECT_THAT(runtime_message([&] {
                TwoActionEnv a, b;
                TrainSac(config, a, b, temp / "run", {});
              }),
              HasSubstr("was trained on environment \"pendulum\""));
}

TEST(SacTrainer, AFreshRunStartsFromAnotherRunsNetworksButNotAResumedOne) {
  at::set_num_threads(1);
  core::ClearInterrupt();
  TempDir temp;
  core::ProgressOptions quiet;
  quiet.quiet = true;
  SacTrainingConfig config = TinyRun();
  config.total_steps = 120;
  PendulumEnv env(ShortPendulum()), eval_env(ShortPendulum());
  TrainSac(config, env, eval_env, temp / "first", quiet);
  const SacAgent first = LoadSacAgent(temp / "first", env);
  // Another seed, no updates (learning_starts = total_steps): the networks stay the first's.
  SacTrainingConfig second = config;
  second.seed = 9;
  second.learning_starts = second.total_steps;
  TrainSac(second, env, eval_env, temp / "second", quiet, temp / "first");
  const std::vector<torch::Tensor> expected = Parameters(first);
  const std::vector<torch::Tensor> started = Parameters(LoadSacAgent(temp / "second", env));
  ASSERT_EQ(started.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_TRUE(torch::equal(started[i], expected[i]));
  // Without it the same seed gives other networks.
  TrainSac(second, env, eval_env, temp / "scratch", quiet);
  EXPECT_FALSE(
      torch::equal(Parameters(LoadSacAgent(temp / "scratch", env)).front(), expected.front()));
  // An initial policy of another environment is named.
  TwoActionEnv a, b;
  try {
    TrainSac(second, a, b, temp / "other", quiet, temp / "first");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("was trained on environment \"pendulum\", not \"other\""));
  }
}

}  // namespace
}  // namespace graspose::rl
