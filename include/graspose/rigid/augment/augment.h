// Background augmentation by Poisson image editing (thesis 3.3.1; Pérez, Gangnet and Blake,
// "Poisson Image Editing", SIGGRAPH 2003).
//
// A capture session films the object on the same table every time, so a network trained on it
// would learn the table. Each labelled frame is therefore turned into `variants_per_frame` new
// frames: the object region (its mask from the automatic labels, dilated by a margin so that
// the blending boundary lies on the capture background) is blended onto a random background
// with cv::seamlessClone, then colour, brightness, blur and noise are jittered. Blending also
// shifts the object's colours slightly towards the new surroundings, which the thesis notes
// helps robustness to lighting.
//
// The object never moves: every object pixel stays at its row and column, so the labels (the
// pose X_CO, camera, boxes, masks) are copied unchanged and stay exactly consistent with the
// pixels. Only photometric changes are made.
//
// Conventions: images CV_8UC3 BGR, masks CV_8UC1 (non-zero = inside), sizes in pixels, grey
// levels on the 0-255 scale.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "graspose/core/progress.h"
#include "graspose/core/random.h"

namespace graspose::rigid {

// ---------------------------------------------------------------------------------------------
// Blending

/// How the object's gradients are combined with the background's inside the blend region.
enum class BlendMode {
  /// Pérez's "seamless cloning": the object's gradients replace the background's
  /// (cv::NORMAL_CLONE). The object keeps its texture; its colours shift smoothly so that the
  /// region's boundary matches the new background.
  kNormal,
  /// Pérez's "mixing gradients": at each pixel the stronger of the object's and the
  /// background's gradients is kept (cv::MIXED_CLONE). The new background's texture shows
  /// through the margin around the object and through flat parts of the object itself.
  /// OpenCV 4.6 ranks the two per channel by |gx - gy| rather than by magnitude, so where an
  /// object's gx equals its gy the background's gradient wins: a few percent of the object's
  /// pixels are dented by up to its local contrast (see tests/rigid/augment_test.cpp).
  kMixed,
};

/// "normal" or "mixed".
const char* BlendModeName(BlendMode mode);

/// Pixels that OpenCV's Poisson solver (cv::seamlessClone) drops from the guidance region at
/// its edge: it erodes the mask with a 3 x 3 square three times. BlendObject dilates the mask
/// by the same amount first, so that the object's gradients are used on the whole mask.
inline constexpr int kSeamlessCloneErosionPx = 3;

/// How far (px) BlendObject's work reaches beyond the mask: kSeamlessCloneErosionPx, plus one
/// pixel because OpenCV takes forward differences (the gradient between a pixel and its right
/// or lower neighbour belongs to the pixel), so the pixels left of and above the mask must be
/// in the guidance region too for every pixel pair that touches the mask to keep the image's
/// gradient, as in Pérez's discretisation.
inline constexpr int kBlendMarginPx = kSeamlessCloneErosionPx + 1;

/// The rectangle (clipped to the image) inside which BlendObject solves the Poisson equation;
/// BlendObject returns the background unchanged outside it. It is the bounding box of the
/// non-zero pixels of `mask` (with, on each side where that box comes within kBlendMarginPx of
/// the image border, the box's mirror image across the border), grown by kBlendMarginPx on
/// each side and then to a size at which the solver's sine transforms are fast (2 w - 2 and
/// 2 h - 2 have no prime factor above 5; this adds at most ~30 px). An empty rectangle when `mask`
/// has no non-zero pixel. Throws std::invalid_argument if `mask` is not a CV_8UC1 image with at
/// least one pixel.
cv::Rect BlendRegion(const cv::Mat& mask);

/// Blends the region `mask` of `image_bgr` onto `background` by Poisson image editing and
/// returns the result (CV_8UC3, the size of the inputs). Every object pixel stays where it is:
/// the source patch is placed at zero offset for any mask size, odd or even.
///
/// The result:
///  - inside `mask`, the image's gradients (kNormal) or the stronger of the image's and the
///    background's (kMixed), so the object's texture is kept while its colours shift smoothly
///    towards the background: where the image around the mask differs from `background` by a
///    constant c, the object's pixels change by exactly c (up to 8-bit rounding, saturated);
///  - between `mask` and BlendRegion(mask), the background's gradients: the background itself
///    when that difference is constant, else the background plus a smooth correction that
///    vanishes at the region's edge (what makes the seam invisible);
///  - outside BlendRegion(mask), the background's pixels exactly.
/// Masks that touch the image border (or come within kBlendMarginPx of it) work: the
/// images are padded by reflection, blended and cropped back, which makes the border a free
/// boundary, so an object cut by the border keeps its texture and colour shift up to it.
/// An empty mask (no non-zero pixel) returns a copy of `background`: nothing to blend.
/// Holes and gaps of the mask narrower than 2 * kSeamlessCloneErosionPx + 1 px are treated as
/// inside (OpenCV's erosion is compensated by a dilation, so the region is the mask's closing).
///
/// `image_bgr` and `background` must be CV_8UC3 and `mask` CV_8UC1, all of the same non-zero
/// size; otherwise throws std::invalid_argument naming the argument, its type and size.
cv::Mat BlendObject(const cv::Mat& image_bgr, const cv::Mat& mask, const cv::Mat& background,
                    BlendMode mode);

// ---------------------------------------------------------------------------------------------
// Photometric jitter

/// One draw of the photometric changes applied after blending (see SamplePhotometricJitter).
/// The identity is the default.
struct PhotometricJitter {
  /// Added to every channel after the colour changes (grey levels, 0-255 scale).
  double brightness_offset = 0.0;
  /// Contrast gain about the image's mean intensity (1 = unchanged), > 0.
  double contrast_gain = 1.0;
  /// Hue rotation (rad) about the grey axis of RGB space; 2 pi / 3 maps red to green, green to
  /// blue and blue to red. Greys are unchanged.
  double hue_shift_rad = 0.0;
  /// Saturation gain (1 = unchanged, 0 = grey): each pixel's distance from its own grey (the
  /// mean of its channels) is scaled by it. >= 0.
  double saturation_gain = 1.0;
  /// Standard deviation of the Gaussian blur (px); 0 = no blur. >= 0.
  double blur_sigma_px = 0.0;
  /// Standard deviation of the added zero-mean Gaussian pixel noise (grey levels); 0 = none.
  double noise_stddev = 0.0;
  /// Seed of the noise pattern (cv::RNG: the same for the same OpenCV version).
  uint64_t noise_seed = 0;

