// What the view networks' trainings share, inside the estimator room: the held-out split of a
// view set, the batches, and the epoch-paced TrainingLoop settings.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "graspose/learn/checkpoint.h"
#include "graspose/learn/training_loop.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/nbv/estimator/view_training.h"

namespace graspose::nbv::internal {

/// A view set split into training views and the held-out last ones.
struct ViewSplit {
  std::vector<CubeView> train;
  std::vector<CubeView> val;
  /// Optimizer steps per pass over `train`.
  int64_t steps_per_epoch = 1;
};

/// Reads `views_dir` and splits it. Throws std::invalid_argument naming the folder when its
/// images are not `image_px` or it has too few views.
ViewSplit LoadViewSplit(const std::filesystem::path& views_dir, int image_px,
                        const ViewTrainingConfig& training);

/// The images of `views` at `indices` as a normalised batch (learn::ImagesToTensor).
torch::Tensor ViewImages(const std::vector<CubeView>& views, const std::vector<int64_t>& indices);
/// The training batch of optimizer step `step`: batch_size indices, a function of (seed, step).
std::vector<int64_t> BatchIndices(const ViewTrainingConfig& training, int64_t step, size_t views);
/// 0, 1, ..., count - 1.
std::vector<int64_t> AllIndices(size_t first, size_t last);

/// The loop's settings: epochs x steps_per_epoch steps, a validation and a checkpoint every
/// epoch, no early stopping.
learn::TrainingLoopConfig EpochLoopConfig(const ViewTrainingConfig& training,
                                          int64_t steps_per_epoch, const std::string& label);

/// The manifest of a view network's model folder: its name, config and seed, and the split's
/// sizes ("train+val") as the data fingerprint.
learn::CheckpointManifest ViewModelManifest(const char* model, const nlohmann::json& config,
                                            const ViewTrainingConfig& training, size_t train_views,
                                            size_t val_views);

/// The model folder of a view network to load: `folder/model` when `folder` is a training
/// folder, else `folder`; its manifest must name `model` (`what` in the message). Throws
/// std::runtime_error naming the folder otherwise.
std::pair<std::filesystem::path, learn::CheckpointManifest> FindViewModel(
    const std::filesystem::path& folder, const char* model, const std::string& what);

}  // namespace graspose::nbv::internal
