// The training loop every learned model of graspose runs (APE's four networks; cloth's edge
// networks and next-best-view's autoencoder next): it owns the learning-rate schedule, the
// non-finite loss check, the metrics log, the validation cadence, early stopping, interrupts
// and checkpoints. A task supplies one step's losses and a validation.
//
// One optimizer step, at step s (0-based; s steps taken before it):
//   1. the learning rate is set to schedule.At(s);
//   2. task.Step(s) returns the loss to minimise and its named values; a value that is NaN or
//      infinite stops the run with NonFiniteLossError naming it and the last good checkpoint;
//   3. zero_grad, backward, optimizer step; s + 1 steps are taken. With micro_batches M > 1 the
//      task's MicroStep(s, m, M) gives the losses of M parts of the batch in turn, each
//      backward-passed with weight 1 / M, and the values logged are their means. In a
//      data-parallel group (SetDistributed, learn/distributed.h) the values and the interrupt
//      flag are averaged over the ranks before the finiteness check, the gradients after the
//      backward pass, batch-norm statistics after the update; rank 0 validates and shares the
//      metrics, and only rank 0 calls OnImprovement;
//   4. every log_every steps (and at the last), the values' means since the last line are
//      appended to the metrics log with the seconds per step spent waiting for data
//      ("time_data_s"), in the forward pass ("time_forward_s") and in the backward pass and
//      update ("time_backward_s");
//   5. every eval_every steps (and at the last), task.Validate() is logged; an improvement of
//      its `early_stopping_metric` calls task.OnImprovement() (which saves the model to use),
//      and patience exhausted stops the run ("early_stopping");
//   6. an interrupt (Ctrl-C) stops the run ("interrupted") after the step;
//   7. every checkpoint_every steps, at the last and when stopping, the module, the optimizer
//      and the loop's state (manifest field "training": early stopping, training time) are
//      saved to the checkpoint folder.
// A run resumed from its checkpoint continues exactly: the schedule is a function of the step,
// the task's data are a function of (seed, step), and the log is cut back to the checkpoint.
#pragma once

#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "graspose/core/progress.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/trainer.h"

