// Training the APE pose network (`graspose train`, thesis 4.1): all four networks in one loop
// on a labelled BOP dataset (the output of `capture`, or of `augment`), with online background
// blending, validation on held-out views with unseen backgrounds, a learning-rate schedule,
// early stopping, atomic checkpoints, exact resume and a metrics log with a training curve.
// The output folder's layout is in ape_estimator.h.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/core/progress.h"
#include "graspose/learn/distributed.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid {

/// Validation metrics of one evaluation (on the held-out images, crops around their true
/// boxes; the detector is measured by its box IoU).
struct ApeValidation {
  int64_t step = 0;
  double loss = 0.0;          ///< Total loss, as in training.
  double detector_iou = 0.0;  ///< Mean IoU of the detected box with the true one.
  /// Mean IoU of the depth network's refined box with the true one (crops around the true
  /// box); 0 for a depth network without box outputs.
  double box_iou = 0.0;
  double position_error_cm = 0.0;   ///< Mean |t_est - t_gt| (cm).
  double rotation_error_deg = 0.0;  ///< Mean geodesic rotation error (deg).
  double rate_5cm5deg = 0.0;        ///< Fraction within 5 cm and 5 deg.
};

/// What TrainApe did.
struct ApeTrainSummary {
  std::filesystem::path out_dir;
  /// Labelled images used for training and validation.
  int64_t train_images = 0;
  int64_t val_images = 0;
  /// Steps done in total (including those before a resume) and in this run.
  int64_t steps = 0;
  int64_t steps_this_run = 0;
  /// True when training resumed from out_dir/checkpoint.
  bool resumed = false;
  /// Why it ended: "completed", "early_stopping" or "interrupted".
  std::string stop_reason;
  /// The best validation (the weights in out_dir/model) and the last one.
  ApeValidation best;
  ApeValidation last;
  /// Wall time of this run (s) and training steps per second.
  double elapsed_s = 0.0;
  double steps_per_s = 0.0;
};

/// The summary as JSON.
nlohmann::json ToJson(const ApeTrainSummary& summary);
/// The validation as JSON.
nlohmann::json ToJson(const ApeValidation& validation);

/// Trains on the images of `object` (by obj_id) in the BOP splits `train_splits` into `out_dir`.
/// Resumes exactly when `out_dir` holds a checkpoint of the same config (the batches, weights
/// and losses continue as if never stopped); throws std::invalid_argument when it holds one of
/// another config (naming the first differing field) or files that are not a training output.
/// Stops on core::InterruptRequested() after the current step, writing the checkpoint.
///
/// Throws std::invalid_argument for an invalid config, no labelled images of the object (an
/// empty dataset, naming the folders), or too few for validation; learn::NonFiniteLossError
/// when a loss becomes NaN or infinite (the message names the loss and step; the last good
/// checkpoint and model stay); std::runtime_error when a file cannot be read or written.
///
/// With distributed.world_size > 1 this process is one rank of a data-parallel run
/// (learn/distributed.h): every rank runs with the same config and data and its own out_dir;
/// rank 0's out_dir gets the model. Throws std::runtime_error when the ranks' configs or data
/// differ, or a rank does not join or stops answering within distributed.timeout_s.
ApeTrainSummary TrainApe(const std::vector<std::filesystem::path>& train_splits,
                         const ObjectConfig& object, const ApeTrainConfig& config,
                         const std::filesystem::path& out_dir,
                         const core::ProgressOptions& progress = {},
                         const learn::DistributedConfig& distributed = {});

/// The libtorch threads training uses when ApeTrainConfig::threads is 0: the cores the loader's
/// workers leave, at least one. On 2 cores one torch thread next to the loader trains ~28%
/// faster than two that share the cores with it (docs/BENCHMARKS.md, "Rigid objects VI").
int DefaultTrainingThreads(int hardware_threads, int loader_workers);

/// File names inside a training output folder.
inline constexpr const char* kApeModelDir = "model";
inline constexpr const char* kApeCheckpointDir = "checkpoint";
inline constexpr const char* kApeTrainConfigFile = "train_config.json";
inline constexpr const char* kApeMetricsFile = "metrics.jsonl";
inline constexpr const char* kApeCurveFile = "training_curve.png";
inline constexpr const char* kApeSummaryFile = "train_summary.json";

}  // namespace graspose::rigid
