#include "graspose/rigid/ape/ape_config.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace {

using nlohmann::json;

constexpr core::EnumName<RotationFrame> kRotationFrames[] = {
    {RotationFrame::kCamera, "camera"},
    {RotationFrame::kViewingRay, "viewing_ray"},
};

constexpr core::EnumName<PoseAnchor> kPoseAnchors[] = {
    {PoseAnchor::kOrigin, "origin"},
    {PoseAnchor::kBoxCentre, "box_centre"},
};
constexpr core::EnumName<RotationCrop> kRotationCrops[] = {
    {RotationCrop::kBox, "box"},
    {RotationCrop::kDepth, "depth"},
};

bool InRange(double value, double low, double high) {
  return std::isfinite(value) && value >= low && value <= high;
}

}  // namespace

const char* RotationFrameName(RotationFrame frame) {
  return core::EnumNameOf(kRotationFrames, frame, "RotationFrame");
}

RotationFrame ParseRotationFrame(const std::string& text) {
  return core::ParseEnumName(kRotationFrames, text, "rotation frame");
}

const char* PoseAnchorName(PoseAnchor anchor) {
  return core::EnumNameOf(kPoseAnchors, anchor, "PoseAnchor");
}

PoseAnchor ParsePoseAnchor(const std::string& text) {
  return core::ParseEnumName(kPoseAnchors, text, "pose anchor");
}

const char* RotationCropName(RotationCrop crop) {
  return core::EnumNameOf(kRotationCrops, crop, "RotationCrop");
}

RotationCrop ParseRotationCrop(const std::string& text) {
  return core::ParseEnumName(kRotationCrops, text, "rotation crop");
}

// ---------------------------------------------------------------------------------------------

void ApeNetworkConfig::ValidateOrThrow() const {
  const char* kWhere = "ApeNetworkConfig: ";
  GRASPOSE_CHECK_ARG(
      detector_width_px >= 32 && detector_width_px <= 2048,
      kWhere << "detector_width_px (" << detector_width_px << ") must lie in [32, 2048]");
  GRASPOSE_CHECK_ARG(
      detector_height_px >= 32 && detector_height_px <= 2048,
      kWhere << "detector_height_px (" << detector_height_px << ") must lie in [32, 2048]");
  GRASPOSE_CHECK_ARG(crop_size_px >= 32 && crop_size_px <= 1024,
                     kWhere << "crop_size_px (" << crop_size_px << ") must lie in [32, 1024]");
  GRASPOSE_CHECK_ARG(InRange(crop_context, 1.0, 4.0),
                     kWhere << "crop_context (" << crop_context << ") must lie in [1, 4]");
  GRASPOSE_CHECK_ARG(InRange(box_depth_weight, 0.0, 1.0),
                     kWhere << "box_depth_weight (" << box_depth_weight << ") must lie in [0, 1]");
  GRASPOSE_CHECK_ARG(InRange(rotation_crop_context, 0.5, 4.0), kWhere << "rotation_crop_context ("
                                                                      << rotation_crop_context
                                                                      << ") must lie in [0.5, 4]");
  GRASPOSE_CHECK_ARG(std::isfinite(heatmap_sigma) && heatmap_sigma > 0.0 && heatmap_sigma <= 16.0,
                     kWhere << "heatmap_sigma (" << heatmap_sigma << ") must lie in (0, 16]");
  detector.ValidateOrThrow();
  position.ValidateOrThrow();
  depth.ValidateOrThrow();
  rotation.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(detector.input_channels == 3 && detector.num_heatmaps == 3,
                     kWhere << "detector.input_channels (" << detector.input_channels
                            << ") must be 3 and detector.num_heatmaps (" << detector.num_heatmaps
                            << ") must be 3 (centre, width, height)");
  GRASPOSE_CHECK_ARG(position.input_channels == 3 && position.num_heatmaps == 1,
                     kWhere << "position.input_channels (" << position.input_channels
                            << ") must be 3 and position.num_heatmaps (" << position.num_heatmaps
                            << ") must be 1");
  GRASPOSE_CHECK_ARG(
      depth.input_channels == 4 && (depth.num_outputs == 1 || depth.num_outputs == 5),
      kWhere << "depth.input_channels (" << depth.input_channels
             << ") must be 4 (crop + heatmap) and depth.num_outputs (" << depth.num_outputs
             << ") must be 1 (depth) or 5 (depth and box)");
  GRASPOSE_CHECK_ARG(box_refinements >= 0 && box_refinements <= 3,
                     kWhere << "box_refinements (" << box_refinements << ") must lie in [0, 3]");
  GRASPOSE_CHECK_ARG(rotation.input_channels == 3 && rotation.num_outputs == 9,
                     kWhere << "rotation.input_channels (" << rotation.input_channels
                            << ") must be 3 and rotation.num_outputs (" << rotation.num_outputs
                            << ") must be 9");
  // Heatmaps are 1/4 of the input and must hold 2^depth cells (hourglass.h).
  const int crop_map = crop_size_px / 4;
  GRASPOSE_CHECK_ARG(crop_map >= (1 << position.depth),
                     kWhere << "crop_size_px (" << crop_size_px << ") is too small for "
                            << "position.depth " << position.depth << ": it needs at least "
                            << 4 * (1 << position.depth) << " px");
  const int detector_map = std::min(detector_width_px, detector_height_px) / 4;
  GRASPOSE_CHECK_ARG(detector_map >= (1 << detector.depth),
                     kWhere << "the detector input (" << detector_width_px << " x "
                            << detector_height_px << ") is too small for detector.depth "
                            << detector.depth << ": each side needs at least "
                            << 4 * (1 << detector.depth) << " px");
}

