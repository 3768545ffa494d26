// graspose nbv demo: the whole next-best-view pipeline in one command (thesis ch. 5): render
// the cube's views, train the pose estimator and the state's autoencoder on them, train the
// policy without occluders, then the 1- and 2-occluder policies from its networks (in
// parallel, one core each), and evaluate Table 5.1 and Fig. 5.7 on held-out episodes.
// Every stage resumes: rerun the same command after an interruption.
#include <ATen/Parallel.h>

#include <chrono>
#include <exception>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/io/json_config.h"
#include "graspose/nbv/estimator/cube_estimator.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/nbv/estimator/view_autoencoder.h"
#include "nbv_commands.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

// What each stage does in a budget.
struct DemoBudget {
  int views = 4000;
  int estimator_epochs = 25;
  int autoencoder_epochs = 20;
  int64_t unoccluded_steps = 100000;
  int64_t occluded_steps = 60000;
  int episodes = 200;
  int fig_episodes = 100;
  std::vector<int> fig_epochs = {1, 2, 3, 5, 10, 15, 20, 25};
};

// The full demo: about 45 minutes on 2 cores (docs/BENCHMARKS.md "Next best view"); --quick
// about 15: the same estimator and autoencoder (they take 3 minutes and the policy is only as
// good as the estimator: with 1,500 views and 10 epochs it read 44 deg, and the quick policies
// hardly beat top-down), under a third of the policy steps, a quarter of the episodes.
DemoBudget QuickBudget() {
  DemoBudget budget;
  budget.unoccluded_steps = 30000;
  budget.occluded_steps = 15000;
  budget.episodes = 50;
  budget.fig_episodes = 20;
  budget.fig_epochs = {1, 5, 25};
  return budget;
}

