// graspose nbv train | eval | episode: the learned next-best-view policy (thesis 5.2.2).
// `train` runs Soft Actor-Critic on the arm world for one scenario (0, 1 or 2 occluders),
// optionally from another run's networks; `eval` plays the held-out episodes of Table 5.1 for
// the baselines and the learned policies, and Fig. 5.7 (the policy with the estimator's
// checkpoints against a single view); `episode` films one episode of any policy.
#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <thread>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/filmstrip.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/nbv/agent/nbv_env.h"
#include "graspose/nbv/agent/nbv_episode.h"
#include "graspose/rl/sac_trainer.h"
#include "nbv_commands.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

// SAC for the arm world: SB3's defaults but a shorter discount (gamma 0.95, an effective
// horizon of 20 steps within the episode's 50), a 2,000-step random warm-up and evaluations
// every 5,000 steps on 10 held-out episodes.
rl::SacTrainingConfig NbvSacDefaults() {
  rl::SacTrainingConfig config;
  config.sac.gamma = 0.95;
  config.total_steps = 60000;
  config.learning_starts = 2000;
  config.buffer_size = 200000;
  config.eval_every = 5000;
  config.eval_episodes = 10;
  config.checkpoint_every = 5000;
  return config;
}

std::unique_ptr<nbv::NbvEnv> MakeEnv(const nbv::NbvEnvConfig& config, const std::string& estimator,
                                     const std::string& encoder) {
  return std::make_unique<nbv::NbvEnv>(
      config, std::shared_ptr<nbv::CubePoseEstimator>(nbv::CubePoseEstimator::Load(estimator)),
      std::shared_ptr<nbv::ViewEncoder>(nbv::ViewEncoder::Load(encoder)));
}

fs::path PolicyRunFolder(const std::string& parent, int occluders) {
  return fs::path(parent) / ("occ_" + std::to_string(occluders));
}

// The environment the policy of `parent`/occ_N learned in (its frozen config's "env").
nbv::NbvEnvConfig TrainedEnvConfig(const std::string& parent, int occluders) {
  const fs::path frozen = PolicyRunFolder(parent, occluders) / "nbv_train_config.json";
  GRASPOSE_CHECK_RUNTIME(fs::exists(frozen), "no trained policy for "
                                                 << occluders
                                                 << " occluder(s): " << core::Quote(frozen.string())
                                                 << " is missing (run nbv train first)");
  return nbv::NbvEnvConfigFromJson(io::ReadJsonFile(frozen).at("env"), frozen.string() + ", env");
}

// ----------------------------------------------------------------------------------- train

}  // namespace

