// Configuration of the APE pose network and its training (ape_config.h): presets, JSON round
// trips, partial configs over a preset, and the messages of bad configs.
#include "graspose/rigid/ape/ape_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "support/common/error_messages.h"

namespace graspose::rigid {
namespace {

using graspose::testing::MessageOf;
using json = nlohmann::json;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Through text and back, as a config file goes (nlohmann writes doubles with round-trip
// precision, so nothing may change).
json ThroughText(const json& value) { return json::parse(value.dump()); }

// A network config in which every field differs from both presets.
ApeNetworkConfig UnusualNetwork() {
  ApeNetworkConfig config = ApeNetworkPreset("cpu");
  config.detector_width_px = 160;
  config.detector_height_px = 120;
  config.detector.stacks = 2;
  config.detector.depth = 3;
  config.detector.channels = 24;
  config.detector.residuals_per_level = 2;
  config.crop_size_px = 96;
  config.crop_context = 1.7;
  config.mask_outside_box = false;
  config.position.stacks = 3;
  config.position.depth = 2;
  config.position.channels = 10;
  config.position.residuals_per_level = 3;
  config.depth.depth = 34;
  config.depth.base_width = 12;
  config.depth.zero_init_residual = true;
  config.rotation.depth = 50;
  config.rotation.base_width = 6;
  config.rotation_frame = RotationFrame::kCamera;
  config.rotation_crop = RotationCrop::kDepth;
  config.rotation_crop_context = 1.35;
  config.heatmap_sigma = 1.75;
  config.anchor = PoseAnchor::kBoxCentre;
  config.box_depth_weight = 0.25;  // Not the presets' 0.5.
  config.ValidateOrThrow();
  return config;
}

ApeTrainConfig UnusualTrainConfig() {
  ApeTrainConfig config = ApeTrainPreset("cpu");
  config.network = UnusualNetwork();
  config.loss = {0.5, 2.0, 3.25, 0.125};
  config.data.backgrounds_dir = "/data/backgrounds";
  config.data.keep_background_probability = 0.35;
  config.data.procedural_background_probability = 0.4;
  config.data.blend.mask_dilation_px = 3;
  config.data.blend.blend_mode = BlendModeChoice::kMixed;
  config.data.crop_shift = 0.05;
  config.data.crop_scale = 0.2;
  config.data.crop_rotation_deg = 7.5;
  config.data.blend_box_probability = 0.75;
  config.data.blend_box_margin = 0.6;
  config.data.detector_zoom = 1.7;
  config.data.val_fraction = 0.25;
  config.data.cache_images = false;
  config.steps = 777;
  config.batch_size = 12;
  config.loader_workers = 3;
  config.schedule.kind = learn::ScheduleKind::kStep;
  config.schedule.base_learning_rate = 3e-4;
  config.schedule.warmup_steps = 7;
  config.schedule.step_size = 300;
  config.schedule.gamma = 0.3;
  config.schedule.total_steps = 5000;  // Not `steps`: explicit values must survive.
  config.schedule.min_learning_rate = 1e-6;
  config.weight_decay = 1e-4;
  config.eval_every = 111;
  config.checkpoint_every = 222;
  config.early_stopping.patience = 4;
  config.early_stopping.min_delta = 0.01;
  config.seed = 1234567890123;
  config.device = "cuda:1";
  config.threads = 2;
  config.ValidateOrThrow();
  return config;
}

// ---------------------------------------------------------------------------------------------
// Presets

TEST(ApeNetworkPreset, CpuHasTheDocumentedSizes) {
  const ApeNetworkConfig config = ApeNetworkPreset("cpu");
  EXPECT_NO_THROW(config.ValidateOrThrow());
  EXPECT_EQ(config.crop_size_px, 64);
  EXPECT_EQ(config.detector_width_px, 128);
  EXPECT_EQ(config.detector_height_px, 96);
  for (const learn::ResNetConfig& resnet : {config.depth, config.rotation}) {
    EXPECT_EQ(resnet.depth, 18);
    EXPECT_EQ(resnet.base_width, 16);
  }
  EXPECT_EQ(config.depth.input_channels, 4);
  EXPECT_EQ(config.depth.num_outputs, 5);  // Depth and the refined box.
  EXPECT_EQ(config.box_refinements, 1);
  EXPECT_EQ(config.rotation.input_channels, 3);
  EXPECT_EQ(config.rotation.num_outputs, 9);
  EXPECT_EQ(config.detector.num_heatmaps, 3);
  EXPECT_EQ(config.position.num_heatmaps, 1);
  EXPECT_EQ(config.position.stacks, 2);
}

TEST(ApeNetworkPreset, ThesisHasTheDocumentedSizes) {
  const ApeNetworkConfig config = ApeNetworkPreset("thesis");
  EXPECT_NO_THROW(config.ValidateOrThrow());
  EXPECT_EQ(config.crop_size_px, 256);
  EXPECT_EQ(config.detector_width_px, 512);
  EXPECT_EQ(config.detector_height_px, 384);
  for (const learn::ResNetConfig& resnet : {config.depth, config.rotation}) {
    EXPECT_EQ(resnet.depth, 152);
    EXPECT_EQ(resnet.base_width, 64);
  }
  EXPECT_EQ(config.position.stacks, 2);
  EXPECT_EQ(config.position.depth, 4);
  EXPECT_EQ(config.position.channels, 256);
}

TEST(ApeNetworkPreset, NamesListsEveryPresetAndOthersAreRejected) {
  EXPECT_THAT(ApeNetworkPresetNames(), ElementsAre("cpu", "long", "thesis"));
  for (const std::string& name : ApeNetworkPresetNames()) {
    EXPECT_NO_THROW(ApeNetworkPreset(name)) << name;
    const ApeTrainConfig train = ApeTrainPreset(name);
    EXPECT_NO_THROW(train.ValidateOrThrow()) << name;
    EXPECT_EQ(train.preset, name);
    EXPECT_EQ(ToJson(train.network), ToJson(ApeNetworkPreset(name)));
    EXPECT_EQ(train.schedule.total_steps, train.steps) << name;
  }
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ApeNetworkPreset("tiny"); }),
              AllOf(HasSubstr("\"tiny\""), HasSubstr("\"cpu\""), HasSubstr("\"long\""),
                    HasSubstr("\"thesis\"")));
  // "long": the cpu networks for two hours.
  const ApeTrainConfig long_run = ApeTrainPreset("long");
  EXPECT_EQ(long_run.steps, 32000);
  EXPECT_EQ(long_run.eval_every, 500);
  EXPECT_EQ(long_run.early_stopping.patience, 20);
  EXPECT_GT(long_run.steps, 10 * ApeTrainPreset("cpu").steps);
}

