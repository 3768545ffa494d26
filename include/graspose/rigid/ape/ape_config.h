// Configuration of the APE pose network (thesis 4.1) and of its training: sizes of the four
// sub-networks, the crop geometry, the loss weights, and the training schedule and data
// augmentation. Free of torch, so configs are read, validated and written anywhere.
//
// The pipeline (docs/user_guide.md, "Pose network"):
//  1. detector: the whole image, resized to detector_width_px x detector_height_px, through a
//     stacked hourglass with 3 output maps: a heatmap peaked at the centre of the object's 2D
//     box and the box's width and height (as fractions of the detector input);
//  2. a square crop around the box (side crop_context x the longer box side, resized to
//     crop_size_px), which the three pose networks see;
//  3. position: a stacked hourglass on the crop whose heatmap peaks at the image position
//     (Cx, Cy) of the anchor: the object origin, or the centre of its 3D box (PoseAnchor),
//     from which the origin is placed with the estimated rotation;
//  4. depth: that heatmap concatenated with the crop (4 channels) through a ResNet to one
//     value: the crop's side length in metres at the anchor's depth, d = Tz * side_px / f
//     (f = sqrt(fx fy)), divided by the object's box diameter. Tz = d * f / side_px then uses
//     the intrinsics at hand, as eq. 4.1 does for Tx, Ty, so a model trained with one camera
//     works with another (the thesis regresses Tz from the whole image, which ties it to the
//     training camera's focal length);
//  5. rotation: the crop masked outside the box, or a crop of its own at the object's scale
//     from the estimated depth (RotationCrop), through a ResNet to 9 numbers, the SVD
//     orthogonalisation layer and the geodesic loss; in the camera frame or relative to the
//     viewing ray through the crop centre (RotationFrame).
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/learn/data_loader.h"
#include "graspose/learn/network_config.h"
#include "graspose/learn/trainer.h"
#include "graspose/rigid/augment/augment.h"

