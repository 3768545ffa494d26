#include "graspose/rigid/ape/ape_estimator.h"

#include <torch/nn/functional/loss.h>
#include <torch/types.h>
#include <torch/utils.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/heatmap.h"
#include "graspose/learn/image_tensor.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/rigid/ape/ape_data.h"
#include "graspose/rigid/ape/ape_network.h"
#include "graspose/rigid/ape/crop_geometry.h"
#include "graspose/rigid/eval/pose_overlay.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;

using core::SecondsSince;

// The depth read from the box is searched within this factor of the depth network's.
constexpr double kBoxDepthRange = 4.0;

}  // namespace

struct ApeEstimator::State {
  ApeNetworkConfig network_config;
  ObjectConfig object;
  double diameter_m = 0.0;
  nlohmann::json metrics;
  c10::Device device = c10::Device(c10::DeviceType::CPU);
  ApeNetwork network{nullptr};
};

ApeEstimator::ApeEstimator(const fs::path& model_dir, const std::string& device)
    : state_(std::make_unique<State>()) {
  fs::path dir = model_dir;
  if (!learn::CheckpointExists(dir) && learn::CheckpointExists(dir / "model")) dir /= "model";
  const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(dir);
  GRASPOSE_CHECK_ARG(manifest.model == "ape", "model folder " << core::Quote(dir.string())
                                                              << " holds a "
                                                              << core::Quote(manifest.model)
                                                              << " model, not an APE pose model");
  const std::string source = (dir / "manifest.json").string();
  const io::JsonFields fields(manifest.config, source + ": config");
  nlohmann::json network = fields.RequiredValue("network");
  // Model folders from before the field cut the rotation crop around the box.
  if (network.is_object() && !network.contains("rotation_crop")) network["rotation_crop"] = "box";
  // ... and located the object's origin.
  if (network.is_object() && !network.contains("anchor")) network["anchor"] = "origin";
  if (network.is_object() && !network.contains("box_depth_weight"))
    network["box_depth_weight"] = 0.0;
  state_->network_config =
      ApeNetworkConfigFromJson(network, source + ": config.network", ApeNetworkPreset("cpu"));
  state_->object = ObjectConfigFromJson(fields.RequiredValue("object"), source + ": config.object");
  state_->diameter_m = fields.Required<double>("diameter_m");
  GRASPOSE_CHECK_ARG(
      std::isfinite(state_->diameter_m) && state_->diameter_m > 0.0,
      source << ": config.diameter_m (" << state_->diameter_m << ") must be positive");
  fields.RejectUnknownKeys();
  state_->metrics = manifest.metrics;
  state_->device = learn::ResolveDevice(device);
  state_->network = ApeNetwork(state_->network_config);
  state_->network->to(state_->device);
  learn::LoadCheckpoint(dir, *state_->network, nullptr);
  state_->network->eval();
}

ApeEstimator::~ApeEstimator() = default;

const ObjectConfig& ApeEstimator::object() const { return state_->object; }
const ApeNetworkConfig& ApeEstimator::network_config() const { return state_->network_config; }
const nlohmann::json& ApeEstimator::manifest_metrics() const { return state_->metrics; }

std::optional<Detection> ApeEstimator::Detect(const cv::Mat& image_bgr) {
  GRASPOSE_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3,
                     "ApeEstimator::Detect: expected a non-empty CV_8UC3 colour image");
  const ApeNetworkConfig& config = state_->network_config;
  const cv::Size size(config.detector_width_px, config.detector_height_px);
  const cv::Rect whole(0, 0, image_bgr.cols, image_bgr.rows);
  const cv::Mat input = ResizeRegion(image_bgr, whole, size, false);
  torch::NoGradGuard no_grad;
  const DetectorBox proposed = DecodeDetectorBoxes(
      state_->network->ForwardDetector(learn::ImagesToTensor({input}, state_->device)).back(),
      config)[0];
  if (!proposed.valid) return std::nullopt;
  // Detector-input pixels -> image pixels (the input is the whole image, resized).
  const Eigen::Vector2d a =
      RegionToImage(Eigen::Vector2d(proposed.box.x_min, proposed.box.y_min), whole, size);
  const Eigen::Vector2d b =
      RegionToImage(Eigen::Vector2d(proposed.box.x_max, proposed.box.y_max), whole, size);
  Detection detection;
  detection.box = geometry::Box2{a.x(), a.y(), b.x(), b.y()};
  detection.score = std::clamp(proposed.peak, 0.0, 1.0);
  return detection;
}

