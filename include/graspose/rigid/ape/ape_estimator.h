// Pose estimation with a trained APE model folder (`graspose predict`, `graspose eval`): find
// the object's 2D box with a detector, crop, and read the pose from the position, depth and
// rotation networks (ape_config.h), with the intrinsics of the camera at hand.
//
// Model folder (written by TrainApe, ape_train.h):
//   model/               the best weights by validation loss (learn/checkpoint.h layout; the
//                        manifest's config holds {"network": ApeNetworkConfig, "object":
//                        ObjectConfig, "diameter_m": D})
//   checkpoint/          the latest weights and optimizer state, for resuming
//   train_config.json    the resolved ApeTrainConfig
//   metrics.jsonl, training_curve.png, train_summary.json
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/core/progress.h"
#include "graspose/geometry/box.h"
#include "graspose/io/pose_estimator.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/eval/pose_eval.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid {

/// A 2D detection of the object.
struct Detection {
  /// The box (px, geometry/box.h convention).
  geometry::Box2 box;
  /// Detector confidence in [0, 1] (the centre heatmap's peak, clamped).
  double score = 0.0;
};

/// Finds the object's 2D box in an image: the first stage of the pipeline, swappable.
class Detector {
 public:
  virtual ~Detector() = default;
  /// The best detection in `image_bgr` (CV_8UC3), or nullopt when there is none.
  virtual std::optional<Detection> Detect(const cv::Mat& image_bgr) = 0;
};

/// A detector that always returns one given box (the ground truth in evaluations of the pose
/// stage alone, or a box from another system).
class FixedBoxDetector : public Detector {
 public:
  explicit FixedBoxDetector(const geometry::Box2& box) : box_(box) {}
  void set_box(const geometry::Box2& box) { box_ = box; }
  std::optional<Detection> Detect(const cv::Mat&) override { return Detection{box_, 1.0}; }

 private:
  geometry::Box2 box_;
};

/// One estimate with its parts and timings.
struct ApeEstimate {
  /// The pose, the box (the depth network's refined box when it reads one, else the
  /// detection's) and the score (the detector's).
  io::PoseEstimate pose;
  /// The anchor's image position (Cx, Cy) from the position network (px): the object origin's,
  /// or its box centre's (ApeNetworkConfig::anchor).
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  /// The anchor's Tz (m): the depth network's, blended with the depth read off the box when
  /// ApeNetworkConfig::box_depth_weight > 0.
  double tz_m = 0.0;
  /// The depth network's Tz alone (m), and the box's (0 when not used or not found).
  double network_tz_m = 0.0;
  double box_tz_m = 0.0;
  /// Wall times (s): detector, pose networks, total (image conversion included).
  double detect_time_s = 0.0;
  double pose_time_s = 0.0;
  double total_time_s = 0.0;
};

/// A loaded APE model: the learned detector and the pose networks. Not thread-safe.
class ApeEstimator : public io::PoseEstimator {
 public:
  /// Loads `model_dir` (a TrainApe output folder, or its model/ subfolder) onto `device`
  /// ("auto", "cpu", "cuda[:N]"). Throws std::runtime_error naming the folder or file when
  /// it is missing, of another format version or unreadable (learn::LoadCheckpoint), and
  /// std::invalid_argument for a malformed manifest.
  explicit ApeEstimator(const std::filesystem::path& model_dir, const std::string& device = "auto");
  ~ApeEstimator() override;
  ApeEstimator(const ApeEstimator&) = delete;
  ApeEstimator& operator=(const ApeEstimator&) = delete;

  /// The object the model was trained for, and the network config.
  const ObjectConfig& object() const;
  const ApeNetworkConfig& network_config() const;
  /// The model's manifest metrics and training step.
  const nlohmann::json& manifest_metrics() const;

  /// The learned detector on `image_bgr` (CV_8UC3, any size): the box at the centre heatmap's
  /// peak, its size clamped to [1/64, 1] of the image; the score is the peak's value. nullopt
  /// only for a non-finite output.
  std::optional<Detection> Detect(const cv::Mat& image_bgr);
  /// The pose networks on the crop around `box`, with `camera` (its size must equal the
  /// image's; throws std::invalid_argument naming both sizes otherwise). With `refine_box`
  /// the crop is cut again around the depth network's box (box_refinements times); without,
  /// the box is taken as exact (true boxes).
  ApeEstimate EstimateFromBox(const cv::Mat& image_bgr, const camera::PinholeCamera& camera,
                              const Detection& detection, bool refine_box = true);
  /// The whole pipeline with `detector` (nullptr: the learned one). nullopt when the detector
  /// finds nothing.
  std::optional<ApeEstimate> EstimateFull(const cv::Mat& image_bgr,
                                          const camera::PinholeCamera& camera,
                                          Detector* detector = nullptr, bool refine_box = true);

  /// io::PoseEstimator: EstimateFull with the learned detector (zero or one estimate).
  std::vector<io::PoseEstimate> Estimate(const cv::Mat& image_bgr,
                                         const camera::PinholeCamera& camera) override;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

/// The learned detector of an ApeEstimator, as a Detector (the estimator must outlive it).
class ApeLearnedDetector : public Detector {
 public:
  explicit ApeLearnedDetector(ApeEstimator& estimator) : estimator_(&estimator) {}
  std::optional<Detection> Detect(const cv::Mat& image_bgr) override {
    return estimator_->Detect(image_bgr);
  }

 private:
  ApeEstimator* estimator_;
};

/// `image_bgr` with `estimate` drawn on it (DrawPoseOverlay: the object's 3D box, axes,
/// detection box, grasps and a "name score" label).
cv::Mat DrawApeEstimate(const cv::Mat& image_bgr, const camera::PinholeCamera& camera,
                        const ObjectConfig& object, const ApeEstimate& estimate);

/// How PredictBopSplit runs.
struct BopPredictOptions {
  /// Stop after this many images (0: all).
  int64_t max_images = 0;
  /// Crop around the ground-truth box of the model's object (scene_gt_info.json bbox_visib)
  /// instead of the detector's, taken as exact (no box refinement): measures the pose
  /// networks alone. Images without that box are skipped.
  bool ground_truth_boxes = false;
  /// With ground_truth_boxes: refine those boxes as the detector's are (box_refinements), to
  /// measure the refinement from exact boxes.
  bool refine_ground_truth_boxes = false;
  /// Estimates with a lower score are not returned as predictions (they still reach
  /// `on_image`).
  double min_score = 0.0;
};

/// One image of a BOP split and its estimate, for callers that write lines or overlays.
struct BopImageResult {
  int scene_id = 0;
  int image_id = 0;
  std::filesystem::path rgb_path;
  const cv::Mat* image = nullptr;
  const camera::PinholeCamera* camera = nullptr;
  /// nullopt when nothing was found.
  const std::optional<ApeEstimate>* estimate = nullptr;
};

/// Runs `estimator` on every image of the BOP split `split_dir` (scenes NNNNNN/ with
/// scene_camera.json giving each image's intrinsics) and returns the predictions, calling
/// `on_image` (unless empty) after each image. Stops early on core::InterruptRequested().
/// Images without a colour file are skipped with a warning. Throws as io::ReadBopScene and
/// std::invalid_argument for a split without scenes.
std::vector<io::PosePrediction> PredictBopSplit(
    ApeEstimator& estimator, const std::filesystem::path& split_dir,
    const BopPredictOptions& options,
    const std::function<void(const BopImageResult&)>& on_image = {},
    const core::ProgressOptions& progress = {});

}  // namespace graspose::rigid
