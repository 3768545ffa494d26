#include "graspose/learn/network_config.h"

#include <stdexcept>

#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::learn {
namespace {

constexpr int kMaxInputChannels = 1024;
constexpr int kMaxResNetWidth = 1024;
constexpr int kMaxOutputs = 1000000;

void CheckField(bool ok, const char* config, const char* field, int value, const char* range) {
  GRASPOSE_CHECK_ARG(ok, config << ": " << field << " (" << value << ") must be " << range);
}

}  // namespace

void ResNetConfig::ValidateOrThrow() const {
  CheckField(depth == 18 || depth == 34 || depth == 50 || depth == 101 || depth == 152,
             "ResNetConfig", "depth", depth, "one of 18, 34, 50, 101, 152");
  CheckField(input_channels >= 1 && input_channels <= kMaxInputChannels, "ResNetConfig",
             "input_channels", input_channels, "in [1, 1024]");
  CheckField(base_width >= 1 && base_width <= kMaxResNetWidth, "ResNetConfig", "base_width",
             base_width, "in [1, 1024]");
  CheckField(num_outputs >= 0 && num_outputs <= kMaxOutputs, "ResNetConfig", "num_outputs",
             num_outputs, "in [0, 1000000] (0: no head, return features)");
}

int64_t ResNetFeatureSize(const ResNetConfig& config) {
  config.ValidateOrThrow();
  const int64_t expansion = config.depth >= 50 ? 4 : 1;
  return 8 * static_cast<int64_t>(config.base_width) * expansion;
}

template <typename Archive>
void Serialize(Archive& a, ResNetConfig& c) {
  a.Field("depth", c.depth);
  a.Field("input_channels", c.input_channels);
  a.Field("base_width", c.base_width);
  a.Field("num_outputs", c.num_outputs);
  a.Field("zero_init_residual", c.zero_init_residual);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ResNetConfig);

nlohmann::json ToJson(const ResNetConfig& config) { return io::WriteConfig(config); }

ResNetConfig ResNetConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<ResNetConfig>(json, source);
}

void HourglassConfig::ValidateOrThrow() const {
  CheckField(input_channels >= 1 && input_channels <= kMaxInputChannels, "HourglassConfig",
             "input_channels", input_channels, "in [1, 1024]");
  CheckField(stacks >= 1 && stacks <= 8, "HourglassConfig", "stacks", stacks, "in [1, 8]");
  CheckField(depth >= 1 && depth <= 7, "HourglassConfig", "depth", depth, "in [1, 7]");
  CheckField(channels >= 2 && channels <= 4096 && channels % 2 == 0, "HourglassConfig", "channels",
             channels, "even and in [2, 4096]");
  CheckField(residuals_per_level >= 1 && residuals_per_level <= 8, "HourglassConfig",
             "residuals_per_level", residuals_per_level, "in [1, 8]");
  CheckField(num_heatmaps >= 1 && num_heatmaps <= 256, "HourglassConfig", "num_heatmaps",
             num_heatmaps, "in [1, 256]");
}

template <typename Archive>
void Serialize(Archive& a, HourglassConfig& c) {
  a.Field("input_channels", c.input_channels);
  a.Field("stacks", c.stacks);
  a.Field("depth", c.depth);
  a.Field("channels", c.channels);
  a.Field("residuals_per_level", c.residuals_per_level);
  a.Field("num_heatmaps", c.num_heatmaps);
}
GRASPOSE_INSTANTIATE_SERIALIZE(HourglassConfig);

nlohmann::json ToJson(const HourglassConfig& config) { return io::WriteConfig(config); }

HourglassConfig HourglassConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<HourglassConfig>(json, source);
}

}  // namespace graspose::learn