namespace graspose::rigid {

/// The frame the rotation network's output is expressed in.
enum class RotationFrame {
  /// R_CO itself.
  kCamera,
  /// R_VO = R_CV^T R_CO, with V the viewing-ray frame of the crop centre: its z axis is the
  /// ray through the crop centre and R_CV is the smallest rotation taking the camera's z axis
  /// onto it. An object seen at the image border then looks as it would at the centre, so
  /// the crop's appearance determines the target ("allocentric" rotation).
  kViewingRay,
};

/// "camera" or "viewing_ray".
const char* RotationFrameName(RotationFrame frame);
/// Parses a RotationFrameName(). Throws std::invalid_argument naming the text and the words.
RotationFrame ParseRotationFrame(const std::string& text);

/// How the rotation network's crop is cut from the image.
enum class RotationCrop {
  /// The pose networks' crop: crop_context x the box's longer side around the box, masked
  /// outside the box (mask_outside_box). The box's shape and place in the crop depend on the
  /// view, and the detector's errors in them change what the network sees.
  kBox,
  /// Around the box's centre with side rotation_crop_context x D f / Tz: the object's
  /// diameter D as seen at the estimated depth Tz (f = sqrt(fx fy)), masked outside the
  /// crop's inscribed disc (mask_outside_box). The object keeps its scale whatever the view,
  /// the box's size errors do not reach the crop, and the mask does not trace the view.
  kDepth,
};

/// "box" or "depth".
const char* RotationCropName(RotationCrop crop);
/// Parses a RotationCropName(). Throws std::invalid_argument naming the text and the words.
RotationCrop ParseRotationCrop(const std::string& text);

/// The point of the object that the position and depth networks locate (its image position
/// and depth); the estimator then places the object's origin from it and the rotation.
enum class PoseAnchor {
  /// The object frame's origin O itself (model folders without the field). For the built-in
  /// objects and most object files it lies at the middle of the object's base, on the table
  /// and hidden under the object: the networks must read where it is from what surrounds it.
  kOrigin,
  /// The centre of the object's 3D box, inside what the camera sees. The origin is then
  /// t_O = t_anchor - R_CO c_O (c_O the box centre in O): a rotation error of theta moves it
  /// by at most 2 |c_O| sin(theta / 2), 0.9 cm for the drill at 5 deg.
  kBoxCentre,
};

/// "origin" or "box_centre".
const char* PoseAnchorName(PoseAnchor anchor);
/// Parses a PoseAnchorName(). Throws std::invalid_argument naming the text and the words.
PoseAnchor ParsePoseAnchor(const std::string& text);

/// The four sub-networks and the crop geometry. The preset names the sizes it started from.
struct ApeNetworkConfig {
  /// Detector input size (px): the image is resized to it (aspect ratio not kept), each in
  /// [32, 2048].
  int detector_width_px = 128;
  int detector_height_px = 96;
  /// The detector: a stacked hourglass with input_channels 3 and num_heatmaps 3.
  learn::HourglassConfig detector;
  /// Side of the square crop the pose networks see (px), in [32, 1024].
  int crop_size_px = 64;
  /// Crop side = crop_context x the longer side of the 2D box, in [1, 4].
  double crop_context = 1.3;
  /// Zero the crop outside the box for the rotation network (thesis: "the RGB image masked
  /// around the bounding box").
  bool mask_outside_box = true;
  /// The position network: input_channels 3, num_heatmaps 1.
  learn::HourglassConfig position;
  /// The depth network: input_channels 4 (crop + heatmap), num_outputs 1 (the normalised
  /// depth) or 5 (the presets): also the object's 2D box in the crop (centre offset from the
  /// crop's centre, width and height, in crop sides), which refines the detector's box.
  learn::ResNetConfig depth;
  /// Times the estimator re-crops around the box the depth network refined before the final
  /// pass, in [0, 3] (used when depth.num_outputs is 5).
  int box_refinements = 1;
  /// The rotation network: input_channels 3, num_outputs 9.
  learn::ResNetConfig rotation;
  /// How the rotation network's crop is cut (model folders without the field: kBox).
  RotationCrop rotation_crop = RotationCrop::kBox;
  /// Side of a kDepth rotation crop in object diameters at the object's depth, in [0.5, 4].
  double rotation_crop_context = 1.0;
  /// Frame of the rotation target.
  RotationFrame rotation_frame = RotationFrame::kViewingRay;
  /// The point the position heatmap peaks at and whose depth the depth network reads.
  PoseAnchor anchor = PoseAnchor::kOrigin;
  /// Weight of the depth read off the refined 2D box with the estimated rotation and the
  /// object's box (DepthFromBox, crop_geometry.h) against the depth network's, in [0, 1]:
  /// Tz = Tz_net^(1 - w) Tz_box^w (0: the depth network alone; model folders without the
  /// field). Used by the estimator only: training does not change.
  double box_depth_weight = 0.0;
  /// Standard deviation of the Gaussian heatmap targets, in heatmap pixels (1/4 of the input
  /// pixels), in (0, 16].
  double heatmap_sigma = 1.0;

  /// Throws std::invalid_argument naming the field and its value when one is out of range or
  /// a sub-network's channels or outputs do not fit its role, or when the crop or detector
  /// input is too small for the hourglass depth.
  void ValidateOrThrow() const;
};

/// The preset network sizes: "cpu" (default; chosen by measurement for 2 CPU cores: crops of
/// 64 px, ResNet-18 of base width 16, a two-stack hourglass of 32 channels, a 128 x 96 detector
/// hourglass of depth 3 and 16 channels), "long" (the same networks, for a 2-hour training)
/// and "thesis" (ResNet-152 of base width 64, two stacks of depth 4 with 256 channels, 256 px
/// crops, a 512 x 384 detector). Throws std::invalid_argument naming the preset and the
/// choices.
ApeNetworkConfig ApeNetworkPreset(const std::string& preset);
/// The names ApeNetworkPreset() accepts.
const std::vector<std::string>& ApeNetworkPresetNames();

/// Names every field of a ApeNetworkConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ApeNetworkConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const ApeNetworkConfig& config);
/// Reads a config: absent fields keep the values of `base` (a preset). Throws
/// std::invalid_argument naming `source` and the field.
ApeNetworkConfig ApeNetworkConfigFromJson(const nlohmann::json& json, const std::string& source,
                                          const ApeNetworkConfig& base);

/// Weights of the total loss alpha L2D + beta Ldepth + gamma Lrot + delta Ldetector + epsilon
/// Lbox (thesis
/// 4.1; the detector's term is ours, since our detector trains in the same loop). Each finite
/// and >= 0, not all zero.
struct ApeLossWeights {
  /// Position heatmaps (peak-weighted MSE, summed over the stacks; see ape_network.h).
  double alpha = 1.0;
  /// Normalised depth (MSE).
  double beta = 1.0;
  /// Rotation (mean geodesic angle, rad).
  double gamma = 1.0;
  /// Detector (peak-weighted heatmap MSE + L1 of the box size fractions).
  double delta = 1.0;
  /// The depth network's box refinement (10 x L1 of the box in crop sides), when it has one.
  double epsilon = 1.0;