TEST(RotationFrame, NamesRoundTripAndUnknownTextIsRejected) {
  for (const RotationFrame frame : {RotationFrame::kCamera, RotationFrame::kViewingRay}) {
    EXPECT_EQ(ParseRotationFrame(RotationFrameName(frame)), frame);
  }
  EXPECT_STREQ(RotationFrameName(RotationFrame::kViewingRay), "viewing_ray");
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] { ParseRotationFrame("object"); }),
      AllOf(HasSubstr("\"object\""), HasSubstr("\"camera\""), HasSubstr("\"viewing_ray\"")));
  EXPECT_EQ(ParseRotationCrop(RotationCropName(RotationCrop::kBox)), RotationCrop::kBox);
  EXPECT_EQ(ParseRotationCrop(RotationCropName(RotationCrop::kDepth)), RotationCrop::kDepth);
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseRotationCrop("disc"); }),
              AllOf(HasSubstr("\"disc\""), HasSubstr("\"box\""), HasSubstr("\"depth\"")));
  EXPECT_EQ(ParsePoseAnchor(PoseAnchorName(PoseAnchor::kOrigin)), PoseAnchor::kOrigin);
  EXPECT_EQ(ParsePoseAnchor("box_centre"), PoseAnchor::kBoxCentre);
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParsePoseAnchor("centre"); }),
              AllOf(HasSubstr("\"centre\""), HasSubstr("\"origin\""), HasSubstr("\"box_centre\"")));
}

// ---------------------------------------------------------------------------------------------
// JSON round trips

