#include "graspose/learn/data_loader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A sample: its dataset index and the first number of its generator.
struct Sample {
  int64_t index = 0;
  double value = 0;
};
using Batch = std::vector<Sample>;

Sample MakeSample(int64_t index, core::Rng& rng) { return {index, rng.Uniform01()}; }
Batch Collate(std::vector<Sample> samples) { return samples; }

std::vector<Batch> RunEpoch(DataLoader<Sample, Batch>& loader, int64_t epoch,
                            int64_t first_batch = 0) {
  loader.StartEpoch(epoch, first_batch);
  std::vector<Batch> batches;
  while (std::optional<Batch> batch = loader.Next()) batches.push_back(std::move(*batch));
  return batches;
}

bool SameBatches(const std::vector<Batch>& a, const std::vector<Batch>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != b[i].size()) return false;
    for (size_t j = 0; j < a[i].size(); ++j) {
      if (a[i][j].index != b[i][j].index || a[i][j].value != b[i][j].value) return false;
    }
  }
  return true;
}

DataLoaderConfig Config(int64_t batch_size, int workers, int prefetch) {
  DataLoaderConfig config;
  config.batch_size = batch_size;
  config.num_workers = workers;
  config.prefetch_batches = prefetch;
  return config;
}

TEST(DataLoader, SameBatchesForAnyWorkerCount) {
  constexpr int64_t kSize = 103;
  constexpr uint64_t kSeed = 7;
  DataLoader<Sample, Batch> reference(kSize, kSeed, Config(8, 0, 1), MakeSample, Collate);
  const std::vector<Batch> epoch0 = RunEpoch(reference, 0);
  const std::vector<Batch> epoch1 = RunEpoch(reference, 1);
  ASSERT_EQ(epoch0.size(), 13u);  // ceil(103 / 8)
  EXPECT_EQ(epoch0.back().size(), 7u);
  for (const auto& [workers, prefetch] : std::vector<std::pair<int, int>>{{1, 1}, {3, 2}, {8, 5}}) {
    DataLoader<Sample, Batch> loader(kSize, kSeed, Config(8, workers, prefetch), MakeSample,
                                     Collate);
    EXPECT_TRUE(SameBatches(RunEpoch(loader, 0), epoch0)) << workers << " workers";
    EXPECT_TRUE(SameBatches(RunEpoch(loader, 1), epoch1)) << workers << " workers";
  }
}

TEST(DataLoader, ShardsTogetherMakeTheWholeBatch) {
  // Three ranks' parts of every batch, side by side, are the batch one loader makes: the same
  // indices in the same order with the same generators.
  constexpr int64_t kSize = 50;
  constexpr uint64_t kSeed = 3;
  DataLoaderConfig config = Config(12, 1, 2);
  config.drop_last = true;
  DataLoader<Sample, Batch> whole(kSize, kSeed, config, MakeSample, Collate);
  const std::vector<Batch> expected = RunEpoch(whole, 1);
  ASSERT_EQ(expected.size(), 4u);  // floor(50 / 12)
  std::vector<std::vector<Batch>> parts;
  for (int rank = 0; rank < 3; ++rank) {
    DataLoader<Sample, Batch> shard(kSize, kSeed, config, MakeSample, Collate, DataShard{3, rank});
    parts.push_back(RunEpoch(shard, 1));
    ASSERT_EQ(parts.back().size(), expected.size());
  }
  for (size_t b = 0; b < expected.size(); ++b) {
    Batch joined;
    for (const std::vector<Batch>& rank_batches : parts) {
      EXPECT_EQ(rank_batches[b].size(), 4u);
      joined.insert(joined.end(), rank_batches[b].begin(), rank_batches[b].end());
    }
    EXPECT_TRUE(SameBatches({joined}, {expected[b]})) << "batch " << b;
  }
  // A batch that does not cut evenly, a short last batch, a shard that is not a part.
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] {
                DataLoader<Sample, Batch>(kSize, kSeed, config, MakeSample, Collate, {5, 0});
              }),
              HasSubstr("multiple of the shard count (5)"));
  DataLoaderConfig ragged = config;
  ragged.drop_last = false;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] {
                DataLoader<Sample, Batch>(kSize, kSeed, ragged, MakeSample, Collate, {3, 1});
              }),
              HasSubstr("needs drop_last"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] {
                DataLoader<Sample, Batch>(kSize, kSeed, config, MakeSample, Collate, {3, 3});
              }),
              HasSubstr("shard 3 of 3"));
}