  /// Throws std::invalid_argument naming the field if a weight is negative or not finite, or
  /// all are zero.
  void ValidateOrThrow() const;
};

/// Names every field of a ApeLossWeights for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ApeLossWeights& config);
/// Every field of `weights`.
nlohmann::json ToJson(const ApeLossWeights& weights);
/// Reads loss weights (absent fields keep their defaults). Throws std::invalid_argument.
ApeLossWeights ApeLossWeightsFromJson(const nlohmann::json& json, const std::string& source);

/// The blending and jitter settings APE training starts from: `augment`'s, with wider colour
/// jitter (brightness 0.25, contrast 0.4, hue 10 deg, saturation 0.4), because a capture
/// session has one lighting and the pose networks meet others.
AugmentConfig DefaultApeBlend();

/// How the training images are made from a labelled dataset.
struct ApeDataConfig {
  /// Background images for online blending ("" = the built-in procedural backgrounds). When a
  /// folder is given, its images are split: every 5th (in natural order) is kept for
  /// validation, the rest are used in training.
  std::string backgrounds_dir;
  /// Probability that a training sample keeps its captured background instead of a blended
  /// one, in [0, 1]. Some real backgrounds keep the network used to the capture table.
  double keep_background_probability = 0.2;
  /// With backgrounds_dir: the probability that a blended sample draws one of the built-in
  /// procedural backgrounds instead of a folder image, in [0, 1] (0: the folder alone). A
  /// folder of one workspace (sim-capture --no-object, or a video of the user's table) then
  /// adds clutter the object must be told apart from, and the procedural kinds keep variety.
  double procedural_background_probability = 0.0;
  /// Blend mode, mask source, mask dilation and photometric jitter ranges, as `augment` uses
  /// them (only those fields are read). A config file's "blend" fields go over these defaults.
  AugmentConfig blend = DefaultApeBlend();
  /// Probability that a blended sample pastes a rectangle around the object's box instead of
  /// its mask (dilated by blend.mask_dilation_px), in [0, 1]. A capture's mask is the hull of
  /// the projected 3D box: pasted as is, the cut-out's outline (board and table around the
  /// object) traces the box the detector must find and the view the rotation network must
  /// read, a cue that images of a real scene do not have.
  double blend_box_probability = 0.5;
  /// Largest margin of that rectangle beyond the box, on each side drawn on its own, as a
  /// fraction of the box's longer side, in [0, 2].
  double blend_box_margin = 0.3;
  /// Largest shift of the position and depth networks' training crop's centre, as a fraction
  /// of the crop side, in [0, 0.5]: it stands for the detector's error, which the depth
  /// network's box outputs learn to undo.
  double crop_shift = 0.08;
  /// Largest change of that crop's side (a factor within exp(+-crop_scale)), in [0, 0.5].
  double crop_scale = 0.12;
  /// The same for the rotation network's crop. When they differ from crop_shift and
  /// crop_scale the rotation network gets a crop of its own (a second blend: a training step
  /// ~40% slower on 2 cores), e.g. crop_shift 0.15 and crop_scale 0.3 for a refinement that
  /// undoes larger detector errors with the rotation crop kept at 0.08 and 0.12 (wide jitter
  /// costs the rotation network accuracy; docs/BENCHMARKS.md).
  double rotation_crop_shift = 0.08;
  double rotation_crop_scale = 0.12;
  /// Largest in-plane rotation of a training crop about its centre (deg), in [0, 180]: the
  /// view of a camera rolled about the viewing ray, whose rotation target is Rz(-angle) times
  /// the crop's (exact for RotationFrame::kViewingRay up to the crop's small perspective
  /// difference from a camera looking along the ray; not applied with kCamera).
  double crop_rotation_deg = 20.0;
  /// Detector inputs are zoomed by a random factor in [1 / z, z] about a random point and
  /// shifted, z in [1, 3].
  double detector_zoom = 1.3;
  /// Fraction of the labelled images held out for validation, in [0, 0.9]: a contiguous block
  /// at the end of each scene (views the training does not see), blended with backgrounds
  /// training does not use.
  double val_fraction = 0.1;
  /// Decode every image once and keep it in memory (faster; ~1.2 MB per 640 x 480 image).
  bool cache_images = true;

