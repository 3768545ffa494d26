// graspose rl: the reinforcement learner of the next-best-view pipeline (thesis ch. 5), checked
// on its own. `rl pendulum` trains Soft Actor-Critic on Pendulum-v1 for several seeds (in
// parallel, one libtorch thread each) and writes the evaluation curves beside SB3's benchmark.
#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/core/statistics.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/rl/pendulum.h"
#include "graspose/rl/sac_trainer.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

// rl-baselines3-zoo's SAC on Pendulum-v1 (benchmark.md): mean and std of the return at 20k steps.
constexpr double kZooMean = -157.0;
constexpr double kZooStd = 89.0;

struct PendulumOptions {
  std::string out = "out/rl/pendulum";
  std::string config;
  std::vector<int64_t> seeds = {1, 2, 3};
  int64_t steps = 0;
  int workers = 0;
  std::string policy;
};

// The run's config: SAC for Pendulum as rl-baselines3-zoo tunes it (learning rate 1e-3, the
// rest SB3's defaults), evaluated every 2,500 steps.
rl::SacTrainingConfig PendulumDefaults() {
  rl::SacTrainingConfig config;
  config.sac.learning_rate = 1e-3;
  config.total_steps = 20000;
  config.eval_every = 2500;
  config.eval_episodes = 10;
  config.checkpoint_every = 5000;
  return config;
}

// The evaluation at `step` of a seed's run, if it ran.
const rl::SacEvaluation* EvaluationAt(const std::vector<rl::SacEvaluation>& evaluations,
                                      int64_t step) {
  for (const rl::SacEvaluation& evaluation : evaluations) {
    if (evaluation.step == step) return &evaluation;
  }
  return nullptr;
}