TEST(DataLoader, SampleGeneratorsDependOnlyOnSeedEpochAndIndex) {
  DataLoader<Sample, Batch> loader(20, 3, Config(4, 2, 2), MakeSample, Collate);
  for (const int64_t epoch : {0, 5}) {
    for (const Batch& batch : RunEpoch(loader, epoch)) {
      for (const Sample& sample : batch) {
        EXPECT_EQ(sample.value, SampleRng(3, epoch, sample.index).Uniform01());
      }
    }
  }
  EXPECT_NE(SampleRng(3, 0, 1).Uniform01(), SampleRng(3, 1, 1).Uniform01());
  EXPECT_NE(SampleRng(3, 0, 1).Uniform01(), SampleRng(3, 0, 2).Uniform01());
  EXPECT_NE(SampleRng(3, 0, 1).Uniform01(), SampleRng(4, 0, 1).Uniform01());
}

TEST(DataLoader, EveryEpochVisitsEverySampleOnceInANewOrder) {
  DataLoader<Sample, Batch> loader(50, 11, Config(6, 2, 3), MakeSample, Collate);
  std::vector<std::vector<int64_t>> orders;
  for (int64_t epoch = 0; epoch < 3; ++epoch) {
    std::vector<int64_t> order;
    for (const Batch& batch : RunEpoch(loader, epoch)) {
      for (const Sample& sample : batch) order.push_back(sample.index);
    }
    std::vector<int64_t> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    ASSERT_EQ(sorted.size(), 50u);
    for (int64_t i = 0; i < 50; ++i) EXPECT_EQ(sorted[static_cast<size_t>(i)], i);
    EXPECT_EQ(order, EpochOrder(50, 11, epoch, true));
    orders.push_back(order);
  }
  EXPECT_NE(orders[0], orders[1]);
  EXPECT_NE(orders[1], orders[2]);
}

TEST(DataLoader, UnshuffledAndDropLast) {
  DataLoaderConfig config = Config(4, 2, 2);
  config.shuffle = false;
  config.drop_last = true;
  DataLoader<Sample, Batch> loader(10, 1, config, MakeSample, Collate);
  EXPECT_EQ(loader.batches_per_epoch(), 2);
  const std::vector<Batch> batches = RunEpoch(loader, 0);
  ASSERT_EQ(batches.size(), 2u);
  EXPECT_EQ(batches[1][3].index, 7);
  EXPECT_EQ(loader.BatchIndices(0), (std::vector<int64_t>{0, 1, 2, 3}));
  DataLoader<Sample, Batch> none(3, 1, config, MakeSample, Collate);
  EXPECT_EQ(none.batches_per_epoch(), 0);
  EXPECT_TRUE(RunEpoch(none, 0).empty());
}

TEST(DataLoader, ResumingMidEpochGivesTheRemainingBatches) {
  DataLoader<Sample, Batch> loader(40, 9, Config(5, 3, 2), MakeSample, Collate);
  const std::vector<Batch> full = RunEpoch(loader, 2);
  const std::vector<Batch> rest = RunEpoch(loader, 2, 3);
  EXPECT_TRUE(SameBatches(rest, std::vector<Batch>(full.begin() + 3, full.end())));
  EXPECT_TRUE(RunEpoch(loader, 2, loader.batches_per_epoch()).empty());
  EXPECT_THROW(loader.StartEpoch(2, loader.batches_per_epoch() + 1), std::invalid_argument);
  EXPECT_THROW(loader.StartEpoch(-1), std::invalid_argument);
}

TEST(DataLoader, NeverMoreThanPrefetchBatchesAhead) {
  constexpr int kPrefetch = 3;
  std::atomic<int> collated{0};
  DataLoader<Sample, Batch> loader(64, 1, Config(2, 4, kPrefetch), MakeSample,
                                   [&](std::vector<Sample> samples) {
                                     ++collated;
                                     return samples;
                                   });
  loader.StartEpoch(0);
  int consumed = 0;
  while (std::optional<Batch> batch = loader.Next()) {
    ++consumed;
    // A slow consumer lets the workers run as far ahead as they may.
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    EXPECT_LE(collated.load() - consumed, kPrefetch);
  }
  EXPECT_EQ(consumed, 32);
  EXPECT_EQ(collated.load(), 32);
}