TEST(ApeNetworkConfigJson, RoundTripsExactlyWhateverTheBase) {
  const ApeNetworkConfig config = UnusualNetwork();
  const json written = ToJson(config);
  // Every field is written, so the base must not matter.
  for (const char* base : {"cpu", "thesis"}) {
    const ApeNetworkConfig read =
        ApeNetworkConfigFromJson(ThroughText(written), "net.json", ApeNetworkPreset(base));
    EXPECT_EQ(ToJson(read), written) << "base " << base;
    EXPECT_EQ(read.crop_context, config.crop_context);
    EXPECT_EQ(read.heatmap_sigma, config.heatmap_sigma);
    EXPECT_EQ(read.rotation_frame, RotationFrame::kCamera);
    EXPECT_EQ(read.rotation_crop, RotationCrop::kDepth);
    EXPECT_EQ(read.rotation_crop_context, 1.35);
    EXPECT_FALSE(read.mask_outside_box);
    EXPECT_EQ(read.rotation.depth, 50);
    EXPECT_TRUE(read.depth.zero_init_residual);
  }
}

TEST(ApeNetworkConfigJson, PartialJsonKeepsTheBaseValues) {
  const ApeNetworkConfig base = ApeNetworkPreset("cpu");
  const ApeNetworkConfig read = ApeNetworkConfigFromJson(
      json{{"crop_size_px", 96}, {"depth", {{"base_width", 8}}}}, "net.json", base);
  EXPECT_EQ(read.crop_size_px, 96);
  EXPECT_EQ(read.depth.base_width, 8);
  // The rest of "depth" (a nested object) comes from the base too.
  EXPECT_EQ(read.depth.depth, base.depth.depth);
  EXPECT_EQ(read.depth.input_channels, 4);
  EXPECT_EQ(read.depth.num_outputs, 5);
  json expected = ToJson(base);
  expected["crop_size_px"] = 96;
  expected["depth"]["base_width"] = 8;
  EXPECT_EQ(ToJson(read), expected);
}

TEST(ApeLossWeightsJson, RoundTripsExactlyAndKeepsDefaults) {
  const ApeLossWeights weights{0.1, 2.5, 1.0 / 3.0, 0.0};
  const ApeLossWeights read = ApeLossWeightsFromJson(ThroughText(ToJson(weights)), "loss.json");
  EXPECT_EQ(read.alpha, weights.alpha);
  EXPECT_EQ(read.beta, weights.beta);
  EXPECT_EQ(read.gamma, weights.gamma);
  EXPECT_EQ(read.delta, weights.delta);
  const ApeLossWeights partial = ApeLossWeightsFromJson(json{{"gamma", 4.0}}, "loss.json");
  EXPECT_EQ(partial.gamma, 4.0);
  EXPECT_EQ(partial.alpha, ApeLossWeights{}.alpha);
  EXPECT_EQ(partial.delta, ApeLossWeights{}.delta);
}

TEST(ApeDataConfigJson, RoundTripsExactly) {
  const ApeDataConfig config = UnusualTrainConfig().data;
  const json written = ToJson(config);
  const ApeDataConfig read = ApeDataConfigFromJson(ThroughText(written), "data.json");
  EXPECT_EQ(ToJson(read), written);
  EXPECT_EQ(read.backgrounds_dir, "/data/backgrounds");
  EXPECT_EQ(read.blend.mask_dilation_px, 3);
  EXPECT_EQ(read.blend.blend_mode, BlendModeChoice::kMixed);
  EXPECT_FALSE(read.cache_images);
  EXPECT_EQ(read.crop_rotation_deg, 7.5);
  EXPECT_EQ(read.blend_box_probability, 0.75);
  EXPECT_EQ(read.blend_box_margin, 0.6);
  EXPECT_EQ(ToJson(ApeDataConfigFromJson(json::object(), "data.json")), ToJson(ApeDataConfig{}));
}

