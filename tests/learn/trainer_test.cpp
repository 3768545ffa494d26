#include "graspose/learn/trainer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

// Schedules are a few flops of double arithmetic; 1e-15 relative covers cos() rounding.
constexpr double kRelative = 1e-15;

LearningRateScheduleConfig Schedule(ScheduleKind kind) {
  LearningRateScheduleConfig config;
  config.kind = kind;
  config.base_learning_rate = 0.1;
  return config;
}

TEST(LearningRateSchedule, ConstantAndWarmup) {
  LearningRateScheduleConfig config = Schedule(ScheduleKind::kConstant);
  EXPECT_EQ(LearningRateSchedule(config).At(0), 0.1);
  EXPECT_EQ(LearningRateSchedule(config).At(1000000), 0.1);
  config.warmup_steps = 4;
  const LearningRateSchedule schedule(config);
  EXPECT_DOUBLE_EQ(schedule.At(0), 0.025);
  EXPECT_DOUBLE_EQ(schedule.At(1), 0.05);
  EXPECT_DOUBLE_EQ(schedule.At(3), 0.1);
  EXPECT_EQ(schedule.At(4), 0.1);
  EXPECT_THROW(schedule.At(-1), std::invalid_argument);
}

TEST(LearningRateSchedule, StepDecaysAtBoundariesAfterWarmup) {
  LearningRateScheduleConfig config = Schedule(ScheduleKind::kStep);
  config.step_size = 10;
  config.gamma = 0.5;
  config.warmup_steps = 5;
  const LearningRateSchedule schedule(config);
  EXPECT_EQ(schedule.At(5), 0.1);    // First step after warm-up: t = 0.
  EXPECT_EQ(schedule.At(14), 0.1);   // t = 9.
  EXPECT_EQ(schedule.At(15), 0.05);  // t = 10.
  EXPECT_EQ(schedule.At(35), 0.0125);
}

TEST(LearningRateSchedule, CosineFromBaseToMinimum) {
  LearningRateScheduleConfig config = Schedule(ScheduleKind::kCosine);
  config.total_steps = 110;
  config.warmup_steps = 10;
  config.min_learning_rate = 0.02;
  const LearningRateSchedule schedule(config);
  EXPECT_NEAR(schedule.At(10), 0.1, 0.1 * kRelative);
  EXPECT_NEAR(schedule.At(60), 0.06, 0.1 * kRelative);  // Half way: (base + min) / 2.
  EXPECT_NEAR(schedule.At(110), 0.02, 0.1 * kRelative);
  EXPECT_NEAR(schedule.At(5000), 0.02, 0.1 * kRelative);
  for (int64_t step = 11; step <= 110; ++step) EXPECT_LT(schedule.At(step), schedule.At(step - 1));
}

TEST(LearningRateSchedule, ConfigValidationAndJson) {
  LearningRateScheduleConfig config = Schedule(ScheduleKind::kStep);
  config.warmup_steps = 7;
  config.step_size = 30;
  config.gamma = 0.3;
  config.total_steps = 500;
  config.min_learning_rate = 0.001;
  const LearningRateScheduleConfig back =
      LearningRateScheduleConfigFromJson(ToJson(config), "test");
  EXPECT_EQ(ToJson(back), ToJson(config));
  EXPECT_EQ(back.kind, ScheduleKind::kStep);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                LearningRateScheduleConfigFromJson({{"kind", "linear"}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("\"linear\""), HasSubstr("cosine")));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                LearningRateScheduleConfigFromJson({{"base_learning_rate", 0.0}}, "train.json");
              }),
              HasSubstr("base_learning_rate (0)"));
  LearningRateScheduleConfig cosine = Schedule(ScheduleKind::kCosine);
  cosine.total_steps = 10;
  cosine.warmup_steps = 10;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { LearningRateSchedule{cosine}; }),
              HasSubstr("total_steps (10) must be > warmup_steps (10)"));
  cosine.warmup_steps = 0;
  cosine.min_learning_rate = 1.0;
  EXPECT_THROW(LearningRateSchedule{cosine}, std::invalid_argument);
  EXPECT_THROW(LearningRateScheduleConfigFromJson({{"gama", 0.1}}, "x"), std::invalid_argument);
}

