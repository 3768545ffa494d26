// A small multi-threaded batch prefetcher.
//
// Worker threads call a user function for each sample and a collate function for each batch,
// and hand the batches to the consumer in order through a bounded queue. Reproducible: sample
// `index` of epoch `e` is always made with the generator core::Rng(seed).Fork(e).Fork(index)
// and the epoch's order depends only on (seed, e), so the batches are the same for any number
// of workers, and a run resumed mid-epoch (StartEpoch(e, first_batch)) sees the same batches.
//
//   DataLoader<Sample, Batch> loader(dataset.size(), seed, config,
//       [&](int64_t index, core::Rng& rng) { return dataset.Load(index, rng); },
//       [](std::vector<Sample> samples) { return Stack(std::move(samples)); });
//   for (int64_t epoch = 0; epoch < epochs; ++epoch) {
//     loader.StartEpoch(epoch);
//     while (std::optional<Batch> batch = loader.Next()) Train(*batch);
//   }
//
// Header-only template over Sample and Batch on top of internal::PrefetchEngine (threads,
// ordering, back-pressure and errors), and free of torch: Batch may hold tensors or anything
// movable.
#pragma once

#include <algorithm>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "graspose/core/error.h"
#include "graspose/core/random.h"

namespace graspose::learn {

/// How a DataLoader batches and prefetches. Every field has a working default.
struct DataLoaderConfig {
  /// Samples per batch, in [1, 1000000]. Default 16.
  int64_t batch_size = 16;
  /// Worker threads, in [0, 256]; 0 makes each batch in the consumer's thread inside Next()
  /// (for debugging). Default 2.
  int num_workers = 2;
  /// Finished or in-progress batches allowed ahead of the consumer, in [1, 1024]. Default 4.
  int prefetch_batches = 4;
  /// Visit the samples in a new random order every epoch (else 0, 1, 2, ...). Default true.
  bool shuffle = true;
  /// Drop the last, smaller batch of an epoch. Default false.
  bool drop_last = false;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// The part of every batch a loader makes, for data-parallel training (learn/distributed.h):
/// each batch of batch_size samples is cut into `count` equal, consecutive parts and the loader
/// makes part `index`. The order and the samples' generators stay those of the whole batch, so
/// the parts of all ranks together are the batch one loader would make.
struct DataShard {
  /// Parts per batch, >= 1; batch_size must be a multiple, and drop_last must be set when
  /// count > 1 (a short last batch does not cut evenly).
  int count = 1;
  /// This loader's part, in [0, count).
  int index = 0;
};

/// Names every field of a DataLoaderConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, DataLoaderConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const DataLoaderConfig& config);
/// Reads a DataLoaderConfig. Throws std::invalid_argument naming `source` and the field.
DataLoaderConfig DataLoaderConfigFromJson(const nlohmann::json& json, const std::string& source);

/// The dataset order of epoch `epoch`: 0..dataset_size-1, shuffled when `shuffle` by
/// Fisher-Yates with a generator derived from (seed, epoch) alone (a separate stream from the
/// per-sample generators). Throws std::invalid_argument if dataset_size < 0 or epoch < 0.
std::vector<int64_t> EpochOrder(int64_t dataset_size, uint64_t seed, int64_t epoch, bool shuffle);

/// The generator of sample `index` in epoch `epoch`: core::Rng(seed).Fork(epoch).Fork(index).
core::Rng SampleRng(uint64_t seed, int64_t epoch, int64_t index);

namespace internal {

/// Runs produce(batch, slot) for batches [first, end) on worker threads, at most `capacity`
/// ahead of the consumer, and hands them out in order. Slots are in [0, capacity): a worker
/// writes its batch into slot batch % capacity, which the consumer has released before. The
/// first exception of a batch is stored and rethrown when the consumer reaches that batch.
class PrefetchEngine {
 public:
  /// produce(batch, slot) makes batch `batch` into `slot`; called concurrently from workers.
  using ProduceFn = std::function<void(int64_t batch, int slot)>;

  /// `num_workers` >= 0 (0: produce inside WaitNext), `capacity` >= 1.
  PrefetchEngine(int num_workers, int capacity);
  PrefetchEngine(const PrefetchEngine&) = delete;
  PrefetchEngine& operator=(const PrefetchEngine&) = delete;
  /// Stops and joins the workers (finishing the batches they are making).
  ~PrefetchEngine();

