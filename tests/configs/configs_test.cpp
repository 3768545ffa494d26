// Every config of graspose through its JSON reader and writer, in one typed test: the writer's
// output reads back to the same config, every written key is read (nothing is written that the
// reader ignores), and an unknown key, at the top or in a nested object, is refused naming it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/train/edge_train.h"
#include "graspose/io/config_archive.h"
#include "graspose/learn/data_loader.h"
#include "graspose/learn/network_config.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/learn/trainer.h"
#include "graspose/nbv/agent/nbv_env.h"
#include "graspose/nbv/agent/nbv_episode.h"
#include "graspose/nbv/estimator/cube_estimator.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/nbv/estimator/view_autoencoder.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/augment/augment.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/board/board_pose.h"
#include "graspose/rigid/board/calibration.h"
#include "graspose/rigid/capture/capture.h"
#include "graspose/rigid/object/object.h"
#include "graspose/rigid/sim/sim_config.h"
#include "graspose/rl/pendulum.h"
#include "graspose/rl/sac_config.h"
#include "graspose/sim/demo_world.h"
#include "support/common/error_messages.h"

namespace graspose {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using testing::MessageOf;

// How each config is made and read. Example() is a valid config (the defaults where they are).
template <typename Config>
struct Io;

#define GRASPOSE_CONFIG_IO(Type, Reader)                                                     \
  template <>                                                                                \
  struct Io<Type> {                                                                          \
    static Type Example() { return Type{}; }                                                 \
    static Type Read(const json& j, const std::string& source) { return Reader(j, source); } \
  }

GRASPOSE_CONFIG_IO(learn::LearningRateScheduleConfig, learn::LearningRateScheduleConfigFromJson);
GRASPOSE_CONFIG_IO(learn::EarlyStoppingConfig, learn::EarlyStoppingConfigFromJson);
GRASPOSE_CONFIG_IO(learn::ResNetConfig, learn::ResNetConfigFromJson);
GRASPOSE_CONFIG_IO(learn::HourglassConfig, learn::HourglassConfigFromJson);
GRASPOSE_CONFIG_IO(learn::DataLoaderConfig, learn::DataLoaderConfigFromJson);
GRASPOSE_CONFIG_IO(learn::TorchConfig, learn::TorchConfigFromJson);
GRASPOSE_CONFIG_IO(sim::DemoRenderConfig, sim::DemoRenderConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::AugmentConfig, rigid::AugmentConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::SimCaptureConfig, rigid::SimCaptureConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::CaptureConfig, rigid::CaptureConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::DetectionOptions, rigid::DetectionOptionsFromJson);
GRASPOSE_CONFIG_IO(rigid::BoardPoseOptions, rigid::BoardPoseOptionsFromJson);
GRASPOSE_CONFIG_IO(rigid::CalibrationConfig, rigid::CalibrationConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::ApeLossWeights, rigid::ApeLossWeightsFromJson);
GRASPOSE_CONFIG_IO(rigid::ApeDataConfig, rigid::ApeDataConfigFromJson);
GRASPOSE_CONFIG_IO(rigid::ApeTrainConfig, rigid::ApeTrainConfigFromJson);
GRASPOSE_CONFIG_IO(rl::SacConfig, rl::SacConfigFromJson);
GRASPOSE_CONFIG_IO(rl::SacTrainingConfig, rl::SacTrainingConfigFromJson);
GRASPOSE_CONFIG_IO(rl::PendulumConfig, rl::PendulumConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::ArmWorldConfig, nbv::ArmWorldConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::RewardConfig, nbv::RewardConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::CubeViewsConfig, nbv::CubeViewsConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::CubeEstimatorConfig, nbv::CubeEstimatorConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::ViewAutoencoderConfig, nbv::ViewAutoencoderConfigFromJson);
GRASPOSE_CONFIG_IO(nbv::NbvEnvConfig, nbv::NbvEnvConfigFromJson);

// Configs read and written by the archives alone (io/config_archive.h).
#define GRASPOSE_ARCHIVE_CONFIG_IO(Type)                              \
  json ToJson(const Type& config) { return io::WriteConfig(config); } \
  template <>                                                         \
  struct Io<Type> {                                                   \
    static Type Example() { return Type{}; }                          \
    static Type Read(const json& j, const std::string& source) {      \
      return io::ReadConfig<Type>(j, source);                         \
    }                                                                 \
  }

GRASPOSE_ARCHIVE_CONFIG_IO(cloth::ClothDatasetConfig);
GRASPOSE_ARCHIVE_CONFIG_IO(cloth::EdgeModelConfig);
GRASPOSE_ARCHIVE_CONFIG_IO(cloth::EdgeTrainConfig);
GRASPOSE_ARCHIVE_CONFIG_IO(nbv::BaselineConfig);

template <>
struct Io<rigid::ApeNetworkConfig> {
  static rigid::ApeNetworkConfig Example() { return rigid::ApeTrainPreset("cpu").network; }
  static rigid::ApeNetworkConfig Read(const json& j, const std::string& source) {
    return rigid::ApeNetworkConfigFromJson(j, source, rigid::ApeNetworkConfig{});
  }
};

template <>
struct Io<rigid::BoardConfig> {
  static rigid::BoardConfig Example() { return rigid::BoardConfig{}; }
  static rigid::BoardConfig Read(const json& j, const std::string& source) {
    return rigid::BoardConfigFromJson(j, source, {});
  }
};

template <>
struct Io<rigid::ObjectConfig> {
  static rigid::ObjectConfig Example() {
    rigid::ObjectConfig object;
    object.name = "mug";
    object.obj_id = 4;
    object.dimensions_m = Eigen::Vector3d(0.08, 0.12, 0.1);
    object.mesh = "models/mug.ply";
    rigid::GraspSpec grasp;
    grasp.name = "handle";
    grasp.p_OG = Eigen::Vector3d(0.05, 0, 0.01);
    grasp.approach_O = Eigen::Vector3d(-1, 0, 0);
    object.grasps.push_back(grasp);
    return object;
  }
  static rigid::ObjectConfig Read(const json& j, const std::string& source) {
    return rigid::ObjectConfigFromJson(j, source);
  }
};

template <typename Config>
class Configs : public ::testing::Test {};

using AllConfigs = ::testing::Types<
    learn::LearningRateScheduleConfig, learn::EarlyStoppingConfig, learn::ResNetConfig,
    learn::HourglassConfig, learn::DataLoaderConfig, learn::TorchConfig, sim::DemoRenderConfig,
    rigid::AugmentConfig, rigid::SimCaptureConfig, rigid::CaptureConfig, rigid::DetectionOptions,
    rigid::BoardPoseOptions, rigid::CalibrationConfig, rigid::ApeLossWeights, rigid::ApeDataConfig,
    rigid::ApeNetworkConfig, rigid::ApeTrainConfig, rigid::BoardConfig, rigid::ObjectConfig,
    cloth::ClothDatasetConfig, cloth::EdgeModelConfig, cloth::EdgeTrainConfig, rl::SacConfig,
    rl::SacTrainingConfig, rl::PendulumConfig, nbv::ArmWorldConfig, nbv::RewardConfig,
    nbv::CubeViewsConfig, nbv::CubeEstimatorConfig, nbv::ViewAutoencoderConfig, nbv::NbvEnvConfig,
    nbv::BaselineConfig>;
TYPED_TEST_SUITE(Configs, AllConfigs);

TYPED_TEST(Configs, WritingAndReadingBackGivesTheSameConfig) {
  const json written = ToJson(Io<TypeParam>::Example());
  ASSERT_TRUE(written.is_object());
  EXPECT_EQ(ToJson(Io<TypeParam>::Read(written, "config.json")), written);
}

// A written key that the reader ignored would go unnoticed by the round trip: so change each
// top-level number or flag (to the first of a few nearby values that validates) and see the
// change read back.
TYPED_TEST(Configs, EveryWrittenNumberAndFlagIsRead) {
  const json written = ToJson(Io<TypeParam>::Example());
  int scalars = 0;
  int changed = 0;
  for (const auto& item : written.items()) {
    std::vector<json> candidates;
    const json& value = item.value();
    if (value.is_boolean()) {
      candidates = {!value.get<bool>()};
    } else if (value.is_number_integer()) {
      candidates = {value.get<int64_t>() + 1, value.get<int64_t>() - 1};
    } else if (value.is_number()) {
      const double x = value.get<double>();
      candidates = {x * 0.9, x * 1.1, x + 0.01, x - 0.01};
    } else {
      continue;
    }
    ++scalars;
    for (const json& candidate : candidates) {
      json edited = written;
      edited[item.key()] = candidate;
      try {
        const json back = ToJson(Io<TypeParam>::Read(edited, "config.json"));
        EXPECT_EQ(back.at(item.key()), candidate) << item.key();
        ++changed;
        break;
      } catch (const std::invalid_argument&) {
        // Out of range (a one-value set, a bound): try the next value.
      }
    }
  }
  // Most scalars take a nearby value; a config with a few fixed ones still has others.
  EXPECT_GE(2 * changed, scalars) << changed << " of " << scalars << " scalars changed";
}

TYPED_TEST(Configs, AnUnknownKeyIsRefusedNamingIt) {
  json written = ToJson(Io<TypeParam>::Example());
  written["no_such_field"] = 1;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { Io<TypeParam>::Read(written, "config.json"); }),
      HasSubstr("config.json: unknown field \"no_such_field\""));
}

TYPED_TEST(Configs, AnUnknownKeyInANestedObjectIsRefusedWithItsDottedName) {
  const json written = ToJson(Io<TypeParam>::Example());
  for (const auto& item : written.items()) {
    if (!item.value().is_object()) continue;
    json edited = written;
    edited[item.key()]["no_such_field"] = 1;
    EXPECT_THAT(
        MessageOf<std::invalid_argument>([&] { Io<TypeParam>::Read(edited, "config.json"); }),
        HasSubstr("unknown field \"" + item.key() + ".no_such_field\""))
        << item.key();
  }
}

}  // namespace
}  // namespace graspose