ApeEstimate ApeEstimator::EstimateFromBox(const cv::Mat& image_bgr,
                                          const camera::PinholeCamera& camera,
                                          const Detection& detection, bool refine_box) {
  const auto start = std::chrono::steady_clock::now();
  GRASPOSE_CHECK_ARG(!image_bgr.empty() && image_bgr.type() == CV_8UC3,
                     "ApeEstimator: expected a non-empty CV_8UC3 colour image");
  GRASPOSE_CHECK_ARG(image_bgr.cols == camera.width_px() && image_bgr.rows == camera.height_px(),
                     "the image is " << image_bgr.cols << " x " << image_bgr.rows
                                     << " px but the camera intrinsics are for "
                                     << camera.width_px() << " x " << camera.height_px()
                                     << " px; give the intrinsics of this camera and resolution");
  GRASPOSE_CHECK_ARG(!detection.box.IsEmpty(), "ApeEstimator: the detection box is empty");
  const ApeNetworkConfig& config = state_->network_config;
  const int size = config.crop_size_px;
  // With box outputs, the depth network reads the box off the crop, finer than the detector
  // does off the whole image; the crop is cut again around it box_refinements times.
  const bool reads_box = config.depth.num_outputs == 5;
  const int passes = 1 + (reads_box && refine_box ? config.box_refinements : 0);
  torch::NoGradGuard no_grad;
  geometry::Box2 box = detection.box;
  CropWindow window;
  cv::Mat crop;
  torch::Tensor heatmap;
  torch::Tensor depth;
  for (int pass = 0; pass < passes; ++pass) {
    window = RoundToPixels(CropAroundBox(box, config.crop_context));
    crop = CropImage(image_bgr, window, size, false);
    const torch::Tensor crops = learn::ImagesToTensor({crop}, state_->device);
    heatmap = state_->network->ForwardPosition(crops).back();
    depth = state_->network->ForwardDepth(crops, heatmap).cpu().to(torch::kFloat64);
    if (!reads_box || !refine_box) break;
    const Eigen::Vector4d encoded(depth[0][1].item<double>(), depth[0][2].item<double>(),
                                  depth[0][3].item<double>(), depth[0][4].item<double>());
    if (!encoded.allFinite()) break;
    box = window.BoxToImage(DecodeCropBox(encoded, size), size);
  }
  const torch::Tensor peak = learn::SubpixelPeak(heatmap.cpu());
  ApeEstimate estimate;
  const double normalised = depth[0][0].item<double>();
  // A non-positive depth cannot be turned into a pose; keep it tiny and positive so the pose
  // is reported (and fails every metric) instead of throwing.
  estimate.tz_m = std::max(
      1e-3, DepthFromNormalised(normalised, window, camera.intrinsics(), state_->diameter_m));
  estimate.network_tz_m = estimate.tz_m;

  CropWindow rotation_window = window;
  cv::Mat rotation_crop = crop;
  if (config.rotation_crop == RotationCrop::kDepth) {
    rotation_window = RoundToPixels(CropAtDepth(box.Centre(), estimate.tz_m, camera.intrinsics(),
                                                state_->diameter_m, config.rotation_crop_context));
    rotation_crop = CropImage(image_bgr, rotation_window, size, false);
    if (config.mask_outside_box) {
      rotation_crop = MaskOutsideDisc(rotation_crop, 0.5 * size);
    }
  } else if (config.mask_outside_box) {
    rotation_crop = MaskOutsideBox(crop, window, box);
  }
  const torch::Tensor R =
      state_->network->ForwardRotation(learn::ImagesToTensor({rotation_crop}, state_->device))
          .cpu()
          .to(torch::kFloat64);

  const Eigen::Vector2d in_crop =
      HeatmapToInputPixels(Eigen::Vector2d(peak[0][0].item<double>(), peak[0][1].item<double>()));
  estimate.centre_px = window.CropToImage(in_crop, size);
  Eigen::Matrix3d R_target;
  auto r = R.accessor<double, 3>();
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) R_target(row, col) = r[0][row][col];
  }
  const Eigen::Matrix3d R_CO =
      RotationFromTarget(config.rotation_frame, R_target, camera, rotation_window.centre_px);
  // The anchor's position, then the origin's: t_O = t_anchor - R_CO anchor_O.
  const Eigen::Matrix3d R_projected =
      geometry::RigidTransform::FromProjectedRotation(R_CO, Eigen::Vector3d::Zero()).rotation();
  const geometry::Box3 box_O = state_->object.Box();
  const Eigen::Vector3d anchor_O = PoseAnchorInObject(config.anchor, box_O);
  if (config.box_depth_weight > 0.0) {
    // The depth at which the object's box, so turned, fills the refined box; blended with the
    // depth network's in log depth (a geometric mean).
    const std::optional<double> from_box =
        DepthFromBox(camera, R_projected, box_O, anchor_O, estimate.centre_px, box,
                     estimate.tz_m / kBoxDepthRange, estimate.tz_m * kBoxDepthRange);
    if (from_box.has_value()) {
      estimate.box_tz_m = *from_box;
      estimate.tz_m = std::exp((1.0 - config.box_depth_weight) * std::log(estimate.tz_m) +
                               config.box_depth_weight * std::log(*from_box));
    }
  }
  const Eigen::Vector3d t_anchor =
      camera.PositionFromCentreAndDepth(estimate.centre_px, estimate.tz_m);
  estimate.pose.obj_id = state_->object.obj_id;
  estimate.pose.X_CO = geometry::RigidTransform(R_projected, t_anchor - R_projected * anchor_O);
  estimate.pose.box = box;
  estimate.pose.score = detection.score;
  estimate.pose_time_s = SecondsSince(start);
  estimate.total_time_s = estimate.pose_time_s;
  return estimate;
}

