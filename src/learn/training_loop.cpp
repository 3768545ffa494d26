#include "graspose/learn/training_loop.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <utility>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/learn/distributed.h"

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
  GRASPOSE_CHECK_ARG(
      micro_batches >= 1 && micro_batches <= 1024,
      "TrainingLoopConfig: micro_batches (" << micro_batches << ") must be in [1, 1024]");
  GRASPOSE_CHECK_ARG(!early_stopping_metric.empty(),
                     "TrainingLoopConfig: early_stopping_metric must name a validation metric");
  schedule.ValidateOrThrow();
  early_stopping.ValidateOrThrow();
}

TrainingStepLosses TrainingTask::MicroStep(int64_t /*step*/, int /*micro_batch*/,
                                           int micro_batches) {
  GRASPOSE_CHECK_INTERNAL(false,
                          "this training task does not cut its batches into parts "
                          "(micro_batches "
                              << micro_batches << ")");
  return {};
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
    resumed_world_size_ = training.value("world_size", 1);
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
  manifest.training = {{"early_stopping", early_stopping_.State()},
                       {"train_time_s", train_time_s},
                       {"world_size", group_ != nullptr ? group_->world_size() : 1}};
  learn::SaveCheckpoint(checkpoint_dir_, module_, &optimizer_, manifest);
  have_checkpoint_ = true;
}

namespace {

// Values from a map in key order, and back.
std::vector<double> ValuesOf(const std::map<std::string, double>& map) {
  std::vector<double> values;
  values.reserve(map.size());
  for (const auto& item : map) values.push_back(item.second);
  return values;
}

void SetValues(const std::vector<double>& values, std::map<std::string, double>* map) {
  size_t i = 0;
  for (auto& item : *map) item.second = values[i++];
}

bool AllFinite(const std::map<std::string, double>& values) {
  for (const auto& item : values) {
    if (!std::isfinite(item.second)) return false;
  }
  return true;
}

// Metrics as JSON text and back, for rank 0's validation shared with the others.
std::string MetricsText(const std::map<std::string, double>& metrics) {
  return json(metrics).dump();
}

std::map<std::string, double> MetricsFromText(const std::string& text) {
  return json::parse(text).get<std::map<std::string, double>>();
}

}  // namespace

TrainingLoopResult TrainingLoop::Run(TrainingTask& task, const core::ProgressOptions& progress) {
  using Clock = std::chrono::steady_clock;
  const int world_size = group_ != nullptr ? group_->world_size() : 1;
  const bool rank_zero = group_ == nullptr || group_->rank() == 0;
  if (resumed_) {
    GRASPOSE_CHECK_ARG(resumed_world_size_ == world_size,
                       "the checkpoint in "
                           << core::Quote(checkpoint_dir_.string())
                           << " was written by a run of world size " << resumed_world_size_
                           << "; resume it with "
                           << (resumed_world_size_ == 1
                                   ? std::string("one process")
                                   : "--world-size " + std::to_string(resumed_world_size_))
                           << ", not " << world_size);
  }
  if (group_ != nullptr) {
    group_->CheckSame("step to start from", std::to_string(step_));
    group_->BroadcastModule(module_);
  }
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
  const int parts = config_.micro_batches;
  while (step_ < config_.steps) {
    const int64_t epoch = task.EpochOf(step_);
    const double learning_rate = schedule_.At(step_);
    SetLearningRate(optimizer_, learning_rate);
    const fs::path last_good = have_checkpoint_ ? checkpoint_dir_ : fs::path();
    optimizer_.zero_grad();
    std::map<std::string, double> values;
    double data_time_s = 0.0;
    double forward_s = 0.0;
    double backward_s = 0.0;
    bool backward_done = true;
    for (int part = 0; part < parts; ++part) {
      const auto forward_start = Clock::now();
      TrainingStepLosses losses =
          parts == 1 ? task.Step(step_) : task.MicroStep(step_, part, parts);
      const auto backward_start = Clock::now();
      forward_s += core::Seconds(backward_start - forward_start) - losses.data_time_s;
      data_time_s += losses.data_time_s;
      for (const auto& [name, value] : losses.values) values[name] += value / parts;
      // A non-finite part is reported after the ranks' values are averaged (below), so that
      // every rank stops together.
      if (!AllFinite(losses.values)) {
        backward_done = false;
        continue;
      }
      GRASPOSE_CHECK_INTERNAL(losses.loss.defined(), "the task gave no loss at step " << step_);
      if (parts == 1) {
        losses.loss.backward();
      } else {
        (losses.loss / static_cast<double>(parts)).backward();
      }
      backward_s += core::SecondsSince(backward_start);
    }
    const auto sync_start = Clock::now();
    bool interrupted = core::InterruptRequested();
    if (group_ != nullptr) {
      std::vector<double> shared = ValuesOf(values);
      shared.push_back(interrupted ? 1.0 : 0.0);
      group_->AverageValues(&shared);
      interrupted = shared.back() > 0.0;
      shared.pop_back();
      SetValues(shared, &values);
    }
    CheckLossesFinite(values, step_, last_good);
    GRASPOSE_CHECK_INTERNAL(backward_done, "a part of step " << step_ << " had non-finite values");
    if (group_ != nullptr) group_->AverageGradients(module_);
    optimizer_.step();
    if (group_ != nullptr) group_->AverageBuffers(module_);
    backward_s += core::SecondsSince(sync_start);
    ++step_;
    for (const auto& [name, value] : values) running[name] += value;
    running["time_data_s"] += data_time_s;
    running["time_forward_s"] += forward_s;
    running["time_backward_s"] += backward_s;
    ++running_count;
    bar.Set(step_);
    bar.SetStatus(task.Status(values));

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
      std::map<std::string, double> metrics;
      if (rank_zero) metrics = task.Validate(step_);
      if (group_ != nullptr)
        metrics = MetricsFromText(group_->ShareFromRankZero(MetricsText(metrics)));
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
      if (early_stopping_.Update(watched->second, step_) && rank_zero) {
        task.OnImprovement(step_, metrics);
      }
      if (early_stopping_.ShouldStop() && !last) {
        result.stop_reason = "early_stopping";
        stop = true;
      }
    }
    if (!stop && interrupted) {
      result.stop_reason = "interrupted";
      stop = true;
    }
    if (step_ % config_.checkpoint_every == 0 || last || stop) SaveCheckpoint(task, train_time());
    if (stop) break;
  }
  if (group_ != nullptr) group_->Barrier();
  bar.Finish();
  result.steps = step_;
  result.run_s = core::SecondsSince(run_start);
  result.train_time_s = train_time();
  entries_ = log.entries();
  return result;
}

}  // namespace graspose::learn