CommandResult RunNbvTrain(const NbvTrainOptions& settings, const GlobalOptions& options) {
  const nlohmann::json file = ReadConfigSections(settings.config, {"env", "training"});
  nbv::NbvEnvConfig env_config;
  rl::SacTrainingConfig training = NbvSacDefaults();
  if (file.contains("env")) {
    env_config = io::ReadConfig<nbv::NbvEnvConfig>(file.at("env"), settings.config + ", env");
  }
  if (file.contains("training")) {
    training = io::ReadConfig<rl::SacTrainingConfig>(file.at("training"),
                                                     settings.config + ", training", training);
  }
  if (settings.occluders >= 0) env_config.world.occluders = settings.occluders;
  if (settings.horizon > 0) env_config.world.horizon = settings.horizon;
  if (settings.steps > 0) training.total_steps = settings.steps;
  env_config.ValidateOrThrow();
  training.ValidateOrThrow();
  at::set_num_threads(options.threads > 0 ? options.threads : 1);

  const fs::path dir = PolicyRunFolder(settings.out, env_config.world.occluders);
  const nlohmann::json frozen = {{"env", nbv::ToJson(env_config)},
                                 {"training", rl::ToJson(training)},
                                 {"estimator", settings.estimator},
                                 {"encoder", settings.encoder},
                                 {"init_from", settings.init_from}};
  io::RunFolderOptions folder;
  folder.config_file = "nbv_train_config.json";
  folder.what = "a next-best-view policy training";
  std::unique_ptr<nbv::NbvEnv> env = MakeEnv(env_config, settings.estimator, settings.encoder);
  std::unique_ptr<nbv::NbvEnv> eval_env = MakeEnv(env_config, settings.estimator, settings.encoder);
  io::OpenRunFolder(dir, frozen, folder);
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  const rl::SacTrainingResult run =
      rl::TrainSac(training, *env, *eval_env, dir, progress, settings.init_from);
  const std::string title = "nbv SAC, " + std::to_string(env_config.world.occluders) +
                            " occluder(s)" +
                            (settings.init_from.empty() ? "" : ", from " + settings.init_from);
  rl::WriteSacCurves(dir, title);

  // Where a training step's time went (this run): the environment's parts and the updates.
  const nbv::NbvEnvTiming& timing = env->timing();
  const double steps = std::max<double>(1.0, static_cast<double>(run.steps - run.first_step));
  const double update_ms = 1e3 * run.update_s / steps;
  CommandResult result;
  result.data = {{"run", rl::ToJson(run)},
                 {"dir", dir.string()},
                 {"env_timing_per_view", nbv::ToJson(timing)},
                 {"update_ms_per_step", update_ms},
                 {"occluders", env_config.world.occluders},
                 {"horizon", env_config.world.horizon}};
  io::WriteJsonFile(dir / "train_report.json", result.data);
  std::ostringstream text;
  text << "nbv train, " << env_config.world.occluders << " occluder(s): " << run.steps << " steps ("
       << run.first_step << " before this run), " << run.updates << " updates in "
       << core::FormatDuration(run.train_time_s) << " (" << run.stop_reason << ")\n";
  if (!run.evaluations.empty()) {
    text << "  evaluation return (" << training.eval_episodes << " held-out episodes) by step:";
    for (const rl::SacEvaluation& evaluation : run.evaluations) {
      text << " " << evaluation.step << ": " << core::Fixed(evaluation.mean_return, 1);
    }
    text << "\n";
  }
  const nlohmann::json per_view = nbv::ToJson(timing);
  text << "  " << core::Fixed(run.steps_per_s, 1) << " steps/s; a step: render "
       << core::Fixed(per_view.at("render_ms").get<double>(), 2) << " ms, networks "
       << core::Fixed(per_view.at("networks_ms").get<double>(), 2) << " ms, reward "
       << core::Fixed(per_view.at("reward_ms").get<double>(), 2) << " ms, IK "
       << core::Fixed(per_view.at("ik_ms").get<double>(), 3) << " ms, MuJoCo "
       << core::Fixed(per_view.at("physics_ms").get<double>(), 3) << " ms, SAC update "
       << core::Fixed(update_ms, 2) << " ms\n"
       << "  run folder " << dir.string() << " (returns.png, losses.png, evaluations.json)\n";
  result.text = text.str();
  return result;
}

namespace {

// ------------------------------------------------------------------------------------ eval

// One unit of the evaluation's work, resumable: `count` episodes from `first`.
struct EvalJob {
  std::string name;
  nbv::ViewPolicy policy = nbv::ViewPolicy::kLearned;
  int occluders = 0;
  /// Fig. 5.7: the estimator's epoch (0: the trained model, Table 5.1).
  int epoch = 0;
  int first = 0;
  int count = 0;
};

std::string ScoreCell(const nbv::NbvPolicyScore& score) {
  return core::Fixed(score.score.mean, 2) + " [" + core::Fixed(score.score.low, 2) + ", " +
         core::Fixed(score.score.high, 2) + "]";
}

}  // namespace