ApeNetworkConfig ApeNetworkPreset(const std::string& preset) {
  ApeNetworkConfig config;
  config.detector.input_channels = 3;
  config.detector.num_heatmaps = 3;
  config.detector.residuals_per_level = 1;
  config.position.input_channels = 3;
  config.position.num_heatmaps = 1;
  config.position.residuals_per_level = 1;
  config.depth.input_channels = 4;
  config.depth.num_outputs = 5;
  config.rotation.input_channels = 3;
  config.rotation.num_outputs = 9;
  // Half of the depth from the box and the rotation: better under both protocols for the
  // drill and the pliers (docs/BENCHMARKS.md, "Rigid objects IX").
  config.box_depth_weight = 0.5;
  if (preset == "cpu" || preset == "long") {
    config.detector_width_px = 128;
    config.detector_height_px = 96;
    config.detector.stacks = 1;
    config.detector.depth = 3;
    config.detector.channels = 16;
    config.crop_size_px = 64;
    config.position.stacks = 2;
    config.position.depth = 3;
    config.position.channels = 32;
    config.depth.depth = 18;
    config.depth.base_width = 16;
    config.rotation.depth = 18;
    config.rotation.base_width = 16;
  } else if (preset == "thesis") {
    config.detector_width_px = 512;
    config.detector_height_px = 384;
    config.detector.stacks = 1;
    config.detector.depth = 4;
    config.detector.channels = 128;
    config.crop_size_px = 256;
    config.position.stacks = 2;
    config.position.depth = 4;
    config.position.channels = 256;
    config.depth.depth = 152;
    config.depth.base_width = 64;
    config.rotation.depth = 152;
    config.rotation.base_width = 64;
  } else {
    GRASPOSE_THROW_ARG("preset " << core::Quote(preset)
                                 << " is not known; expected \"cpu\", \"long\" or \"thesis\"");
  }
  config.ValidateOrThrow();
  return config;
}

const std::vector<std::string>& ApeNetworkPresetNames() {
  static const std::vector<std::string> names = {"cpu", "long", "thesis"};
  return names;
}

