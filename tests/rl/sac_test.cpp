// Soft Actor-Critic's parts: the soft update, the squashed Gaussian's log-probability, the
// temperature's direction and a seeded update.
#include "graspose/rl/sac.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "graspose/rl/replay_buffer.h"

namespace graspose::rl {
namespace {

SacConfig SmallConfig() {
  SacConfig config;
  config.hidden = {32, 32};
  config.batch_size = 64;
  config.learning_rate = 3e-3;
  return config;
}

ReplayBuffer RandomBuffer(int observation_dim, int action_dim, int count, uint64_t seed) {
  ReplayBuffer buffer(count, observation_dim, action_dim);
  core::Rng rng(seed);
  for (int i = 0; i < count; ++i) {
    std::vector<float> observation(observation_dim), next(observation_dim), action(action_dim);
    for (float& x : observation) x = static_cast<float>(rng.Normal());
    for (float& x : next) x = static_cast<float>(rng.Normal());
    for (float& x : action) x = static_cast<float>(rng.Uniform(-1.0, 1.0));
    buffer.Add(observation, action, rng.Normal(), next, rng.Bernoulli(0.1));
  }
  return buffer;
}

std::vector<torch::Tensor> Snapshot(const torch::nn::Module& module) {
  std::vector<torch::Tensor> tensors;
  for (const torch::Tensor& p : module.parameters()) tensors.push_back(p.detach().clone());
  return tensors;
}

TEST(Sac, PolyakUpdateMixesEveryParameter) {
  torch::manual_seed(1);
  torch::nn::Sequential target = MakeMlp(3, {4}, 2);
  torch::nn::Sequential source = MakeMlp(3, {4}, 2);
  const std::vector<torch::Tensor> before_target = Snapshot(*target);
  const std::vector<torch::Tensor> before_source = Snapshot(*source);
  PolyakUpdate(*target, *source, 0.25);
  const std::vector<torch::Tensor> after = Snapshot(*target);
  ASSERT_EQ(after.size(), 4u);
  for (size_t i = 0; i < after.size(); ++i) {
    EXPECT_TRUE(
        torch::allclose(after[i], 0.75 * before_target[i] + 0.25 * before_source[i], 1e-6, 1e-7));
  }
  EXPECT_TRUE(torch::equal(Snapshot(*source)[0], before_source[0]));  // the source is untouched
  PolyakUpdate(*target, *source, 1.0);
  EXPECT_TRUE(torch::equal(Snapshot(*target)[2], before_source[2]));
  EXPECT_THROW(PolyakUpdate(*target, *source, 0.0), std::invalid_argument);
}

// The density of a = tanh(u), u ~ N(mean, sigma), integrated numerically over (-1, 1), is 1,
// and its mass below a0 is the Gaussian's below atanh(a0).
TEST(Sac, SquashedGaussianLogProbIsTheDensityOfTanhOfAGaussian) {
  const double mean = 0.3, sigma = 0.8;
  const int n = 200000;
  std::vector<float> actions(n);
  for (int i = 0; i < n; ++i) actions[i] = static_cast<float>(-1.0 + (i + 0.5) * 2.0 / n);
  const torch::Tensor a = torch::tensor(actions, torch::kFloat64).unsqueeze(1);
  const torch::Tensor u = torch::atanh(a);
  const torch::Tensor density = torch::exp(
      SquashedGaussianLogProb(u, torch::full_like(u, mean), torch::full_like(u, std::log(sigma))));
  const double total = density.sum().item<double>() * 2.0 / n;
  EXPECT_NEAR(total, 1.0, 1e-3);
  const int below = static_cast<int>(std::floor((0.5 + 1.0) / 2.0 * n));  // a < 0.5
  const double mass = density.slice(0, 0, below).sum().item<double>() * 2.0 / n;
  const double expected = 0.5 * std::erfc(-(std::atanh(0.5) - mean) / (sigma * std::sqrt(2.0)));
  EXPECT_NEAR(mass, expected, 1e-4);
  // Stable where tanh saturates: finite, and the Jacobian term grows like 2|u|.
  const torch::Tensor far = torch::full({1, 1}, 20.0, torch::kFloat64);
  const double log_prob =
      SquashedGaussianLogProb(far, torch::zeros_like(far), torch::zeros_like(far)).item<double>();
  EXPECT_TRUE(std::isfinite(log_prob));
  EXPECT_NEAR(log_prob, -200.0 - 0.5 * std::log(2.0 * M_PI) - 2.0 * (std::log(2.0) - 20.0), 1e-6);
  // Sums over action dimensions.
  const torch::Tensor two = torch::zeros({1, 2}, torch::kFloat64);
  EXPECT_NEAR(SquashedGaussianLogProb(two, two, two).item<double>(), -std::log(2.0 * M_PI), 1e-9);
}

TEST(Sac, TemperatureFallsWhenTheEntropyIsAboveTargetAndRisesWhenBelow) {
  at::set_num_threads(1);
  const ReplayBuffer buffer = RandomBuffer(3, 2, 512, 3);
  // Initial policies have log std about 0: the entropy of tanh(N(0, 1)) is about 0.68 nats per
  // dimension, above a target of -1 and below +2 (beyond tanh's maximum, log 2).
  for (const double target : {-1.0, 2.0}) {
    SacConfig config = SmallConfig();
    config.target_entropy_per_dim = target;
    SacAgent agent(config, 3, 2, 7);
    core::Rng rng(1);
    const double before = agent.temperature();
    for (int i = 0; i < 20; ++i) agent.Update(buffer.Sample(64, rng), rng);
    if (target < 0) {
      EXPECT_LT(agent.temperature(), before) << "target " << target;
    } else {
      EXPECT_GT(agent.temperature(), before) << "target " << target;
    }
  }
  // A fixed temperature stays.
  SacConfig fixed = SmallConfig();
  fixed.auto_temperature = false;
  fixed.initial_temperature = 0.2;
  SacAgent agent(fixed, 3, 2, 7);
  core::Rng rng(1);
  agent.Update(buffer.Sample(64, rng), rng);
  EXPECT_NEAR(agent.temperature(), 0.2, 1e-7);
}

TEST(Sac, UpdatesAreDeterministicForASeedAndMoveTheNetworks) {
  at::set_num_threads(1);
  const ReplayBuffer buffer = RandomBuffer(4, 1, 256, 5);
  SacAgent a(SmallConfig(), 4, 1, 11);
  SacAgent b(SmallConfig(), 4, 1, 11);
  const std::vector<torch::Tensor> initial = Snapshot(*a.networks());
  core::Rng rng_a(2), rng_b(2);
  SacUpdateStats stats;
  for (int i = 0; i < 5; ++i) {
    stats = a.Update(buffer.Sample(64, rng_a), rng_a);
    b.Update(buffer.Sample(64, rng_b), rng_b);
  }
  const std::vector<torch::Tensor> after_a = Snapshot(*a.networks());
  const std::vector<torch::Tensor> after_b = Snapshot(*b.networks());
  int moved = 0;
  for (size_t i = 0; i < after_a.size(); ++i) {
    EXPECT_TRUE(torch::equal(after_a[i], after_b[i])) << "parameter " << i;
    if (!torch::equal(after_a[i], initial[i])) ++moved;
  }
  EXPECT_EQ(moved, static_cast<int>(after_a.size()));  // actor, critics, targets and alpha
  EXPECT_TRUE(std::isfinite(stats.critic_loss));
  EXPECT_GT(stats.entropy, -10.0);

  core::Rng act_rng(3);
  const std::vector<float> action = a.Act({0.1f, 0.2f, 0.3f, 0.4f}, true, act_rng);
  ASSERT_EQ(action.size(), 1u);
  EXPECT_LE(std::abs(action[0]), 1.0f);
  EXPECT_EQ(action, a.Act({0.1f, 0.2f, 0.3f, 0.4f}, true, act_rng));
  EXPECT_THROW(a.Act({0.1f}, true, act_rng), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::rl