TEST(ApeTrainConfigJson, RoundTripsExactly) {
  const ApeTrainConfig config = UnusualTrainConfig();
  const json written = ToJson(config);
  const ApeTrainConfig read = ApeTrainConfigFromJson(ThroughText(written), "train.json");
  EXPECT_EQ(ToJson(read), written);
  EXPECT_EQ(read.schedule.total_steps, 5000);
  EXPECT_EQ(read.seed, 1234567890123);
  EXPECT_EQ(read.device, "cuda:1");
  // The thesis preset's own values round trip too.
  const json thesis = ToJson(ApeTrainPreset("thesis"));
  EXPECT_EQ(ToJson(ApeTrainConfigFromJson(ThroughText(thesis), "train.json")), thesis);
}

// ---------------------------------------------------------------------------------------------
// Partial training configs

TEST(ApeTrainConfigJson, EmptyJsonIsTheCpuPreset) {
  EXPECT_EQ(ToJson(ApeTrainConfigFromJson(json::object(), "train.json")),
            ToJson(ApeTrainPreset("cpu")));
}

TEST(ApeTrainConfigJson, PartialNetworkKeepsThePresetsOtherValues) {
  const ApeTrainConfig read =
      ApeTrainConfigFromJson(json{{"network", {{"crop_size_px", 96}}}}, "train.json");
  json expected = ToJson(ApeNetworkPreset("cpu"));
  expected["crop_size_px"] = 96;
  EXPECT_EQ(ToJson(read.network), expected);
  EXPECT_EQ(read.preset, "cpu");
}

TEST(ApeTrainConfigJson, PresetSwitchesTheNetworkAndTheSchedule) {
  const ApeTrainConfig read = ApeTrainConfigFromJson(json{{"preset", "thesis"}}, "train.json");
  EXPECT_EQ(read.preset, "thesis");
  EXPECT_EQ(ToJson(read.network), ToJson(ApeNetworkPreset("thesis")));
  EXPECT_EQ(read.network.rotation.depth, 152);
  EXPECT_EQ(read.steps, ApeTrainPreset("thesis").steps);
  EXPECT_EQ(ToJson(read), ToJson(ApeTrainPreset("thesis")));

  // A partial network applies over the chosen preset, not over "cpu".
  const ApeTrainConfig partial = ApeTrainConfigFromJson(
      json{{"preset", "thesis"}, {"network", {{"crop_context", 1.5}}}}, "train.json");
  EXPECT_EQ(partial.network.crop_size_px, 256);
  EXPECT_EQ(partial.network.crop_context, 1.5);
}

TEST(ApeTrainConfigJson, StepsAloneMakesTheScheduleFollow) {
  const ApeTrainConfig read = ApeTrainConfigFromJson(json{{"steps", 5000}}, "train.json");
  EXPECT_EQ(read.steps, 5000);
  EXPECT_EQ(read.schedule.total_steps, 5000);
  EXPECT_NO_THROW(read.ValidateOrThrow());

  // Fewer steps than the preset's warm-up and evaluation period: both shrink to fit.
  const ApeTrainConfig short_run = ApeTrainConfigFromJson(json{{"steps", 50}}, "train.json");
  EXPECT_EQ(short_run.schedule.total_steps, 50);
  EXPECT_LT(short_run.schedule.warmup_steps, 50);
  EXPECT_LE(short_run.eval_every, 50);

  // An explicit total_steps wins over steps.
  const ApeTrainConfig explicit_total = ApeTrainConfigFromJson(
      json{{"steps", 5000}, {"schedule", {{"total_steps", 9000}}}}, "train.json");
  EXPECT_EQ(explicit_total.schedule.total_steps, 9000);
}

// Regression: a "schedule" object without total_steps made total_steps follow `steps` but kept
// the preset's warm-up of 100 steps, so {"steps": 50, "schedule": {...}} failed with
// "total_steps (50) must be > warmup_steps (100)", a field the file never set (while "steps"
// alone was accepted).
TEST(ApeTrainConfigJson, ScheduleWithoutTotalStepsFollowsShortSteps) {
  const ApeTrainConfig read = ApeTrainConfigFromJson(
      json{{"steps", 50}, {"schedule", {{"base_learning_rate", 2e-3}}}}, "train.json");
  EXPECT_EQ(read.schedule.base_learning_rate, 2e-3);
  EXPECT_EQ(read.schedule.total_steps, 50);
  EXPECT_LT(read.schedule.warmup_steps, 50);
  // An explicit warm-up is the user's choice and is still checked.
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"steps", 50}, {"schedule", {{"warmup_steps", 60}}}},
                                       "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("warmup_steps (60)")));
}