template <typename Archive>
void Serialize(Archive& a, ApeNetworkConfig& c) {
  a.Field("detector_width_px", c.detector_width_px);
  a.Field("detector_height_px", c.detector_height_px);
  a.Object("detector", c.detector);
  a.Field("crop_size_px", c.crop_size_px);
  a.Field("crop_context", c.crop_context);
  a.Field("mask_outside_box", c.mask_outside_box);
  a.Object("position", c.position);
  a.Object("depth", c.depth);
  a.Field("box_refinements", c.box_refinements);
  a.Object("rotation", c.rotation);
  a.Enum("rotation_frame", c.rotation_frame, kRotationFrames, "rotation frame");
  a.Enum("rotation_crop", c.rotation_crop, kRotationCrops, "rotation crop");
  a.Field("rotation_crop_context", c.rotation_crop_context);
  a.Enum("anchor", c.anchor, kPoseAnchors, "pose anchor");
  a.Field("box_depth_weight", c.box_depth_weight);
  a.Field("heatmap_sigma", c.heatmap_sigma);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ApeNetworkConfig);

json ToJson(const ApeNetworkConfig& config) { return io::WriteConfig(config); }

ApeNetworkConfig ApeNetworkConfigFromJson(const json& document, const std::string& source,
                                          const ApeNetworkConfig& base) {
  return io::ReadConfig<ApeNetworkConfig>(document, source, base);
}

// ---------------------------------------------------------------------------------------------

void ApeLossWeights::ValidateOrThrow() const {
  const std::pair<const char*, double> weights[] = {
      {"alpha", alpha}, {"beta", beta}, {"gamma", gamma}, {"delta", delta}, {"epsilon", epsilon}};
  double sum = 0.0;
  for (const auto& [name, value] : weights) {
    GRASPOSE_CHECK_ARG(std::isfinite(value) && value >= 0.0,
                       "ApeLossWeights: " << name << " (" << value << ") must be finite and >= 0");
    sum += value;
  }
  GRASPOSE_CHECK_ARG(sum > 0.0, "ApeLossWeights: alpha, beta, gamma, delta and epsilon are all 0");
}

template <typename Archive>
void Serialize(Archive& a, ApeLossWeights& c) {
  a.Field("alpha", c.alpha);
  a.Field("beta", c.beta);
  a.Field("gamma", c.gamma);
  a.Field("delta", c.delta);
  a.Field("epsilon", c.epsilon);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ApeLossWeights);

json ToJson(const ApeLossWeights& weights) { return io::WriteConfig(weights); }

ApeLossWeights ApeLossWeightsFromJson(const json& document, const std::string& source) {
  return io::ReadConfig<ApeLossWeights>(document, source);
}

// ---------------------------------------------------------------------------------------------

AugmentConfig DefaultApeBlend() {
  AugmentConfig blend;
  blend.brightness_jitter = 0.25;
  blend.contrast_jitter = 0.4;
  blend.hue_jitter_deg = 10.0;
  blend.saturation_jitter = 0.4;
  return blend;
}