  /// Stops any previous run, then starts producing batches [first, end).
  void Start(int64_t first, int64_t end, ProduceFn produce);
  /// Waits for the next batch in order and returns its slot, or nullopt after the last one.
  /// Rethrows the exception of a failed batch (then the run is over: further calls return
  /// nullopt until the next Start).
  std::optional<int> WaitNext();
  /// Marks the slot returned by the last WaitNext() as free.
  void Release();
  /// Stops the workers and waits for them (also called by Start and the destructor).
  void Stop();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace internal

/// Loads batches of Sample, collated into Batch, in the background. Not thread-safe itself:
/// one consumer thread calls StartEpoch() and Next(). `sample` and `collate` are called
/// concurrently from the worker threads and must be thread-safe (the Rng they get is their
/// own). A worker using libtorch shares the process' intra-op thread pool; keep per-sample
/// tensor work small or lower the worker count.
template <typename Sample, typename Batch>
class DataLoader {
 public:
  /// Makes sample `index` (in [0, dataset_size)) with its own generator.
  using SampleFn = std::function<Sample(int64_t index, core::Rng& rng)>;
  /// Turns the samples of one batch, in batch order, into a Batch.
  using CollateFn = std::function<Batch(std::vector<Sample> samples)>;

  /// A loader over `dataset_size` (>= 1) samples that makes part `shard` of every batch.
  /// Throws std::invalid_argument for an invalid config or shard, dataset_size < 1, or empty
  /// functions. Nothing runs before StartEpoch().
  DataLoader(int64_t dataset_size, uint64_t seed, const DataLoaderConfig& config, SampleFn sample,
             CollateFn collate, DataShard shard = {})
      : dataset_size_(dataset_size),
        seed_(seed),
        config_(Validated(config)),
        shard_(shard),
        sample_(std::move(sample)),
        collate_(std::move(collate)),
        slots_(static_cast<size_t>(config_.prefetch_batches)),
        engine_(config_.num_workers, config_.prefetch_batches) {
    GRASPOSE_CHECK_ARG(dataset_size_ >= 1,
                       "DataLoader: dataset_size (" << dataset_size_ << ") must be >= 1");
    GRASPOSE_CHECK_ARG(sample_ && collate_,
                       "DataLoader: the sample and collate functions must "
                       "be set");
    GRASPOSE_CHECK_ARG(shard_.count >= 1 && shard_.index >= 0 && shard_.index < shard_.count,
                       "DataLoader: shard " << shard_.index << " of " << shard_.count
                                            << " is not a part of the batch");
    GRASPOSE_CHECK_ARG(config_.batch_size % shard_.count == 0,
                       "DataLoader: batch_size (" << config_.batch_size
                                                  << ") must be a multiple of the shard count ("
                                                  << shard_.count << ")");
    GRASPOSE_CHECK_ARG(shard_.count == 1 || config_.drop_last,
                       "DataLoader: a batch cut into " << shard_.count
                                                       << " parts needs drop_last (a short last "
                                                          "batch does not cut evenly)");
  }
  DataLoader(const DataLoader&) = delete;
  DataLoader& operator=(const DataLoader&) = delete;
  /// Stops and joins the workers.
  ~DataLoader() { engine_.Stop(); }

  /// Batches in one epoch: ceil(dataset_size / batch_size), or floor with drop_last (then 0
  /// when dataset_size < batch_size).
  int64_t batches_per_epoch() const {
    const int64_t full = dataset_size_ / config_.batch_size;
    return config_.drop_last || dataset_size_ % config_.batch_size == 0 ? full : full + 1;
  }

  /// Starts epoch `epoch` (>= 0) at batch `first_batch` (in [0, batches_per_epoch()]; > 0 to
  /// resume mid-epoch), stopping the current epoch's work first. Throws std::invalid_argument
  /// for out-of-range arguments.
  void StartEpoch(int64_t epoch, int64_t first_batch = 0) {
    GRASPOSE_CHECK_ARG(epoch >= 0, "DataLoader::StartEpoch: epoch (" << epoch << ") must be >= 0");
    GRASPOSE_CHECK_ARG(first_batch >= 0 && first_batch <= batches_per_epoch(),
                       "DataLoader::StartEpoch: first_batch (" << first_batch << ") must be in [0, "
                                                               << batches_per_epoch() << "]");
    engine_.Stop();
    epoch_ = epoch;
    order_ = EpochOrder(dataset_size_, seed_, epoch, config_.shuffle);
    for (std::optional<Batch>& slot : slots_) slot.reset();
    engine_.Start(first_batch, batches_per_epoch(),
                  [this](int64_t batch, int slot) { Produce(batch, slot); });
  }

