#include "graspose/learn/network_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>

#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

TEST(ResNetConfig, DefaultsAreValidAndMatchTheThesis) {
  const ResNetConfig config;
  EXPECT_NO_THROW(config.ValidateOrThrow());
  EXPECT_EQ(config.base_width, 64);
  EXPECT_EQ(config.input_channels, 3);
}

TEST(ResNetConfig, JsonRoundTripKeepsEveryField) {
  ResNetConfig config;
  config.depth = 152;
  config.input_channels = 4;
  config.base_width = 16;
  config.num_outputs = 9;
  config.zero_init_residual = true;
  const ResNetConfig back = ResNetConfigFromJson(ToJson(config), "test");
  EXPECT_EQ(back.depth, 152);
  EXPECT_EQ(back.input_channels, 4);
  EXPECT_EQ(back.base_width, 16);
  EXPECT_EQ(back.num_outputs, 9);
  EXPECT_TRUE(back.zero_init_residual);
  EXPECT_EQ(ToJson(back), ToJson(config));
}

TEST(ResNetConfig, AbsentFieldsKeepDefaults) {
  const ResNetConfig config = ResNetConfigFromJson({{"depth", 50}}, "test");
  EXPECT_EQ(config.depth, 50);
  EXPECT_EQ(config.base_width, ResNetConfig{}.base_width);
}

TEST(ResNetConfig, RejectsUnknownKeysAndBadValuesNamingThem) {
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                ResNetConfigFromJson({{"dept", 18}}, "net.json");
              }),
              AllOf(HasSubstr("net.json"), HasSubstr("dept")));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                ResNetConfigFromJson({{"depth", 20}}, "net.json");
              }),
              AllOf(HasSubstr("net.json"), HasSubstr("depth (20)"), HasSubstr("18, 34")));
  ResNetConfig config;
  config.input_channels = 0;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("input_channels (0)"));
  config = ResNetConfig{};
  config.base_width = 0;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("base_width (0)"));
  config = ResNetConfig{};
  config.num_outputs = -1;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("num_outputs (-1)"));
}

TEST(ResNetConfig, FeatureSizeFollowsBlockType) {
  ResNetConfig config;
  for (const int depth : {18, 34}) {
    config.depth = depth;
    EXPECT_EQ(ResNetFeatureSize(config), 512);
  }
  for (const int depth : {50, 101, 152}) {
    config.depth = depth;
    EXPECT_EQ(ResNetFeatureSize(config), 2048);
  }
  config.base_width = 8;
  EXPECT_EQ(ResNetFeatureSize(config), 256);
}

TEST(HourglassConfig, DefaultsAreTheThesisNetwork) {
  const HourglassConfig config;
  EXPECT_NO_THROW(config.ValidateOrThrow());
  EXPECT_EQ(config.stacks, 2);
  EXPECT_EQ(config.depth, 4);
  EXPECT_EQ(config.num_heatmaps, 1);
}

TEST(HourglassConfig, JsonRoundTripAndValidation) {
  HourglassConfig config;
  config.input_channels = 4;
  config.stacks = 3;
  config.depth = 2;
  config.channels = 32;
  config.residuals_per_level = 2;
  config.num_heatmaps = 5;
  EXPECT_EQ(ToJson(HourglassConfigFromJson(ToJson(config), "test")), ToJson(config));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                HourglassConfigFromJson({{"channels", 33}}, "hg.json");
              }),
              AllOf(HasSubstr("hg.json"), HasSubstr("channels (33)"), HasSubstr("even")));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                HourglassConfigFromJson({{"stacks", 0}}, "hg.json");
              }),
              HasSubstr("stacks (0)"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                HourglassConfigFromJson({{"levels", 4}}, "hg.json");
              }),
              HasSubstr("levels"));
}

}  // namespace
}  // namespace graspose::learn