void ApeDataConfig::ValidateOrThrow() const {
  const char* kWhere = "ApeDataConfig: ";
  GRASPOSE_CHECK_ARG(InRange(keep_background_probability, 0.0, 1.0),
                     kWhere << "keep_background_probability (" << keep_background_probability
                            << ") must lie in [0, 1]");
  GRASPOSE_CHECK_ARG(InRange(procedural_background_probability, 0.0, 1.0),
                     kWhere << "procedural_background_probability ("
                            << procedural_background_probability << ") must lie in [0, 1]");
  blend.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(InRange(blend_box_probability, 0.0, 1.0), kWhere << "blend_box_probability ("
                                                                      << blend_box_probability
                                                                      << ") must lie in [0, 1]");
  GRASPOSE_CHECK_ARG(InRange(blend_box_margin, 0.0, 2.0),
                     kWhere << "blend_box_margin (" << blend_box_margin << ") must lie in [0, 2]");
  GRASPOSE_CHECK_ARG(InRange(crop_shift, 0.0, 0.5),
                     kWhere << "crop_shift (" << crop_shift << ") must lie in [0, 0.5]");
  GRASPOSE_CHECK_ARG(InRange(crop_scale, 0.0, 0.5),
                     kWhere << "crop_scale (" << crop_scale << ") must lie in [0, 0.5]");
  GRASPOSE_CHECK_ARG(InRange(rotation_crop_shift, 0.0, 0.5), kWhere << "rotation_crop_shift ("
                                                                    << rotation_crop_shift
                                                                    << ") must lie in [0, 0.5]");
  GRASPOSE_CHECK_ARG(InRange(rotation_crop_scale, 0.0, 0.5), kWhere << "rotation_crop_scale ("
                                                                    << rotation_crop_scale
                                                                    << ") must lie in [0, 0.5]");
  GRASPOSE_CHECK_ARG(InRange(crop_rotation_deg, 0.0, 180.0), kWhere << "crop_rotation_deg ("
                                                                    << crop_rotation_deg
                                                                    << ") must lie in [0, 180]");
  GRASPOSE_CHECK_ARG(InRange(detector_zoom, 1.0, 3.0),
                     kWhere << "detector_zoom (" << detector_zoom << ") must lie in [1, 3]");
  GRASPOSE_CHECK_ARG(InRange(val_fraction, 0.0, 0.9),
                     kWhere << "val_fraction (" << val_fraction << ") must lie in [0, 0.9]");
}

template <typename Archive>
void Serialize(Archive& a, ApeDataConfig& c) {
  a.Field("backgrounds_dir", c.backgrounds_dir);
  a.Field("keep_background_probability", c.keep_background_probability);
  a.Field("procedural_background_probability", c.procedural_background_probability);
  a.Object("blend", c.blend);
  a.Field("blend_box_probability", c.blend_box_probability);
  a.Field("blend_box_margin", c.blend_box_margin);
  a.Field("crop_shift", c.crop_shift);
  a.Field("crop_scale", c.crop_scale);
  a.Field("rotation_crop_shift", c.rotation_crop_shift);
  a.Field("rotation_crop_scale", c.rotation_crop_scale);
  a.Field("crop_rotation_deg", c.crop_rotation_deg);
  a.Field("detector_zoom", c.detector_zoom);
  a.Field("val_fraction", c.val_fraction);
  a.Field("cache_images", c.cache_images);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ApeDataConfig);

json ToJson(const ApeDataConfig& config) { return io::WriteConfig(config); }

ApeDataConfig ApeDataConfigFromJson(const json& document, const std::string& source) {
  return io::ReadConfig<ApeDataConfig>(document, source);
}

// ---------------------------------------------------------------------------------------------

void ApeTrainConfig::ValidateOrThrow() const {
  const char* kWhere = "ApeTrainConfig: ";
  network.ValidateOrThrow();
  loss.ValidateOrThrow();
  data.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(steps >= 1 && steps <= 100000000,
                     kWhere << "steps (" << steps << ") must lie in [1, 10^8]");
  GRASPOSE_CHECK_ARG(batch_size >= 1 && batch_size <= 4096,
                     kWhere << "batch_size (" << batch_size << ") must lie in [1, 4096]");
  GRASPOSE_CHECK_ARG(micro_batches >= 1 && micro_batches <= 64 && batch_size % micro_batches == 0,
                     kWhere << "micro_batches (" << micro_batches
                            << ") must lie in [1, 64] and divide batch_size (" << batch_size
                            << ")");
  GRASPOSE_CHECK_ARG(loader_workers >= 0 && loader_workers <= 64,
                     kWhere << "loader_workers (" << loader_workers << ") must lie in [0, 64]");
  schedule.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(InRange(weight_decay, 0.0, 1.0),
                     kWhere << "weight_decay (" << weight_decay << ") must lie in [0, 1]");
  GRASPOSE_CHECK_ARG(
      eval_every >= 1 && eval_every <= steps,
      kWhere << "eval_every (" << eval_every << ") must lie in [1, steps = " << steps << "]");
  GRASPOSE_CHECK_ARG(
      checkpoint_every >= 1 && checkpoint_every <= 100000000,
      kWhere << "checkpoint_every (" << checkpoint_every << ") must lie in [1, 10^8]");
  early_stopping.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(seed >= 0, kWhere << "seed (" << seed << ") must be >= 0");
  GRASPOSE_CHECK_ARG(threads >= 0 && threads <= 1024,
                     kWhere << "threads (" << threads << ") must lie in [0, 1024]");
}

