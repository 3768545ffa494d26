#include "graspose/rigid/augment/augment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/photo.hpp>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/core/thread_pool.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/rigid/augment/backgrounds.h"

namespace graspose::rigid {
namespace {

constexpr core::EnumName<BlendMode> kBlendModeNames[] = {{BlendMode::kNormal, "normal"},
                                                         {BlendMode::kMixed, "mixed"}};
constexpr core::EnumName<BlendModeChoice> kBlendModeChoiceNames[] = {
    {BlendModeChoice::kNormal, "normal"},
    {BlendModeChoice::kMixed, "mixed"},
    {BlendModeChoice::kRandom, "random"}};
constexpr core::EnumName<MaskSource> kMaskSourceNames[] = {{MaskSource::kAuto, "auto"},
                                                           {MaskSource::kMaskVisib, "mask_visib"},
                                                           {MaskSource::kMask, "mask"},
                                                           {MaskSource::kBox, "bbox"}};
constexpr core::EnumName<AugmentFailureReason> kAugmentFailureReasonNames[] = {
    {AugmentFailureReason::kMissingImage, "missing_image"},
    {AugmentFailureReason::kUnreadableImage, "unreadable_image"},
    {AugmentFailureReason::kNoGroundTruth, "no_ground_truth"},
    {AugmentFailureReason::kMissingMask, "missing_mask"},
    {AugmentFailureReason::kUnreadableMask, "unreadable_mask"},
    {AugmentFailureReason::kMaskSizeMismatch, "mask_size_mismatch"},
    {AugmentFailureReason::kMissingBox, "missing_box"},
    {AugmentFailureReason::kEmptyMask, "empty_mask"}};

namespace fs = std::filesystem;
using json = nlohmann::json;

using core::kPi;

// The crops handed to cv::seamlessClone extend this far beyond the solve rectangle: OpenCV
// needs the rectangle inside the destination, and some versions clear the mask's outermost
// pixel row and column.
constexpr int kCropMarginPx = 2;

// Config ranges (see the field comments in augment.h).
constexpr int kMaxVariantsPerFrame = 1000;
constexpr int kMaxMaskDilationPx = 200;
constexpr double kMaxHueJitterDeg = 180.0;
constexpr double kMaxBlurSigmaPx = 20.0;
constexpr double kMaxNoiseStddev = 64.0;
constexpr int kMaxFlushEvery = 1000000;
constexpr int kMaxThreads = 256;

std::string TypeAndSize(const cv::Mat& image) {
  std::ostringstream text;
  text << cv::typeToString(image.type()) << " " << image.cols << " x " << image.rows;
  return text.str();
}

// The smallest n >= min_size (and >= 3) for which 2 n - 2 has no prime factor above 5:
// OpenCV's Poisson solver runs sine transforms of length 2 n - 2 over each side, which are
// several times faster at such lengths (150 px: 69 ms, 151 px: 10 ms on our machines).
int FastSolveSize(int min_size) {
  int size = std::max(min_size, 3);
  while (cv::getOptimalDFTSize(2 * size - 2) != 2 * size - 2) ++size;
  return size;
}

cv::Rect Grow(const cv::Rect& rect, int left, int top, int right, int bottom) {
  return cv::Rect(rect.x - left, rect.y - top, rect.width + left + right,
                  rect.height + top + bottom);
}

// The solve rectangle for a mask whose non-zero pixels have bounding box `mask_box`, in image
// coordinates (it may extend beyond the image).
cv::Rect UnclippedSolveRect(const cv::Rect& mask_box) {
  const int e = kBlendMarginPx;
  const cv::Rect grown = Grow(mask_box, e, e, e, e);
  const int extra_x = FastSolveSize(grown.width) - grown.width;
  const int extra_y = FastSolveSize(grown.height) - grown.height;
  return Grow(grown, extra_x / 2, extra_y / 2, extra_x - extra_x / 2, extra_y - extra_y / 2);
}

// The box a mask's blend is planned around: its non-zero pixels' bounding box `box`, and on
// every side where the box grown by kBlendMarginPx crosses the image border, also the
// box's mirror image across that border. With the images padded by reflection, the Poisson
// problem is then symmetric about the border, so its solution has no gradient across it: the
// border acts as a free (Neumann) boundary and an object cut by it keeps its colours up to it.
cv::Rect PlanningBox(const cv::Rect& box, cv::Size image_size) {
  const int e = kBlendMarginPx;
  int left = box.x;
  int top = box.y;
  int right = box.br().x;
  int bottom = box.br().y;
  // With BORDER_REFLECT, column c mirrors to -1 - c across the left border and to 2 W - 1 - c
  // across the right one (rows likewise).
  if (box.x - e < 0) left = -box.br().x;
  if (box.y - e < 0) top = -box.br().y;
  if (box.br().x + e > image_size.width) right = 2 * image_size.width - box.x;
  if (box.br().y + e > image_size.height) bottom = 2 * image_size.height - box.y;
  return cv::Rect(left, top, right - left, bottom - top);
}

// `image`'s pixels in `rect` (which may extend beyond the image), padded by reflection.
cv::Mat CropWithReflectedBorder(const cv::Mat& image, const cv::Rect& rect) {
  const cv::Rect inside = rect & cv::Rect(0, 0, image.cols, image.rows);
  GRASPOSE_CHECK_INTERNAL(!inside.empty(), "crop " << rect << " misses the image");
  cv::Mat out;
  cv::copyMakeBorder(image(inside), out, inside.y - rect.y, rect.br().y - inside.br().y,
                     inside.x - rect.x, rect.br().x - inside.br().x,
                     cv::BORDER_REFLECT | cv::BORDER_ISOLATED);
  return out;
}

void CheckBlendInputs(const cv::Mat& image_bgr, const cv::Mat& mask, const cv::Mat& background) {
  GRASPOSE_CHECK_ARG(
      !image_bgr.empty() && image_bgr.type() == CV_8UC3,
      "BlendObject: image_bgr must be a non-empty CV_8UC3 image, got " << TypeAndSize(image_bgr));
  GRASPOSE_CHECK_ARG(mask.type() == CV_8UC1 && mask.size() == image_bgr.size(),
                     "BlendObject: mask must be CV_8UC1 of the image's size ("
                         << image_bgr.cols << " x " << image_bgr.rows << "), got "
                         << TypeAndSize(mask));
  GRASPOSE_CHECK_ARG(background.type() == CV_8UC3 && background.size() == image_bgr.size(),
                     "BlendObject: background must be CV_8UC3 of the image's size ("
                         << image_bgr.cols << " x " << image_bgr.rows << "), got "
                         << TypeAndSize(background));
}

// Parses the JSON string field `key` (if present) as one of `values` named by `name`.
void CheckRange(bool ok, const char* field, double value, const char* range) {
  GRASPOSE_CHECK_ARG(ok, "AugmentConfig: " << field << " (" << value << ") must be " << range);
}

// ----- datasets -----

// One input image, ready to be augmented.
struct LoadedInput {
  int image_id = 0;
  cv::Mat image;
  // The blend region: the object region dilated by mask_dilation_px.
  cv::Mat region;
  // The input's mask files: (is mask_visib, gt index, bytes).
  struct MaskFile {
    bool visible = false;
    int gt_index = 0;
    std::string bytes;
  };
  std::vector<MaskFile> masks;
};

// One augmented image to make.
struct VariantJob {
  const LoadedInput* input = nullptr;
  int variant = 0;
  int output_id = 0;
  fs::path rgb_path;
  std::vector<fs::path> mask_paths;  // one per input.masks entry
};

class InputFailure : public std::runtime_error {
 public:
  InputFailure(AugmentFailureReason reason, const std::string& message)
      : std::runtime_error(message), reason_(reason) {}
  AugmentFailureReason reason() const { return reason_; }