  /// The next batch of the current epoch, or nullopt after its last batch (or before the first
  /// StartEpoch). Throws, once, the error of a sample or collate call: std::runtime_error (or
  /// std::invalid_argument / core::InternalError, keeping the original kind) with
  /// "data loader: sample 17 (epoch 2, batch 3): <original message>"; the epoch then ends.
  std::optional<Batch> Next() {
    const std::optional<int> slot = engine_.WaitNext();
    if (!slot.has_value()) return std::nullopt;
    std::optional<Batch> batch = std::move(slots_[static_cast<size_t>(*slot)]);
    slots_[static_cast<size_t>(*slot)].reset();
    engine_.Release();
    return batch;
  }

  /// The dataset indices of this loader's part of batch `batch` of the current epoch, in order
  /// (empty before the first StartEpoch). Throws std::invalid_argument if `batch` is out of
  /// range.
  std::vector<int64_t> BatchIndices(int64_t batch) const {
    GRASPOSE_CHECK_ARG(batch >= 0 && batch < batches_per_epoch(),
                       "DataLoader::BatchIndices: batch (" << batch << ") must be in [0, "
                                                           << batches_per_epoch() << ")");
    if (order_.empty()) return {};
    const int64_t part = config_.batch_size / shard_.count;
    const int64_t begin = batch * config_.batch_size + shard_.index * part;
    const int64_t end =
        std::min(shard_.count == 1 ? begin + config_.batch_size : begin + part, dataset_size_);
    return std::vector<int64_t>(order_.begin() + begin, order_.begin() + end);
  }

  /// The configuration.
  const DataLoaderConfig& config() const { return config_; }
  /// The part of every batch this loader makes.
  const DataShard& shard() const { return shard_; }
  /// Samples in the dataset.
  int64_t dataset_size() const { return dataset_size_; }

 private:
  static const DataLoaderConfig& Validated(const DataLoaderConfig& config) {
    config.ValidateOrThrow();
    return config;
  }

  // Runs on a worker: makes every sample of `batch`, collates them into `slot`.
  void Produce(int64_t batch, int slot) {
    const std::vector<int64_t> indices = BatchIndices(batch);
    std::vector<Sample> samples;
    samples.reserve(indices.size());
    for (const int64_t index : indices) {
      core::Rng rng = SampleRng(seed_, epoch_, index);
      try {
        samples.push_back(sample_(index, rng));
      } catch (...) {
        RethrowWithContext("sample " + std::to_string(index) + " (epoch " + std::to_string(epoch_) +
                           ", batch " + std::to_string(batch) + ")");
      }
    }
    try {
      slots_[static_cast<size_t>(slot)].emplace(collate_(std::move(samples)));
    } catch (...) {
      RethrowWithContext("collating batch " + std::to_string(batch) + " (epoch " +
                         std::to_string(epoch_) + ")");
    }
  }

  // Rethrows the exception in flight with "data loader: <where>: " before its message,
  // keeping invalid_argument and InternalError apart from other errors.
  [[noreturn]] static void RethrowWithContext(const std::string& where) {
    const std::string prefix = "data loader: " + where + ": ";
    try {
      throw;
    } catch (const core::InternalError& error) {
      throw core::InternalError(prefix + error.what());
    } catch (const std::invalid_argument& error) {
      throw std::invalid_argument(prefix + error.what());
    } catch (const std::exception& error) {
      throw std::runtime_error(prefix + error.what());
    } catch (...) {
      throw std::runtime_error(prefix + "unknown exception");
    }
  }

  int64_t dataset_size_;
  uint64_t seed_;
  DataLoaderConfig config_;
  DataShard shard_;
  SampleFn sample_;
  CollateFn collate_;
  int64_t epoch_ = 0;
  std::vector<int64_t> order_;
  std::vector<std::optional<Batch>> slots_;
  internal::PrefetchEngine engine_;  // Last: its workers use the members above.
};

}  // namespace graspose::learn
