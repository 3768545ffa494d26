// Training the two edge detectors (`graspose cloth train`, thesis 4.2.4) on cloth datasets
// (cloth_dataset.h): first the local detector on patches around V_d with the BCE loss (eq.
// 4.2), then the global detector on whole windows with the deeply supervised multi-label loss
// (eq. 4.5), each through the shared training loop (learn/training_loop.h): learning-rate
// schedule, validation on held-out rounds, atomic checkpoints, exact resume and curves.
//
// Labels: the colour labels (the painted hem, as a user with a real camera makes them), or
// the simulator's exact labels (`labels: "exact"`, to measure what label noise costs).
// Validation holds out the last rounds of each dataset (whole shapes, never seen in training).
//
// Output folder (a run folder: rerun the same command to resume):
//   edge_train_config.json        the config (EdgeTrainConfig)
//   model/                        the model to use (edge_classifier.h), each detector at its
//                                 best validation loss
//   local_checkpoint/, global_checkpoint/   the loops' checkpoints (to resume)
//   local_metrics.jsonl, global_metrics.jsonl, local_curve.png, global_curve.png
//   edge_train_summary.json       EdgeTrainSummary
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/core/progress.h"
#include "graspose/learn/trainer.h"

namespace graspose::cloth {

/// Which label images a run trains on.
enum class EdgeLabelSource { kColour, kExact };
/// "colour" or "exact".
const char* EdgeLabelSourceName(EdgeLabelSource source);

/// One detector's optimisation. The defaults are the local detector's (EdgeTrainConfig sets
/// the global one's).
struct DetectorTrainConfig {
  /// Optimizer steps, in [1, 10^7].
  int64_t steps = 4000;
  /// Patches (local) or windows (global) per step, in [1, 8192].
  int batch_size = 128;
  /// Adam's learning rate over the steps: cosine from 1e-3 after 100 warm-up steps (the
  /// cosine's total_steps follows `steps`).
  learn::LearningRateScheduleConfig schedule = DefaultSchedule();
  /// Steps between validations and between checkpoints, >= 1.
  int64_t eval_every = 500;
  int64_t checkpoint_every = 500;

  static learn::LearningRateScheduleConfig DefaultSchedule() {
    learn::LearningRateScheduleConfig schedule;
    schedule.warmup_steps = 100;
    return schedule;
  }

  void ValidateOrThrow(const std::string& name) const;
};

/// What `graspose cloth train` does.
struct EdgeTrainConfig {
  /// The model's edges, input geometry and global network size.
  EdgeModelConfig model;
  /// The local detector's run (4,000 steps of 128 patches) and the global detector's (2,400
  /// steps of 8 windows). About 25 minutes on 2 cores (docs/BENCHMARKS.md, "Cloth edges").
  DetectorTrainConfig local;
  DetectorTrainConfig global = GlobalDefaults();
  /// Weight lambda of the deep supervision (eq. 4.5), in [0, 1]. Thesis: 1.
  double lambda = 1.0;
  /// Weighting of the global detector's loss (edge_networks.h): "edge_pixels" (default) or
  /// "thesis" (eq. 4.3 as written).
  MultiLabelWeighting global_weighting = MultiLabelWeighting::kEdgePixels;
  /// Fusion weight beta for the validation's fused accuracy, in [0, 1]. Thesis: 0.6.
  double beta = 0.6;
  /// Labels trained on.
  EdgeLabelSource labels = EdgeLabelSource::kColour;
  /// Fraction of each dataset's rounds held out for validation, in (0, 0.5].
  double val_fraction = 0.1;
  /// Training frames used, 0 = all (the dataset-size study), >= 0.
  int max_frames = 0;
  /// Validation patches of the local detector, in [64, 100000].
  int val_patches = 4096;
  /// Mirror patches and windows left-right at random (a hanging cloth's mirror image is a
  /// hanging cloth).
  bool mirror = true;
  /// Adam's weight decay, in [0, 1).
  double weight_decay = 1e-4;
  /// Seed of the weights and every draw, >= 0.
  int64_t seed = 1;
  /// libtorch threads, 0 = one per core, in [0, 1024].
  int threads = 0;

  void ValidateOrThrow() const;

  static DetectorTrainConfig GlobalDefaults() {
    DetectorTrainConfig global;
    global.steps = 2400;
    global.batch_size = 8;
    global.eval_every = 300;
    global.checkpoint_every = 300;
    return global;
  }
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, EdgeTrainConfig& config);

/// One detector's result.
struct DetectorTrainResult {
  int64_t steps = 0;
  int64_t steps_this_run = 0;
  std::string stop_reason;
  /// Validation at the best step (the model's) and the last: loss, accuracy on V_d against
  /// the trained-on labels and against the exact ones.
  int64_t best_step = 0;
  double best_loss = 0.0;
  double best_accuracy = 0.0;
  double best_accuracy_exact = 0.0;
  double last_accuracy = 0.0;
  double seconds = 0.0;  ///< training time of all runs
};

/// What TrainEdgeDetectors did.
struct EdgeTrainSummary {
  std::filesystem::path out_dir;
  int train_frames = 0;
  int val_frames = 0;
  int64_t train_edge_pixels = 0;  ///< patches available (thesis: 3.2 million)
  bool resumed = false;
  DetectorTrainResult local;
  DetectorTrainResult global;
  /// Validation pixel accuracy of the fused classifier (the model), against the trained-on and
  /// the exact labels.
  double fused_accuracy = 0.0;
  double fused_accuracy_exact = 0.0;
  bool interrupted = false;
  double elapsed_s = 0.0;
};
nlohmann::json ToJson(const EdgeTrainSummary& summary);

/// Trains both detectors on the datasets `datasets` into `out_dir`. Resumes when `out_dir`
/// holds a run of the same config. Throws std::invalid_argument for a bad config, datasets
/// filmed with another camera size, too few rounds to hold some out, or a folder holding
/// another run; std::runtime_error for unreadable files.
EdgeTrainSummary TrainEdgeDetectors(const std::vector<std::filesystem::path>& datasets,
                                    const EdgeTrainConfig& config,
                                    const std::filesystem::path& out_dir,
                                    const core::ProgressOptions& progress);

}  // namespace graspose::cloth
