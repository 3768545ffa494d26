// The one thread pool of graspose: a fixed set of worker threads running queued tasks, with
// futures for results (capture's frame pipeline) and a blocking parallel-for (augment's
// variants). Workers are started once and reused; nothing here is specific to a pipeline.
#pragma once

#include <cstddef>
#include <exception>
#include <functional>
#include <future>
#include <memory>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace graspose::core {

/// A fixed set of threads running queued tasks in FIFO order. Not copyable or movable.
/// The destructor discards the tasks that have not started (their futures report
/// std::future_errc::broken_promise), waits for the running ones and joins the threads.
class ThreadPool {
 public:
  /// Starts `threads` worker threads (>= 0; 0 makes a pool whose ParallelFor() runs on the
  /// calling thread only and whose Submit() is an error). Throws std::invalid_argument if < 0.
  explicit ThreadPool(int threads);
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  ~ThreadPool();

  /// Queues `work` (a callable taking no argument) and returns the future of its result; an
  /// exception thrown by `work` is stored in the future. Throws core::InternalError on a pool
  /// without threads (the task would never run).
  template <typename Work>
  std::future<std::invoke_result_t<Work>> Submit(Work work) {
    using Result = std::invoke_result_t<Work>;
    auto task = std::make_shared<std::packaged_task<Result()>>(std::move(work));
    std::future<Result> future = task->get_future();
    Enqueue([task] { (*task)(); });
    return future;
  }

  /// Runs work(i) for every i in [0, jobs) on the pool's threads and the calling thread, each
  /// index once, and returns when all have finished. Every job runs even when some throw; the
  /// first failure in index order is then rethrown. Must not be called from a pool task.
  template <typename Work>
  void ParallelFor(std::size_t jobs, const Work& work) {
    std::vector<std::exception_ptr> errors(jobs);
    RunIndexed(jobs, [&](std::size_t i) {
      try {
        work(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
    for (const std::exception_ptr& error : errors) {
      if (error) std::rethrow_exception(error);
    }
  }

  /// The number of worker threads.
  int size() const { return static_cast<int>(threads_.size()); }

 private:
  struct State;
  void Enqueue(std::function<void()> task);
  // Runs job(i) for i in [0, jobs) on min(jobs - 1, size()) workers and the caller; `job`
  // must not throw.
  void RunIndexed(std::size_t jobs, const std::function<void(std::size_t)>& job);

  std::shared_ptr<State> state_;
  std::vector<std::thread> threads_;
};

}  // namespace graspose::core
