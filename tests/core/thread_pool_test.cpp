// The thread pool (thread_pool.h): futures for submitted work, a parallel-for that runs every
// index once and rethrows the first failure in index order, and a pool of no threads.
#include "graspose/core/thread_pool.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "graspose/core/error.h"

namespace graspose::core {
namespace {

TEST(ThreadPool, SubmitReturnsTheResultAndTheException) {
  ThreadPool pool(2);
  EXPECT_EQ(pool.size(), 2);
  std::future<int> answer = pool.Submit([] { return 6 * 7; });
  std::future<void> failure = pool.Submit([] { throw std::runtime_error("frame 3 failed"); });
  EXPECT_EQ(answer.get(), 42);
  EXPECT_THROW(
      {
        try {
          failure.get();
        } catch (const std::runtime_error& error) {
          EXPECT_STREQ(error.what(), "frame 3 failed");
          throw;
        }
      },
      std::runtime_error);
}

TEST(ThreadPool, RunsSubmittedTasksInOrderOnOneThread) {
  ThreadPool pool(1);
  std::vector<int> order;
  std::vector<std::future<void>> done;
  for (int i = 0; i < 20; ++i) done.push_back(pool.Submit([&order, i] { order.push_back(i); }));
  for (std::future<void>& future : done) future.get();
  std::vector<int> expected(20);
  for (int i = 0; i < 20; ++i) expected[i] = i;
  EXPECT_EQ(order, expected);
}

TEST(ThreadPool, ParallelForRunsEveryIndexOnceOnSeveralThreads) {
  ThreadPool pool(3);
  std::vector<std::atomic<int>> runs(1000);
  std::mutex mutex;
  std::set<std::thread::id> threads;
  pool.ParallelFor(runs.size(), [&](size_t i) {
    ++runs[i];
    std::lock_guard<std::mutex> lock(mutex);
    threads.insert(std::this_thread::get_id());
  });
  for (const std::atomic<int>& count : runs) EXPECT_EQ(count.load(), 1);
  EXPECT_LE(threads.size(), 4u);  // three workers and the caller
  pool.ParallelFor(0, [](size_t) { FAIL() << "no job to run"; });
}

TEST(ThreadPool, ParallelForRunsAllJobsThenRethrowsTheFirstFailureInIndexOrder) {
  ThreadPool pool(2);
  std::atomic<int> ran{0};
  try {
    pool.ParallelFor(50, [&](size_t i) {
      ++ran;
      if (i == 17 || i == 40) throw std::runtime_error("job " + std::to_string(i));
    });
    FAIL() << "expected a failure";
  } catch (const std::runtime_error& error) {
    EXPECT_STREQ(error.what(), "job 17");
  }
  EXPECT_EQ(ran.load(), 50);
}

TEST(ThreadPool, APoolWithoutThreadsRunsParallelForOnTheCaller) {
  ThreadPool pool(0);
  const std::thread::id caller = std::this_thread::get_id();
  int count = 0;
  pool.ParallelFor(5, [&](size_t) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    ++count;
  });
  EXPECT_EQ(count, 5);
  EXPECT_THROW(pool.Submit([] { return 1; }), InternalError);
  EXPECT_THROW(ThreadPool(-1), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::core