std::optional<ApeEstimate> ApeEstimator::EstimateFull(const cv::Mat& image_bgr,
                                                      const camera::PinholeCamera& camera,
                                                      Detector* detector, bool refine_box) {
  const auto start = std::chrono::steady_clock::now();
  const std::optional<Detection> detection =
      detector != nullptr ? detector->Detect(image_bgr) : Detect(image_bgr);
  const double detect_time = SecondsSince(start);
  if (!detection.has_value() || detection->box.IsEmpty()) return std::nullopt;
  ApeEstimate estimate = EstimateFromBox(image_bgr, camera, *detection, refine_box);
  estimate.detect_time_s = detect_time;
  estimate.total_time_s = SecondsSince(start);
  return estimate;
}

std::vector<io::PoseEstimate> ApeEstimator::Estimate(const cv::Mat& image_bgr,
                                                     const camera::PinholeCamera& camera) {
  std::optional<ApeEstimate> estimate = EstimateFull(image_bgr, camera, nullptr);
  if (!estimate.has_value()) return {};
  return {estimate->pose};
}

cv::Mat DrawApeEstimate(const cv::Mat& image_bgr, const camera::PinholeCamera& camera,
                        const ObjectConfig& object, const ApeEstimate& estimate) {
  cv::Mat overlay = image_bgr.clone();
  PoseOverlayItem item;
  item.X_CO = estimate.pose.X_CO;
  item.box_O = object.Box();
  item.detection_box = estimate.pose.box;
  item.grasps = GraspPosesInFrame(object, estimate.pose.X_CO);
  char score[32];
  std::snprintf(score, sizeof(score), " %.2f", estimate.pose.score);
  item.label = object.name + score;
  DrawPoseOverlay(overlay, camera, item);
  return overlay;
}

