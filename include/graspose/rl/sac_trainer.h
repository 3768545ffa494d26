// A Soft Actor-Critic training run on an Env, with evaluations, a metrics log, checkpoints and
// exact resume (seeded, one torch thread).
//
// The run, one environment step at a time (Stable-Baselines3's schedule with train_freq 1):
//   - before `learning_starts` steps the action is uniform in [-1, 1]^n, after it a sample of
//     the policy; the transition (unit action) goes to the replay buffer;
//   - once more than learning_starts steps are taken, `gradient_steps` updates follow each step;
//   - training episode k is reset with TrainingEpisodeSeed(seed, k);
//   - every eval_every steps (and after the last) the deterministic policy plays eval_episodes
//     episodes on the evaluation environment, seeds EvaluationEpisodeSeed(seed, 0...), the same
//     ones each time, so evaluations compare.
// Folder layout (`dir`):
//   checkpoint/       a model folder (learn/checkpoint.h): the networks, the three
//                     optimizers, replay.bin (the buffer) and state.json (steps, episodes, the
//                     generator, the evaluations so far); written at episode ends only, so an
//                     environment never needs its mid-episode state saved
//   metrics.jsonl     one line per finished training episode (episode_return, the last
//                     update's losses, temperature, entropy) and per evaluation
//                     (eval_return_mean, eval_return_std)
//   evaluations.json  every evaluation: step, mean, std and the returns
// A run resumed from checkpoint/ (same config) gives the same networks, log and evaluations as
// one uninterrupted run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/core/progress.h"
#include "graspose/rl/env.h"
#include "graspose/rl/sac.h"
#include "graspose/rl/sac_config.h"

namespace graspose::rl {

/// One evaluation of the deterministic policy.
struct SacEvaluation {
  /// Environment steps of training before it.
  int64_t step = 0;
  double mean_return = 0.0;
  double std_return = 0.0;
  std::vector<double> returns;
};

nlohmann::json ToJson(const SacEvaluation& evaluation);
SacEvaluation SacEvaluationFromJson(const nlohmann::json& json, const std::string& source);

/// How a run ended.
struct SacTrainingResult {
  /// Steps before this run (0 unless resumed) and in all.
  int64_t first_step = 0;
  int64_t steps = 0;
  /// Gradient updates in all.
  int64_t updates = 0;
  /// "completed" or "interrupted".
  std::string stop_reason = "completed";
  /// Seconds of this run, and of all runs (carried in the checkpoint).
  double run_s = 0.0;
  double train_time_s = 0.0;
  /// Environment steps per second of this run; gradient updates per second of update time,
  /// over all runs; this run's seconds in the environment, in updates and in evaluations.
  double steps_per_s = 0.0;
  double updates_per_s = 0.0;
  double env_s = 0.0;
  double update_s = 0.0;
  double eval_s = 0.0;
  /// Every evaluation of the run so far.
  std::vector<SacEvaluation> evaluations;
};

nlohmann::json ToJson(const SacTrainingResult& result);

/// Plays `episodes` episodes of the policy (deterministic unless `stochastic`, noise from a
/// generator seeded `seed`) on `env`, episode i reset with `episode_seed(i)`; returns the
/// undiscounted returns.
std::vector<double> EvaluatePolicy(const SacAgent& agent, Env& env, int episodes,
                                   const std::function<uint64_t(int64_t)>& episode_seed,
                                   bool stochastic = false, uint64_t seed = 0);

/// Trains on `env`, evaluating on `eval_env` (a second instance of the same environment), in
/// `dir` (created; a checkpoint there is resumed from). A fresh run starts from the networks
/// (actor, critics, targets, temperature; not the optimizers or the buffer) of
/// `initial_policy` when given (a run folder or a model folder: thesis 5.2.2 trains the
/// occluded scenarios from the unoccluded policy). The caller freezes the config in the
/// folder (io::OpenRunFolder). Throws std::invalid_argument for an invalid config or
/// environments whose specs differ; std::runtime_error naming the file for a checkpoint or
/// initial policy that does not fit (another environment, observation or action size).
SacTrainingResult TrainSac(const SacTrainingConfig& config, Env& env, Env& eval_env,
                           const std::filesystem::path& dir, const core::ProgressOptions& progress,
                           const std::filesystem::path& initial_policy = {});

/// Plots a run folder's metrics.jsonl: returns.png (training episode returns and the
/// evaluations' mean) and losses.png (critic loss and temperature, log axis), titled
/// "`title`: returns" and "`title`: critic loss and temperature". Keys the log lacks (a run
/// stopped before its first update) are left out; nothing is drawn for an empty log.
void WriteSacCurves(const std::filesystem::path& dir, const std::string& title);

/// Loads the policy of a run folder's checkpoint (or a model folder) for `env`. Throws
/// std::runtime_error naming the folder when it is missing or was trained on another
/// environment or observation / action size.
SacAgent LoadSacAgent(const std::filesystem::path& folder, const Env& env);

}  // namespace graspose::rl