// ---------------------------------------------------------------------------------------------
// Unknown keys

TEST(ApeTrainConfigJson, RejectsUnknownKeysNamingThem) {
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"step", 10}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("unknown field \"step\"")));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"network", {{"crop_sise_px", 96}}}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("network"),
                    HasSubstr("unknown field \"network.crop_sise_px\"")));
  // Two levels down: network.depth.dept.
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] {
        ApeTrainConfigFromJson(json{{"network", {{"depth", {{"dept", 18}}}}}}, "train.json");
      }),
      AllOf(HasSubstr("train.json"), HasSubstr("network"), HasSubstr("depth"),
            HasSubstr("unknown field \"network.depth.dept\"")));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"loss", {{"zeta", 1.0}}}}, "train.json");
              }),
              AllOf(HasSubstr("loss"), HasSubstr("unknown field \"loss.zeta\"")));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] {
        ApeTrainConfigFromJson(json{{"data", {{"blend", {{"mode", "mixed"}}}}}}, "train.json");
      }),
      AllOf(HasSubstr("blend"), HasSubstr("unknown field \"data.blend.mode\"")));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] {
        ApeTrainConfigFromJson(json{{"schedule", {{"kind", "cosine"}, {"totl", 5}}}}, "train.json");
      }),
      AllOf(HasSubstr("schedule"), HasSubstr("unknown field \"schedule.totl\"")));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] {
        ApeTrainConfigFromJson(json{{"early_stopping", {{"patients", 3}}}}, "train.json");
      }),
      AllOf(HasSubstr("early_stopping"), HasSubstr("unknown field \"early_stopping.patients\"")));
}

TEST(ApeTrainConfigJson, RejectsWrongTypes) {
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"steps", "many"}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("\"steps\""), HasSubstr("\"many\"")));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ApeTrainConfigFromJson(json{{"network", 3}}, "train.json");
              }),
              HasSubstr("train.json"));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] { ApeTrainConfigFromJson(json::array(), "train.json"); }),
      HasSubstr("train.json"));
}

// ---------------------------------------------------------------------------------------------
// Bad values

std::string TrainMessage(const json& document) {
  return MessageOf<std::invalid_argument>(
      [&document] { ApeTrainConfigFromJson(document, "train.json"); });
}

