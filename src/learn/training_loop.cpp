#include "graspose/learn/training_loop.h"

#include <chrono>
#include <limits>
#include <utility>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"

namespace graspose::learn {

namespace fs = std::filesystem;
using nlohmann::json;

void TrainingLoopConfig::ValidateOrThrow() const {
  const auto check = [](bool ok, const char* field, int64_t value) {
    GRASPOSE_CHECK_ARG(ok, "TrainingLoopConfig: " << field << " (" << value << ") must be >= 1");
  };
  check(steps >= 1, "steps", steps);
  check(eval_every >= 1, "eval_every", eval_every);
  check(checkpoint_every >= 1, "checkpoint_every", checkpoint_every);
  check(log_every >= 1, "log_every", log_every);
  GRASPOSE_CHECK_ARG(!early_stopping_metric.empty(),
                     "TrainingLoopConfig: early_stopping_metric must name a validation metric");
  schedule.ValidateOrThrow();
  early_stopping.ValidateOrThrow();
}

std::string TrainingTask::Status(const std::map<std::string, double>& values) const {
  const auto loss = values.find("loss");
  return loss == values.end() ? std::string() : "loss " + core::Fixed(loss->second, 3);
}

TrainingLoop::TrainingLoop(const TrainingLoopConfig& config, torch::nn::Module& module,
                           torch::optim::Optimizer& optimizer, fs::path checkpoint_dir,
                           fs::path metrics_file)
    : config_((config.ValidateOrThrow(), config)),
      module_(module),
      optimizer_(optimizer),
      checkpoint_dir_(std::move(checkpoint_dir)),
      metrics_file_(std::move(metrics_file)),
      schedule_(config.schedule),
      early_stopping_(config.early_stopping) {}

CheckpointManifest TrainingLoop::Resume() {
  const CheckpointManifest manifest = LoadCheckpoint(checkpoint_dir_, module_, &optimizer_);
  step_ = manifest.step;
  const json& training = manifest.training;
  if (training.contains("early_stopping")) {
    early_stopping_.RestoreState(training.at("early_stopping"));
    time_before_s_ = training.value("train_time_s", 0.0);
  } else {
    // Checkpoints written before the "training" field kept the state among the metrics.
    const json& m = manifest.metrics;
    early_stopping_.RestoreState(
        {{"best_value", m.contains("early_best_value") ? m["early_best_value"] : json()},
         {"best_step", m.value("early_best_step", int64_t{-1})},
         {"evaluations_since_best", m.value("early_evaluations_since_best", 0)}});
    time_before_s_ = m.value("train_time_s", 0.0);
  }
  resumed_ = true;
  have_checkpoint_ = true;
  return manifest;
}

void TrainingLoop::SaveCheckpoint(TrainingTask& task, double train_time_s) {
  CheckpointManifest manifest = task.Manifest();
  manifest.step = step_;
  manifest.epoch = task.EpochOf(step_);
  manifest.training = {{"early_stopping", early_stopping_.State()}, {"train_time_s", train_time_s}};
  learn::SaveCheckpoint(checkpoint_dir_, module_, &optimizer_, manifest);
  have_checkpoint_ = true;
}

TrainingLoopResult TrainingLoop::Run(TrainingTask& task, const core::ProgressOptions& progress) {
  using Clock = std::chrono::steady_clock;
  MetricsLog log =
      resumed_ ? MetricsLog::Resume(metrics_file_, step_) : MetricsLog::Create(metrics_file_);
  TrainingLoopResult result;
  result.first_step = step_;
  core::ProgressBar bar(config_.label, config_.steps, progress);
  bar.Set(step_);
  module_.train();
  std::map<std::string, double> running;
  int64_t running_count = 0;
  const auto run_start = Clock::now();
  const auto train_time = [&] { return time_before_s_ + core::SecondsSince(run_start); };
  while (step_ < config_.steps) {
    const int64_t epoch = task.EpochOf(step_);
    const double learning_rate = schedule_.At(step_);
    SetLearningRate(optimizer_, learning_rate);
    const fs::path last_good = have_checkpoint_ ? checkpoint_dir_ : fs::path();
    const auto forward_start = Clock::now();
    TrainingStepLosses losses = task.Step(step_);
    CheckLossesFinite(losses.values, step_, last_good);
    GRASPOSE_CHECK_INTERNAL(losses.loss.defined(), "the task gave no loss at step " << step_);
    const auto backward_start = Clock::now();
    optimizer_.zero_grad();
    losses.loss.backward();
    optimizer_.step();
    ++step_;
    for (const auto& [name, value] : losses.values) running[name] += value;
    running["time_data_s"] += losses.data_time_s;
    running["time_forward_s"] += core::Seconds(backward_start - forward_start) - losses.data_time_s;
    running["time_backward_s"] += core::SecondsSince(backward_start);
    ++running_count;
    bar.Set(step_);
    bar.SetStatus(task.Status(losses.values));

    const bool last = step_ == config_.steps;
    if (step_ % config_.log_every == 0 || last) {
      MetricsEntry entry;
      entry.step = step_;
      entry.epoch = epoch;
      entry.learning_rate = learning_rate;
      entry.time_s = train_time();
      for (const auto& [name, sum] : running) entry.values[name] = sum / running_count;
      task.AddDerivedValues(&entry.values);
      log.Append(entry);
      running.clear();
      running_count = 0;
    }
    bool stop = false;
    if (step_ % config_.eval_every == 0 || last) {
      const std::map<std::string, double> metrics = task.Validate(step_);
      const auto watched = metrics.find(config_.early_stopping_metric);
      GRASPOSE_CHECK_INTERNAL(watched != metrics.end(),
                              "validation has no metric " << config_.early_stopping_metric);
      result.last_validation = metrics;
      MetricsEntry entry;
      entry.step = step_;
      entry.epoch = epoch;
      entry.learning_rate = learning_rate;
      entry.time_s = train_time();
      entry.values = metrics;
      log.Append(entry);
      if (early_stopping_.Update(watched->second, step_)) task.OnImprovement(step_, metrics);
      if (early_stopping_.ShouldStop() && !last) {
        result.stop_reason = "early_stopping";
        stop = true;
      }
    }
    if (!stop && core::InterruptRequested()) {
      result.stop_reason = "interrupted";
      stop = true;
    }
    if (step_ % config_.checkpoint_every == 0 || last || stop) SaveCheckpoint(task, train_time());
    if (stop) break;
  }
  bar.Finish();
  result.steps = step_;
  result.run_s = core::SecondsSince(run_start);
  result.train_time_s = train_time();
  entries_ = log.entries();
  return result;
}

}  // namespace graspose::learn