  /// Throws std::invalid_argument naming the field if a value is not finite or out of range.
  void ValidateOrThrow() const;
};

/// Applies `jitter` to a CV_8UC3 BGR image: colour (hue, saturation, contrast, brightness as
/// one affine map of each pixel's BGR vector, saturated to [0, 255]), then blur, then noise.
/// The identity jitter returns an equal image. Throws std::invalid_argument for an image that
/// is not a non-empty CV_8UC3 or an invalid jitter.
cv::Mat ApplyPhotometricJitter(const cv::Mat& image_bgr, const PhotometricJitter& jitter);

// ---------------------------------------------------------------------------------------------
// Configuration

/// Which blend mode each augmented image uses.
enum class BlendModeChoice {
  /// Always BlendMode::kNormal.
  kNormal,
  /// Always BlendMode::kMixed.
  kMixed,
  /// Each image draws normal or mixed with probability 1/2.
  kRandom,
};

/// Which region of the input image is blended (before mask_dilation_px).
enum class MaskSource {
  /// Per ground-truth instance: mask_visib/ if the file exists, else mask/ (default).
  kAuto,
  /// Only mask_visib/ (visible part of the silhouette).
  kMaskVisib,
  /// Only mask/ (whole silhouette).
  kMask,
  /// The visible 2D box (scene_gt_info.json bbox_visib), as the thesis did.
  kBox,
};

/// "normal", "mixed" or "random".
const char* BlendModeChoiceName(BlendModeChoice choice);
/// "auto", "mask_visib", "mask" or "bbox".
const char* MaskSourceName(MaskSource source);

/// Settings of AugmentDataset. Every field has a working default; a JSON config uses the same
/// field names (AugmentConfigFromJson), and the resolved config is written next to the output.
struct AugmentConfig {
  /// Augmented images written per input image, in [1, 1000]. Output image ids are
  /// input_id * variants_per_frame + k, k in [0, variants_per_frame).
  int variants_per_frame = 4;
  /// Folder of background images (see BackgroundSource::FromFolder); empty: the built-in
  /// procedural backgrounds.
  std::string backgrounds_dir;
  /// Blend mode of each image.
  BlendModeChoice blend_mode = BlendModeChoice::kRandom;
  /// Region that is blended.
  MaskSource mask_source = MaskSource::kAuto;
  /// Margin (px) added around the object region (a disc dilation) so that the Poisson boundary
  /// lies on the capture background, not on the object, in [0, 200].
  int mask_dilation_px = 8;
  /// Largest brightness change as a fraction of the 0-255 range: the offset is uniform in
  /// [-b, b] * 255. In [0, 1].
  double brightness_jitter = 0.1;
  /// Largest relative contrast change: the gain is uniform in [1 - c, 1 + c]. In [0, 1).
  double contrast_jitter = 0.2;
  /// Largest hue rotation (deg): uniform in [-h, h]. In [0, 180].
  double hue_jitter_deg = 5.0;
  /// Largest relative saturation change: the gain is uniform in [1 - s, 1 + s]. In [0, 1].
  double saturation_jitter = 0.2;
  /// Probability that an image is blurred, in [0, 1].
  double blur_probability = 0.3;
  /// Largest Gaussian blur sigma (px): a blurred image's sigma is uniform in (0, this]. In
  /// [0, 20]; 0 disables blur.
  double blur_max_sigma_px = 1.5;
  /// Largest standard deviation of the added Gaussian pixel noise (grey levels of 255): each
  /// image's is uniform in [0, this]. In [0, 64].
  double noise_max_stddev = 3.0;
  /// Augment only the last tail_fraction of each scene's images (in id order; at least one of a
  /// scene of two or more), in (0, 1]; 1 augments every image. With a training's
  /// data.val_fraction these are the views the training held out (HeldOutTailCount, as
  /// SplitTrainVal counts them): the thesis's test, "same session, unseen backgrounds".
  double tail_fraction = 1.0;
  /// Seed of every random choice; the image for (scene, image, variant) depends only on it and
  /// on those ids. In [0, 2^63).
  int64_t seed = 1;
  /// Output image format: "png" (lossless, default) or "jpg".
  std::string image_format = "png";
  /// JPEG quality in [1, 100] when image_format is "jpg".
  int jpg_quality = 95;
  /// Scene files are checkpointed (BopSceneWriter::Flush) every this many written images, in
  /// [1, 1000000]; an interrupted run resumes after the last checkpoint.
  int flush_every = 100;
  /// Worker threads; 0 = one per hardware core. In [0, 256]. Does not change the output.
  int threads = 0;

