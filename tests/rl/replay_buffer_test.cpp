// The replay buffer: the ring, uniform and seeded sampling, bytes for checkpoints.
#include "graspose/rl/replay_buffer.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace graspose::rl {
namespace {

using ::testing::HasSubstr;

ReplayBuffer Filled(int64_t capacity, int count) {
  ReplayBuffer buffer(capacity, 2, 1);
  for (int i = 0; i < count; ++i) {
    const float x = static_cast<float>(i);
    buffer.Add({x, -x}, {x / 10.0f}, x * 2.0, {x + 1.0f, -x - 1.0f}, i % 3 == 0);
  }
  return buffer;
}

TEST(ReplayBuffer, StoresTransitionsAndOverwritesTheOldestWhenFull) {
  ReplayBuffer buffer = Filled(4, 6);  // rows hold 4, 5, 2, 3
  EXPECT_EQ(buffer.size(), 4);
  const TransitionBatch batch = buffer.Gather({0, 1, 2, 3});
  EXPECT_EQ(batch.observation, (std::vector<float>{4, -4, 5, -5, 2, -2, 3, -3}));
  EXPECT_EQ(batch.next_observation, (std::vector<float>{5, -5, 6, -6, 3, -3, 4, -4}));
  EXPECT_EQ(batch.reward, (std::vector<float>{8, 10, 4, 6}));
  EXPECT_EQ(batch.terminated, (std::vector<float>{0, 0, 0, 1}));
  EXPECT_FLOAT_EQ(batch.action[1], 0.5f);
}

TEST(ReplayBuffer, SamplingIsUniformAndDeterministicForASeed) {
  const ReplayBuffer buffer = Filled(10, 10);
  core::Rng a(5), b(5);
  EXPECT_EQ(buffer.SampleIndices(64, a), buffer.SampleIndices(64, b));
  core::Rng rng(11);
  std::vector<int> counts(10, 0);
  const int draws = 100000;
  for (const int64_t index : buffer.SampleIndices(draws, rng)) ++counts[index];
  // Chi-square with 9 degrees of freedom; 27.9 is its 99.9% quantile.
  double chi2 = 0.0;
  for (const int count : counts) chi2 += std::pow(count - draws / 10.0, 2) / (draws / 10.0);
  EXPECT_LT(chi2, 27.9);
  // Only filled rows are drawn.
  const ReplayBuffer partial = Filled(10, 3);
  for (const int64_t index : partial.SampleIndices(1000, rng)) EXPECT_LT(index, 3);
}

TEST(ReplayBuffer, BytesRoundTripAndBadBytesAreNamed) {
  const ReplayBuffer buffer = Filled(8, 5);
  const std::string bytes = buffer.ToBytes();
  const ReplayBuffer read = ReplayBuffer::FromBytes(bytes, "replay.bin");
  EXPECT_EQ(read.size(), 5);
  EXPECT_EQ(read.capacity(), 8);
  EXPECT_EQ(read.Gather({0, 1, 2, 3, 4}).next_observation,
            buffer.Gather({0, 1, 2, 3, 4}).next_observation);
  ReplayBuffer extended = ReplayBuffer::FromBytes(bytes, "replay.bin");
  ReplayBuffer original = Filled(8, 5);
  extended.Add({9, 9}, {0.1f}, 1.0, {9, 9}, false);
  original.Add({9, 9}, {0.1f}, 1.0, {9, 9}, false);
  EXPECT_EQ(extended.ToBytes(), original.ToBytes());
  try {
    ReplayBuffer::FromBytes(bytes.substr(0, bytes.size() - 3), "run/replay.bin");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("run/replay.bin: the replay buffer is truncated"));
  }
  EXPECT_THROW(ReplayBuffer::FromBytes("not a buffer at all, really", "x"), std::runtime_error);
}

TEST(ReplayBuffer, BadSizesAreNamed) {
  EXPECT_THROW(ReplayBuffer(0, 2, 1), std::invalid_argument);
  ReplayBuffer buffer(4, 2, 1);
  core::Rng rng(1);
  EXPECT_THROW(buffer.SampleIndices(1, rng), std::invalid_argument);
  try {
    buffer.Add({1.0f}, {0.0f}, 0.0, {1.0f, 2.0f}, false);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("the observation has 1 values, expected 2"));
  }
}

}  // namespace
}  // namespace graspose::rl
