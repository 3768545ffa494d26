#include "graspose/rigid/ape/ape_config.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace {

using nlohmann::json;

constexpr core::EnumName<RotationFrame> kRotationFrames[] = {
    {RotationFrame::kCamera, "camera"},
    {RotationFrame::kViewingRay, "viewing_ray"},
};

constexpr core::EnumName<RotationCrop> kRotationCrops[] = {
    {RotationCrop::kBox, "box"},
    {RotationCrop::kDepth, "depth"},
};

bool InRange(double value, double low, double high) {
  return std::isfinite(value) && value >= low && value <= high;
}

// The JSON of `base` with the fields of `patch` put over it (recursively for objects), so that
// a config file names only what it changes. Unknown keys of `patch` survive and are rejected by
// the strict reader that parses the result.
json Overlay(json base, const json& patch, const std::string& source) {
  GRASPOSE_CHECK_ARG(patch.is_object(),
                     source << ": expected a JSON object, got " << io::JsonValueForMessage(patch));
  for (const auto& item : patch.items()) {
    if (item.value().is_object() && base.contains(item.key()) && base[item.key()].is_object()) {
      base[item.key()] = Overlay(base[item.key()], item.value(), source);
    } else {
      base[item.key()] = item.value();
    }
  }
  return base;
}

}  // namespace

const char* RotationFrameName(RotationFrame frame) {
  return core::EnumNameOf(kRotationFrames, frame, "RotationFrame");
}

RotationFrame ParseRotationFrame(const std::string& text) {
  return core::ParseEnumName(kRotationFrames, text, "rotation frame");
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
  if (preset == "cpu") {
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
                                 << " is not known; expected \"cpu\" or \"thesis\"");
  }
  config.ValidateOrThrow();
  return config;
}

const std::vector<std::string>& ApeNetworkPresetNames() {
  static const std::vector<std::string> names = {"cpu", "thesis"};
  return names;
}

json ToJson(const ApeNetworkConfig& config) {
  return {{"detector_width_px", config.detector_width_px},
          {"detector_height_px", config.detector_height_px},
          {"detector", learn::ToJson(config.detector)},
          {"crop_size_px", config.crop_size_px},
          {"crop_context", config.crop_context},
          {"mask_outside_box", config.mask_outside_box},
          {"position", learn::ToJson(config.position)},
          {"depth", learn::ToJson(config.depth)},
          {"box_refinements", config.box_refinements},
          {"rotation", learn::ToJson(config.rotation)},
          {"rotation_frame", RotationFrameName(config.rotation_frame)},
          {"rotation_crop", RotationCropName(config.rotation_crop)},
          {"rotation_crop_context", config.rotation_crop_context},
          {"heatmap_sigma", config.heatmap_sigma}};
}