  /// Throws std::invalid_argument naming the field and value if anything is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a AugmentConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, AugmentConfig& config);
/// Every field of `config` (enums as their names).
nlohmann::json ToJson(const AugmentConfig& config);
/// Reads an AugmentConfig: absent fields keep their defaults. Throws std::invalid_argument
/// naming `source` and the field for a wrong type, an unknown enum name (listing the accepted
/// ones), an unknown field, or a value that fails ValidateOrThrow.
AugmentConfig AugmentConfigFromJson(const nlohmann::json& json, const std::string& source);

/// How many of a scene's `count` images, the last ones, a fraction `fraction` (in [0, 1]) holds
/// out: floor(fraction x count), but at least one when fraction > 0 and count >= 2. Training's
/// validation split (SplitTrainVal) and AugmentConfig::tail_fraction count alike.
int64_t HeldOutTailCount(int64_t count, double fraction);

/// Draws one image's jitter from `config`'s ranges (blur with blur_probability, noise seed
/// from `rng`).
PhotometricJitter SamplePhotometricJitter(const AugmentConfig& config, core::Rng& rng);

// ---------------------------------------------------------------------------------------------
// Datasets

/// Why an input image produced no augmented images.
enum class AugmentFailureReason {
  /// No rgb/ (or gray/) file for the image.
  kMissingImage,
  /// The colour image exists but does not decode (corrupt or unsupported).
  kUnreadableImage,
  /// The image has no ground truth to keep (scene without scene_gt.json, or an empty list).
  kNoGroundTruth,
  /// A ground-truth instance has no mask file of the configured source.
  kMissingMask,
  /// A mask file exists but does not decode.
  kUnreadableMask,
  /// A mask's size differs from the image's.
  kMaskSizeMismatch,
  /// mask_source is bbox and the scene has no scene_gt_info.json.
  kMissingBox,
  /// The object region is empty (object out of view, empty masks or boxes).
  kEmptyMask,
};

/// The snake_case name of a reason ("missing_mask").
const char* AugmentFailureReasonName(AugmentFailureReason reason);

/// One input image that produced no output.
struct AugmentFailure {
  /// Scene id of the input image.
  int scene_id = 0;
  /// Image id of the input image.
  int image_id = 0;
  /// Why.
  AugmentFailureReason reason = AugmentFailureReason::kMissingImage;
  /// A message naming the file and what was wrong with it.
  std::string message;
};

/// What AugmentDataset did. Counts are of this run only.
struct AugmentSummary {
  /// Scenes of the input split.
  int scenes = 0;
  /// Images in the input split.
  int64_t input_images = 0;
  /// Input images read in this run (failed ones included; inputs whose outputs all existed
  /// are not read).
  int64_t images_read = 0;
  /// Augmented images written in this run.
  int64_t images_written = 0;
  /// Augmented images skipped because an earlier run had already written them.
  int64_t images_skipped = 0;
  /// Input images that produced no output, in processing order (each also logged as a
  /// warning). A rerun tries them again.
  std::vector<AugmentFailure> failures;
  /// True when the run stopped early on core::InterruptRequested(); rerun to continue.
  bool interrupted = false;
  /// Wall-clock time of the run (s).
  double elapsed_s = 0.0;