TEST(ApeTrainConfigJson, BadValuesNameTheFieldAndValue) {
  EXPECT_THAT(TrainMessage({{"network", {{"crop_size_px", 16}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("crop_size_px (16)")));
  EXPECT_THAT(TrainMessage({{"network", {{"rotation", {{"num_outputs", 3}}}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("rotation.num_outputs (3)")));
  EXPECT_THAT(TrainMessage({{"network", {{"depth", {{"input_channels", 3}}}}}}),
              HasSubstr("depth.input_channels (3)"));
  EXPECT_THAT(TrainMessage({{"network", {{"crop_context", 0.5}}}}),
              HasSubstr("crop_context (0.5)"));
  EXPECT_THAT(TrainMessage({{"network", {{"rotation_crop_context", 0.25}}}}),
              HasSubstr("rotation_crop_context (0.25)"));
  EXPECT_THAT(TrainMessage({{"network", {{"rotation_crop", "disc"}}}}), HasSubstr("\"disc\""));
  EXPECT_THAT(TrainMessage({{"network", {{"heatmap_sigma", 0.0}}}}),
              HasSubstr("heatmap_sigma (0)"));
  EXPECT_THAT(TrainMessage({{"loss", {{"beta", -1.0}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("beta (-1)")));
  EXPECT_THAT(
      TrainMessage(
          {{"loss", {{"alpha", 0}, {"beta", 0}, {"gamma", 0}, {"delta", 0}, {"epsilon", 0}}}}),
      AllOf(HasSubstr("train.json"), HasSubstr("all 0")));
  // A depth network reads the depth alone (1 output) or the depth and the box (5).
  EXPECT_THAT(TrainMessage({{"network", {{"depth", {{"num_outputs", 3}}}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("depth.num_outputs (3)")));
  EXPECT_EQ(ApeTrainConfigFromJson(json{{"network", {{"depth", {{"num_outputs", 1}}}}}}, "t.json")
                .network.depth.num_outputs,
            1);
  EXPECT_THAT(TrainMessage({{"network", {{"box_refinements", 4}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("box_refinements (4)")));
  EXPECT_THAT(TrainMessage({{"steps", 100}, {"eval_every", 500}}),
              AllOf(HasSubstr("train.json"), HasSubstr("eval_every (500)"), HasSubstr("100")));
  EXPECT_THAT(TrainMessage({{"batch_size", 0}}), HasSubstr("batch_size (0)"));
  EXPECT_THAT(TrainMessage({{"data", {{"val_fraction", 0.95}}}}),
              AllOf(HasSubstr("data"), HasSubstr("val_fraction (0.95)")));
  EXPECT_THAT(TrainMessage({{"data", {{"crop_shift", 0.6}}}}), HasSubstr("crop_shift (0.6)"));
  EXPECT_THAT(TrainMessage({{"data", {{"crop_rotation_deg", 200}}}}),
              HasSubstr("crop_rotation_deg (200)"));
  EXPECT_THAT(TrainMessage({{"data", {{"blend_box_probability", 1.5}}}}),
              HasSubstr("blend_box_probability (1.5)"));
  EXPECT_THAT(TrainMessage({{"data", {{"blend_box_margin", -0.1}}}}),
              HasSubstr("blend_box_margin (-0.1)"));
  EXPECT_THAT(TrainMessage({{"data", {{"procedural_background_probability", 1.2}}}}),
              HasSubstr("procedural_background_probability (1.2)"));
  EXPECT_THAT(TrainMessage({{"network", {{"box_depth_weight", -0.5}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("box_depth_weight (-0.5)")));
  EXPECT_THAT(TrainMessage({{"network", {{"anchor", "centre"}}}}),
              AllOf(HasSubstr("\"centre\""), HasSubstr("\"box_centre\"")));
  EXPECT_THAT(TrainMessage({{"preset", "tiny"}}),
              AllOf(HasSubstr("\"tiny\""), HasSubstr("\"cpu\""), HasSubstr("\"thesis\"")));
  EXPECT_THAT(TrainMessage({{"network", {{"rotation_frame", "object"}}}}),
              AllOf(HasSubstr("train.json"), HasSubstr("rotation_frame"), HasSubstr("\"object\""),
                    HasSubstr("\"viewing_ray\"")));
}

TEST(ApeNetworkConfig, RejectsInputsTooSmallForTheHourglassDepth) {
  ApeNetworkConfig config = ApeNetworkPreset("cpu");
  config.position.depth = 5;  // 64 px crops give 16 px heatmaps; depth 5 needs 32.
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&config] { config.ValidateOrThrow(); }),
      AllOf(HasSubstr("crop_size_px (64)"), HasSubstr("position.depth 5"), HasSubstr("128 px")));
  config = ApeNetworkPreset("cpu");
  config.detector_height_px = 40;  // 10 px heatmap rows; depth 2 needs 4: still fine.
  EXPECT_NO_THROW(config.ValidateOrThrow());
  config.detector.depth = 4;  // Needs 16 rows.
  EXPECT_THAT(MessageOf<std::invalid_argument>([&config] { config.ValidateOrThrow(); }),
              AllOf(HasSubstr("detector.depth 4"), HasSubstr("128 x 40")));
}

TEST(ApeLossWeights, RejectsNonFiniteAndNegativeWeights) {
  ApeLossWeights weights;
  weights.gamma = std::numeric_limits<double>::infinity();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&weights] { weights.ValidateOrThrow(); }),
              HasSubstr("gamma (inf)"));
  weights = {0.0, 0.0, 0.0, 1.0};  // One non-zero weight is enough.
  EXPECT_NO_THROW(weights.ValidateOrThrow());
  weights.delta = -0.5;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&weights] { weights.ValidateOrThrow(); }),
              HasSubstr("delta (-0.5)"));
}

}  // namespace
}  // namespace graspose::rigid