CommandResult RunNbvEval(const NbvEvalOptions& settings, const GlobalOptions& options) {
  const nlohmann::json file = ReadConfigSections(settings.config, {"env", "baselines"});
  nbv::NbvEnvConfig env_base;
  nbv::BaselineConfig baselines;
  if (file.contains("env")) {
    env_base = io::ReadConfig<nbv::NbvEnvConfig>(file.at("env"), settings.config + ", env");
  }
  if (file.contains("baselines")) {
    baselines =
        io::ReadConfig<nbv::BaselineConfig>(file.at("baselines"), settings.config + ", baselines");
  }
  GRASPOSE_CHECK_ARG(!settings.occluders.empty(), "--occluders lists no scenario");
  GRASPOSE_CHECK_ARG(!settings.policies.empty(), "--policies lists no policy");
  std::vector<nbv::ViewPolicy> policies;
  for (const std::string& name : settings.policies) policies.push_back(nbv::ParseViewPolicy(name));
  const bool learned = std::count(policies.begin(), policies.end(), nbv::ViewPolicy::kLearned) > 0;
  baselines.ValidateOrThrow();

  // The policy runs' folders and their env configs (a policy plays in the world it learned).
  std::map<int, nbv::NbvEnvConfig> env_of;
  for (const int occluders : settings.occluders) {
    nbv::NbvEnvConfig config = env_base;
    if (learned) config = TrainedEnvConfig(settings.train, occluders);
    config.world.occluders = occluders;
    config.ValidateOrThrow();
    env_of[occluders] = config;
  }
  // The estimator's per-epoch models: beside its model/ in its training folder.
  const fs::path estimator_epochs = fs::exists(fs::path(settings.estimator) / "epochs")
                                        ? fs::path(settings.estimator) / "epochs"
                                        : fs::path(settings.estimator).parent_path() / "epochs";
  std::vector<int> fig_epochs;
  if (settings.fig_episodes > 0 && learned) {
    for (const int epoch : settings.fig_epochs) {
      if (fs::exists(estimator_epochs / ("epoch_" + std::to_string(epoch)))) {
        fig_epochs.push_back(epoch);
      } else {
        GRASPOSE_LOG(kWarning)
            << "Fig. 5.7: no estimator checkpoint "
            << core::Quote((estimator_epochs / ("epoch_" + std::to_string(epoch))).string())
            << "; that epoch is left out";
      }
    }
  }

  std::vector<EvalJob> jobs;
  const auto add_jobs = [&](nbv::ViewPolicy policy, int occluders, int epoch, int episodes) {
    for (int first = 0; first < episodes; first += settings.chunk) {
      EvalJob job;
      job.policy = policy;
      job.occluders = occluders;
      job.epoch = epoch;
      job.first = first;
      job.count = std::min(settings.chunk, episodes - first);
      job.name = (epoch > 0 ? "fig57_epoch" + std::to_string(epoch) : std::string("table")) +
                 "_occ" + std::to_string(occluders) + "_" + nbv::ToString(policy) + "_" +
                 std::to_string(first);
      jobs.push_back(job);
    }
  };
  for (const int occluders : settings.occluders) {
    for (const nbv::ViewPolicy policy : policies) {
      add_jobs(policy, occluders, 0, settings.episodes);
    }
  }
  for (const int epoch : fig_epochs) {
    add_jobs(nbv::ViewPolicy::kLearned, settings.occluders.front(), epoch, settings.fig_episodes);
  }
  // The learned episodes cost the most: start them first so the workers finish together.
  std::stable_sort(jobs.begin(), jobs.end(), [](const EvalJob& a, const EvalJob& b) {
    return (a.policy == nbv::ViewPolicy::kLearned) > (b.policy == nbv::ViewPolicy::kLearned);
  });

  const fs::path out(settings.out);
  const fs::path chunks = out / "episodes";
  fs::create_directories(chunks);
  const int workers = settings.workers > 0 ? settings.workers : core::HardwareThreads();
  at::set_num_threads(1);
  std::atomic<size_t> next{0};
  std::vector<std::exception_ptr> errors(static_cast<size_t>(workers));
  core::ProgressOptions progress_options;
  progress_options.quiet = options.quiet;
  core::ProgressBar bar("nbv eval", static_cast<int64_t>(jobs.size()), progress_options);
  std::mutex bar_mutex;
  std::atomic<int64_t> done{0};
  const auto work = [&](int worker) {
    try {
      // Each worker its own networks and worlds, built when first needed.
      std::map<int, std::unique_ptr<nbv::NbvEnv>> envs;
      std::map<int, std::unique_ptr<rl::SacAgent>> agents;
      std::map<int, std::shared_ptr<nbv::CubePoseEstimator>> estimators;
      std::shared_ptr<nbv::ViewEncoder> encoder;
      const auto estimator_of = [&](int epoch) {
        auto& slot = estimators[epoch];
        if (!slot) {
          slot = nbv::CubePoseEstimator::Load(epoch == 0 ? fs::path(settings.estimator)
                                                         : estimator_epochs /
                                                               ("epoch_" + std::to_string(epoch)));
        }
        return slot;
      };
      for (size_t i = next++; i < jobs.size() && !core::InterruptRequested(); i = next++) {
        const EvalJob& job = jobs[i];
        const fs::path path = chunks / (job.name + ".json");
        if (!fs::exists(path)) {
          if (!encoder) encoder = nbv::ViewEncoder::Load(settings.encoder);
          auto& env = envs[job.occluders];
          if (!env) {
            env = std::make_unique<nbv::NbvEnv>(env_of.at(job.occluders), estimator_of(0), encoder);
          }
          env->SetEstimator(estimator_of(job.epoch));
          const rl::SacAgent* agent = nullptr;
          if (job.policy == nbv::ViewPolicy::kLearned) {
            auto& slot = agents[job.occluders];
            if (!slot) {
              slot = std::make_unique<rl::SacAgent>(
                  rl::LoadSacAgent(PolicyRunFolder(settings.train, job.occluders), *env));
            }
            agent = slot.get();
          }
          nlohmann::json episodes = nlohmann::json::array();
          for (int e = job.first; e < job.first + job.count; ++e) {
            const uint64_t seed = nbv::HeldOutEpisodeSeed(static_cast<uint64_t>(settings.seed), e);
            episodes.push_back(
                nbv::ToJson(nbv::RunNbvEpisode(*env, job.policy, seed, agent, baselines)));
          }
          io::WriteJsonFile(path, {{"job", job.name}, {"episodes", episodes}});
        }
        std::lock_guard<std::mutex> lock(bar_mutex);
        bar.Set(++done);
      }
    } catch (...) {
      errors[static_cast<size_t>(worker)] = std::current_exception();
      core::RequestInterrupt();
    }
  };
  std::vector<std::thread> threads;
  for (int w = 1; w < workers; ++w) threads.emplace_back(work, w);
  work(0);
  for (std::thread& thread : threads) thread.join();
  bar.Finish();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  CommandResult result;
  if (core::InterruptRequested()) {
    result.text = "interrupted: rerun the same command to finish the evaluation\n";
    return result;
  }

  // Gather the episodes per (epoch, occluders, policy).
  std::map<std::tuple<int, int, nbv::ViewPolicy>, std::vector<nbv::NbvEpisodeResult>> groups;
  for (const EvalJob& job : jobs) {
    const fs::path path = chunks / (job.name + ".json");
    const nlohmann::json json = io::ReadJsonFile(path, "evaluation episodes");
    for (const nlohmann::json& episode : json.at("episodes")) {
      groups[{job.epoch, job.occluders, job.policy}].push_back(
          nbv::NbvEpisodeResultFromJson(episode, path.string()));
    }
  }
  // Table 5.1.
  nlohmann::json table = nlohmann::json::array();
  std::ostringstream markdown;
  markdown << "| policy |";
  for (const int occluders : settings.occluders) markdown << " " << occluders << " occluder(s) |";
  markdown << "\n|---|";
  for (size_t i = 0; i < settings.occluders.size(); ++i) markdown << "---|";
  markdown << "\n";
  std::map<std::pair<int, nbv::ViewPolicy>, nbv::NbvPolicyScore> scores;
  for (const nbv::ViewPolicy policy : policies) {
    markdown << "| " << nbv::ToString(policy) << " |";
    for (const int occluders : settings.occluders) {
      const nbv::NbvPolicyScore score = nbv::ScoreEpisodes(groups.at({0, occluders, policy}));
      scores[{occluders, policy}] = score;
      table.push_back(nbv::ToJson(score));
      markdown << " " << ScoreCell(score) << " |";
    }
    markdown << "\n";
  }
  std::ostringstream text;
  text << "nbv eval: Table 5.1, mean rotation error of the last " << baselines.last_estimates
       << " estimates (rad) [95% bootstrap interval], " << settings.episodes
       << " held-out episodes per cell\n"
       << markdown.str();
  nlohmann::json targets = nlohmann::json::array();
  if (learned) {
    for (const int occluders : settings.occluders) {
      const nbv::NbvPolicyScore& mine = scores.at({occluders, nbv::ViewPolicy::kLearned});
      nlohmann::json target = {{"occluders", occluders}};
      if (scores.count({occluders, nbv::ViewPolicy::kTopDown})) {
        const double ratio =
            mine.score.mean / scores.at({occluders, nbv::ViewPolicy::kTopDown}).score.mean;
        target["learned_over_top_down"] = ratio;
        target["at_most_0.35_top_down"] = ratio <= 0.35;
        text << "  " << occluders << " occluder(s): learned / top-down " << core::Fixed(ratio, 2)
             << " (target <= 0.35: " << (ratio <= 0.35 ? "met" : "missed") << ")";
      }
      if (scores.count({occluders, nbv::ViewPolicy::kOrbit})) {
        const bool better =
            mine.score.mean < scores.at({occluders, nbv::ViewPolicy::kOrbit}).score.mean;
        target["better_than_orbit"] = better;
        text << "; better than the orbit: " << (better ? "yes" : "no");
      }
      text << "\n";
      targets.push_back(target);
    }
  }
  io::WriteFileAtomically(out / "table_5_1.md", markdown.str());

  // Fig. 5.7: the learned policy's score and the start view's error per estimator epoch.
  nlohmann::json figure = nlohmann::json::array();
  if (!fig_epochs.empty()) {
    std::vector<learn::MetricsEntry> curve;
    text << "  Fig. 5.7 (" << settings.fig_episodes << " episodes, " << settings.occluders.front()
         << " occluder(s)), mean error (deg) by estimator epoch, "
         << "NBV / single view:";
    for (const int epoch : fig_epochs) {
      const std::vector<nbv::NbvEpisodeResult>& episodes =
          groups.at({epoch, settings.occluders.front(), nbv::ViewPolicy::kLearned});
      std::vector<double> single;
      for (const nbv::NbvEpisodeResult& episode : episodes)
        single.push_back(episode.start_view_rad);
      const nbv::NbvPolicyScore nbv_score = nbv::ScoreEpisodes(episodes);
      const core::MeanInterval single_view = core::BootstrapMeanInterval(single);
      learn::MetricsEntry entry;
      entry.step = epoch;
      entry.values = {{"NBV (learned policy)", core::Degrees(nbv_score.score.mean)},
                      {"single view (start)", core::Degrees(single_view.mean)}};
      curve.push_back(entry);
      figure.push_back({{"epoch", epoch},
                        {"nbv_mean_rad", nbv_score.score.mean},
                        {"nbv_ci95", {nbv_score.score.low, nbv_score.score.high}},
                        {"single_view_mean_rad", single_view.mean},
                        {"single_view_ci95", {single_view.low, single_view.high}}});
      text << " " << epoch << ": " << core::Fixed(core::Degrees(nbv_score.score.mean), 1) << " / "
           << core::Fixed(core::Degrees(single_view.mean), 1);
    }
    text << "\n";
    learn::TrainingCurveOptions plot;
    plot.title = "Fig. 5.7: mean rotation error (deg), next best view vs single view";
    plot.x_label = "estimator training epoch";
    learn::WriteTrainingCurvePng(curve, out / "fig_5_7.png",
                                 {"NBV (learned policy)", "single view (start)"}, plot);
  }
  result.data = {{"table_5_1", table},    {"targets", targets},
                 {"fig_5_7", figure},     {"episodes_per_cell", settings.episodes},
                 {"seed", settings.seed}, {"baselines", io::WriteConfig(baselines)}};
  io::WriteJsonFile(out / "nbv_eval.json", result.data);
  text << "  written: " << (out / "table_5_1.md").string() << ", "
       << (out / "nbv_eval.json").string()
       << (fig_epochs.empty() ? std::string() : ", " + (out / "fig_5_7.png").string()) << "\n";
  result.text = text.str();
  return result;
}

