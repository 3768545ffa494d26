// Soft Actor-Critic (Haarnoja et al. 2018), as Stable-Baselines3 implements it: a
// tanh-squashed Gaussian policy, twin Q critics with Polyak-averaged targets, and the
// temperature learned towards a target entropy.
//
// The policy acts in [-1, 1]^n (rl::ScaleAction maps to the environment's box). For an
// observation s the actor gives mean mu(s) and log std (clamped to [log_std_min, log_std_max]);
// u = mu + sigma * eps with eps ~ N(0, I), a = tanh(u), and
//   log pi(a|s) = sum_i [ log N(u_i; mu_i, sigma_i) - log(1 - tanh(u_i)^2) ]
// with log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)) (stable for large |u|). One update on
// a batch, in SB3's order:
//   1. temperature: minimise -log(alpha) (log pi(a~|s) + target_entropy), a~ ~ pi(.|s);
//   2. critics: y = r + gamma (1 - terminated) (min_j Q'_j(s', a') - alpha log pi(a'|s')),
//      a' ~ pi(.|s'), loss 0.5 sum_j mean (Q_j(s, a) - y)^2;
//   3. actor: minimise mean(alpha log pi(a~|s) - min_j Q_j(s, a~));
//   4. targets: Q'_j <- (1 - tau) Q'_j + tau Q_j.
// All noise comes from a core::Rng passed in, so an update is a function of the networks, the
// optimizers, the batch and the generator's state: a resumed run repeats a single one exactly
// (with one torch thread).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/rl/replay_buffer.h"
#include "graspose/rl/sac_config.h"

namespace graspose::rl {

/// log pi(tanh(u)) of a diagonal Gaussian in u squashed by tanh, summed over the last
/// dimension: u, mean and log_std of shape [batch, n]; returns [batch].
torch::Tensor SquashedGaussianLogProb(const torch::Tensor& u, const torch::Tensor& mean,
                                      const torch::Tensor& log_std);

/// target <- (1 - tau) target + tau source, parameter by parameter (same architecture).
void PolyakUpdate(torch::nn::Module& target, const torch::nn::Module& source, double tau);

/// A ReLU MLP: in -> hidden... -> out (linear output).
torch::nn::Sequential MakeMlp(int in, const std::vector<int>& hidden, int out);

/// Every network of the learner, one module (one model.pt): "actor" (trunk and heads),
/// "critic" (q1, q2), "critic_target", and the parameter "log_alpha".
class SacNetworksImpl : public torch::nn::Module {
 public:
  SacNetworksImpl(const SacConfig& config, int observation_dim, int action_dim);

  /// The actor's mean and clamped log std, [batch, n] each.
  std::pair<torch::Tensor, torch::Tensor> Policy(const torch::Tensor& observation) const;
  /// The two critics' Q(s, a), [batch] each (`target` for the target critics).
  std::pair<torch::Tensor, torch::Tensor> Q(const torch::Tensor& observation,
                                            const torch::Tensor& action, bool target) const;

  torch::nn::Sequential actor_trunk{nullptr};
  torch::nn::Linear actor_mean{nullptr};
  torch::nn::Linear actor_log_std{nullptr};
  torch::nn::Sequential q1{nullptr}, q2{nullptr};
  torch::nn::Sequential q1_target{nullptr}, q2_target{nullptr};
  torch::Tensor log_alpha;

  std::vector<torch::Tensor> ActorParameters() const;
  std::vector<torch::Tensor> CriticParameters() const;

 private:
  double log_std_min_;
  double log_std_max_;
};
TORCH_MODULE(SacNetworks);

/// One update's values (means over the batch).
struct SacUpdateStats {
  double critic_loss = 0.0;
  double actor_loss = 0.0;
  double temperature_loss = 0.0;
  /// alpha after the update.
  double temperature = 0.0;
  /// -mean log pi of the policy's actions (nats).
  double entropy = 0.0;
  /// Mean Q of the batch's actions (first critic).
  double q_mean = 0.0;
};

/// The learner.
class SacAgent {
 public:
  /// Networks initialised from torch's generator, seeded here with `seed`. Throws
  /// std::invalid_argument if `config` is invalid or a dimension < 1.
  SacAgent(const SacConfig& config, int observation_dim, int action_dim, uint64_t seed);

  /// An action in [-1, 1]^n for one observation: tanh(mu) when `deterministic`, else a sample
  /// with noise from `rng`.
  std::vector<float> Act(const std::vector<float>& observation, bool deterministic,
                         core::Rng& rng) const;
  /// One gradient update on `batch` (its actions in [-1, 1]), noise from `rng`.
  SacUpdateStats Update(const TransitionBatch& batch, core::Rng& rng);

  /// The current temperature alpha.
  double temperature() const;
  /// The target entropy.
  double target_entropy() const { return target_entropy_; }

  SacNetworks& networks() { return networks_; }
  const SacNetworks& networks() const { return networks_; }
  /// The optimizers by name ("actor", "critic", "temperature"), for checkpoints.
  std::map<std::string, torch::optim::Optimizer*> optimizers();

  int observation_dim() const { return observation_dim_; }
  int action_dim() const { return action_dim_; }
  const SacConfig& config() const { return config_; }

 private:
  torch::Tensor Noise(int64_t rows, core::Rng& rng) const;

  SacConfig config_;
  int observation_dim_;
  int action_dim_;
  double target_entropy_;
  SacNetworks networks_{nullptr};
  std::unique_ptr<torch::optim::Adam> actor_optimizer_;
  std::unique_ptr<torch::optim::Adam> critic_optimizer_;
  std::unique_ptr<torch::optim::Adam> temperature_optimizer_;
};

}  // namespace graspose::rl