  /// Throws std::invalid_argument naming the field if a value is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a ApeDataConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ApeDataConfig& config);
/// Every field of `config` (blend as AugmentConfig JSON).
nlohmann::json ToJson(const ApeDataConfig& config);
/// Reads a data config. Throws std::invalid_argument naming `source` and the field.
ApeDataConfig ApeDataConfigFromJson(const nlohmann::json& json, const std::string& source);

/// Everything `graspose train` needs besides the data and the object.
struct ApeTrainConfig {
  /// The preset the network starts from ("cpu", "long" or "thesis").
  std::string preset = "cpu";
  /// The networks (the preset's unless overridden).
  ApeNetworkConfig network = ApeNetworkPreset("cpu");
  /// Loss weights.
  ApeLossWeights loss;
  /// Training data.
  ApeDataConfig data;
  /// Optimizer steps, in [1, 10^8].
  int64_t steps = 2400;
  /// Samples per step, in [1, 4096]; in data-parallel training (train --world-size N),
  /// samples per step and rank: a step then learns from N x batch_size samples.
  int batch_size = 32;
  /// Parts each step's batch is cut into, each with its own forward and backward pass (the
  /// gradients add up), in [1, 64]; batch_size must be a multiple. Batch norm then normalises
  /// each part alone: one process at batch N B cut into N parts learns exactly what N ranks at
  /// batch B learn (learn/distributed.h).
  int micro_batches = 1;
  /// Data loading threads, in [0, 64] (0: in the training thread).
  int loader_workers = 2;
  /// Adam's learning-rate schedule; total_steps follows `steps` unless set explicitly.
  learn::LearningRateScheduleConfig schedule;
  /// Adam's L2 weight decay, in [0, 1].
  double weight_decay = 0.0;
  /// Validate (and keep the best model) every this many steps, in [1, steps]; also at the end.
  int64_t eval_every = 200;
  /// Write the resumable checkpoint every this many steps, in [1, 10^8].
  int64_t checkpoint_every = 200;
  /// Stop when the validation loss has not improved for `patience` evaluations.
  learn::EarlyStoppingConfig early_stopping;
  /// Seed of the weights and of every data draw, in [0, 2^63).
  int64_t seed = 1;
  /// "auto", "cpu", "cuda" or "cuda:N".
  std::string device = "auto";
  /// libtorch intra-op threads, in [0, 1024]; 0: the cores the loader's workers leave, at least
  /// one (DefaultTrainingThreads(), ape_train.h). Like loader_workers and device, it may differ
  /// when a run resumes.
  int threads = 0;

  /// Throws std::invalid_argument naming the field if a value is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a ApeTrainConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ApeTrainConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const ApeTrainConfig& config);
/// Reads a training config: "preset" is read first and the network starts from it; absent
/// fields keep their defaults; schedule.total_steps defaults to `steps`. Throws
/// std::invalid_argument naming `source` and the field.
ApeTrainConfig ApeTrainConfigFromJson(const nlohmann::json& json, const std::string& source);
/// The default config of a preset (its network; steps and batch size chosen for it): "cpu"
/// 2400 steps of 32 (the demo trains 1600), "long" 32000 steps of 32 (2 hours on 2 cores,
/// validation every 500, patience 20), "thesis" 40000 steps of 16.
ApeTrainConfig ApeTrainPreset(const std::string& preset);

}  // namespace graspose::rigid
