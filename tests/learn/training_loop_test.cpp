// The shared training loop (training_loop.h) on a tiny regression task: a resumed run equals
// one run, early stopping and interrupts stop and checkpoint, a non-finite loss names the last
// good checkpoint, and old manifests' state is read.
#include "graspose/learn/training_loop.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "graspose/core/process.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/torch_setup.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::learn {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::MessageOf;
using testing::TempDir;

// y = 2x - 1 on 8 fixed points, one point a step (the batch of step s is point s mod 8), so
// the data are a function of the step as the loop requires.
class LineTask : public TrainingTask {
 public:
  explicit LineTask(torch::nn::Linear& model) : model_(model) {}
  TrainingStepLosses Step(int64_t step) override {
    if (step == interrupt_at_) core::RequestInterrupt();
    const double x = static_cast<double>(step % 8) / 4.0 - 1.0;
    const torch::Tensor input = torch::full({1, 1}, x, torch::kFloat64);
    const torch::Tensor target = torch::full({1, 1}, 2.0 * x - 1.0 + nan_offset_, torch::kFloat64);
    TrainingStepLosses out;
    out.loss = torch::mse_loss(model_->forward(input), target);
    out.values = {{"loss", out.loss.item<double>()}};
    return out;
  }
  std::map<std::string, double> Validate(int64_t) override {
    ++validations;
    torch::NoGradGuard no_grad;
    const torch::Tensor x = torch::linspace(-1, 1, 5, torch::kFloat64).unsqueeze(1);
    const double loss = torch::mse_loss(model_->forward(x), 2 * x - 1).item<double>();
    return {{"val_loss", fixed_validation_.value_or(loss)}};
  }
  void OnImprovement(int64_t step, const std::map<std::string, double>&) override {
    best_steps.push_back(step);
  }
  CheckpointManifest Manifest() const override {
    CheckpointManifest manifest;
    manifest.model = "line";
    return manifest;
  }
  int64_t EpochOf(int64_t step) const override { return step / 8; }

  std::vector<int64_t> best_steps;
  int validations = 0;
  double nan_offset_ = 0.0;
  int64_t interrupt_at_ = -1;
  std::optional<double> fixed_validation_;

 private:
  torch::nn::Linear& model_;
};

TrainingLoopConfig Config(int64_t steps) {
  TrainingLoopConfig config;
  config.steps = steps;
  config.eval_every = 10;
  config.checkpoint_every = 10;
  config.log_every = 5;
  config.schedule.kind = ScheduleKind::kCosine;
  config.schedule.base_learning_rate = 0.2;
  config.schedule.total_steps = steps;
  config.early_stopping.patience = 100;
  return config;
}

core::ProgressOptions Quiet() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

