// The state's image part (thesis Fig. 5.3): an autoencoder of the wrist camera's view, whose
// latent vector, with the joints, is what the next-best-view policy observes.
//
// Encoder: four stride-2 4x4 convolutions (ReLU; channels base, 2 base, 4 base, 8 base) from
// the 64 x 64 RGB image to 4 x 4, then a linear layer to `latent` values. Decoder: the mirror
// (a linear layer, four stride-2 transposed convolutions), linear output. Loss: the squared
// error in the input's normalisation (learn/image_tensor.h: (v / 255 - 0.5) / 0.25), each pixel
// weighted 1 + object_weight * min(1, d / 0.5), d its mean absolute deviation from the
// training views' mean image (0.5 is 32 grey levels): the table, which every view shows, weighs
// 1, the cube and the occluders up to 1 + object_weight, so that a small red face is not
// averaged away (unweighted, the reconstructions lost it). Reported as the plain RMSE in grey
// levels (0-255) and the RMSE on the objects' pixels (d >= 0.25). Trained with the shared
// TrainingLoop on a cube view set (cube_views.h), the last val_fraction of it held out. Folder:
// checkpoint/, metrics.jsonl, model/ (the best), reconstructions.png (8 held-out views above their
// reconstructions), autoencoder_config.json (frozen), curve.png.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graspose/core/progress.h"
#include "graspose/learn/trainer.h"
#include "graspose/nbv/estimator/view_training.h"

namespace graspose::nbv {

/// Model folder name of the autoencoder.
inline constexpr const char* kViewAutoencoderModel = "nbv_view_autoencoder";

struct ViewAutoencoderConfig {
  /// Latent values, in [2, 1024]. Default 32.
  int latent = 32;
  /// Channels of the first convolution, in [4, 256]. Default 16.
  int base_channels = 16;
  /// Input side (px): 64 (four stride-2 layers to 4 x 4).
  int image_px = 64;
  /// Extra weight of the pixels that differ from the mean image (see the file comment), in
  /// [0, 100]; 0 is the plain mean squared error. Default 8.
  double object_weight = 8.0;
  /// Epochs (default 20), batches, schedule, held-out share, seed.
  ViewTrainingConfig training = [] {
    ViewTrainingConfig config;
    config.epochs = 20;
    return config;
  }();
  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, ViewAutoencoderConfig& config);
nlohmann::json ToJson(const ViewAutoencoderConfig& config);
ViewAutoencoderConfig ViewAutoencoderConfigFromJson(const nlohmann::json& json,
                                                    const std::string& source);

struct ViewAutoencoderSummary {
  int64_t steps = 0;
  std::string stop_reason;
  double seconds = 0.0;
  int train_views = 0;
  int val_views = 0;
  /// The best held-out reconstruction RMSE (grey levels, 0-255), and that of predicting every
  /// view as the training views' mean image (the baseline an encoder must beat).
  double best_val_rmse = 0.0;
  double mean_image_rmse = 0.0;
  /// The best model's held-out RMSE on the objects' pixels (grey levels).
  double best_val_rmse_object = 0.0;
};
nlohmann::json ToJson(const ViewAutoencoderSummary& summary);

/// Trains on the view set `views_dir` into `out_dir` (resumes). Throws std::invalid_argument
/// for a bad config or a view set of another size.
ViewAutoencoderSummary TrainViewAutoencoder(const ViewAutoencoderConfig& config,
                                            const std::filesystem::path& views_dir,
                                            const std::filesystem::path& out_dir,
                                            const core::ProgressOptions& progress);

/// The trained encoder.
class ViewEncoder {
 public:
  /// Loads `folder` (a training folder's model/ when given the training folder). Throws
  /// std::runtime_error naming the folder when it is missing or holds another network.
  static std::unique_ptr<ViewEncoder> Load(const std::filesystem::path& folder);
  ~ViewEncoder();
  /// The latent vectors of BGR images (any size; resized to image_px).
  std::vector<std::vector<float>> Encode(const std::vector<cv::Mat>& images_bgr);
  /// The reconstructions of BGR images (image_px square, BGR).
  std::vector<cv::Mat> Reconstruct(const std::vector<cv::Mat>& images_bgr);
  int latent() const;

 private:
  struct State;
  explicit ViewEncoder(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace graspose::nbv