std::vector<io::PosePrediction> PredictBopSplit(
    ApeEstimator& estimator, const fs::path& split_dir, const BopPredictOptions& options,
    const std::function<void(const BopImageResult&)>& on_image,
    const core::ProgressOptions& progress) {
  const std::vector<int> scene_ids = io::ListBopSceneIds(split_dir);
  GRASPOSE_CHECK_ARG(!scene_ids.empty(), core::Quote(split_dir.string())
                                             << " has no BOP scenes (folders NNNNNN with "
                                                "scene_camera.json)");
  std::vector<io::BopScene> scenes;
  int64_t total = 0;
  for (const int scene_id : scene_ids) {
    scenes.push_back(io::ReadBopScene(split_dir / io::BopIdString(scene_id)));
    total += static_cast<int64_t>(scenes.back().size());
  }
  if (options.max_images > 0) total = std::min(total, options.max_images);
  const int obj_id = estimator.object().obj_id;
  std::vector<io::PosePrediction> predictions;
  core::ProgressBar bar("estimating poses", total, progress);
  int64_t done = 0;
  for (const io::BopScene& scene : scenes) {
    for (const auto& [image_id, entry] : scene.images()) {
      if (done >= total || core::InterruptRequested()) break;
      const std::optional<fs::path> rgb = scene.FindColorImage(image_id);
      if (!rgb.has_value()) {
        GRASPOSE_LOG(kWarning) << "scene " << scene.scene_id() << " image " << image_id
                               << " has no colour image; skipped";
        continue;
      }
      std::optional<FixedBoxDetector> truth;
      if (options.ground_truth_boxes) {
        for (size_t i = 0; i < entry.gt.size() && entry.gt_info.has_value(); ++i) {
          const io::BopBoxPx& box = (*entry.gt_info)[i].bbox_visib;
          if (entry.gt[i].obj_id == obj_id && box.width > 0 && box.height > 0) {
            truth.emplace(geometry::Box2{static_cast<double>(box.x), static_cast<double>(box.y),
                                         static_cast<double>(box.x + box.width),
                                         static_cast<double>(box.y + box.height)});
            break;
          }
        }
        if (!truth.has_value()) continue;
      }
      const cv::Mat image = io::ReadColorImage(*rgb);
      const camera::PinholeCamera camera(entry.camera.ToIntrinsics(image.cols, image.rows));
      const std::optional<ApeEstimate> estimate = estimator.EstimateFull(
          image, camera, truth.has_value() ? &*truth : nullptr,
          /*refine_box=*/!truth.has_value() || options.refine_ground_truth_boxes);
      if (estimate.has_value() && estimate->pose.score >= options.min_score) {
        io::PosePrediction prediction;
        prediction.scene_id = scene.scene_id();
        prediction.im_id = image_id;
        prediction.obj_id = estimate->pose.obj_id;
        prediction.score = estimate->pose.score;
        prediction.X_CO = estimate->pose.X_CO;
        prediction.time_s = estimate->total_time_s;
        predictions.push_back(prediction);
      }
      if (on_image) {
        BopImageResult result;
        result.scene_id = scene.scene_id();
        result.image_id = image_id;
        result.rgb_path = *rgb;
        result.image = &image;
        result.camera = &camera;
        result.estimate = &estimate;
        on_image(result);
      }
      ++done;
      bar.Advance();
    }
  }
  bar.Finish();
  return predictions;
}

}  // namespace graspose::rigid