struct LineRun {
  torch::nn::Linear model{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer;
  std::unique_ptr<TrainingLoop> loop;
  LineRun(const fs::path& dir, const TrainingLoopConfig& config) {
    torch::manual_seed(3);
    model = torch::nn::Linear(1, 1);
    model->to(torch::kFloat64);
    optimizer =
        std::make_unique<torch::optim::Adam>(model->parameters(), torch::optim::AdamOptions(0.05));
    loop = std::make_unique<TrainingLoop>(config, *model, *optimizer, dir / "checkpoint",
                                          dir / "metrics.jsonl");
  }
};

// The log without its timing values.
std::vector<nlohmann::json> Lines(const std::vector<MetricsEntry>& entries) {
  std::vector<nlohmann::json> lines;
  for (MetricsEntry entry : entries) {
    entry.time_s = 0;
    for (const char* key : {"time_data_s", "time_forward_s", "time_backward_s"}) {
      entry.values.erase(key);
    }
    lines.push_back(ToJson(entry));
  }
  return lines;
}

TEST(TrainingLoop, LearnsLogsValidatesAndCheckpoints) {
  SetUpTorch(TorchConfig{});
  TempDir dir;
  LineRun run(dir.path(), Config(200));
  LineTask task(run.model);
  const TrainingLoopResult result = run.loop->Run(task, Quiet());
  EXPECT_EQ(result.steps, 200);
  EXPECT_EQ(result.stop_reason, "completed");
  EXPECT_EQ(task.validations, 20);
  ASSERT_TRUE(result.last_validation.has_value());
  EXPECT_LT(result.last_validation->at("val_loss"), 0.05);
  // 40 training lines (every 5 steps) and 20 validation lines.
  EXPECT_EQ(run.loop->log_entries().size(), 60u);
  const MetricsEntry& first = run.loop->log_entries().front();
  EXPECT_EQ(first.step, 5);
  EXPECT_TRUE(first.values.count("time_forward_s"));
  const CheckpointManifest manifest = ReadCheckpointManifest(dir / "checkpoint");
  EXPECT_EQ(manifest.step, 200);
  EXPECT_EQ(manifest.epoch, 25);
  EXPECT_EQ(manifest.training.at("early_stopping").at("best_step"), task.best_steps.back());
  EXPECT_TRUE(manifest.training.contains("train_time_s"));
}

TEST(TrainingLoop, AResumedRunEqualsOneRun) {
  SetUpTorch(TorchConfig{});
  TempDir one, two;
  LineRun whole(one.path(), Config(40));
  LineTask whole_task(whole.model);
  whole.loop->Run(whole_task, Quiet());

  // The first run is interrupted during step 20 and stops after it, the second resumes from
  // its checkpoint.
  {
    LineRun first(two.path(), Config(40));
    LineTask task(first.model);
    task.interrupt_at_ = 19;
    const TrainingLoopResult result = first.loop->Run(task, Quiet());
    core::ClearInterrupt();
    EXPECT_EQ(result.stop_reason, "interrupted");
    EXPECT_EQ(result.steps, 20);
  }
  LineRun second(two.path(), Config(40));
  const CheckpointManifest manifest = second.loop->Resume();
  EXPECT_EQ(manifest.step, 20);
  LineTask task(second.model);
  const TrainingLoopResult result = second.loop->Run(task, Quiet());
  EXPECT_EQ(result.first_step, 20);
  EXPECT_EQ(result.steps, 40);
  EXPECT_EQ(Lines(second.loop->log_entries()), Lines(whole.loop->log_entries()));
  EXPECT_TRUE(torch::equal(second.model->weight, whole.model->weight));
  // The best steps after the resumption are those of the whole run.
  std::vector<int64_t> later;
  for (int64_t step : whole_task.best_steps) {
    if (step > 20) later.push_back(step);
  }
  EXPECT_EQ(task.best_steps, later);
}

TEST(TrainingLoop, EarlyStoppingStopsAndCheckpoints) {
  SetUpTorch(TorchConfig{});
  TempDir dir;
  TrainingLoopConfig config = Config(100);
  config.early_stopping.patience = 2;
  LineRun run(dir.path(), config);
  LineTask task(run.model);
  task.fixed_validation_ = 1.0;  // never improves after the first
  const TrainingLoopResult result = run.loop->Run(task, Quiet());
  EXPECT_EQ(result.stop_reason, "early_stopping");
  EXPECT_EQ(result.steps, 30);
  EXPECT_EQ(task.best_steps, std::vector<int64_t>{10});
  EXPECT_EQ(ReadCheckpointManifest(dir / "checkpoint").step, 30);
}

TEST(TrainingLoop, ANonFiniteLossNamesTheLastGoodCheckpoint) {
  SetUpTorch(TorchConfig{});
  TempDir dir;
  LineRun run(dir.path(), Config(40));
  LineTask task(run.model);
  task.nan_offset_ = std::numeric_limits<double>::quiet_NaN();
  const std::string message = MessageOf<NonFiniteLossError>([&] { run.loop->Run(task, Quiet()); });
  EXPECT_THAT(message, HasSubstr("became NaN at step 0"));
  EXPECT_THAT(message, HasSubstr("no checkpoint has been written yet"));
}

TEST(TrainingLoop, ResumesTheStateOfManifestsWrittenBeforeTheTrainingField) {
  SetUpTorch(TorchConfig{});
  TempDir dir;
  LineRun run(dir.path(), Config(40));
  CheckpointManifest old;
  old.step = 20;
  old.metrics = {{"early_best_value", 0.5},
                 {"early_best_step", 10},
                 {"early_evaluations_since_best", 1},
                 {"train_time_s", 7.5}};
  SaveCheckpoint(dir / "checkpoint", *run.model, run.optimizer.get(), old);
  run.loop->Resume();
  EXPECT_EQ(run.loop->step(), 20);
  EXPECT_DOUBLE_EQ(run.loop->early_stopping().best_value(), 0.5);
  EXPECT_EQ(run.loop->early_stopping().best_step(), 10);
  EXPECT_EQ(run.loop->early_stopping().evaluations_since_best(), 1);
}

TEST(TrainingLoopConfig, RejectsOutOfRangeFields) {
  TrainingLoopConfig config = Config(10);
  config.eval_every = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("eval_every (0) must be >= 1"));
}

}  // namespace
}  // namespace graspose::learn
