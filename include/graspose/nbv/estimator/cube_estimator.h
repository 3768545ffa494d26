// The cube's pose estimator for next best view, behind the shared io::PoseEstimator: a small
// ResNet reads the wrist camera's RGB image (resized to image_px) and regresses the cube's
// rotation in the camera frame through the SVD layer (learn/rotation_layers.h). The loss is
// the geodesic angle over the cube's symmetry: the smallest over the 4 turns about its red
// face's normal (CubeRotationError). It estimates rotation only: the translation of its
// PoseEstimate is zero (next best view scores rotations, thesis Table 5.1).
//
// Training (TrainCubeEstimator) runs the shared TrainingLoop on a cube view set
// (cube_views.h): the last val_fraction of the views are held out; every epoch the model is
// validated (mean error in deg over the held-out views, and over those that show the red face)
// and saved to epochs/epoch_K, K the epochs completed (thesis Fig. 5.7 compares NBV with the
// estimator at each epoch);
// the best is model/. Folder: checkpoint/ (resume), metrics.jsonl, model/, epochs/,
// estimator_config.json (frozen), curve.png.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/core/progress.h"
#include "graspose/io/pose_estimator.h"
#include "graspose/learn/network_config.h"
#include "graspose/learn/trainer.h"
#include "graspose/nbv/estimator/view_training.h"

namespace graspose::nbv {

/// Model folder name of the estimator ("model" in its manifest).
inline constexpr const char* kCubeEstimatorModel = "nbv_cube_rotation";

struct CubeEstimatorConfig {
  /// The backbone: a ResNet with 9 outputs (the matrix the SVD layer projects). Default
  /// ResNet-18 at base width 16 on 3 channels.
  learn::ResNetConfig net = [] {
    learn::ResNetConfig config;
    config.depth = 18;
    config.base_width = 16;
    config.input_channels = 3;
    config.num_outputs = 9;
    return config;
  }();
  /// Input side (px), in [16, 256]; must be the view set's. Default 64.
  int image_px = 64;
  /// Epochs (the model of each is kept; thesis 5.2.1: 25), batches, schedule, held-out share,
  /// seed.
  ViewTrainingConfig training;
  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, CubeEstimatorConfig& config);
nlohmann::json ToJson(const CubeEstimatorConfig& config);
CubeEstimatorConfig CubeEstimatorConfigFromJson(const nlohmann::json& json,
                                                const std::string& source);

/// One epoch's validation.
struct CubeEstimatorEpoch {
  int64_t epoch = 0;
  int64_t step = 0;
  /// Mean rotation error (deg) over the held-out views, and over those showing the red face.
  double val_error_deg = 0.0;
  double val_error_red_visible_deg = 0.0;
};

struct CubeEstimatorSummary {
  int64_t steps = 0;
  std::string stop_reason;
  double seconds = 0.0;
  int train_views = 0;
  int val_views = 0;
  std::vector<CubeEstimatorEpoch> epochs;
  double best_val_error_deg = 0.0;
};
nlohmann::json ToJson(const CubeEstimatorSummary& summary);

/// Trains on the view set `views_dir` into `out_dir` (resumes a checkpoint there). Throws
/// std::invalid_argument for a bad config, a view set of another image size or too few views.
CubeEstimatorSummary TrainCubeEstimator(const CubeEstimatorConfig& config,
                                        const std::filesystem::path& views_dir,
                                        const std::filesystem::path& out_dir,
                                        const core::ProgressOptions& progress);

/// The trained estimator (a model folder: out_dir/model, or an epochs/epoch_K).
class CubePoseEstimator : public io::PoseEstimator {
 public:
  /// Loads `folder` (a training folder's model/ is taken when given the training folder).
  /// Throws std::runtime_error naming the folder when it is missing or holds another network.
  static std::unique_ptr<CubePoseEstimator> Load(const std::filesystem::path& folder);
  ~CubePoseEstimator() override;

  /// One estimate: the cube's rotation in the camera frame (translation zero, score 1).
  std::vector<io::PoseEstimate> Estimate(const cv::Mat& image_bgr,
                                         const camera::PinholeCamera& camera) override;
  /// The rotations R_CO of a batch of images (any size; resized to image_px).
  std::vector<Eigen::Matrix3d> EstimateRotations(const std::vector<cv::Mat>& images_bgr);

 private:
  struct State;
  explicit CubePoseEstimator(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

}  // namespace graspose::nbv