CommandResult RunPendulum(const PendulumOptions& settings, const GlobalOptions& options) {
  rl::SacTrainingConfig base = PendulumDefaults();
  rl::PendulumConfig pendulum;
  if (!settings.config.empty()) {
    const nlohmann::json file = io::ReadJsonFile(settings.config);
    io::JsonFields fields(file, settings.config);
    if (file.contains("training")) {
      base = io::ReadConfig<rl::SacTrainingConfig>(file.at("training"),
                                                   settings.config + ", training", base);
    }
    if (file.contains("pendulum")) {
      pendulum = rl::PendulumConfigFromJson(file.at("pendulum"), settings.config + ", pendulum");
    }
    for (const std::string& key : fields.UnknownKeys()) {
      if (key != "training" && key != "pendulum") {
        GRASPOSE_THROW_ARG(settings.config << ": unknown field " << core::Quote(key)
                                           << " (expected training, pendulum)");
      }
    }
  }
  if (settings.steps > 0) base.total_steps = settings.steps;
  base.ValidateOrThrow();
  pendulum.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(!settings.seeds.empty(), "--seeds lists no seed");

  if (!settings.policy.empty()) {
    // Evaluate a trained policy only: the run's held-out episodes of the first seed.
    rl::PendulumEnv env(pendulum);
    at::set_num_threads(options.threads > 0 ? options.threads : 1);
    const rl::SacAgent agent = rl::LoadSacAgent(settings.policy, env);
    const uint64_t seed = static_cast<uint64_t>(settings.seeds.front());
    const std::vector<double> returns = rl::EvaluatePolicy(
        agent, env, base.eval_episodes,
        [&](int64_t episode) { return rl::EvaluationEpisodeSeed(seed, episode); });
    CommandResult result;
    result.data = {{"policy", settings.policy},
                   {"episodes", returns.size()},
                   {"mean_return", core::Mean(returns)},
                   {"std_return", core::StandardDeviation(returns)},
                   {"returns", returns}};
    result.text = "policy " + settings.policy + " on Pendulum-v1: mean return " +
                  core::Fixed(core::Mean(returns), 1) + " +- " +
                  core::Fixed(core::StandardDeviation(returns), 1) + " over " +
                  std::to_string(returns.size()) + " held-out episodes\n";
    return result;
  }
  const int seeds = static_cast<int>(settings.seeds.size());
  const int workers = settings.workers > 0 ? std::min(settings.workers, seeds)
                                           : std::min(seeds, core::HardwareThreads());
  at::set_num_threads(options.threads > 0 ? options.threads : 1);
  std::vector<rl::SacTrainingResult> results(seeds);
  std::vector<std::exception_ptr> errors(seeds);
  std::atomic<int> next{0};
  const auto work = [&] {
    for (int i = next++; i < seeds; i = next++) {
      try {
        rl::SacTrainingConfig config = base;
        config.seed = static_cast<uint64_t>(settings.seeds[i]);
        const fs::path dir = fs::path(settings.out) / ("seed_" + std::to_string(config.seed));
        const nlohmann::json frozen = {{"training", rl::ToJson(config)},
                                       {"pendulum", rl::ToJson(pendulum)}};
        io::RunFolderOptions folder;
        folder.config_file = "sac_config.json";
        folder.what = "a SAC training run";
        io::OpenRunFolder(dir, frozen, folder);
        rl::PendulumEnv env(pendulum), eval_env(pendulum);
        core::ProgressOptions progress;
        progress.quiet = options.quiet;
        results[i] = rl::TrainSac(config, env, eval_env, dir, progress);
      } catch (...) {
        errors[i] = std::current_exception();
        core::RequestInterrupt();  // the other seeds checkpoint and stop
      }
    }
  };
  std::vector<std::thread> threads;
  for (int w = 1; w < workers; ++w) threads.emplace_back(work);
  work();
  for (std::thread& thread : threads) thread.join();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }

  // The curves: evaluation return per seed against environment steps.
  std::vector<learn::MetricsEntry> curve;
  std::vector<std::string> keys;
  for (int i = 0; i < seeds; ++i) keys.push_back("seed " + std::to_string(settings.seeds[i]));
  for (int64_t step = base.eval_every; step <= base.total_steps + base.eval_every - 1;
       step += base.eval_every) {
    const int64_t at = std::min(step, base.total_steps);
    learn::MetricsEntry entry;
    entry.step = at;
    for (int i = 0; i < seeds; ++i) {
      if (const rl::SacEvaluation* evaluation = EvaluationAt(results[i].evaluations, at)) {
        entry.values[keys[i]] = evaluation->mean_return;
      }
    }
    if (!entry.values.empty()) curve.push_back(entry);
  }
  const fs::path curve_png = fs::path(settings.out) / "pendulum_eval.png";
  learn::TrainingCurveOptions plot;
  plot.title = "SAC on Pendulum-v1: mean evaluation return (10 episodes); SB3 -157 at 20k";
  plot.x_label = "environment steps";
  if (!curve.empty()) learn::WriteTrainingCurvePng(curve, curve_png, keys, plot);

  // Each seed's training curves: returns, and the critic loss with the temperature (log axis).
  for (int i = 0; i < seeds; ++i) {
    rl::WriteSacCurves(fs::path(settings.out) / ("seed_" + std::to_string(settings.seeds[i])),
                       "SAC on Pendulum-v1, seed " + std::to_string(settings.seeds[i]));
  }

  CommandResult result;
  nlohmann::json runs = nlohmann::json::array();
  std::ostringstream text;
  text << "SAC on Pendulum-v1, " << seeds << " seeds, " << base.total_steps << " steps each ("
       << workers << " in parallel); rl-baselines3-zoo: " << core::Fixed(kZooMean, 0) << " +- "
       << core::Fixed(kZooStd, 0) << " at 20k\n"
       << "  seed   return at 5k    10k      20k      final    updates/s  wall\n";
  bool all_reach = true;
  std::vector<double> finals;
  for (int i = 0; i < seeds; ++i) {
    const rl::SacTrainingResult& run = results[i];
    nlohmann::json json = rl::ToJson(run);
    json["seed"] = settings.seeds[i];
    runs.push_back(json);
    text << "  " << settings.seeds[i];
    for (const int64_t step : {int64_t{5000}, int64_t{10000}, int64_t{20000}}) {
      const rl::SacEvaluation* evaluation = EvaluationAt(run.evaluations, step);
      text << "   " << (evaluation ? core::Fixed(evaluation->mean_return, 1) : std::string("-"));
    }
    const double final_return = run.evaluations.empty() ? NAN : run.evaluations.back().mean_return;
    finals.push_back(final_return);
    all_reach = all_reach && final_return >= -200.0;
    text << "   " << core::Fixed(final_return, 1) << "   " << core::Fixed(run.updates_per_s, 0)
         << "   " << core::FormatDuration(run.train_time_s)
         << (run.stop_reason == "completed" ? "" : "   (" + run.stop_reason + ": rerun to resume)")
         << "\n";
  }
  text << "  mean final return " << core::Fixed(core::Mean(finals), 1)
       << " (target >= -200 on every seed: " << (all_reach ? "met" : "missed") << ")\n"
       << "  curves: " << curve_png.string() << "\n";
  result.data = {{"runs", runs},
                 {"total_steps", base.total_steps},
                 {"mean_final_return", core::Mean(finals)},
                 {"every_seed_at_least_minus_200", all_reach},
                 {"sb3_zoo", {{"mean", kZooMean}, {"std", kZooStd}}},
                 {"curve_png", curve_png.string()}};
  io::WriteJsonFile(fs::path(settings.out) / "pendulum_report.json", result.data);
  result.text = text.str();
  return result;
}

}  // namespace

