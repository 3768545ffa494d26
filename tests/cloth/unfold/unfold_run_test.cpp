// Runs of many unfolding episodes (unfold_run.h): where a failure's cause is put, and a run on
// two workers, a run on one and a resumed run give the same summary.
#include "graspose/cloth/unfold/unfold_run.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "graspose/io/json_config.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

UnfoldStep Step(CornerType perceived, CornerType exact, CornerType truth) {
  UnfoldStep step;
  step.perceived = {perceived, CornerType::kReal};
  step.exact = {exact, CornerType::kReal};
  step.truth = {truth, CornerType::kReal};
  return step;
}

TEST(UnfoldCauseTest, EachFailureGoesToItsFirstCause) {
  UnfoldEpisode episode;
  episode.perception = UnfoldPerception::kClassifier;
  episode.success = true;
  EXPECT_STREQ(UnfoldCauseName(episode), "none");
  episode.success = false;
  episode.failure = UnfoldFailure::kInitialNotCorner;
  EXPECT_STREQ(UnfoldCauseName(episode), "initial");
  episode.failure = UnfoldFailure::kNotSpread;
  episode.steps = {Step(CornerType::kReal, CornerType::kReal, CornerType::kReal),
                   Step(CornerType::kHem, CornerType::kFoldedBackward, CornerType::kHem)};
  EXPECT_STREQ(UnfoldCauseName(episode), "classifier") << "perceived differs from exact";
  episode.perception = UnfoldPerception::kExactLabels;
  EXPECT_STREQ(UnfoldCauseName(episode), "typing") << "exact differs from the truth";
  episode.steps = {Step(CornerType::kReal, CornerType::kReal, CornerType::kReal)};
  episode.events.unreachable = 1;
  EXPECT_STREQ(UnfoldCauseName(episode), "reach");
  episode.events.unreachable = 0;
  episode.events.missed_grasps = 1;
  EXPECT_STREQ(UnfoldCauseName(episode), "grasp");
  episode.events.missed_grasps = 0;
  EXPECT_STREQ(UnfoldCauseName(episode), "unfold");
  // The extreme baseline types nothing: its failures are never the typing's.
  episode.perception = UnfoldPerception::kLateralExtreme;
  episode.steps = {Step(CornerType::kUnknown, CornerType::kFoldedBackward, CornerType::kHem)};
  EXPECT_STREQ(UnfoldCauseName(episode), "unfold");
  EXPECT_EQ(UnfoldCauseNames().size(), 6u);
}

// A cheap episode: a small cloth seen at a quarter of the Kinect's size, short settles and two
// actions.
UnfoldConfig QuickConfig() {
  UnfoldConfig config;
  config.world.cloth.width_m = 0.27;
  config.world.cloth.height_m = 0.27;
  config.max_actions = 2;
  config.initial_settle_s = 1.0;
  config.action_settle_s = 0.3;
  return config;
}

nlohmann::json WithoutTimes(nlohmann::json summary) {
  summary.erase("mean_wall_s");
  summary.erase("out");
  return summary;
}

TEST(UnfoldRunTest, WorkersAndResumeGiveTheSameSummary) {
  testing::TempDir dir;
  UnfoldRunOptions options;
  options.first_seed = 3;
  options.attempts = 2;
  options.progress = false;
  options.workers = 2;
  const UnfoldConfig config = QuickConfig();
  const nlohmann::json two =
      RunUnfoldEpisodes(config, UnfoldPerception::kExactLabels, nullptr, dir.path() / "a", options);
  EXPECT_EQ(two.at("attempts"), 2);
  EXPECT_EQ(two.at("episodes").size(), 2u);
  EXPECT_EQ(two.at("episodes")[0].at("seed"), 3);
  for (const char* file : {"unfold_config.json", "unfold_summary.json", "episode_3.json",
                           "episode_4.json", "episode_3.png", "episode_4.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "a" / file)) << file;
  }
  options.workers = 1;
  const nlohmann::json one =
      RunUnfoldEpisodes(config, UnfoldPerception::kExactLabels, nullptr, dir.path() / "b", options);
  EXPECT_EQ(WithoutTimes(one), WithoutTimes(two));
  // Resumed: the episodes are read back, not run again (their files are kept as they are).
  const auto written = std::filesystem::last_write_time(dir.path() / "a" / "episode_3.json");
  const nlohmann::json resumed =
      RunUnfoldEpisodes(config, UnfoldPerception::kExactLabels, nullptr, dir.path() / "a", options);
  EXPECT_EQ(std::filesystem::last_write_time(dir.path() / "a" / "episode_3.json"), written);
  EXPECT_EQ(resumed, two);
  EXPECT_THAT(UnfoldSummaryText(two), HasSubstr("perception exact: spread in"));
}

TEST(UnfoldRunTest, BadOptionsNameTheValue) {
  UnfoldRunOptions options;
  options.attempts = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("attempts (0) must be in [1, 100000]"));
  options.attempts = 1;
  options.workers = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("workers (0) must be in [1, 64]"));
}

}  // namespace
}  // namespace graspose::cloth