namespace {

// --------------------------------------------------------------------------------- episode

struct EpisodeOptions {
  std::string out = "out/nbv/episode";
  std::string policy = "learned";
  std::string train = "out/nbv/train";
  std::string estimator = kDefaultEstimator;
  std::string encoder = kDefaultEncoder;
  int occluders = 0;
  int64_t seed = 1;
  int frames = 12;
  std::string video;
};

CommandResult RunEpisode(const EpisodeOptions& settings, const GlobalOptions& options) {
  const nbv::ViewPolicy policy = nbv::ParseViewPolicy(settings.policy);
  nbv::NbvEnvConfig config;
  const fs::path run = PolicyRunFolder(settings.train, settings.occluders);
  if (policy == nbv::ViewPolicy::kLearned)
    config = TrainedEnvConfig(settings.train, settings.occluders);
  config.world.occluders = settings.occluders;
  config.ValidateOrThrow();
  at::set_num_threads(options.threads > 0 ? options.threads : 1);
  std::unique_ptr<nbv::NbvEnv> env = MakeEnv(config, settings.estimator, settings.encoder);
  std::unique_ptr<rl::SacAgent> agent;
  if (policy == nbv::ViewPolicy::kLearned) {
    agent = std::make_unique<rl::SacAgent>(rl::LoadSacAgent(run, *env));
  }
  // Every view: the wrist camera (with its estimate's error) beside the scene.
  std::vector<cv::Mat> tiles;
  cv::VideoWriter video;
  const auto on_view = [&](nbv::NbvEnv& e) {
    const nbv::NbvViewRecord& view = e.views().back();
    cv::Mat wrist;
    cv::resize(e.last_image(), wrist, cv::Size(240, 240), 0, 0, cv::INTER_NEAREST);
    cv::Mat tile = io::SideBySide(wrist, e.world().RenderScene(320, 240));
    std::ostringstream label;
    label << "view " << view.step << ": error " << core::Fixed(core::Degrees(view.error_rad), 0)
          << " deg, red " << core::Fixed(100.0 * view.visibility.red_fraction, 0) << "%";
    cv::putText(tile, label.str(), cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    tiles.push_back(tile);
    if (!settings.video.empty()) {
      if (!video.isOpened()) {
        video.open(settings.video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0, tile.size());
        GRASPOSE_CHECK_RUNTIME(video.isOpened(), "cannot write the video "
                                                     << core::Quote(settings.video)
                                                     << " (use a .avi path)");
      }
      video.write(tile);
    }
  };
  nbv::BaselineConfig baselines;
  const nbv::NbvEpisodeResult episode = nbv::RunNbvEpisode(
      *env, policy, static_cast<uint64_t>(settings.seed), agent.get(), baselines, on_view);
  video.release();
  // The filmstrip: `frames` views evenly picked, the last one always.
  std::vector<cv::Mat> picked;
  const int count = static_cast<int>(tiles.size());
  const int shown = std::min(settings.frames, count);
  for (int k = 0; k < shown; ++k) {
    const int index = shown == 1 ? count - 1 : k * (count - 1) / (shown - 1);
    picked.push_back(tiles[static_cast<size_t>(index)]);
  }
  const fs::path out(settings.out);
  const std::string stem = "episode_" + settings.policy + "_occ" +
                           std::to_string(settings.occluders) + "_seed" +
                           std::to_string(settings.seed);
  std::ostringstream title;
  title << "nbv " << settings.policy << ", " << settings.occluders << " occluder(s), seed "
        << settings.seed << ": wrist camera | scene; last-" << baselines.last_estimates << " error "
        << core::Fixed(core::Degrees(episode.score_rad), 1) << " deg";
  io::WriteImage(out / (stem + ".png"), io::TileFilmstrip(picked, 3, 560, title.str()));
  nlohmann::json views = nlohmann::json::array();
  for (const nbv::NbvViewRecord& view : env->views()) views.push_back(nbv::ToJson(view));
  CommandResult result;
  result.data = {{"episode", nbv::ToJson(episode)},
                 {"scenario", nbv::ToJson(env->world().scenario())},
                 {"views", views},
                 {"timing_per_view", nbv::ToJson(env->timing())},
                 {"filmstrip", (out / (stem + ".png")).string()}};
  if (!settings.video.empty()) result.data["video"] = settings.video;
  io::WriteJsonFile(out / (stem + ".json"), result.data);
  std::ostringstream text;
  text << "nbv episode: " << settings.policy << ", " << settings.occluders << " occluder(s), seed "
       << settings.seed << ": " << episode.views << " views, last-" << baselines.last_estimates
       << " rotation error " << core::Fixed(core::Degrees(episode.score_rad), 1)
       << " deg (start view " << core::Fixed(core::Degrees(episode.start_view_rad), 1)
       << " deg), red face " << core::Fixed(100.0 * episode.final_red_fraction, 0)
       << "% visible at the end, " << episode.collisions << " refused moves\n"
       << "  filmstrip " << (out / (stem + ".png")).string()
       << (settings.video.empty() ? std::string() : ", video " + settings.video) << "\n";
  result.text = text.str();
  return result;
}

void AddNetworkOptions(CLI::App& app, std::string* estimator, std::string* encoder) {
  app.add_option("--estimator", *estimator,
                 "The pose estimator (nbv estimator's estimator/ or a model folder)")
      ->capture_default_str();
  app.add_option("--encoder", *encoder, "The state's view autoencoder (nbv autoencoder's folder)")
      ->capture_default_str();
}

}  // namespace

nlohmann::json ReadConfigSections(const std::string& path,
                                  const std::vector<std::string>& sections) {
  if (path.empty()) return nlohmann::json::object();
  const nlohmann::json file = io::ReadJsonFile(path);
  GRASPOSE_CHECK_ARG(file.is_object(), path << ": the config must be a JSON object");
  for (const auto& item : file.items()) {
    if (std::find(sections.begin(), sections.end(), item.key()) == sections.end()) {
      std::string expected;
      for (const std::string& section : sections) {
        expected += (expected.empty() ? "" : ", ") + section;
      }
      GRASPOSE_THROW_ARG(path << ": unknown field " << core::Quote(item.key()) << " (expected "
                              << expected << ")");
    }
  }
  return file;
}

void RegisterNbvAgentCommands(CLI::App& nbv, GlobalOptions& options,
                              std::vector<NbvSubcommand>* subcommands) {
  auto* train_settings = new NbvTrainOptions();  // Lives as long as the process.
  CLI::App* train = nbv.add_subcommand(
      "train",
      "Train the next-best-view policy with Soft Actor-Critic in the arm world for one "
      "scenario (0, 1 or 2 occluders); the thesis trains the occluded ones from the "
      "unoccluded policy (--init-from)");
  train->footer(
      "Example:\n"
      "  graspose nbv train --occluders 0 --steps 60000 --out out/nbv/train\n"
      "  graspose nbv train --occluders 1 --init-from out/nbv/train/occ_0 --out out/nbv/train\n"
      "Output: OUT/occ_N/ (a run folder: nbv_train_config.json, checkpoint/, metrics.jsonl,\n"
      "evaluations.json, returns.png, losses.png, train_report.json with the time per step).\n"
      "Rerun to resume. --config JSON: {\"env\": NbvEnvConfig fields, \"training\":\n"
      "SacTrainingConfig fields}.");
  train->add_option("--out", train_settings->out, "Parent folder of the runs (occ_N/)")
      ->capture_default_str();
  train->add_option("--config", train_settings->config, "JSON config")->check(CLI::ExistingFile);
  AddNetworkOptions(*train, &train_settings->estimator, &train_settings->encoder);
  train->add_option("--occluders", train_settings->occluders, "Occluders (default 0)")
      ->check(IntRange(0, 2));
  train->add_option("--steps", train_settings->steps, "Environment steps (default 60000)")
      ->check(IntRange(1, 100000000));
  train->add_option("--horizon", train_settings->horizon, "Steps per episode (default 50)")
      ->check(IntRange(1, 100000));
  train->add_option("--init-from", train_settings->init_from,
                    "Start from the networks of this run folder (another scenario's)");
  AddGlobalFlags(*train, options);
  DescribeThreads(*train, "libtorch threads (0: 1, which keeps a run exactly resumable)");
  subcommands->push_back(
      {train, [train_settings, &options] { return RunNbvTrain(*train_settings, options); }});

  auto* eval_settings = new NbvEvalOptions();  // Lives as long as the process.
  CLI::App* eval = nbv.add_subcommand(
      "eval",
      "Thesis Table 5.1 (random, top-down, orbit and learned views over held-out episodes, "
      "each scenario) and Fig. 5.7 (the learned policy with each estimator epoch vs a single "
      "view)");
  eval->footer(
      "Example:\n"
      "  graspose nbv eval --train out/nbv/train --episodes 200 --out out/nbv/eval\n"
      "  graspose nbv eval --policies random,top_down,orbit --fig-episodes 0\n"
      "Output: table_5_1.md, nbv_eval.json (every cell with its 95% bootstrap interval, the\n"
      "targets), fig_5_7.png, episodes/ (one file per chunk of episodes; rerun to resume).\n"
      "--config JSON: {\"env\": NbvEnvConfig fields (baselines only), \"baselines\":\n"
      "BaselineConfig fields}.");
  eval->add_option("--out", eval_settings->out, "Output folder")->capture_default_str();
  eval->add_option("--train", eval_settings->train, "nbv train's parent folder (occ_N/ runs)")
      ->capture_default_str();
  eval->add_option("--config", eval_settings->config, "JSON config")->check(CLI::ExistingFile);
  AddNetworkOptions(*eval, &eval_settings->estimator, &eval_settings->encoder);
  eval->add_option("--occluders", eval_settings->occluders, "Scenarios (comma-separated)")
      ->delimiter(',')
      ->check(IntRange(0, 2))
      ->capture_default_str();
  eval->add_option("--policies", eval_settings->policies,
                   "Policies: random, top_down, orbit, learned (comma-separated)")
      ->delimiter(',')
      ->capture_default_str();
  eval->add_option("--episodes", eval_settings->episodes, "Held-out episodes per cell")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  eval->add_option("--fig-epochs", eval_settings->fig_epochs,
                   "Fig. 5.7: estimator epochs (epochs/epoch_K beside --estimator)")
      ->delimiter(',')
      ->check(IntRange(1, 1000))
      ->capture_default_str();
  eval->add_option("--fig-episodes", eval_settings->fig_episodes,
                   "Fig. 5.7: episodes per epoch (0: no figure)")
      ->check(IntRange(0, 100000))
      ->capture_default_str();
  eval->add_option("--seed", eval_settings->seed, "Seed of the held-out episodes")
      ->check(AtLeast(0))
      ->capture_default_str();
  eval->add_option("--workers", eval_settings->workers, "Parallel workers (0: one per core)")
      ->check(IntRange(0, 64));
  eval->add_option("--chunk", eval_settings->chunk, "Episodes per resumable chunk")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  AddGlobalFlags(*eval, options);
  DescribeThreads(*eval, "unused (one libtorch thread per worker; see --workers)");
  subcommands->push_back(
      {eval, [eval_settings, &options] { return RunNbvEval(*eval_settings, options); }});

  auto* episode_settings = new EpisodeOptions();  // Lives as long as the process.
  CLI::App* episode = nbv.add_subcommand(
      "episode",
      "Play one episode of a policy (learned, random, top_down, orbit) and write a filmstrip "
      "(wrist camera | scene) with each view's estimate error, and optionally a video");
  episode->footer(
      "Example:\n"
      "  graspose nbv episode --policy learned --occluders 1 --seed 7 --video ep.avi\n"
      "Output: episode_POLICY_occN_seedS.png (filmstrip) and .json (every view: estimate,\n"
      "error, visible fractions, reward terms, contacts), the video when asked (MJPG .avi).");
  episode->add_option("--out", episode_settings->out, "Output folder")->capture_default_str();
  episode->add_option("--policy", episode_settings->policy, "learned, random, top_down or orbit")
      ->capture_default_str();
  episode->add_option("--train", episode_settings->train, "nbv train's parent folder")
      ->capture_default_str();
  AddNetworkOptions(*episode, &episode_settings->estimator, &episode_settings->encoder);
  episode->add_option("--occluders", episode_settings->occluders, "Occluders")
      ->check(IntRange(0, 2))
      ->capture_default_str();
  episode->add_option("--seed", episode_settings->seed, "Scenario seed")
      ->check(AtLeast(0))
      ->capture_default_str();
  episode->add_option("--frames", episode_settings->frames, "Filmstrip tiles")
      ->check(IntRange(1, 100))
      ->capture_default_str();
  episode->add_option("--video", episode_settings->video, "Also write this video (.avi)");
  AddGlobalFlags(*episode, options);
  DescribeThreads(*episode, "libtorch threads (0: 1)");
  subcommands->push_back(
      {episode, [episode_settings, &options] { return RunEpisode(*episode_settings, options); }});
}

}  // namespace graspose::app
