#include "graspose/core/random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace graspose::core {
namespace {

constexpr int kSamples = 200000;
// Standard error of a mean of kSamples draws is ~sigma / 450; 5 standard errors keeps the test
// deterministic-in-practice (it is seeded anyway) while still catching a wrong mapping.
constexpr double kMeanTolerance = 5.0 / 447.0;

TEST(Rng, SameSeedSameSequence) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const double x = a.Uniform01();
    EXPECT_EQ(x, b.Uniform01());
    if (i == 0) {
      EXPECT_NE(x, c.Uniform01());
    }
  }
}

TEST(Rng, KnownFirstValuesArePlatformIndependent) {
  // mt19937_64's 10000th output for the default seed is fixed by the C++ standard; our
  // mapping to [0,1) uses the top 53 bits, so the value below is the same everywhere.
  std::mt19937_64 reference(5489u);
  Rng rng(5489u);
  const uint64_t first = reference();
  EXPECT_EQ(rng.Uniform01(), static_cast<double>(first >> 11) * 0x1.0p-53);
}

TEST(Rng, UniformRangeAndMean) {
  Rng rng(7);
  double sum = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = rng.Uniform(-2.0, 4.0);
    ASSERT_GE(x, -2.0);
    ASSERT_LT(x, 4.0);
    sum += x;
  }
  EXPECT_NEAR(sum / kSamples, 1.0, kMeanTolerance * std::sqrt(3.0));
}

TEST(Rng, NormalMomentsMatch) {
  Rng rng(11);
  double sum = 0, sum_sq = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double x = rng.Normal(3.0, 2.0);
    sum += x;
    sum_sq += x * x;
  }
  const double mean = sum / kSamples;
  const double variance = sum_sq / kSamples - mean * mean;
  EXPECT_NEAR(mean, 3.0, 2.0 * kMeanTolerance);
  EXPECT_NEAR(std::sqrt(variance), 2.0, 0.02);
}

TEST(Rng, UniformIntCoversInclusiveRangeEvenly) {
  Rng rng(3);
  std::vector<int> counts(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const int64_t value = rng.UniformInt(-3, 3);
    ASSERT_GE(value, -3);
    ASSERT_LE(value, 3);
    ++counts[value + 3];
  }
  for (int count : counts) EXPECT_NEAR(count, 10000, 500);
  EXPECT_EQ(rng.UniformInt(5, 5), 5);
  EXPECT_THROW(rng.UniformInt(2, 1), std::invalid_argument);
}

TEST(Rng, ForkIsIndependentOfParentUse) {
  Rng parent(99);
  Rng fork_before = parent.Fork(4);
  for (int i = 0; i < 10; ++i) parent.Uniform01();
  Rng fork_after = parent.Fork(4);
  EXPECT_EQ(fork_before.Uniform01(), fork_after.Uniform01());
  EXPECT_NE(parent.Fork(4).Uniform01(), parent.Fork(5).Uniform01());
}

TEST(Rng, StateRestoresTheExactSequenceWithASpareNormal) {
  Rng rng(17);
  rng.Normal();  // leaves a spare normal sample
  const std::string state = rng.State();
  std::vector<double> expected;
  for (int i = 0; i < 5; ++i) expected.push_back(rng.Normal());
  expected.push_back(rng.Uniform01());
  Rng restored(999);
  restored.SetState(state);
  EXPECT_EQ(restored.seed(), 17u);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(restored.Normal(), expected[i]);
  EXPECT_EQ(restored.Uniform01(), expected[5]);
  EXPECT_THROW(restored.SetState("not a state"), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::core
