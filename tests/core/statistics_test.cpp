// Error statistics (statistics.h): mean, NumPy-style percentiles, empty lists and NaN.
#include "graspose/core/statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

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

}  // namespace
}  // namespace graspose::core
