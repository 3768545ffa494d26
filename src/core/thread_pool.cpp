#include "graspose/core/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "graspose/core/error.h"

namespace graspose::core {

struct ThreadPool::State {
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<std::function<void()>> tasks;
  bool stopping = false;

  void Loop() {
    while (true) {
      std::function<void()> task;
      {
        std::unique_lock<std::mutex> lock(mutex);
        wake.wait(lock, [this] { return stopping || !tasks.empty(); });
        if (stopping) return;
        task = std::move(tasks.front());
        tasks.pop_front();
      }
      task();
    }
  }
};

ThreadPool::ThreadPool(int threads) : state_(std::make_shared<State>()) {
  GRASPOSE_CHECK_ARG(threads >= 0, "thread pool size (" << threads << ") must be >= 0");
  threads_.reserve(static_cast<std::size_t>(threads));
  for (int i = 0; i < threads; ++i) threads_.emplace_back([state = state_] { state->Loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stopping = true;
    // Destroying a queued packaged_task breaks its promise: the future reports it.
    state_->tasks.clear();
  }
  state_->wake.notify_all();
  for (std::thread& thread : threads_) thread.join();
}

void ThreadPool::Enqueue(std::function<void()> task) {
  GRASPOSE_CHECK_INTERNAL(!threads_.empty(), "Submit() on a thread pool without threads");
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->tasks.push_back(std::move(task));
  }
  state_->wake.notify_one();
}

void ThreadPool::RunIndexed(std::size_t jobs, const std::function<void(std::size_t)>& job) {
  if (jobs == 0) return;
  std::atomic<std::size_t> next{0};
  const auto claim_all = [&] {
    for (std::size_t i = next++; i < jobs; i = next++) job(i);
  };
  const std::size_t helpers = std::min(jobs - 1, threads_.size());
  std::vector<std::future<void>> done;
  done.reserve(helpers);
  for (std::size_t t = 0; t < helpers; ++t) done.push_back(Submit(claim_all));
  claim_all();
  for (std::future<void>& helper : done) helper.get();
}

}  // namespace graspose::core
