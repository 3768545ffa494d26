// Configurations of the learn module's networks, kept free of torch headers so that config
// files can be read, validated and written without compiling against libtorch.
//
// JSON: ToJson() writes every field; XxxFromJson() keeps the in-class default for an absent
// field, rejects unknown keys and validates (see io/json_config.h for the message format).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

namespace graspose::learn {

/// A ResNet (He et al. 2016, torchvision's layout and parameter names) for classification or
/// regression. With base_width 64 and num_outputs 1000 it is exactly torchvision's resnetN.
struct ResNetConfig {
  /// Number of weighted layers: 18 or 34 (basic blocks), 50, 101 or 152 (bottleneck blocks).
  int depth = 18;
  /// Channels of the input image, >= 1: 3 for RGB, 4 for the thesis' RGB + heatmap input.
  int input_channels = 3;
  /// Channels of the stem and of the first stage, in [1, 1024]; the four stages have
  /// base_width * {1, 2, 4, 8} planes. 64 in the thesis and torchvision; 8-32 for CPU presets.
  int base_width = 64;
  /// Outputs of the final linear layer, in [0, 1000000]; 0 means no head: forward() returns
  /// the pooled feature vector (FeatureSize() values per sample).
  int num_outputs = 0;
  /// Initialise the last batch norm of every residual branch to zero so each block starts as
  /// the identity (Goyal et al. 2017; torchvision's zero_init_residual). Default false.
  bool zero_init_residual = false;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// Channels of the pooled feature vector: 8 * base_width for depth 18/34, 32 * base_width for
/// 50/101/152 (bottleneck expansion 4). Throws std::invalid_argument for an invalid config.
int64_t ResNetFeatureSize(const ResNetConfig& config);

/// Names every field of a ResNetConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ResNetConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const ResNetConfig& config);
/// Reads a ResNetConfig; `source` names the file in messages. Throws std::invalid_argument.
ResNetConfig ResNetConfigFromJson(const nlohmann::json& json, const std::string& source);

/// A stacked hourglass network (Newell et al. 2016) that outputs heatmaps at 1/4 of the input
/// resolution, one set per stack for intermediate supervision. The thesis' position network
/// (4.1) has two stacks; we read its "four residual modules" as hourglasses of depth 4 (four
/// down-sampling levels, each with residual modules).
struct HourglassConfig {
  /// Channels of the input image, >= 1 (3 for RGB).
  int input_channels = 3;
  /// Number of stacked hourglasses, in [1, 8]. Thesis: 2.
  int stacks = 2;
  /// Down-sampling levels inside each hourglass, in [1, 7]. The heatmap size (input / 4) must
  /// be at least 2^depth in both directions. Default 4 (Newell et al.).
  int depth = 4;
  /// Feature channels inside the hourglasses, even, in [2, 4096]. Newell et al.: 256; the stem
  /// uses channels / 4 and channels / 2.
  int channels = 256;
  /// Residual modules per level and after each hourglass, in [1, 8]. Newell et al.: 1.
  int residuals_per_level = 1;
  /// Heatmaps predicted per stack (one per keypoint), in [1, 256]. APE: 1 (object centre).
  int num_heatmaps = 1;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a HourglassConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, HourglassConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const HourglassConfig& config);
/// Reads a HourglassConfig; `source` names the file in messages. Throws std::invalid_argument.
HourglassConfig HourglassConfigFromJson(const nlohmann::json& json, const std::string& source);

}  // namespace graspose::learn
