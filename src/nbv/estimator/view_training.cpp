#include "graspose/nbv/estimator/view_training.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/learn/image_tensor.h"
#include "view_training_internal.h"

namespace graspose::nbv {

void ViewTrainingConfig::ValidateOrThrow(const std::string& what) const {
  GRASPOSE_CHECK_ARG(epochs >= 1 && epochs <= 1000,
                     what << " training.epochs must be in [1, 1000], got " << epochs);
  GRASPOSE_CHECK_ARG(batch_size >= 1 && batch_size <= 4096,
                     what << " training.batch_size must be in [1, 4096], got " << batch_size);
  schedule.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(val_fraction > 0.0 && val_fraction <= 0.5,
                     what << " training.val_fraction must be in (0, 0.5], got " << val_fraction);
  GRASPOSE_CHECK_ARG(seed < (uint64_t{1} << 63), what << " training.seed must be below 2^63");
}

template <typename Archive>
void Serialize(Archive& a, ViewTrainingConfig& c) {
  a.Field("epochs", c.epochs);
  a.Field("batch_size", c.batch_size);
  a.Object("schedule", c.schedule);
  a.Field("val_fraction", c.val_fraction);
  a.Field("seed", c.seed);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ViewTrainingConfig);

namespace internal {

ViewSplit LoadViewSplit(const std::filesystem::path& views_dir, int image_px,
                        const ViewTrainingConfig& training) {
  std::vector<CubeView> views = ReadCubeViews(views_dir);
  GRASPOSE_CHECK_ARG(!views.empty() && views.front().image.cols == image_px,
                     "cube view set " << core::Quote(views_dir.string()) << " does not have "
                                      << image_px << " px images");
  const size_t val_count = std::max<size_t>(
      1,
      static_cast<size_t>(std::lround(training.val_fraction * static_cast<double>(views.size()))));
  GRASPOSE_CHECK_ARG(views.size() > val_count, "cube view set " << core::Quote(views_dir.string())
                                                                << " has too few views ("
                                                                << views.size() << ")");
  ViewSplit split;
  split.val.assign(views.end() - static_cast<std::ptrdiff_t>(val_count), views.end());
  views.resize(views.size() - val_count);
  split.train = std::move(views);
  split.steps_per_epoch =
      (static_cast<int64_t>(split.train.size()) + training.batch_size - 1) / training.batch_size;
  return split;
}

torch::Tensor ViewImages(const std::vector<CubeView>& views, const std::vector<int64_t>& indices) {
  std::vector<cv::Mat> images;
  for (const int64_t i : indices) images.push_back(views[static_cast<size_t>(i)].image);
  return learn::ImagesToTensor(images, torch::kCPU);
}

std::vector<int64_t> BatchIndices(const ViewTrainingConfig& training, int64_t step, size_t views) {
  core::Rng rng = core::Rng(training.seed).Fork(static_cast<uint64_t>(step));
  std::vector<int64_t> indices;
  for (int k = 0; k < training.batch_size; ++k) {
    indices.push_back(rng.UniformInt(0, static_cast<int64_t>(views) - 1));
  }
  return indices;
}

std::vector<int64_t> AllIndices(size_t first, size_t last) {
  std::vector<int64_t> indices;
  for (size_t i = first; i < last; ++i) indices.push_back(static_cast<int64_t>(i));
  return indices;
}

learn::TrainingLoopConfig EpochLoopConfig(const ViewTrainingConfig& training,
                                          int64_t steps_per_epoch, const std::string& label) {
  learn::TrainingLoopConfig loop;
  loop.steps = steps_per_epoch * training.epochs;
  loop.eval_every = steps_per_epoch;
  loop.checkpoint_every = steps_per_epoch;
  loop.log_every = std::min<int64_t>(20, steps_per_epoch);
  loop.schedule = training.schedule;
  loop.schedule.total_steps = std::max(loop.steps, training.schedule.warmup_steps + 1);
  loop.early_stopping.patience = 1000000;
  loop.label = label;
  return loop;
}

learn::CheckpointManifest ViewModelManifest(const char* model, const nlohmann::json& config,
                                            const ViewTrainingConfig& training, size_t train_views,
                                            size_t val_views) {
  learn::CheckpointManifest manifest;
  manifest.model = model;
  manifest.config = config;
  manifest.seed = training.seed;
  manifest.dataset_fingerprint = std::to_string(train_views) + "+" + std::to_string(val_views);
  return manifest;
}

std::pair<std::filesystem::path, learn::CheckpointManifest> FindViewModel(
    const std::filesystem::path& folder, const char* model, const std::string& what) {
  const std::filesystem::path dir =
      learn::CheckpointExists(folder / "model") ? folder / "model" : folder;
  learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(dir);
  GRASPOSE_CHECK_RUNTIME(manifest.model == model, "model folder " << core::Quote(dir.string())
                                                                  << " holds a "
                                                                  << core::Quote(manifest.model)
                                                                  << " network, not the " << what);
  return {dir, std::move(manifest)};
}

}  // namespace internal
}  // namespace graspose::nbv