 private:
  AugmentFailureReason reason_;
};

std::string ImageName(const io::BopScene& scene, int image_id) {
  return "scene " + std::to_string(scene.scene_id()) + ", image " + std::to_string(image_id);
}

// Reads what blending needs for one input image; throws InputFailure when something is missing.
LoadedInput LoadInput(const io::BopScene& scene, int image_id, const AugmentConfig& config) {
  const std::string name = ImageName(scene, image_id);
  LoadedInput input;
  input.image_id = image_id;
  const std::optional<fs::path> image_path = scene.FindColorImage(image_id);
  if (!image_path.has_value()) {
    throw InputFailure(AugmentFailureReason::kMissingImage,
                       name + ": no colour image (looked for " +
                           core::Quote(io::BopRgbPath(scene.scene_dir(), image_id).string()) +
                           " and .jpg)");
  }
  const io::BopImageEntry& entry = scene.image(image_id);
  if (entry.gt.empty()) {
    throw InputFailure(AugmentFailureReason::kNoGroundTruth,
                       name + ": no ground-truth object (" +
                           (scene.has_gt() ? "empty list in scene_gt.json" : "no scene_gt.json") +
                           "), nothing to blend");
  }
  try {
    input.image = io::ReadColorImage(*image_path);
  } catch (const std::runtime_error& error) {
    throw InputFailure(AugmentFailureReason::kUnreadableImage, name + ": " + error.what());
  }

  cv::Mat object = cv::Mat::zeros(input.image.size(), CV_8UC1);
  const int gt_count = static_cast<int>(entry.gt.size());
  if (config.mask_source == MaskSource::kBox) {
    if (!entry.gt_info.has_value()) {
      throw InputFailure(AugmentFailureReason::kMissingBox,
                         name + ": mask_source is \"bbox\" but " +
                             core::Quote((scene.scene_dir() / io::kBopSceneGtInfoFile).string()) +
                             " does not exist");
    }
    const cv::Rect image_rect(0, 0, object.cols, object.rows);
    for (const io::BopGtInfo& info : *entry.gt_info) {
      const io::BopBoxPx& box = info.bbox_visib;
      if (box.width <= 0 || box.height <= 0) continue;
      object(cv::Rect(box.x, box.y, box.width, box.height) & image_rect).setTo(255);
    }
  } else {
    for (int g = 0; g < gt_count; ++g) {
      std::optional<fs::path> path;
      if (config.mask_source != MaskSource::kMask) path = scene.FindMaskVisib(image_id, g);
      if (!path.has_value() && config.mask_source != MaskSource::kMaskVisib) {
        path = scene.FindMask(image_id, g);
      }
      if (!path.has_value()) {
        const fs::path visib = io::BopMaskVisibPath(scene.scene_dir(), image_id, g);
        const fs::path full = io::BopMaskPath(scene.scene_dir(), image_id, g);
        const std::string looked_for =
            config.mask_source == MaskSource::kMaskVisib ? core::Quote(visib.string())
            : config.mask_source == MaskSource::kMask
                ? core::Quote(full.string())
                : core::Quote(visib.string()) + " nor " + core::Quote(full.string());
        throw InputFailure(
            AugmentFailureReason::kMissingMask,
            name + ", object " + std::to_string(g) + ": no mask (no " + looked_for + ")");
      }
      cv::Mat mask;
      try {
        mask = io::ReadMask(*path);
      } catch (const std::runtime_error& error) {
        throw InputFailure(AugmentFailureReason::kUnreadableMask, name + ": " + error.what());
      }
      if (mask.size() != object.size()) {
        std::ostringstream message;
        message << name << ": mask " << core::Quote(path->string()) << " is " << mask.cols << " x "
                << mask.rows << " px but the image is " << object.cols << " x " << object.rows;
        throw InputFailure(AugmentFailureReason::kMaskSizeMismatch, message.str());
      }
      object |= mask;
    }
  }
  if (cv::countNonZero(object) == 0) {
    throw InputFailure(AugmentFailureReason::kEmptyMask,
                       name + ": the object region (mask_source " +
                           core::Quote(MaskSourceName(config.mask_source)) +
                           ") is empty: the object is not visible");
  }
  if (config.mask_dilation_px > 0) {
    const int r = config.mask_dilation_px;
    cv::dilate(object, input.region,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  } else {
    input.region = object;
  }

  // Every mask file of the input is copied to every output image, whatever mask_source is.
  for (int g = 0; g < gt_count; ++g) {
    for (bool visible : {false, true}) {
      const std::optional<fs::path> path =
          visible ? scene.FindMaskVisib(image_id, g) : scene.FindMask(image_id, g);
      if (path.has_value()) {
        input.masks.push_back({visible, g, io::ReadFileToString(*path)});
      }
    }
  }
  return input;
}

void RunVariant(const VariantJob& job, int scene_id, const AugmentConfig& config,
                const BackgroundSource& backgrounds, const core::Rng& root) {
  const LoadedInput& input = *job.input;
  core::Rng rng = root.Fork(static_cast<uint64_t>(scene_id))
                      .Fork(static_cast<uint64_t>(input.image_id))
                      .Fork(static_cast<uint64_t>(job.variant));
  const cv::Mat background = backgrounds.Next(input.image.size(), rng);
  BlendMode mode = BlendMode::kNormal;
  switch (config.blend_mode) {
    case BlendModeChoice::kNormal:
      mode = BlendMode::kNormal;
      break;
    case BlendModeChoice::kMixed:
      mode = BlendMode::kMixed;
      break;
    case BlendModeChoice::kRandom:
      mode = rng.Bernoulli(0.5) ? BlendMode::kMixed : BlendMode::kNormal;
      break;
  }
  const cv::Mat blended = BlendObject(input.image, input.region, background, mode);
  const cv::Mat augmented = ApplyPhotometricJitter(blended, SamplePhotometricJitter(config, rng));

  std::vector<int> parameters;
  if (config.image_format == "jpg") parameters = {cv::IMWRITE_JPEG_QUALITY, config.jpg_quality};
  std::vector<unsigned char> bytes;
  GRASPOSE_CHECK_RUNTIME(
      cv::imencode("." + config.image_format, augmented, bytes, parameters),
      "cannot encode " << core::Quote(job.rgb_path.string()) << " as " << config.image_format);
  io::WriteFileAtomically(job.rgb_path, bytes);
  for (size_t m = 0; m < input.masks.size(); ++m) {
    io::WriteFileAtomically(job.mask_paths[m], input.masks[m].bytes);
  }
}

// Writes augment_config.json, or checks that the one an earlier run left matches `config`.
void WriteOrCheckConfig(const fs::path& output_split_dir, const AugmentConfig& config) {
  io::RunFolderOptions options;
  options.config_file = kAugmentConfigFile;
  options.what = "an augmentation";
  options.volatile_fields = {"threads", "flush_every"};  // neither changes the output
  options.resolve = [](const json& stored, const std::string& source) {
    return ToJson(AugmentConfigFromJson(stored, source));
  };
  // Other files may sit beside the scenes (notes, a README), but no scenes of another run.
  options.may_adopt = [](const fs::path& dir) { return io::ListBopSceneIds(dir).empty(); };
  io::OpenRunFolder(output_split_dir, ToJson(config), options);
}

// The last HeldOutTailCount(ids, fraction) of `ids` (all of them for fraction 1).
std::vector<int> TailOf(const std::vector<int>& ids, double fraction) {
  if (fraction >= 1.0) return ids;
  const int64_t count = static_cast<int64_t>(ids.size());
  const int64_t held = HeldOutTailCount(count, fraction);
  return std::vector<int>(ids.end() - held, ids.end());
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* BlendModeName(BlendMode mode) {
  return core::EnumNameOf(kBlendModeNames, mode, "BlendMode");
}

const char* BlendModeChoiceName(BlendModeChoice choice) {
  return core::EnumNameOf(kBlendModeChoiceNames, choice, "BlendModeChoice");
}

const char* MaskSourceName(MaskSource source) {
  return core::EnumNameOf(kMaskSourceNames, source, "MaskSource");
}

const char* AugmentFailureReasonName(AugmentFailureReason reason) {
  return core::EnumNameOf(kAugmentFailureReasonNames, reason, "AugmentFailureReason");
}

cv::Rect BlendRegion(const cv::Mat& mask) {
  GRASPOSE_CHECK_ARG(
      !mask.empty() && mask.type() == CV_8UC1,
      "BlendRegion: mask must be a non-empty CV_8UC1 image, got " << TypeAndSize(mask));
  const cv::Rect box = cv::boundingRect(mask);
  if (box.empty()) return cv::Rect();
  return UnclippedSolveRect(PlanningBox(box, mask.size())) & cv::Rect(0, 0, mask.cols, mask.rows);
}

cv::Mat BlendObject(const cv::Mat& image_bgr, const cv::Mat& mask, const cv::Mat& background,
                    BlendMode mode) {
  CheckBlendInputs(image_bgr, mask, background);
  const cv::Rect box = cv::boundingRect(mask);
  if (box.empty()) return background.clone();

  const cv::Rect planning_box = PlanningBox(box, image_bgr.size());
  const cv::Rect solve = UnclippedSolveRect(planning_box);
  const cv::Rect crop = Grow(solve, kCropMarginPx, kCropMarginPx, kCropMarginPx, kCropMarginPx);
  const cv::Mat source = CropWithReflectedBorder(image_bgr, crop);
  const cv::Mat destination = CropWithReflectedBorder(background, crop);
  const cv::Mat object = CropWithReflectedBorder(mask, crop) != 0;

  // OpenCV takes the source's forward differences at the pixels of its mask: add the pixels
  // left of and above the object, so that every pixel pair touching it gets the source's
  // gradient. OpenCV erodes the mask by kSeamlessCloneErosionPx first: dilate by as much.
  // Both stay within the planning box grown by kBlendMarginPx.
  const cv::Mat left_and_up = (cv::Mat_<uint8_t>(3, 3) << 0, 0, 0, 0, 1, 1, 0, 1, 0);
  cv::Mat with_pairs;
  cv::dilate(object, with_pairs, left_and_up);
  const int e = kSeamlessCloneErosionPx;
  cv::Mat dilated;
  cv::dilate(with_pairs, dilated,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * e + 1, 2 * e + 1)));
  const int m = kBlendMarginPx;
  const cv::Rect grown = Grow(planning_box, m, m, m, m) - crop.tl();
  cv::Mat guidance = cv::Mat::zeros(object.size(), CV_8UC1);
  dilated(grown).copyTo(guidance(grown));
  // seamlessClone solves inside the bounding box of its mask. Two corner pixels make that box
  // the fast-solving `solve` rectangle; OpenCV's erosion removes them again, so they change
  // no gradient.
  const cv::Rect solve_in_crop = solve - crop.tl();
  guidance.at<uint8_t>(solve_in_crop.tl()) = 255;
  guidance.at<uint8_t>(solve_in_crop.br() - cv::Point(1, 1)) = 255;
  GRASPOSE_CHECK_INTERNAL(
      cv::boundingRect(guidance) == solve_in_crop,
      "solve rectangle " << solve_in_crop << " vs mask box " << cv::boundingRect(guidance));
  // seamlessClone centres the source's mask box at `centre` in the destination; this centre
  // puts it back exactly where it was (zero offset) for odd and even sizes alike.
  const cv::Point centre(solve_in_crop.x + solve_in_crop.width / 2,
                         solve_in_crop.y + solve_in_crop.height / 2);
  cv::Mat blended;
  cv::seamlessClone(source, destination, guidance, centre, blended,
                    mode == BlendMode::kMixed ? cv::MIXED_CLONE : cv::NORMAL_CLONE);

  cv::Mat result = background.clone();
  const cv::Rect visible = solve & cv::Rect(0, 0, image_bgr.cols, image_bgr.rows);
  blended(visible - crop.tl()).copyTo(result(visible));
  return result;
}

// ---------------------------------------------------------------------------------------------

void PhotometricJitter::ValidateOrThrow() const {
  const auto check = [](bool ok, const char* field, double value, const char* range) {
    GRASPOSE_CHECK_ARG(ok,
                       "PhotometricJitter: " << field << " (" << value << ") must be " << range);
  };
  check(std::isfinite(brightness_offset), "brightness_offset", brightness_offset, "finite");
  check(std::isfinite(contrast_gain) && contrast_gain > 0, "contrast_gain", contrast_gain,
        "finite and > 0");
  check(std::isfinite(hue_shift_rad), "hue_shift_rad", hue_shift_rad, "finite");
  check(std::isfinite(saturation_gain) && saturation_gain >= 0, "saturation_gain", saturation_gain,
        "finite and >= 0");
  check(std::isfinite(blur_sigma_px) && blur_sigma_px >= 0, "blur_sigma_px", blur_sigma_px,
        "finite and >= 0");
  check(std::isfinite(noise_stddev) && noise_stddev >= 0, "noise_stddev", noise_stddev,
        "finite and >= 0");
}

cv::Mat ApplyPhotometricJitter(const cv::Mat& image_bgr, const PhotometricJitter& jitter) {
  GRASPOSE_CHECK_ARG(
      !image_bgr.empty() && image_bgr.type() == CV_8UC3,
      "ApplyPhotometricJitter: expected a non-empty CV_8UC3 image, got " << TypeAndSize(image_bgr));
  jitter.ValidateOrThrow();
  cv::Mat out;
  const bool colour_identity = jitter.brightness_offset == 0.0 && jitter.contrast_gain == 1.0 &&
                               jitter.hue_shift_rad == 0.0 && jitter.saturation_gain == 1.0;
  if (colour_identity) {
    out = image_bgr.clone();
  } else {
    // Hue: rotation about the grey axis u = (1, 1, 1) / sqrt(3) (Rodrigues); it keeps each
    // pixel's mean and permutes R -> G -> B at 120 degrees. The axis and the mean are the same
    // in BGR order, where a rotation by +angle in RGB is one by -angle.
    const double c = std::cos(-jitter.hue_shift_rad);
    const double s = std::sin(-jitter.hue_shift_rad);
    const double k = 1.0 / std::sqrt(3.0);
    const cv::Matx33d cross(0, -k, k, k, 0, -k, -k, k, 0);
    const cv::Matx33d outer = cv::Matx33d::all(1.0 / 3.0);
    const cv::Matx33d hue = c * cv::Matx33d::eye() + s * cross + (1.0 - c) * outer;
    // Saturation: scale each pixel's distance from its own mean (its grey).
    const double g = jitter.saturation_gain;
    const cv::Matx33d saturation = g * cv::Matx33d::eye() + (1.0 - g) * outer;
    // Contrast about the image's mean intensity (which hue and saturation keep), then
    // brightness.
    const cv::Scalar channel_means = cv::mean(image_bgr);
    const double mean = (channel_means[0] + channel_means[1] + channel_means[2]) / 3.0;
    const cv::Matx33d linear = jitter.contrast_gain * (saturation * hue);
    const double offset = (1.0 - jitter.contrast_gain) * mean + jitter.brightness_offset;
    cv::Matx34f affine;
    for (int r = 0; r < 3; ++r) {
      for (int col = 0; col < 3; ++col) affine(r, col) = static_cast<float>(linear(r, col));
      affine(r, 3) = static_cast<float>(offset);
    }
    cv::transform(image_bgr, out, affine);
  }
  if (jitter.blur_sigma_px > 0) {
    cv::GaussianBlur(out, out, cv::Size(), jitter.blur_sigma_px, jitter.blur_sigma_px,
                     cv::BORDER_REFLECT_101);
  }
  if (jitter.noise_stddev > 0) {
    cv::Mat noisy;
    out.convertTo(noisy, CV_32FC3);
    cv::Mat noise(out.size(), CV_32FC3);
    cv::RNG noise_rng(jitter.noise_seed);
    noise_rng.fill(noise, cv::RNG::NORMAL, 0.0, jitter.noise_stddev);
    noisy += noise;
    noisy.convertTo(out, CV_8UC3);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

int64_t HeldOutTailCount(int64_t count, double fraction) {
  int64_t held = static_cast<int64_t>(std::floor(fraction * static_cast<double>(count)));
  if (fraction > 0.0 && held == 0 && count >= 2) held = 1;
  return std::min(held, count);
}

void AugmentConfig::ValidateOrThrow() const {
  CheckRange(variants_per_frame >= 1 && variants_per_frame <= kMaxVariantsPerFrame,
             "variants_per_frame", variants_per_frame, "in [1, 1000]");
  CheckRange(mask_dilation_px >= 0 && mask_dilation_px <= kMaxMaskDilationPx, "mask_dilation_px",
             mask_dilation_px, "in [0, 200]");
  CheckRange(std::isfinite(brightness_jitter) && brightness_jitter >= 0 && brightness_jitter <= 1,
             "brightness_jitter", brightness_jitter, "in [0, 1]");
  CheckRange(std::isfinite(contrast_jitter) && contrast_jitter >= 0 && contrast_jitter < 1,
             "contrast_jitter", contrast_jitter, "in [0, 1)");
  CheckRange(
      std::isfinite(hue_jitter_deg) && hue_jitter_deg >= 0 && hue_jitter_deg <= kMaxHueJitterDeg,
      "hue_jitter_deg", hue_jitter_deg, "in [0, 180]");
  CheckRange(std::isfinite(saturation_jitter) && saturation_jitter >= 0 && saturation_jitter <= 1,
             "saturation_jitter", saturation_jitter, "in [0, 1]");
  CheckRange(std::isfinite(blur_probability) && blur_probability >= 0 && blur_probability <= 1,
             "blur_probability", blur_probability, "in [0, 1]");
  CheckRange(std::isfinite(blur_max_sigma_px) && blur_max_sigma_px >= 0 &&
                 blur_max_sigma_px <= kMaxBlurSigmaPx,
             "blur_max_sigma_px", blur_max_sigma_px, "in [0, 20]");
  CheckRange(std::isfinite(noise_max_stddev) && noise_max_stddev >= 0 &&
                 noise_max_stddev <= kMaxNoiseStddev,
             "noise_max_stddev", noise_max_stddev, "in [0, 64]");
  CheckRange(std::isfinite(tail_fraction) && tail_fraction > 0 && tail_fraction <= 1,
             "tail_fraction", tail_fraction, "in (0, 1]");
  GRASPOSE_CHECK_ARG(seed >= 0, "AugmentConfig: seed (" << seed << ") must be >= 0");
  GRASPOSE_CHECK_ARG(image_format == "png" || image_format == "jpg",
                     "AugmentConfig: image_format (" << core::Quote(image_format)
                                                     << ") must be \"png\" or \"jpg\"");
  CheckRange(jpg_quality >= 1 && jpg_quality <= 100, "jpg_quality", jpg_quality, "in [1, 100]");
  CheckRange(flush_every >= 1 && flush_every <= kMaxFlushEvery, "flush_every", flush_every,
             "in [1, 1000000]");
  CheckRange(threads >= 0 && threads <= kMaxThreads, "threads", threads, "in [0, 256]");
}

template <typename Archive>
void Serialize(Archive& a, AugmentConfig& c) {
  a.Field("variants_per_frame", c.variants_per_frame);
  a.Field("tail_fraction", c.tail_fraction);
  a.Field("backgrounds_dir", c.backgrounds_dir);
  a.Enum("blend_mode", c.blend_mode, kBlendModeChoiceNames, "blend mode");
  a.Enum("mask_source", c.mask_source, kMaskSourceNames, "mask source");
  a.Field("mask_dilation_px", c.mask_dilation_px);
  a.Field("brightness_jitter", c.brightness_jitter);
  a.Field("contrast_jitter", c.contrast_jitter);
  a.Field("hue_jitter_deg", c.hue_jitter_deg);
  a.Field("saturation_jitter", c.saturation_jitter);
  a.Field("blur_probability", c.blur_probability);
  a.Field("blur_max_sigma_px", c.blur_max_sigma_px);
  a.Field("noise_max_stddev", c.noise_max_stddev);
  a.Field("seed", c.seed);
  a.Field("image_format", c.image_format);
  a.Field("jpg_quality", c.jpg_quality);
  a.Field("flush_every", c.flush_every);
  a.Field("threads", c.threads);
}
GRASPOSE_INSTANTIATE_SERIALIZE(AugmentConfig);

json ToJson(const AugmentConfig& config) { return io::WriteConfig(config); }

AugmentConfig AugmentConfigFromJson(const json& document, const std::string& source) {
  return io::ReadConfig<AugmentConfig>(document, source);
}

PhotometricJitter SamplePhotometricJitter(const AugmentConfig& config, core::Rng& rng) {
  PhotometricJitter jitter;
  // Every draw happens whatever the ranges, so that one setting does not shift the others.
  jitter.brightness_offset =
      rng.Uniform(-config.brightness_jitter, config.brightness_jitter) * 255.0;
  jitter.contrast_gain = rng.Uniform(1.0 - config.contrast_jitter, 1.0 + config.contrast_jitter);
  jitter.hue_shift_rad = rng.Uniform(-config.hue_jitter_deg, config.hue_jitter_deg) * kPi / 180.0;
  jitter.saturation_gain =
      rng.Uniform(1.0 - config.saturation_jitter, 1.0 + config.saturation_jitter);
  const bool blurred = rng.Bernoulli(config.blur_probability);
  // 1 - U is in (0, 1], so a blurred image always has a positive sigma.
  const double sigma = config.blur_max_sigma_px * (1.0 - rng.Uniform01());
  jitter.blur_sigma_px = blurred ? sigma : 0.0;
  jitter.noise_stddev = rng.Uniform(0.0, config.noise_max_stddev);
  jitter.noise_seed = rng.engine()();
  return jitter;
}

// ---------------------------------------------------------------------------------------------

int64_t AugmentSummary::FailureCount(AugmentFailureReason reason) const {
  return std::count_if(failures.begin(), failures.end(),
                       [&](const AugmentFailure& failure) { return failure.reason == reason; });
}

std::string AugmentSummary::Describe() const {
  std::ostringstream text;
  text << "augment: " << input_images << " input images in " << scenes << " scenes; read "
       << images_read << ", wrote " << images_written << " images, skipped " << images_skipped
       << " already there, " << failures.size() << " inputs failed";
  std::map<std::string, int64_t> by_reason;
  for (const AugmentFailure& failure : failures)
    ++by_reason[AugmentFailureReasonName(failure.reason)];
  if (!by_reason.empty()) {
    text << " (";
    bool first = true;
    for (const auto& [reason, count] : by_reason) {
      text << (first ? "" : ", ") << reason << " " << count;
      first = false;
    }
    text << ")";
  }
  const double rate = elapsed_s > 0 ? images_written / elapsed_s : 0.0;
  text << "; " << std::fixed << std::setprecision(1) << rate << " images/s";
  if (interrupted) text << "; interrupted (rerun to continue)";
  return text.str();
}

json ToJson(const AugmentSummary& summary) {
  json out;
  out["scenes"] = summary.scenes;
  out["input_images"] = summary.input_images;
  out["images_read"] = summary.images_read;
  out["images_written"] = summary.images_written;
  out["images_skipped"] = summary.images_skipped;
  json by_reason = json::object();
  json failures = json::array();
  for (const AugmentFailure& failure : summary.failures) {
    const char* reason = AugmentFailureReasonName(failure.reason);
    by_reason[reason] = by_reason.value(reason, 0) + 1;
    failures.push_back({{"scene_id", failure.scene_id},
                        {"image_id", failure.image_id},
                        {"reason", reason},
                        {"message", failure.message}});
  }
  out["failures_by_reason"] = std::move(by_reason);
  out["failures"] = std::move(failures);
  out["interrupted"] = summary.interrupted;
  out["elapsed_s"] = summary.elapsed_s;
  return out;
}

AugmentSummary AugmentDataset(const fs::path& input_split_dir, const fs::path& output_split_dir,
                              const AugmentConfig& config, const core::ProgressOptions& progress) {
  const auto start = std::chrono::steady_clock::now();
  config.ValidateOrThrow();
  const std::vector<int> scene_ids = io::ListBopSceneIds(input_split_dir);
  GRASPOSE_CHECK_ARG(!scene_ids.empty(), "input BOP split "
                                             << core::Quote(input_split_dir.string())
                                             << " has no scenes (sub-folders named by a 6-digit "
                                                "scene id, e.g. 000001)");
  std::error_code error;
  GRASPOSE_CHECK_ARG(!fs::equivalent(input_split_dir, output_split_dir, error),
                     "the output split folder " << core::Quote(output_split_dir.string())
                                                << " is the input folder; choose another one");
  const BackgroundSource backgrounds =
      BackgroundSource::FromFolderOrProcedural(config.backgrounds_dir);

  const int variants = config.variants_per_frame;
  AugmentSummary summary;
  std::vector<io::BopScene> scenes;
  for (int scene_id : scene_ids) {
    scenes.push_back(io::ReadBopScene(io::BopSceneDir(input_split_dir, scene_id)));
    const io::BopScene& scene = scenes.back();
    if (scene.size() > 0) {
      const int64_t last_id =
          static_cast<int64_t>(scene.images().rbegin()->first) * variants + variants - 1;
      GRASPOSE_CHECK_ARG(last_id <= io::kBopMaxId,
                         ImageName(scene, scene.images().rbegin()->first)
                             << ": output image id " << last_id << " (input id * "
                             << "variants_per_frame " << variants << " + " << variants - 1
                             << ") exceeds " << io::kBopMaxId
                             << "; use fewer variants or renumber the input");
    }
    summary.input_images += TailOf(scene.image_ids(), config.tail_fraction).size();
  }
  summary.scenes = static_cast<int>(scenes.size());
  WriteOrCheckConfig(output_split_dir, config);
  GRASPOSE_LOG(kInfo) << "augment: " << summary.input_images << " images in " << summary.scenes
                      << " scenes x " << variants << " variants, " << backgrounds.Describe();

  const int threads = config.threads > 0 ? config.threads : core::HardwareThreads();
  // The calling thread works too: the pool holds the others.
  core::ThreadPool pool(threads - 1);
  // Enough input images per batch to keep every thread busy.
  const size_t batch_size = static_cast<size_t>(std::max(1, (threads + variants - 1) / variants));
  const core::Rng root(static_cast<uint64_t>(config.seed));
  core::ProgressBar bar("augment", summary.input_images * variants, progress);

  for (const io::BopScene& scene : scenes) {
    io::BopSceneWriter writer =
        io::BopSceneWriter::OpenForAppend(io::BopSceneDir(output_split_dir, scene.scene_id()));
    const std::vector<int> image_ids = TailOf(scene.image_ids(), config.tail_fraction);
    size_t next_image = 0;
    int unflushed = 0;
    try {
      while (next_image < image_ids.size()) {
        // The next batch of input images with at least one variant still to write.
        std::vector<LoadedInput> inputs;
        inputs.reserve(batch_size);
        bool read_any = false;
        while (next_image < image_ids.size() && inputs.size() < batch_size) {
          const int image_id = image_ids[next_image++];
          int present = 0;
          for (int k = 0; k < variants; ++k) present += writer.HasImage(image_id * variants + k);
          summary.images_skipped += present;
          bar.Advance(present);
          if (present == variants) continue;
          ++summary.images_read;
          read_any = true;
          try {
            inputs.push_back(LoadInput(scene, image_id, config));
          } catch (const InputFailure& failure) {
            GRASPOSE_LOG(kWarning) << "augment: skipping " << failure.what();
            summary.failures.push_back(
                {scene.scene_id(), image_id, failure.reason(), failure.what()});
            bar.Advance(variants - present);
          }
        }
        // Output paths are made here, in one thread, because making them creates folders.
        std::vector<VariantJob> jobs;
        for (const LoadedInput& input : inputs) {
          for (int k = 0; k < variants; ++k) {
            const int output_id = input.image_id * variants + k;
            if (writer.HasImage(output_id)) continue;
            VariantJob job;
            job.input = &input;
            job.variant = k;
            job.output_id = output_id;
            job.rgb_path = writer.RgbPath(output_id, "." + config.image_format);
            for (const LoadedInput::MaskFile& mask : input.masks) {
              job.mask_paths.push_back(mask.visible ? writer.MaskVisibPath(output_id, mask.gt_index)
                                                    : writer.MaskPath(output_id, mask.gt_index));
            }
            jobs.push_back(std::move(job));
          }
        }
        pool.ParallelFor(jobs.size(), [&](size_t i) {
          RunVariant(jobs[i], scene.scene_id(), config, backgrounds, root);
        });
        for (const VariantJob& job : jobs) {
          writer.AddImage(job.output_id, scene.image(job.input->image_id));
        }
        summary.images_written += static_cast<int64_t>(jobs.size());
        unflushed += static_cast<int>(jobs.size());
        bar.Advance(static_cast<int64_t>(jobs.size()));
        if (unflushed >= config.flush_every) {
          writer.Flush();
          unflushed = 0;
        }
        // "After the current image": a batch that only skipped finished images did no work.
        if (read_any && core::InterruptRequested()) {
          summary.interrupted = true;
          break;
        }
      }
      writer.Flush();
    } catch (...) {
      // Keep what earlier batches finished; the original error is the one to report.
      try {
        if (writer.has_unflushed_images()) writer.Flush();
      } catch (const std::exception& flush_error) {
        GRASPOSE_LOG(kError) << "augment: could not checkpoint " << writer.scene_dir() << ": "
                             << flush_error.what();
      }
      throw;
    }
    if (summary.interrupted) break;
  }
  bar.Finish();
  summary.elapsed_s = core::SecondsSince(start);
  GRASPOSE_LOG(kInfo) << summary.Describe();
  return summary;
}

}  // namespace graspose::rigid