ApeNetworkConfig ApeNetworkConfigFromJson(const json& document, const std::string& source,
                                          const ApeNetworkConfig& base) {
  const json merged = Overlay(ToJson(base), document, source);
  ApeNetworkConfig config;
  const io::JsonFields fields(merged, source);
  fields.ReadIfPresent("detector_width_px", &config.detector_width_px);
  fields.ReadIfPresent("detector_height_px", &config.detector_height_px);
  config.detector =
      learn::HourglassConfigFromJson(fields.RequiredValue("detector"), source + ": detector");
  fields.ReadIfPresent("crop_size_px", &config.crop_size_px);
  fields.ReadIfPresent("crop_context", &config.crop_context);
  fields.ReadIfPresent("mask_outside_box", &config.mask_outside_box);
  config.position =
      learn::HourglassConfigFromJson(fields.RequiredValue("position"), source + ": position");
  config.depth = learn::ResNetConfigFromJson(fields.RequiredValue("depth"), source + ": depth");
  fields.ReadIfPresent("box_refinements", &config.box_refinements);
  config.rotation =
      learn::ResNetConfigFromJson(fields.RequiredValue("rotation"), source + ": rotation");
  io::ReadParsedIfPresent(fields, "rotation_frame", ParseRotationFrame, &config.rotation_frame);
  io::ReadParsedIfPresent(fields, "rotation_crop", ParseRotationCrop, &config.rotation_crop);
  fields.ReadIfPresent("rotation_crop_context", &config.rotation_crop_context);
  fields.ReadIfPresent("heatmap_sigma", &config.heatmap_sigma);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(config, source);
  return config;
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

json ToJson(const ApeLossWeights& weights) {
  return {{"alpha", weights.alpha},
          {"beta", weights.beta},
          {"gamma", weights.gamma},
          {"delta", weights.delta},
          {"epsilon", weights.epsilon}};
}

ApeLossWeights ApeLossWeightsFromJson(const json& document, const std::string& source) {
  ApeLossWeights weights;
  const io::JsonFields fields(document, source);
  fields.ReadIfPresent("alpha", &weights.alpha);
  fields.ReadIfPresent("beta", &weights.beta);
  fields.ReadIfPresent("gamma", &weights.gamma);
  fields.ReadIfPresent("delta", &weights.delta);
  fields.ReadIfPresent("epsilon", &weights.epsilon);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(weights, source);
  return weights;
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

json ToJson(const ApeDataConfig& config) {
  return {{"backgrounds_dir", config.backgrounds_dir},
          {"keep_background_probability", config.keep_background_probability},
          {"blend", ToJson(config.blend)},
          {"blend_box_probability", config.blend_box_probability},
          {"blend_box_margin", config.blend_box_margin},
          {"crop_shift", config.crop_shift},
          {"crop_scale", config.crop_scale},
          {"rotation_crop_shift", config.rotation_crop_shift},
          {"rotation_crop_scale", config.rotation_crop_scale},
          {"crop_rotation_deg", config.crop_rotation_deg},
          {"detector_zoom", config.detector_zoom},
          {"val_fraction", config.val_fraction},
          {"cache_images", config.cache_images}};
}

ApeDataConfig ApeDataConfigFromJson(const json& document, const std::string& source) {
  ApeDataConfig config;
  const io::JsonFields fields(document, source);
  fields.ReadIfPresent("backgrounds_dir", &config.backgrounds_dir);
  fields.ReadIfPresent("keep_background_probability", &config.keep_background_probability);
  if (const json* blend = fields.Find("blend")) {
    config.blend = AugmentConfigFromJson(Overlay(ToJson(config.blend), *blend, source + ": blend"),
                                         source + ": blend");
  }
  fields.ReadIfPresent("blend_box_probability", &config.blend_box_probability);
  fields.ReadIfPresent("blend_box_margin", &config.blend_box_margin);
  fields.ReadIfPresent("crop_shift", &config.crop_shift);
  fields.ReadIfPresent("crop_scale", &config.crop_scale);
  fields.ReadIfPresent("rotation_crop_shift", &config.rotation_crop_shift);
  fields.ReadIfPresent("rotation_crop_scale", &config.rotation_crop_scale);
  fields.ReadIfPresent("crop_rotation_deg", &config.crop_rotation_deg);
  fields.ReadIfPresent("detector_zoom", &config.detector_zoom);
  fields.ReadIfPresent("val_fraction", &config.val_fraction);
  fields.ReadIfPresent("cache_images", &config.cache_images);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(config, source);
  return config;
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
  }
  config.schedule.kind = learn::ScheduleKind::kCosine;
  config.schedule.base_learning_rate = 1e-3;
  config.schedule.warmup_steps = std::min<int64_t>(100, config.steps / 10);
  config.schedule.total_steps = config.steps;
  config.schedule.min_learning_rate = 1e-5;
  config.early_stopping.patience = 10;
  return config;
}

json ToJson(const ApeTrainConfig& config) {
  return {{"preset", config.preset},
          {"network", ToJson(config.network)},
          {"loss", ToJson(config.loss)},
          {"data", ToJson(config.data)},
          {"steps", config.steps},
          {"batch_size", config.batch_size},
          {"loader_workers", config.loader_workers},
          {"schedule", learn::ToJson(config.schedule)},
          {"weight_decay", config.weight_decay},
          {"eval_every", config.eval_every},
          {"checkpoint_every", config.checkpoint_every},
          {"early_stopping", learn::ToJson(config.early_stopping)},
          {"seed", config.seed},
          {"device", config.device},
          {"threads", config.threads}};
}

ApeTrainConfig ApeTrainConfigFromJson(const json& document, const std::string& source) {
  const io::JsonFields fields(document, source);
  ApeTrainConfig config = ApeTrainPreset(fields.ValueOr<std::string>("preset", "cpu"));
  if (const json* network = fields.Find("network")) {
    config.network = ApeNetworkConfigFromJson(*network, source + ": network", config.network);
  }
  if (const json* loss = fields.Find("loss")) {
    config.loss = ApeLossWeightsFromJson(*loss, source + ": loss");
  }
  if (const json* data = fields.Find("data")) {
    config.data = ApeDataConfigFromJson(*data, source + ": data");
  }
  const bool steps_given = fields.ReadIfPresent("steps", &config.steps);
  fields.ReadIfPresent("batch_size", &config.batch_size);
  fields.ReadIfPresent("loader_workers", &config.loader_workers);
  if (const json* schedule = fields.Find("schedule")) {
    const bool total_given = schedule->is_object() && schedule->contains("total_steps");
    const bool warmup_given = schedule->is_object() && schedule->contains("warmup_steps");
    config.schedule = learn::LearningRateScheduleConfigFromJson(
        Overlay(learn::ToJson(config.schedule), *schedule, source + ": schedule"),
        source + ": schedule");
    if (!total_given) {
      config.schedule.total_steps = config.steps;
      // As with "steps" alone: the preset's warm-up must fit a shorter run.
      if (!warmup_given) {
        config.schedule.warmup_steps =
            std::min<int64_t>(config.schedule.warmup_steps, std::max<int64_t>(0, config.steps - 1));
      }
    }
  } else if (steps_given) {
    config.schedule.total_steps = config.steps;
    config.schedule.warmup_steps =
        std::min<int64_t>(config.schedule.warmup_steps, std::max<int64_t>(0, config.steps - 1));
  }
  fields.ReadIfPresent("weight_decay", &config.weight_decay);
  if (!fields.ReadIfPresent("eval_every", &config.eval_every)) {
    config.eval_every = std::min(config.eval_every, config.steps);
  }
  fields.ReadIfPresent("checkpoint_every", &config.checkpoint_every);
  if (const json* early = fields.Find("early_stopping")) {
    config.early_stopping = learn::EarlyStoppingConfigFromJson(
        Overlay(learn::ToJson(config.early_stopping), *early, source + ": early_stopping"),
        source + ": early_stopping");
  }
  fields.ReadIfPresent("seed", &config.seed);
  fields.ReadIfPresent("device", &config.device);
  fields.ReadIfPresent("threads", &config.threads);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(config, source);
  return config;
}

}  // namespace graspose::rigid