Command RegisterRlCommand(CLI::App& parent, GlobalOptions& options) {
  Command command;
  command.app = parent.add_subcommand(
      "rl", "Reinforcement learning (thesis ch. 5): Soft Actor-Critic, checked on Pendulum");
  command.app->require_subcommand(1);
  command.app->footer(
      "Example:\n"
      "  graspose rl pendulum --seeds 1,2,3 --out out/rl/pendulum\n"
      "Commands: pendulum. Options of every command: --json, --quiet, --threads, --log-level.");
  auto* settings = new PendulumOptions();  // Lives as long as the process.
  CLI::App* pendulum = command.app->add_subcommand(
      "pendulum",
      "Train SAC on Pendulum-v1 (a C++ port of Gymnasium's) for each seed and evaluate the "
      "deterministic policy every 2,500 steps on 10 held-out episodes");
  pendulum->footer(
      "Example:\n"
      "  graspose rl pendulum --seeds 1,2,3 --steps 20000 --out out/rl/pendulum --json\n"
      "  graspose rl pendulum --policy out/rl/pendulum/seed_1\n"
      "Output: seed_N/ (a run folder: sac_config.json, checkpoint/, metrics.jsonl,\n"
      "evaluations.json, returns.png, losses.png; rerun to resume), pendulum_eval.png,\n"
      "pendulum_report.json.\n"
      "The target: a mean evaluation return >= -200 at 20k steps on every seed\n"
      "(rl-baselines3-zoo's SAC: -157 +- 89).");
  pendulum->add_option("--out", settings->out, "Output folder")->capture_default_str();
  pendulum
      ->add_option("--config", settings->config,
                   "JSON config: {\"training\": SacTrainingConfig fields, \"pendulum\": "
                   "PendulumConfig fields}")
      ->check(CLI::ExistingFile);
  pendulum->add_option("--seeds", settings->seeds, "Seeds, one run each (comma-separated)")
      ->delimiter(',')
      ->check(AtLeast(0))
      ->capture_default_str();
  pendulum->add_option("--steps", settings->steps, "Environment steps per seed (default 20000)")
      ->check(IntRange(1, 100000000));
  pendulum
      ->add_option("--workers", settings->workers,
                   "Seeds trained at once (0: one per core, at most the number of seeds)")
      ->check(IntRange(0, 64));
  pendulum->add_option("--policy", settings->policy,
                       "Only evaluate this trained run (a seed_N folder or its checkpoint/) on "
                       "the first seed's held-out episodes");
  AddGlobalFlags(*pendulum, options);
  DescribeThreads(*pendulum, "libtorch threads per seed (0: 1)");
  AddGlobalFlags(*command.app, options);
  command.run = [settings, pendulum, &options] {
    GRASPOSE_CHECK_INTERNAL(pendulum->parsed(), "rl: no subcommand ran");
    return RunPendulum(*settings, options);
  };
  return command;
}

}  // namespace graspose::app