TEST(DataLoader, SampleErrorsReachTheConsumerWithTheIndex) {
  for (const int workers : {0, 1, 4}) {
    DataLoaderConfig config = Config(4, workers, 2);
    config.shuffle = false;
    DataLoader<Sample, Batch> loader(
        40, 1, config,
        [](int64_t index, core::Rng& rng) {
          if (index == 13) throw std::runtime_error("cannot decode image 13.png");
          return MakeSample(index, rng);
        },
        Collate);
    loader.StartEpoch(0);
    // Batches 0..2 (samples 0..11) arrive; batch 3 holds sample 13.
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(loader.Next().has_value()) << workers;
    EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { loader.Next(); }),
                AllOf(HasSubstr("data loader: sample 13 (epoch 0, batch 3)"),
                      HasSubstr("cannot decode image 13.png")))
        << workers << " workers";
    EXPECT_FALSE(loader.Next().has_value()) << "the failed epoch is over";
    // A new epoch runs again (and fails at the same place).
    loader.StartEpoch(1);
    EXPECT_TRUE(loader.Next().has_value());
  }
}

TEST(DataLoader, ErrorKindsAreKeptAndCollateErrorsNamed) {
  DataLoader<Sample, Batch> bad_argument(
      8, 1, Config(4, 2, 2),
      [](int64_t, core::Rng&) -> Sample { throw std::invalid_argument("bad field"); }, Collate);
  bad_argument.StartEpoch(0);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { bad_argument.Next(); }),
              HasSubstr("bad field"));
  DataLoader<Sample, Batch> bad_collate(
      8, 1, Config(4, 2, 2), MakeSample,
      [](std::vector<Sample>) -> Batch { throw std::runtime_error("shapes differ"); });
  bad_collate.StartEpoch(0);
  EXPECT_THAT(LearnMessageOf<std::runtime_error>([&] { bad_collate.Next(); }),
              AllOf(HasSubstr("collating batch 0 (epoch 0)"), HasSubstr("shapes differ")));
}

TEST(DataLoader, StopsCleanlyWithWorkersWaitingOrBusy) {
  // Destroy loaders mid-epoch with a full queue and with workers inside a slow sample call;
  // the destructor must join them (a hang here fails the test by timeout).
  for (int round = 0; round < 5; ++round) {
    DataLoader<Sample, Batch> loader(
        1000, 1, Config(2, 4, 2),
        [](int64_t index, core::Rng& rng) {
          std::this_thread::sleep_for(std::chrono::microseconds(200));
          return MakeSample(index, rng);
        },
        Collate);
    loader.StartEpoch(0);
    ASSERT_TRUE(loader.Next().has_value());
    if (round % 2 == 1) loader.StartEpoch(1);  // Restart mid-epoch too.
  }
  DataLoader<Sample, Batch> never_started(10, 1, Config(2, 2, 2), MakeSample, Collate);
  EXPECT_FALSE(never_started.Next().has_value());
}

TEST(DataLoader, ValidatesArgumentsAndConfig) {
  using Loader = DataLoader<Sample, Batch>;
  const auto make = [](int64_t size, const DataLoaderConfig& config, Loader::SampleFn sample) {
    Loader loader(size, 1, config, std::move(sample), Collate);
  };
  EXPECT_THROW(make(0, Config(2, 1, 1), MakeSample), std::invalid_argument);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { make(10, Config(0, 1, 1), MakeSample); }),
              HasSubstr("batch_size (0)"));
  EXPECT_THROW(make(10, Config(2, -1, 1), MakeSample), std::invalid_argument);
  EXPECT_THROW(make(10, Config(2, 1, 0), MakeSample), std::invalid_argument);
  EXPECT_THROW(make(10, Config(2, 1, 1), nullptr), std::invalid_argument);
}

TEST(DataLoaderConfig, JsonRoundTrip) {
  DataLoaderConfig config = Config(32, 6, 8);
  config.shuffle = false;
  config.drop_last = true;
  EXPECT_EQ(ToJson(DataLoaderConfigFromJson(ToJson(config), "test")), ToJson(config));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                DataLoaderConfigFromJson({{"workers", 2}}, "train.json");
              }),
              AllOf(HasSubstr("train.json"), HasSubstr("workers")));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                DataLoaderConfigFromJson({{"prefetch_batches", 0}}, "train.json");
              }),
              HasSubstr("prefetch_batches (0)"));
}

TEST(EpochOrder, IsAReproduciblePermutation) {
  EXPECT_EQ(EpochOrder(30, 5, 2, true), EpochOrder(30, 5, 2, true));
  EXPECT_NE(EpochOrder(30, 5, 2, true), EpochOrder(30, 6, 2, true));
  EXPECT_EQ(EpochOrder(4, 5, 2, false), (std::vector<int64_t>{0, 1, 2, 3}));
  std::vector<int64_t> order = EpochOrder(30, 5, 2, true);
  std::sort(order.begin(), order.end());
  EXPECT_EQ(order, EpochOrder(30, 5, 2, false));
  EXPECT_TRUE(EpochOrder(0, 5, 0, true).empty());
  EXPECT_THROW(EpochOrder(-1, 5, 0, true), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::learn
