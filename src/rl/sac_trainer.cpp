#include "graspose/rl/sac_trainer.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/core/statistics.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/metrics_log.h"

namespace graspose::rl {
namespace {

namespace fs = std::filesystem;

constexpr const char* kModelName = "sac";
constexpr const char* kReplayFile = "replay.bin";
constexpr const char* kStateFile = "state.json";

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// What a run carries between checkpoints besides tensors and the buffer.
struct RunState {
  int64_t step = 0;
  int64_t episode = 0;
  int64_t updates = 0;
  double train_time_s = 0.0;
  /// Seconds spent in updates, all runs.
  double update_time_s = 0.0;
  std::vector<SacEvaluation> evaluations;
};

nlohmann::json ModelConfig(const SacConfig& sac, const std::string& env, int observation_dim,
                           int action_dim) {
  return {{"sac", ToJson(sac)},
          {"env", env},
          {"observation_dim", observation_dim},
          {"action_dim", action_dim}};
}

// Checks that the model folder `dir` holds SAC for an environment like `env`; returns its
// learner config.
SacConfig CheckModelFits(const fs::path& dir, const learn::CheckpointManifest& manifest,
                         const std::string& env, int observation_dim, int action_dim) {
  const std::string where = "model folder " + core::Quote(dir.string());
  GRASPOSE_CHECK_RUNTIME(manifest.model == kModelName, where << " holds a "
                                                             << core::Quote(manifest.model)
                                                             << " network, not a SAC policy");
  io::JsonFields fields(manifest.config, where + ", manifest config");
  const std::string stored_env = fields.Required<std::string>("env");
  const int stored_observation = fields.Required<int>("observation_dim");
  const int stored_action = fields.Required<int>("action_dim");
  GRASPOSE_CHECK_RUNTIME(stored_env == env, where << " was trained on environment "
                                                  << core::Quote(stored_env) << ", not "
                                                  << core::Quote(env));
  GRASPOSE_CHECK_RUNTIME(stored_observation == observation_dim && stored_action == action_dim,
                         where << " was trained with observation size " << stored_observation
                               << " and action size " << stored_action << "; this environment has "
                               << observation_dim << " and " << action_dim);
  return SacConfigFromJson(manifest.config.at("sac"), where + ", manifest config.sac");
}

// The model folder of `folder`: its checkpoint/ when it is a run folder, else itself.
fs::path ModelFolderOf(const fs::path& folder) {
  return learn::CheckpointExists(folder / "checkpoint") ? folder / "checkpoint" : folder;
}

void SaveRun(const fs::path& dir, SacAgent& agent, const ReplayBuffer& buffer, const core::Rng& rng,
             const RunState& state, const SacTrainingConfig& config, const std::string& env) {
  nlohmann::json evaluations = nlohmann::json::array();
  for (const SacEvaluation& evaluation : state.evaluations)
    evaluations.push_back(ToJson(evaluation));
  const nlohmann::json run = {{"step", state.step},
                              {"episode", state.episode},
                              {"updates", state.updates},
                              {"train_time_s", state.train_time_s},
                              {"update_time_s", state.update_time_s},
                              {"torch_threads", at::get_num_threads()},
                              {"rng", rng.State()},
                              {"evaluations", evaluations}};
  learn::CheckpointManifest manifest;
  manifest.model = kModelName;
  manifest.config = ModelConfig(config.sac, env, agent.observation_dim(), agent.action_dim());
  manifest.seed = config.seed;
  manifest.step = state.step;
  manifest.epoch = state.episode;
  if (!state.evaluations.empty()) {
    manifest.metrics = {{"eval_return_mean", state.evaluations.back().mean_return}};
  }
  learn::NamedOptimizers optimizers;
  for (const auto& [name, optimizer] : agent.optimizers()) optimizers[name] = optimizer;
  learn::SaveCheckpoint(dir, *agent.networks(), optimizers,
                        {{kReplayFile, buffer.ToBytes()}, {kStateFile, run.dump()}}, manifest);
}

RunState LoadRun(const fs::path& dir, SacAgent& agent, ReplayBuffer* buffer, core::Rng* rng,
                 const std::string& env) {
  const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(dir);
  CheckModelFits(dir, manifest, env, agent.observation_dim(), agent.action_dim());
  learn::LoadCheckpoint(dir, *agent.networks(), agent.optimizers());
  const std::string source = (dir / kStateFile).string();
  const nlohmann::json run =
      io::ParseJsonText(learn::ReadCheckpointFile(dir, kStateFile), source, "SAC run state");
  io::JsonFields fields(run, source);
  RunState state;
  state.step = fields.Required<int64_t>("step");
  state.episode = fields.Required<int64_t>("episode");
  state.updates = fields.Required<int64_t>("updates");
  state.train_time_s = fields.Required<double>("train_time_s");
  state.update_time_s = fields.ValueOr<double>("update_time_s", 0.0);
  const int threads = fields.ValueOr<int>("torch_threads", at::get_num_threads());
  if (threads != at::get_num_threads()) {
    GRASPOSE_LOG(kWarning) << "resuming " << core::Quote(dir.string()) << " with "
                           << at::get_num_threads() << " libtorch threads; it ran with " << threads
                           << ", so the rest of the run may differ from one uninterrupted run";
  }
  rng->SetState(fields.Required<std::string>("rng"));
  for (const nlohmann::json& evaluation : fields.Required<nlohmann::json>("evaluations")) {
    state.evaluations.push_back(SacEvaluationFromJson(evaluation, source));
  }
  *buffer = ReplayBuffer::FromBytes(learn::ReadCheckpointFile(dir, kReplayFile),
                                    (dir / kReplayFile).string());
  GRASPOSE_CHECK_RUNTIME(buffer->observation_dim() == agent.observation_dim() &&
                             buffer->action_dim() == agent.action_dim(),
                         (dir / kReplayFile).string()
                             << ": the buffer's sizes do not fit the policy");
  return state;
}

void WriteEvaluations(const fs::path& path, const std::vector<SacEvaluation>& evaluations) {
  nlohmann::json json = nlohmann::json::array();
  for (const SacEvaluation& evaluation : evaluations) json.push_back(ToJson(evaluation));
  io::WriteFileAtomically(path, json.dump(2) + "\n");
}

}  // namespace

nlohmann::json ToJson(const SacEvaluation& evaluation) {
  return {{"step", evaluation.step},
          {"mean_return", evaluation.mean_return},
          {"std_return", evaluation.std_return},
          {"returns", evaluation.returns}};
}

SacEvaluation SacEvaluationFromJson(const nlohmann::json& json, const std::string& source) {
  io::JsonFields fields(json, source);
  SacEvaluation evaluation;
  evaluation.step = fields.Required<int64_t>("step");
  evaluation.mean_return = fields.Required<double>("mean_return");
  evaluation.std_return = fields.Required<double>("std_return");
  evaluation.returns = fields.Required<std::vector<double>>("returns");
  fields.RejectUnknownKeys();
  return evaluation;
}

nlohmann::json ToJson(const SacTrainingResult& result) {
  nlohmann::json evaluations = nlohmann::json::array();
  for (const SacEvaluation& evaluation : result.evaluations) {
    evaluations.push_back(ToJson(evaluation));
  }
  return {{"first_step", result.first_step},
          {"steps", result.steps},
          {"updates", result.updates},
          {"stop_reason", result.stop_reason},
          {"run_s", result.run_s},
          {"train_time_s", result.train_time_s},
          {"steps_per_s", result.steps_per_s},
          {"updates_per_s", result.updates_per_s},
          {"env_s", result.env_s},
          {"update_s", result.update_s},
          {"eval_s", result.eval_s},
          {"evaluations", evaluations}};
}

std::vector<double> EvaluatePolicy(const SacAgent& agent, Env& env, int episodes,
                                   const std::function<uint64_t(int64_t)>& episode_seed,
                                   bool stochastic, uint64_t seed) {
  GRASPOSE_CHECK_ARG(episodes >= 1, "EvaluatePolicy: episodes must be >= 1, got " << episodes);
  const BoxSpec spec = env.action_spec();
  core::Rng rng(seed);
  std::vector<double> returns;
  for (int episode = 0; episode < episodes; ++episode) {
    std::vector<float> observation = env.Reset(episode_seed(episode));
    double total = 0.0;
    while (true) {
      const std::vector<float> unit = agent.Act(observation, !stochastic, rng);
      StepResult result = env.Step(ScaleAction(spec, unit));
      total += result.reward;
      observation = std::move(result.observation);
      if (result.terminated || result.truncated) break;
    }
    returns.push_back(total);
  }
  return returns;
}

SacTrainingResult TrainSac(const SacTrainingConfig& config, Env& env, Env& eval_env,
                           const fs::path& dir, const core::ProgressOptions& progress,
                           const fs::path& initial_policy) {
  config.ValidateOrThrow();
  const BoxSpec observation_spec = env.observation_spec();
  const BoxSpec action_spec = env.action_spec();
  observation_spec.ValidateOrThrow(env.name() + " observation spec", /*finite=*/false);
  action_spec.ValidateOrThrow(env.name() + " action spec", /*finite=*/true);
  GRASPOSE_CHECK_ARG(eval_env.observation_spec().size() == observation_spec.size() &&
                         eval_env.action_spec().size() == action_spec.size() &&
                         eval_env.name() == env.name(),
                     "TrainSac: the evaluation environment " << core::Quote(eval_env.name())
                                                             << " differs from the training one "
                                                             << core::Quote(env.name()));
  const int observation_dim = observation_spec.size();
  const int action_dim = action_spec.size();
  SacAgent agent(config.sac, observation_dim, action_dim, config.seed);
  ReplayBuffer buffer(std::min(config.buffer_size, config.total_steps), observation_dim,
                      action_dim);
  core::Rng rng(core::MixSeed(config.seed ^ 0x5AC0000000000000ULL));
  const fs::path checkpoint_dir = dir / "checkpoint";
  const fs::path metrics_path = dir / "metrics.jsonl";
  const fs::path evaluations_path = dir / "evaluations.json";
  RunState state;
  const bool resumed = learn::CheckpointExists(checkpoint_dir);
  if (resumed) {
    state = LoadRun(checkpoint_dir, agent, &buffer, &rng, env.name());
    // An evaluation written after the checkpoint is redone: the file matches the checkpoint.
    WriteEvaluations(evaluations_path, state.evaluations);
  } else if (!initial_policy.empty()) {
    const fs::path from = ModelFolderOf(initial_policy);
    const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(from);
    CheckModelFits(from, manifest, env.name(), observation_dim, action_dim);
    learn::LoadCheckpoint(from, *agent.networks(), nullptr);
    GRASPOSE_LOG(kInfo) << "starting from the networks of " << core::Quote(from.string()) << " ("
                        << manifest.step << " steps)";
  }
  learn::MetricsLog metrics = resumed ? learn::MetricsLog::Resume(metrics_path, state.step)
                                      : learn::MetricsLog::Create(metrics_path);

  SacTrainingResult result;
  result.first_step = state.step;
  const auto run_start = std::chrono::steady_clock::now();
  const double time_before_s = state.train_time_s;
  const auto train_time = [&] { return time_before_s + Seconds(run_start); };
  core::ProgressBar bar("sac " + env.name(), config.total_steps, progress);
  bar.Set(state.step);
  const auto evaluate = [&] {
    const auto start = std::chrono::steady_clock::now();
    SacEvaluation evaluation;
    evaluation.step = state.step;
    evaluation.returns = EvaluatePolicy(
        agent, eval_env, config.eval_episodes,
        [&](int64_t episode) { return EvaluationEpisodeSeed(config.seed, episode); });
    evaluation.mean_return = core::Mean(evaluation.returns);
    evaluation.std_return = core::StandardDeviation(evaluation.returns);
    state.evaluations.push_back(evaluation);
    learn::MetricsEntry entry;
    entry.step = state.step;
    entry.epoch = state.episode;
    entry.learning_rate = config.sac.learning_rate;
    entry.time_s = train_time();
    entry.values = {{"eval_return_mean", evaluation.mean_return},
                    {"eval_return_std", evaluation.std_return}};
    metrics.Append(entry);
    WriteEvaluations(evaluations_path, state.evaluations);
    result.eval_s += Seconds(start);
  };
  int64_t next_checkpoint = (state.step / config.checkpoint_every + 1) * config.checkpoint_every;
  SacUpdateStats stats;
  while (state.step < config.total_steps) {
    auto env_start = std::chrono::steady_clock::now();
    std::vector<float> observation = env.Reset(TrainingEpisodeSeed(config.seed, state.episode));
    result.env_s += Seconds(env_start);
    double episode_return = 0.0;
    int64_t episode_steps = 0;
    while (true) {
      std::vector<float> unit(action_dim);
      if (state.step < config.learning_starts) {
        for (float& value : unit) value = static_cast<float>(rng.Uniform(-1.0, 1.0));
      } else {
        unit = agent.Act(observation, /*deterministic=*/false, rng);
      }
      env_start = std::chrono::steady_clock::now();
      StepResult step = env.Step(ScaleAction(action_spec, unit));
      result.env_s += Seconds(env_start);
      buffer.Add(observation, unit, step.reward, step.observation, step.terminated);
      observation = std::move(step.observation);
      episode_return += step.reward;
      ++state.step;
      ++episode_steps;
      if (state.step > config.learning_starts) {
        const auto update_start = std::chrono::steady_clock::now();
        for (int g = 0; g < config.gradient_steps; ++g) {
          stats = agent.Update(buffer.Sample(config.sac.batch_size, rng), rng);
          ++state.updates;
        }
        const double seconds = Seconds(update_start);
        result.update_s += seconds;
        state.update_time_s += seconds;
        GRASPOSE_CHECK_RUNTIME(std::isfinite(stats.critic_loss) && std::isfinite(stats.actor_loss),
                               "SAC diverged at step "
                                   << state.step << " (critic loss " << stats.critic_loss
                                   << ", actor loss " << stats.actor_loss << "); the last good "
                                   << "checkpoint is " << core::Quote(checkpoint_dir.string()));
      }
      if (state.step % config.eval_every == 0 || state.step == config.total_steps) evaluate();
      bar.Set(state.step);
      if (step.terminated || step.truncated || state.step >= config.total_steps) break;
    }
    ++state.episode;
    learn::MetricsEntry entry;
    entry.step = state.step;
    entry.epoch = state.episode;
    entry.learning_rate = config.sac.learning_rate;
    entry.time_s = train_time();
    entry.values = {{"episode_return", episode_return},
                    {"episode_steps", static_cast<double>(episode_steps)}};
    if (state.step > config.learning_starts) {
      entry.values.insert({{"critic_loss", stats.critic_loss},
                           {"actor_loss", stats.actor_loss},
                           {"temperature", stats.temperature},
                           {"entropy", stats.entropy},
                           {"q_mean", stats.q_mean}});
    }
    metrics.Append(entry);
    bar.SetStatus("return " + core::Fixed(episode_return, 1) +
                  (state.evaluations.empty()
                       ? std::string()
                       : ", eval " + core::Fixed(state.evaluations.back().mean_return, 1)));
    const bool interrupted = core::InterruptRequested();
    if (interrupted || state.step >= next_checkpoint || state.step >= config.total_steps) {
      state.train_time_s = train_time();
      SaveRun(checkpoint_dir, agent, buffer, rng, state, config, env.name());
      next_checkpoint = (state.step / config.checkpoint_every + 1) * config.checkpoint_every;
    }
    if (interrupted) {
      result.stop_reason = "interrupted";
      break;
    }
  }
  bar.Finish();
  result.steps = state.step;
  result.updates = state.updates;
  result.run_s = Seconds(run_start);
  result.train_time_s =
      resumed && result.first_step == state.step ? state.train_time_s : train_time();
  const int64_t run_steps = state.step - result.first_step;
  result.steps_per_s = result.run_s > 0.0 ? run_steps / result.run_s : 0.0;
  result.updates_per_s = state.update_time_s > 0.0 ? state.updates / state.update_time_s : 0.0;
  result.evaluations = state.evaluations;
  return result;
}

void WriteSacCurves(const fs::path& dir, const std::string& title) {
  const std::vector<learn::MetricsEntry> log = learn::ReadMetricsLog(dir / "metrics.jsonl");
  // Only the keys the log has.
  const auto present = [&](std::vector<std::string> keys) {
    keys.erase(std::remove_if(keys.begin(), keys.end(),
                              [&](const std::string& key) {
                                return std::none_of(log.begin(), log.end(),
                                                    [&](const learn::MetricsEntry& entry) {
                                                      return entry.values.count(key) > 0;
                                                    });
                              }),
               keys.end());
    return keys;
  };
  learn::TrainingCurveOptions plot;
  plot.x_label = "environment steps";
  plot.title = title + ": returns";
  const std::vector<std::string> returns = present({"episode_return", "eval_return_mean"});
  if (!returns.empty()) learn::WriteTrainingCurvePng(log, dir / "returns.png", returns, plot);
  const std::vector<std::string> losses = present({"critic_loss", "temperature"});
  if (!losses.empty()) {
    plot.title = title + ": critic loss and temperature";
    plot.log_scale = true;
    learn::WriteTrainingCurvePng(log, dir / "losses.png", losses, plot);
  }
}

SacAgent LoadSacAgent(const fs::path& folder, const Env& env) {
  const fs::path dir = ModelFolderOf(folder);
  const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(dir);
  const int observation_dim = env.observation_spec().size();
  const int action_dim = env.action_spec().size();
  const SacConfig sac = CheckModelFits(dir, manifest, env.name(), observation_dim, action_dim);
  SacAgent agent(sac, observation_dim, action_dim, manifest.seed);
  learn::LoadCheckpoint(dir, *agent.networks(), nullptr);
  return agent;
}

}  // namespace graspose::rl
