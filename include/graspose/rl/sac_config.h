// The settings of Soft Actor-Critic (Haarnoja et al. 2018, with the automatic temperature of
// "SAC algorithms and applications"), as Stable-Baselines3 implements it, and of its training
// run. Torch-free: commands and tests that only read configs do not link libtorch.
//
// Units: rewards are the environment's; learning rates per Adam step; steps are environment
// steps (one transition each).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspose::rl {

/// The learner: networks, losses and optimizers.
struct SacConfig {
  /// Hidden layer widths of the actor and of each critic (ReLU MLPs), each in [1, 4096], 1 to 8
  /// layers. Default {256, 256}.
  std::vector<int> hidden = {256, 256};
  /// Adam learning rate of actor, critics and temperature, in (0, 1]. Default 3e-4 (the SAC
  /// paper; rl-baselines3-zoo uses 1e-3 for Pendulum).
  double learning_rate = 3e-4;
  /// Discount, in [0, 1). Default 0.99.
  double gamma = 0.99;
  /// Polyak factor of the target critics (target <- (1 - tau) target + tau critic), in
  /// (0, 1]. Default 0.005.
  double tau = 0.005;
  /// Transitions per gradient step, in [1, 65536]. Default 256.
  int batch_size = 256;
  /// Learn the temperature alpha (true) or keep initial_temperature. Default true.
  bool auto_temperature = true;
  /// alpha at the start, > 0. Default 1 (as SB3's "auto").
  double initial_temperature = 1.0;
  /// Target entropy per action dimension: the target is this times dim(A). In [-10, 10].
  /// Default -1 (target -dim(A)).
  double target_entropy_per_dim = -1.0;
  /// Bounds of the policy's log standard deviation, min < max, in [-30, 10]. Default -20, 2.
  double log_std_min = -20.0;
  double log_std_max = 2.0;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, SacConfig& config);
nlohmann::json ToJson(const SacConfig& config);
SacConfig SacConfigFromJson(const nlohmann::json& json, const std::string& source);

/// A training run: its length, the exploration, updates, evaluations and checkpoints.
struct SacTrainingConfig {
  /// The learner.
  SacConfig sac;
  /// Environment steps of the whole run (a resumed run continues to this), >= 1.
  int64_t total_steps = 20000;
  /// Steps with uniformly random actions before learning starts, >= 0. Default 100 (SB3).
  int64_t learning_starts = 100;
  /// Gradient steps after each environment step once learning has started, in [1, 64].
  int gradient_steps = 1;
  /// Replay capacity in transitions, >= 1. Default 1,000,000.
  int64_t buffer_size = 1000000;
  /// Environment steps between evaluations, >= 1 (one also follows the last step).
  int64_t eval_every = 5000;
  /// Deterministic episodes per evaluation, in [1, 10000]. Default 10.
  int eval_episodes = 10;
  /// Environment steps between checkpoints, >= 1; a checkpoint is written at the end of the
  /// first episode that ends at or after each multiple (and at the end, and on an
  /// interrupt, after the episode under way). Default 5000.
  int64_t checkpoint_every = 5000;
  /// Seed of the run: network initialisation, exploration, sampling and the episodes' seeds.
  /// In [0, 2^63).
  uint64_t seed = 1;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, SacTrainingConfig& config);
nlohmann::json ToJson(const SacTrainingConfig& config);
SacTrainingConfig SacTrainingConfigFromJson(const nlohmann::json& json, const std::string& source);

/// The seed of training episode `episode` (0-based) of a run seeded `seed`, and of evaluation
/// episode `episode` (these never coincide with training ones).
uint64_t TrainingEpisodeSeed(uint64_t seed, int64_t episode);
uint64_t EvaluationEpisodeSeed(uint64_t seed, int64_t episode);

}  // namespace graspose::rl