namespace graspose::learn {

class DistributedGroup;

/// When the loop steps, logs, validates, checkpoints and stops.
struct TrainingLoopConfig {
  /// Optimizer steps of the whole run (a resumed run continues to this), >= 1.
  int64_t steps = 1000;
  /// Steps between validations, >= 1 (a validation also follows the last step).
  int64_t eval_every = 500;
  /// Steps between checkpoints, >= 1 (a checkpoint also follows the last step and a stop).
  int64_t checkpoint_every = 500;
  /// Steps averaged into one metrics-log line, >= 1. Default 20.
  int64_t log_every = 20;
  /// The learning rate at each step.
  LearningRateScheduleConfig schedule;
  /// When validation stops improving.
  EarlyStoppingConfig early_stopping;
  /// The validation metric early stopping watches (a key of TrainingTask::Validate()).
  std::string early_stopping_metric = "val_loss";
  /// The progress bar's label.
  std::string label = "training";
  /// Parts each step's batch is cut into (TrainingTask::MicroStep), in [1, 1024]; 1 calls
  /// TrainingTask::Step.
  int micro_batches = 1;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// One step's losses.
struct TrainingStepLosses {
  /// The scalar to minimise (may be undefined when a value is not finite).
  torch::Tensor loss;
  /// Named values, logged as means and checked finite before the backward pass ("loss",
  /// "loss_rotation", ...).
  std::map<std::string, double> values;
  /// Seconds of the step spent waiting for the batch.
  double data_time_s = 0.0;
};

/// What a model supplies to the loop.
class TrainingTask {
 public:
  virtual ~TrainingTask() = default;
  /// The losses of the batch of optimizer step `step` (0-based), with the module in training
  /// mode and the learning rate set.
  virtual TrainingStepLosses Step(int64_t step) = 0;
  /// The losses of part `micro_batch` (in [0, micro_batches)) of step `step`'s batch, when the
  /// loop's micro_batches > 1; called for the parts in order, each followed by its backward
  /// pass. Default: throws core::InternalError (the task does not cut batches).
  virtual TrainingStepLosses MicroStep(int64_t step, int micro_batch, int micro_batches);
  /// Validation after `step` steps: named metrics, logged as one line. Must leave the module
  /// in training mode.
  virtual std::map<std::string, double> Validate(int64_t step) = 0;
  /// The validation after `step` steps improved on the best so far (typically: save the model
  /// for use, with `metrics` in its manifest).
  virtual void OnImprovement(int64_t step, const std::map<std::string, double>& metrics) = 0;
  /// The manifest of a checkpoint (model, config, seed, dataset fingerprint); the loop sets its
  /// step, epoch (EpochOf()) and training state.
  virtual CheckpointManifest Manifest() const = 0;
  /// The epoch of optimizer step `step`, for logs and manifests; default 0.
  virtual int64_t EpochOf(int64_t /*step*/) const { return 0; }
  /// Adds values derived from a log line's means (degrees from radians); default none.
  virtual void AddDerivedValues(std::map<std::string, double>* /*means*/) const {}
  /// The progress bar's status after a step; default "loss <value>".
  virtual std::string Status(const std::map<std::string, double>& values) const;
};

/// How a run ended.
struct TrainingLoopResult {
  /// Steps taken before this run (0 unless resumed) and in all.
  int64_t first_step = 0;
  int64_t steps = 0;
  /// "completed", "early_stopping" or "interrupted".
  std::string stop_reason = "completed";
  /// Seconds of this run's loop (excluding what came before Run()).
  double run_s = 0.0;
  /// Training time of all runs so far (carried across resumes in the checkpoint).
  double train_time_s = 0.0;
  /// The last validation's metrics, if one ran in this run.
  std::optional<std::map<std::string, double>> last_validation;
};

/// The loop; one object per run of a command.
class TrainingLoop {
 public:
  /// Trains `module` with `optimizer` (both outlive the loop), keeping its checkpoint in
  /// `checkpoint_dir` and its metrics log in `metrics_file`. Throws std::invalid_argument if
  /// `config` is invalid.
  TrainingLoop(const TrainingLoopConfig& config, torch::nn::Module& module,
               torch::optim::Optimizer& optimizer, std::filesystem::path checkpoint_dir,
               std::filesystem::path metrics_file);

  /// Restores the module, the optimizer, the step, early stopping and the training time from
  /// the checkpoint folder, and returns its manifest for the caller's checks (dataset
  /// fingerprint). Manifests written before the "training" field read their state from the
  /// metrics keys early_best_value, early_best_step, early_evaluations_since_best and
  /// train_time_s. Throws as LoadCheckpoint().
  CheckpointManifest Resume();

  /// Trains as one rank of `group` (which outlives the loop); nullptr (the default) trains
  /// alone. Set before Run(). The checkpoint records the world size, and Run() refuses to
  /// resume one written with another.
  void SetDistributed(DistributedGroup* group) { group_ = group; }

  /// Runs from the current step (0, or the resumed one) to config.steps or a stop.
  TrainingLoopResult Run(TrainingTask& task, const core::ProgressOptions& progress);

  /// The steps taken.
  int64_t step() const { return step_; }
  /// Whether Resume() was called.
  bool resumed() const { return resumed_; }
  /// The early-stopping state (its best value and step).
  const EarlyStopping& early_stopping() const { return early_stopping_; }
  /// The metrics log's entries (valid after Run()).
  const std::vector<MetricsEntry>& log_entries() const { return entries_; }

 private:
  void SaveCheckpoint(TrainingTask& task, double train_time_s);

  TrainingLoopConfig config_;
  torch::nn::Module& module_;
  torch::optim::Optimizer& optimizer_;
  std::filesystem::path checkpoint_dir_;
  std::filesystem::path metrics_file_;
  LearningRateSchedule schedule_;
  EarlyStopping early_stopping_;
  int64_t step_ = 0;
  double time_before_s_ = 0.0;
  bool resumed_ = false;
  bool have_checkpoint_ = false;
  int resumed_world_size_ = 1;
  DistributedGroup* group_ = nullptr;
  std::vector<MetricsEntry> entries_;
};

}  // namespace graspose::learn