ApeTrainConfig ApeTrainPreset(const std::string& preset) {
  ApeTrainConfig config;
  config.preset = preset;
  config.network = ApeNetworkPreset(preset);
  if (preset == "thesis") {
    config.steps = 40000;
    config.batch_size = 16;
    config.eval_every = 1000;
    config.checkpoint_every = 1000;
  } else if (preset == "long") {
    // Two hours on 2 cores at the cpu preset's 4.4 steps/s (docs/BENCHMARKS.md, "Rigid objects
    // IX"); validation every 500 steps, and patience for 10000 steps without a better loss.
    config.steps = 32000;
    config.eval_every = 500;
    config.checkpoint_every = 500;
  }
  config.schedule.kind = learn::ScheduleKind::kCosine;
  config.schedule.base_learning_rate = 1e-3;
  config.schedule.warmup_steps = std::min<int64_t>(100, config.steps / 10);
  config.schedule.total_steps = config.steps;
  config.schedule.min_learning_rate = 1e-5;
  config.early_stopping.patience = preset == "long" ? 20 : 10;
  return config;
}

template <typename Archive>
void Serialize(Archive& a, ApeTrainConfig& c) {
  a.Field("preset", c.preset);
  a.Object("network", c.network);
  a.Object("loss", c.loss);
  a.Object("data", c.data);
  a.Field("steps", c.steps);
  a.Field("batch_size", c.batch_size);
  a.Field("micro_batches", c.micro_batches);
  a.Field("loader_workers", c.loader_workers);
  a.Object("schedule", c.schedule);
  a.Field("weight_decay", c.weight_decay);
  a.Field("eval_every", c.eval_every);
  a.Field("checkpoint_every", c.checkpoint_every);
  a.Object("early_stopping", c.early_stopping);
  a.Field("seed", c.seed);
  a.Field("device", c.device);
  a.Field("threads", c.threads);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ApeTrainConfig);

json ToJson(const ApeTrainConfig& config) { return io::WriteConfig(config); }

ApeTrainConfig ApeTrainConfigFromJson(const json& document, const std::string& source) {
  const io::JsonFields fields(document, source);
  ApeTrainConfig config = io::ReadConfigFields(
      document, source, ApeTrainPreset(fields.ValueOr<std::string>("preset", "cpu")));
  // The preset's schedule follows the run's length unless the file sets it, and its warm-up
  // must fit a shorter run.
  const json* schedule = fields.Find("schedule");
  const bool total_given = schedule != nullptr && schedule->contains("total_steps");
  const bool warmup_given = schedule != nullptr && schedule->contains("warmup_steps");
  if (!total_given && (schedule != nullptr || fields.Has("steps"))) {
    config.schedule.total_steps = config.steps;
    if (!warmup_given) {
      config.schedule.warmup_steps =
          std::min<int64_t>(config.schedule.warmup_steps, std::max<int64_t>(0, config.steps - 1));
    }
  }
  if (!fields.Has("eval_every")) config.eval_every = std::min(config.eval_every, config.steps);
  io::ValidateConfigFrom(config, source);
  return config;
}

}  // namespace graspose::rigid
