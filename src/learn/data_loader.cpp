#include "graspose/learn/data_loader.h"

#include <condition_variable>
#include <mutex>
#include <thread>

#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::learn {
namespace {

// Separates the shuffling generator from the per-sample ones derived from the same seed.
constexpr uint64_t kShuffleStream = 0x53485546464C4531ULL;  // "SHUFFLE1"

}  // namespace

void DataLoaderConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(batch_size >= 1 && batch_size <= 1000000,
                     "DataLoaderConfig: batch_size (" << batch_size << ") must be in [1, 1000000]");
  GRASPOSE_CHECK_ARG(num_workers >= 0 && num_workers <= 256,
                     "DataLoaderConfig: num_workers (" << num_workers << ") must be in [0, 256]");
  GRASPOSE_CHECK_ARG(
      prefetch_batches >= 1 && prefetch_batches <= 1024,
      "DataLoaderConfig: prefetch_batches (" << prefetch_batches << ") must be in [1, 1024]");
}

template <typename Archive>
void Serialize(Archive& a, DataLoaderConfig& c) {
  a.Field("batch_size", c.batch_size);
  a.Field("num_workers", c.num_workers);
  a.Field("prefetch_batches", c.prefetch_batches);
  a.Field("shuffle", c.shuffle);
  a.Field("drop_last", c.drop_last);
}
GRASPOSE_INSTANTIATE_SERIALIZE(DataLoaderConfig);

nlohmann::json ToJson(const DataLoaderConfig& config) { return io::WriteConfig(config); }

DataLoaderConfig DataLoaderConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<DataLoaderConfig>(json, source);
}

std::vector<int64_t> EpochOrder(int64_t dataset_size, uint64_t seed, int64_t epoch, bool shuffle) {
  GRASPOSE_CHECK_ARG(dataset_size >= 0 && epoch >= 0, "EpochOrder: dataset_size ("
                                                          << dataset_size << ") and epoch ("
                                                          << epoch << ") must be >= 0");
  std::vector<int64_t> order(static_cast<size_t>(dataset_size));
  for (int64_t i = 0; i < dataset_size; ++i) order[static_cast<size_t>(i)] = i;
  if (!shuffle) return order;
  // Fisher-Yates with core::Rng::UniformInt, which (unlike std::shuffle) is the same on every
  // standard library.
  core::Rng rng =
      core::Rng(core::MixSeed(seed) ^ kShuffleStream).Fork(static_cast<uint64_t>(epoch));
  for (int64_t i = dataset_size - 1; i > 0; --i) {
    const int64_t j = rng.UniformInt(0, i);
    std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(j)]);
  }
  return order;
}

core::Rng SampleRng(uint64_t seed, int64_t epoch, int64_t index) {
  return core::Rng(seed).Fork(static_cast<uint64_t>(epoch)).Fork(static_cast<uint64_t>(index));
}

namespace internal {

namespace {

enum class SlotStatus { kEmpty, kReady, kFailed };

}  // namespace

struct PrefetchEngine::State {
  int num_workers = 0;
  int capacity = 1;
  std::mutex mutex;
  std::condition_variable changed;
  ProduceFn produce;
  int64_t next_to_claim = 0;    // Next batch a worker takes.
  int64_t next_to_consume = 0;  // Batch the consumer waits for or holds.
  int64_t end = 0;
  bool stopping = false;
  bool finished = false;  // A failure was delivered: the run is over.
  std::vector<SlotStatus> status;
  std::vector<std::exception_ptr> errors;
  std::vector<std::thread> workers;

  int SlotOf(int64_t batch) const { return static_cast<int>(batch % capacity); }

  void WorkerLoop() {
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      changed.wait(lock, [&] {
        return stopping || next_to_claim >= end || next_to_claim < next_to_consume + capacity;
      });
      if (stopping || next_to_claim >= end) return;
      const int64_t batch = next_to_claim++;
      const int slot = SlotOf(batch);
      lock.unlock();
      std::exception_ptr error;
      try {
        produce(batch, slot);
      } catch (...) {
        error = std::current_exception();
      }
      lock.lock();
      status[static_cast<size_t>(slot)] = error ? SlotStatus::kFailed : SlotStatus::kReady;
      errors[static_cast<size_t>(slot)] = error;
      changed.notify_all();
    }
  }
};

PrefetchEngine::PrefetchEngine(int num_workers, int capacity) : state_(std::make_unique<State>()) {
  GRASPOSE_CHECK_ARG(num_workers >= 0 && capacity >= 1,
                     "PrefetchEngine: num_workers (" << num_workers << ") must be >= 0 and "
                                                     << "capacity (" << capacity << ") >= 1");
  state_->num_workers = num_workers;
  state_->capacity = capacity;
  state_->status.assign(static_cast<size_t>(capacity), SlotStatus::kEmpty);
  state_->errors.assign(static_cast<size_t>(capacity), nullptr);
}

PrefetchEngine::~PrefetchEngine() { Stop(); }

void PrefetchEngine::Stop() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stopping = true;
  }
  state_->changed.notify_all();
  for (std::thread& worker : state_->workers) worker.join();
  state_->workers.clear();
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->status.assign(state_->status.size(), SlotStatus::kEmpty);
  state_->errors.assign(state_->errors.size(), nullptr);
  state_->next_to_claim = state_->next_to_consume = state_->end = 0;
}

void PrefetchEngine::Start(int64_t first, int64_t end, ProduceFn produce) {
  Stop();
  GRASPOSE_CHECK_ARG(first >= 0 && first <= end,
                     "PrefetchEngine::Start: batches [" << first << ", " << end << ") are invalid");
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->produce = std::move(produce);
    state_->next_to_claim = state_->next_to_consume = first;
    state_->end = end;
    state_->stopping = false;
    state_->finished = false;
  }
  const int threads =
      static_cast<int>(std::min<int64_t>(state_->num_workers, std::max<int64_t>(0, end - first)));
  for (int i = 0; i < threads; ++i) state_->workers.emplace_back([this] { state_->WorkerLoop(); });
}

std::optional<int> PrefetchEngine::WaitNext() {
  State& state = *state_;
  std::unique_lock<std::mutex> lock(state.mutex);
  if (state.finished || state.next_to_consume >= state.end) return std::nullopt;
  const int64_t batch = state.next_to_consume;
  const int slot = state.SlotOf(batch);
  if (state.num_workers == 0) {
    lock.unlock();
    try {
      state.produce(batch, slot);
    } catch (...) {
      lock.lock();
      state.finished = true;
      throw;
    }
    return slot;
  }
  state.changed.wait(lock,
                     [&] { return state.status[static_cast<size_t>(slot)] != SlotStatus::kEmpty; });
  if (state.status[static_cast<size_t>(slot)] == SlotStatus::kFailed) {
    const std::exception_ptr error = state.errors[static_cast<size_t>(slot)];
    state.finished = true;
    state.stopping = true;
    lock.unlock();
    state.changed.notify_all();
    std::rethrow_exception(error);
  }
  return slot;
}

void PrefetchEngine::Release() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    const size_t slot = static_cast<size_t>(state_->SlotOf(state_->next_to_consume));
    state_->status[slot] = SlotStatus::kEmpty;
    state_->errors[slot] = nullptr;
    ++state_->next_to_consume;
  }
  state_->changed.notify_all();
}

}  // namespace internal
}  // namespace graspose::learn