TEST(EarlyStopping, StopsAfterPatienceEvaluationsWithoutImprovement) {
  EarlyStoppingConfig config;
  config.patience = 3;
  config.min_delta = 0.01;
  EarlyStopping stopping(config);
  EXPECT_TRUE(stopping.Update(1.0, 100));
  EXPECT_TRUE(stopping.Update(0.5, 200));
  EXPECT_FALSE(stopping.Update(0.495, 300));  // Better, but by less than min_delta.
  EXPECT_FALSE(stopping.Update(NAN, 400));    // Never an improvement.
  EXPECT_FALSE(stopping.ShouldStop());
  EXPECT_FALSE(stopping.Update(0.6, 500));
  EXPECT_TRUE(stopping.ShouldStop());
  EXPECT_EQ(stopping.best_value(), 0.5);
  EXPECT_EQ(stopping.best_step(), 200);
  EXPECT_EQ(stopping.evaluations_since_best(), 3);
  EXPECT_TRUE(stopping.Update(0.1, 600));  // An improvement resets the count.
  EXPECT_FALSE(stopping.ShouldStop());
}

TEST(EarlyStopping, MaximizeAndNonFiniteFirstValues) {
  EarlyStoppingConfig config;
  config.patience = 1;
  config.maximize = true;
  EarlyStopping stopping(config);
  EXPECT_FALSE(stopping.Update(INFINITY, 1));
  EXPECT_TRUE(std::isnan(stopping.best_value()));
  EXPECT_EQ(stopping.best_step(), -1);
  EXPECT_TRUE(stopping.Update(0.7, 2));
  EXPECT_TRUE(stopping.Update(0.8, 3));
  EXPECT_FALSE(stopping.Update(0.75, 4));
  EXPECT_TRUE(stopping.ShouldStop());
}

TEST(EarlyStopping, StateRoundTripContinuesTheCount) {
  EarlyStoppingConfig config;
  config.patience = 3;
  EarlyStopping original(config);
  original.Update(1.0, 10);
  original.Update(2.0, 20);
  EarlyStopping resumed(config);
  resumed.RestoreState(original.State());
  EXPECT_EQ(resumed.best_value(), 1.0);
  EXPECT_EQ(resumed.best_step(), 10);
  EXPECT_EQ(resumed.evaluations_since_best(), 1);
  resumed.Update(1.5, 30);
  EXPECT_FALSE(resumed.ShouldStop());
  resumed.Update(1.5, 40);
  EXPECT_TRUE(resumed.ShouldStop());
  // The state before any finite value, and malformed states.
  EarlyStopping fresh(config);
  EarlyStopping copy(config);
  copy.RestoreState(fresh.State());
  EXPECT_EQ(copy.best_step(), -1);
  EXPECT_THROW(copy.RestoreState({{"best_step", 3}, {"evaluations_since_best", 0}}),
               std::invalid_argument);
  EXPECT_THROW(
      copy.RestoreState({{"best_step", 3}, {"evaluations_since_best", 0}, {"best_value", nullptr}}),
      std::invalid_argument);
  EXPECT_THROW(
      copy.RestoreState({{"best_step", 3}, {"evaluations_since_best", -1}, {"best_value", 1.0}}),
      std::invalid_argument);
}

TEST(EarlyStoppingConfig, ValidationAndJson) {
  EarlyStoppingConfig config;
  config.patience = 4;
  config.min_delta = 0.5;
  config.maximize = true;
  EXPECT_EQ(ToJson(EarlyStoppingConfigFromJson(ToJson(config), "x")), ToJson(config));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                EarlyStoppingConfigFromJson({{"patience", 0}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("patience (0)")));
  EXPECT_THROW(EarlyStoppingConfigFromJson({{"min_delta", -1.0}}, "x"), std::invalid_argument);
}

TEST(CheckLossFinite, MessagesNameTheStepAndTheLastGoodCheckpoint) {
  EXPECT_NO_THROW(CheckLossFinite(0.25, 5, "run/model"));
  EXPECT_EQ(LearnMessageOf<NonFiniteLossError>([] { CheckLossFinite(NAN, 120, "run/model"); }),
            "loss became NaN at step 120; the last good checkpoint is kept in \"run/model\"");
  EXPECT_EQ(LearnMessageOf<std::runtime_error>([] { CheckLossFinite(INFINITY, 3, "m"); }),
            "loss became +inf at step 3; the last good checkpoint is kept in \"m\"");
  EXPECT_EQ(LearnMessageOf<NonFiniteLossError>([] { CheckLossFinite(-INFINITY, 0, ""); }),
            "loss became -inf at step 0; no checkpoint has been written yet");
}

TEST(CheckLossFinite, NamedLossesReportTheFirstBadOne) {
  EXPECT_NO_THROW(CheckLossesFinite({{"depth", 0.1}, {"rotation", 0.2}}, 1, "m"));
  EXPECT_EQ(LearnMessageOf<NonFiniteLossError>([] {
              CheckLossesFinite({{"depth", 0.1}, {"rotation", NAN}, {"total", NAN}}, 9, "m");
            }),
            "loss \"rotation\" became NaN at step 9; the last good checkpoint is kept in \"m\"");
}

}  // namespace
}  // namespace graspose::learn