  /// Number of failures with `reason`.
  int64_t FailureCount(AugmentFailureReason reason) const;
  /// One line for logs: counts, failures by reason, images/s, "interrupted" when it was.
  std::string Describe() const;
};

/// The summary as JSON (counts, failures by reason, each failure, interrupted, elapsed_s).
nlohmann::json ToJson(const AugmentSummary& summary);

/// Augments a BOP split (`<root>/<split>`, as capture and sim-capture write: scenes NNNNNN
/// with rgb/, mask/ and/or mask_visib/, scene_camera.json, scene_gt.json and optionally
/// scene_gt_info.json) into `output_split_dir`:
///  - for every scene and input image, config.variants_per_frame blended, jittered images go
///    into the same scene id of the output, with image ids input_id * V + k;
///  - each output image's camera, ground truth (obj_id, X_CO) and gt_info entries are the
///    input image's, unchanged, and its mask/ and mask_visib/ files are byte copies of the
///    input's (the object did not move). Depth images are not written (the new background has
///    no depth);
///  - the resolved config is written to `output_split_dir`/augment_config.json.
/// Resumable: a rerun continues where an interrupted or failed run stopped
/// (BopSceneWriter::OpenForAppend); output images whose entries were checkpointed are skipped,
/// and each image's random draws come from Rng(seed).Fork(scene).Fork(image).Fork(variant), so
/// the files do not depend on where a run resumed nor on `threads`. A rerun must use the same
/// config except for threads and flush_every.
/// Input images without what blending needs (see AugmentFailureReason) are counted in the
/// summary, logged, and produce no output; they never stop the run.
/// On core::InterruptRequested() the run stops after the input images in progress (one when
/// threads <= variants_per_frame), checkpoints, and returns with `interrupted` set.
///
/// Throws std::invalid_argument for an invalid config, an input that is not a folder or has no
/// scenes, an output that is the input, an output made with a different config (naming the
/// field), an image id for which input_id * V + V - 1 exceeds io::kBopMaxId, or bad scene
/// files (as io::ReadBopScene); std::runtime_error for a backgrounds folder without images, a
/// background or output file that cannot be read or written. Images checkpointed before such
/// an error are kept (the writer is flushed first).
AugmentSummary AugmentDataset(const std::filesystem::path& input_split_dir,
                              const std::filesystem::path& output_split_dir,
                              const AugmentConfig& config,
                              const core::ProgressOptions& progress = {});

/// Name of the resolved config file AugmentDataset writes into the output split folder.
inline constexpr const char* kAugmentConfigFile = "augment_config.json";

}  // namespace graspose::rigid