struct DemoOptions {
  std::string out = "out/nbv/demo";
  bool quick = false;
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

CommandResult RunDemo(const DemoOptions& settings, const GlobalOptions& options) {
  const DemoBudget budget = settings.quick ? QuickBudget() : DemoBudget{};
  const fs::path out(settings.out);
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  nlohmann::json stages = nlohmann::json::object();
  std::ostringstream text;
  text << "nbv demo" << (settings.quick ? " (quick)" : "") << " in " << out.string() << "\n";
  const auto interrupted = [&](const std::string& stage) {
    CommandResult result;
    result.data = {{"stages", stages}, {"interrupted_in", stage}};
    result.text = text.str() + "interrupted in " + stage + ": rerun the same command to go on\n";
    return result;
  };

  // 1. The cube's views, the estimator and the autoencoder (both cores).
  at::set_num_threads(options.threads > 0 ? options.threads : core::HardwareThreads());
  auto start = std::chrono::steady_clock::now();
  nbv::CubeViewsConfig views;
  views.views = budget.views;
  const nbv::CubeViewsSummary made = nbv::GenerateCubeViews(views, out / "views", progress);
  stages["views"] = {{"summary", nbv::ToJson(made)}, {"seconds", Seconds(start)}};
  if (made.interrupted) return interrupted("views");
  start = std::chrono::steady_clock::now();
  nbv::CubeEstimatorConfig estimator;
  estimator.training.epochs = budget.estimator_epochs;
  const nbv::CubeEstimatorSummary trained =
      nbv::TrainCubeEstimator(estimator, out / "views", out / "estimator", progress);
  stages["estimator"] = {{"summary", nbv::ToJson(trained)}, {"seconds", Seconds(start)}};
  if (trained.stop_reason == "interrupted") return interrupted("estimator");
  text << "  estimator: " << trained.train_views << " views, held-out error "
       << core::Fixed(trained.best_val_error_deg, 1) << " deg\n";
  start = std::chrono::steady_clock::now();
  nbv::ViewAutoencoderConfig autoencoder;
  autoencoder.training.epochs = budget.autoencoder_epochs;
  const nbv::ViewAutoencoderSummary encoded =
      nbv::TrainViewAutoencoder(autoencoder, out / "views", out / "autoencoder", progress);
  stages["autoencoder"] = {{"summary", nbv::ToJson(encoded)}, {"seconds", Seconds(start)}};
  if (encoded.stop_reason == "interrupted") return interrupted("autoencoder");
  text << "  autoencoder: held-out RMSE " << core::Fixed(encoded.best_val_rmse, 1)
       << " grey levels (mean image " << core::Fixed(encoded.mean_image_rmse, 1) << ")\n";

  // 2. The policies: 0 occluders, then 1 and 2 from its networks, one core each.
  NbvTrainOptions train;
  train.out = (out / "train").string();
  train.estimator = (out / "estimator").string();
  train.encoder = (out / "autoencoder").string();
  GlobalOptions one_thread = options;
  one_thread.threads = 1;
  start = std::chrono::steady_clock::now();
  NbvTrainOptions unoccluded = train;
  unoccluded.occluders = 0;
  unoccluded.steps = budget.unoccluded_steps;
  stages["train_0"] = RunNbvTrain(unoccluded, one_thread).data;
  stages["train_0"]["seconds"] = Seconds(start);
  if (core::InterruptRequested()) return interrupted("train_0");
  start = std::chrono::steady_clock::now();
  std::vector<CommandResult> occluded(2);
  std::vector<std::exception_ptr> errors(2);
  GlobalOptions parallel = one_thread;
  parallel.quiet = true;  // two progress bars would interleave
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) {
    threads.emplace_back([&, i] {
      try {
        NbvTrainOptions run = train;
        run.occluders = i + 1;
        run.steps = budget.occluded_steps;
        run.init_from = (out / "train" / "occ_0").string();
        occluded[static_cast<size_t>(i)] = RunNbvTrain(run, parallel);
      } catch (...) {
        errors[static_cast<size_t>(i)] = std::current_exception();
        core::RequestInterrupt();
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  stages["train_1"] = occluded[0].data;
  stages["train_2"] = occluded[1].data;
  stages["train_1_2_seconds"] = Seconds(start);
  if (core::InterruptRequested()) return interrupted("train_1_2");
  for (const nlohmann::json* stage : {&stages["train_0"], &stages["train_1"], &stages["train_2"]}) {
    const nlohmann::json& run = stage->at("run");
    text << "  policy, " << stage->at("occluders") << " occluder(s): " << run.at("steps")
         << " steps, last evaluation return "
         << (run.at("evaluations").empty()
                 ? std::string("-")
                 : core::Fixed(run.at("evaluations").back().at("mean_return").get<double>(), 1))
         << ", " << core::Fixed(run.at("steps_per_s").get<double>(), 0) << " steps/s\n";
  }

  // 3. Table 5.1 and Fig. 5.7.
  start = std::chrono::steady_clock::now();
  NbvEvalOptions eval;
  eval.out = (out / "eval").string();
  eval.train = train.out;
  eval.estimator = train.estimator;
  eval.encoder = train.encoder;
  eval.episodes = budget.episodes;
  eval.fig_episodes = budget.fig_episodes;
  eval.fig_epochs.clear();
  for (const int epoch : budget.fig_epochs) {
    if (epoch <= budget.estimator_epochs) eval.fig_epochs.push_back(epoch);
  }
  const CommandResult table = RunNbvEval(eval, options);
  stages["eval"] = table.data;
  stages["eval_seconds"] = Seconds(start);
  text << table.text;
  CommandResult result;
  result.data = {{"quick", settings.quick}, {"stages", stages}};
  io::WriteJsonFile(out / "demo_report.json", result.data);
  double total_s = 0.0;
  for (const char* key : {"views", "estimator", "autoencoder", "train_0"}) {
    total_s += stages[key].at("seconds").get<double>();
  }
  total_s += stages["train_1_2_seconds"].get<double>() + stages["eval_seconds"].get<double>();
  text << "  this run took " << core::FormatDuration(total_s) << "; report "
       << (out / "demo_report.json").string() << "\n";
  result.text = text.str();
  return result;
}

}  // namespace

void RegisterNbvDemoCommand(CLI::App& nbv, GlobalOptions& options,
                            std::vector<NbvSubcommand>* subcommands) {
  auto* settings = new DemoOptions();  // Lives as long as the process.
  CLI::App* demo = nbv.add_subcommand(
      "demo",
      "The whole next-best-view pipeline: views, estimator, autoencoder, the policies for 0, "
      "1 and 2 occluders (the occluded ones from the unoccluded), Table 5.1 and Fig. 5.7");
  demo->footer(
      "Example:\n"
      "  graspose nbv demo --out out/nbv/demo           (about 45 min on 2 cores)\n"
      "  graspose nbv demo --quick --out out/nbv/quick  (about 15 min)\n"
      "Output: views/, estimator/, autoencoder/, train/occ_N/ (returns.png, losses.png),\n"
      "eval/ (table_5_1.md, fig_5_7.png, nbv_eval.json), demo_report.json. Every stage\n"
      "resumes: rerun the same command after an interruption.");
  demo->add_option("--out", settings->out, "Output folder")->capture_default_str();
  demo->add_flag("--quick", settings->quick,
                 "The short budget (about 15 min): fewer policy steps and episodes");
  AddGlobalFlags(*demo, options);
  DescribeThreads(*demo,
                  "libtorch threads for the estimator and autoencoder (0: one per core); the "
                  "policies train on one thread each");
  subcommands->push_back({demo, [settings, &options] { return RunDemo(*settings, options); }});
}

}  // namespace graspose::app
