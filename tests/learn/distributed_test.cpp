#include "graspose/learn/distributed.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <thread>
#include <vector>

#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A port per test and process, so that tests running side by side do not meet.
int TestPort(int offset) { return 20000 + (static_cast<int>(getpid()) * 7 + offset) % 30000; }

DistributedConfig Rank(int rank, int world_size, int port, double timeout_s = 20.0) {
  DistributedConfig config;
  config.world_size = world_size;
  config.rank = rank;
  config.master = "127.0.0.1:" + std::to_string(port);
  config.timeout_s = timeout_s;
  return config;
}

// Runs body(group) on `world_size` threads, one rank each; rethrows the first failure.
void RunRanks(int world_size, int port, const std::function<void(DistributedGroup&)>& body) {
  std::vector<std::thread> threads;
  std::vector<std::exception_ptr> errors(static_cast<size_t>(world_size));
  for (int rank = 0; rank < world_size; ++rank) {
    threads.emplace_back([&, rank] {
      try {
        DistributedGroup group(Rank(rank, world_size, port));
        body(group);
      } catch (...) {
        errors[static_cast<size_t>(rank)] = std::current_exception();
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
}

TEST(DistributedConfig, RejectsBadFieldsNamingThem) {
  DistributedConfig config;
  config.ValidateOrThrow();
  EXPECT_FALSE(config.enabled());
  config.world_size = 2;
  config.rank = 2;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("rank (2) must be in [0, 2)"));
  config.rank = 1;
  for (const char* master : {"host", "host:", ":29500", "host:0", "host:70000", "host:29x"}) {
    config.master = master;
    EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
                HasSubstr("must be HOST:PORT"))
        << master;
  }
  config.master = "127.0.0.1:29500";
  config.timeout_s = 0;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { config.ValidateOrThrow(); }),
              HasSubstr("timeout_s (0)"));
}

TEST(DistributedGroup, AveragesGradientsBuffersAndValuesAndSharesRankZerosText) {
  RunRanks(3, TestPort(1), [](DistributedGroup& group) {
    const double r = group.rank();
    torch::nn::Linear linear(2, 1);
    torch::nn::BatchNorm1d norm(1);
    torch::nn::Sequential module(linear, norm);
    // Different weights per rank; rank 0's reach everyone.
    {
      torch::NoGradGuard no_grad;
      for (torch::Tensor& p : module->parameters()) p.fill_(r + 1.0);
    }
    group.BroadcastModule(*module);
    for (const torch::Tensor& p : module->parameters()) {
      EXPECT_TRUE(torch::allclose(p, torch::ones_like(p)));
    }
    // Gradient r on every entry: the mean over ranks 0, 1, 2 is 1; no gradient counts as 0.
    linear->weight.mutable_grad() = torch::full_like(linear->weight, r);
    group.AverageGradients(*module);
    EXPECT_TRUE(torch::allclose(linear->weight.grad(), torch::full_like(linear->weight, 1.0)));
    ASSERT_TRUE(linear->bias.grad().defined());
    EXPECT_EQ(linear->bias.grad().abs().max().item<double>(), 0.0);
    // Running statistics are averaged; the integer batch counter is left alone.
    {
      torch::NoGradGuard no_grad;
      norm->running_mean.fill_(3.0 * r);
    }
    group.AverageBuffers(*module);
    EXPECT_DOUBLE_EQ(norm->running_mean.item<double>(), 3.0);
    std::vector<double> values = {r, 10.0 * r};
    group.AverageValues(&values);
    EXPECT_DOUBLE_EQ(values[0], 1.0);
    EXPECT_DOUBLE_EQ(values[1], 10.0);
    EXPECT_EQ(group.ShareFromRankZero(r == 0 ? "{\"val_loss\": 0.5}" : "ignored"),
              "{\"val_loss\": 0.5}");
    EXPECT_EQ(group.ShareFromRankZero(r == 0 ? "second" : ""), "second");
    group.CheckSame("step", "12");
    group.Barrier();
  });
}

TEST(DistributedGroup, ARankWithAnotherConfigIsNamed) {
  const std::string message = LearnMessageOf<std::runtime_error>([] {
    RunRanks(2, TestPort(2), [](DistributedGroup& group) {
      group.CheckSame("training config", group.rank() == 0 ? "aaaa" : "bbbb");
    });
  });
  EXPECT_THAT(message, AllOf(HasSubstr("rank 1's training config (bbbb) differs from rank 0's "
                                       "(aaaa)"),
                             HasSubstr("same command")));
}

TEST(DistributedGroup, ARankThatNeverJoinsTimesOut) {
  // Rank 0 of 2 alone: the store waits for rank 1 at most the timeout.
  const auto start = std::chrono::steady_clock::now();
  const std::string message = LearnMessageOf<std::runtime_error>(
      [] { DistributedGroup group(Rank(0, 2, TestPort(3), /*timeout_s=*/2.0)); });
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_THAT(message, AllOf(HasSubstr("rank 0 of 2"), HasSubstr("joining the group at 127.0.0.1"),
                             HasSubstr("waiting at most 2 s")));
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_LT(waited, 30.0);
}

TEST(DistributedGroup, ARankThatLeavesFailsTheOthersCollective) {
  const std::string message = LearnMessageOf<std::runtime_error>([] {
    RunRanks(2, TestPort(4), [](DistributedGroup& group) {
      std::vector<double> values = {1.0};
      group.AverageValues(&values);
      if (group.rank() == 1) return;  // Rank 1 stops; its group closes its connections.
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      group.AverageValues(&values);
    });
  });
  EXPECT_THAT(message,
              AllOf(HasSubstr("rank 0 of 2"), HasSubstr("averaging the step's losses failed"),
                    HasSubstr("another rank may have stopped")));
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

}  // namespace
}  // namespace graspose::learn
