// Error statistics (statistics.h): mean, NumPy-style percentiles, empty lists and NaN.
#include "graspose/core/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace graspose::core {
namespace {

TEST(ErrorStats, MatchesHandComputedPercentiles) {
  const ErrorStats stats = ComputeErrorStats({4, 1, 3, 2, 5});
  EXPECT_EQ(stats.count, 5);
  EXPECT_DOUBLE_EQ(stats.mean, 3);
  EXPECT_DOUBLE_EQ(stats.median, 3);
  EXPECT_DOUBLE_EQ(stats.p95, 4.8);  // position 0.95 * 4 = 3.8 between 4 and 5
  EXPECT_DOUBLE_EQ(stats.max, 5);
  EXPECT_EQ(ComputeErrorStats({}).count, 0);
  EXPECT_THROW(ComputeErrorStats({1, std::nan("")}), std::invalid_argument);
}

TEST(ErrorStats, IgnoresTheOrderOfTheValues) {
  const ErrorStats sorted = ComputeErrorStats({0.5, 1, 2, 8});
  const ErrorStats shuffled = ComputeErrorStats({8, 0.5, 2, 1});
  EXPECT_DOUBLE_EQ(shuffled.median, sorted.median);
  EXPECT_DOUBLE_EQ(shuffled.median, 1.5);
  EXPECT_DOUBLE_EQ(shuffled.p95, sorted.p95);
  EXPECT_DOUBLE_EQ(shuffled.p95, 2 + 0.85 * 6);  // position 0.95 * 3 = 2.85 between 2 and 8
}

TEST(BootstrapMeanInterval, HoldsTheMeanRepeatsAndNarrowsWithMoreValues) {
  std::vector<double> few, many;
  for (int i = 0; i < 20; ++i) few.push_back(i % 2 == 0 ? 0.0 : 1.0);
  for (int i = 0; i < 2000; ++i) many.push_back(i % 2 == 0 ? 0.0 : 1.0);
  const MeanInterval a = BootstrapMeanInterval(few);
  EXPECT_DOUBLE_EQ(a.mean, 0.5);
  EXPECT_LT(a.low, 0.5);
  EXPECT_GT(a.high, 0.5);
  // About +-1.96 sqrt(0.25 / n): 0.22 for 20 values, 0.022 for 2000.
  EXPECT_NEAR(a.half_width(), 0.22, 0.05);
  const MeanInterval b = BootstrapMeanInterval(many);
  EXPECT_NEAR(b.half_width(), 0.022, 0.004);
  const MeanInterval again = BootstrapMeanInterval(few);
  EXPECT_EQ(again.low, a.low);
  EXPECT_EQ(again.high, a.high);
  EXPECT_EQ(BootstrapMeanInterval({}).mean, 0.0);
  EXPECT_EQ(BootstrapMeanInterval({3.0, 3.0}).low, 3.0);
  EXPECT_THROW(BootstrapMeanInterval(few, 1.0), std::invalid_argument);
  EXPECT_THROW(BootstrapMeanInterval(few, 0.95, 10), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::core
