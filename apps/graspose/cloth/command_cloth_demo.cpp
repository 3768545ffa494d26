// graspose cloth demo: the cloth pipeline end to end on 2 cores: film the training cloth and the
// four unseen ones, train the edge detectors, score them (thesis Table 4.5), and unfold each
// cloth in closed loop with the classifier and both baselines (Tables 4.3 and 4.4). Every stage
// resumes, so a rerun after a stop continues where it stopped.
//
// Output layout under --out:
//   training_1, training_2/   the training cloth's two datasets (filmed at once, two seeds)
//   A, B, C, D/               the unseen cloths' datasets
//   edges/                    the trained model (cloth train's run folder)
//   eval/                     Table 4.5 (cloth eval)
//   unfold/CLOTH_PERCEPTION/  the episodes (cloth unfold's run folders)
//   cloth_demo_report.md      the three tables beside the thesis's, and each stage's time
#include <ATen/Parallel.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cloth/cloth_commands.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/train/edge_eval.h"
#include "graspose/cloth/train/edge_train.h"
#include "graspose/cloth/unfold/unfold_run.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/core/thread_pool.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct DemoOptions {
  std::string out = "out/cloth_demo";
  bool quick = false;
  int workers = 2;
};

// What each stage does; the quick variant (for tests) shrinks everything.
struct DemoPlan {
  int training_rounds = 12, unseen_rounds = 2, frames_per_turn = 16;
  int local_steps = 1500, global_steps = 600;
  int training_attempts = 20, unseen_attempts = 10, baseline_attempts = 10;
  int max_actions = 0;  // 0: the episode config's default
};

DemoPlan MakePlan(bool quick) {
  DemoPlan plan;
  if (!quick) return plan;
  plan.training_rounds = 2;
  plan.unseen_rounds = 1;
  plan.frames_per_turn = 2;
  plan.local_steps = 30;
  plan.global_steps = 10;
  plan.training_attempts = 1;
  plan.unseen_attempts = 1;
  plan.baseline_attempts = 1;
  plan.max_actions = 1;
  return plan;
}

class StageClock {
 public:
  void Done(const std::string& stage) {
    const auto now = std::chrono::steady_clock::now();
    times_.push_back({stage, std::chrono::duration<double>(now - last_).count()});
    last_ = now;
  }
  std::string Markdown() const {
    std::ostringstream text;
    text << "| stage | minutes |\n|---|---|\n";
    double total = 0.0;
    for (const auto& [stage, seconds] : times_) {
      text << "| " << stage << " | " << core::Fixed(seconds / 60.0, 1) << " |\n";
      total += seconds;
    }
    text << "| all | " << core::Fixed(total / 60.0, 1) << " |\n";
    return text.str();
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  std::vector<std::pair<std::string, double>> times_;
};

std::string Ratio(const json& summary, const char* numerator, const char* denominator) {
  const int d = summary.at(denominator).get<int>();
  return d > 0 ? core::Percent(double(summary.at(numerator).get<int>()) / d) + "%" : "-";
}

// Thesis Table 4.3 for one perception on the training cloth.
std::string CasesRow(const std::string& name, const json& s) {
  const json& c = s.at("cases");
  const int n = s.at("attempts").get<int>();
  const auto pct = [&](const char* key) { return core::Percent(double(c.at(key).get<int>()) / n); };
  std::ostringstream row;
  row << "| " << name << " | " << n << " | " << pct("O_O") << " | " << pct("X_O") << " | "
      << pct("O_X") << " | " << pct("X_X") << " | " << Ratio(s, "successes", "attempts") << " | "
      << Ratio(s, "correctly_classified_steps", "classified_steps") << " |\n";
  return row.str();
}

std::string CausesText(const json& s) {
  std::string text;
  for (const auto& [cause, count] : s.at("causes").items()) {
    if (count.get<int>() > 0)
      text += (text.empty() ? "" : ", ") + cause + " " + std::to_string(count.get<int>());
  }
  return text.empty() ? "-" : text;
}

CommandResult RunDemo(const DemoOptions& settings, const GlobalOptions& options) {
  const DemoPlan plan = MakePlan(settings.quick);
  const fs::path out(settings.out);
  fs::create_directories(out);
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  StageClock clock;
  core::ThreadPool pool(settings.workers - 1);

  // 1. Film: the training cloth as two datasets at once, then the four unseen cloths.
  struct Film {
    std::string cloth, folder;
    int rounds;
    int64_t seed;
  };
  std::vector<Film> films = {{"training", "training_1", plan.training_rounds, 1},
                             {"training", "training_2", plan.training_rounds, 2}};
  for (const std::string& name : {"A", "B", "C", "D"})
    films.push_back({name, name, plan.unseen_rounds, 1000 + name[0]});
  pool.ParallelFor(films.size(), [&](size_t k) {
    cloth::ClothDatasetConfig config;
    config.world.cloth = cloth::BuiltinCloth(films[k].cloth);
    config.rounds = films[k].rounds;
    config.frames_per_turn = plan.frames_per_turn;
    config.seed = films[k].seed;
    core::ProgressOptions quiet;
    quiet.quiet = true;
    cloth::GenerateClothDataset(config, out / films[k].folder, quiet);
  });
  clock.Done("film the datasets");

  // 2. Train the detectors on both training datasets.
  at::set_num_threads(options.threads > 0 ? options.threads : core::HardwareThreads());
  cloth::EdgeTrainConfig train;
  train.local.steps = plan.local_steps;
  train.local.eval_every = train.local.checkpoint_every = std::max(1, plan.local_steps / 3);
  train.global.steps = plan.global_steps;
  train.global.eval_every = train.global.checkpoint_every = std::max(1, plan.global_steps / 3);
  const cloth::EdgeTrainSummary trained = cloth::TrainEdgeDetectors(
      {out / "training_1", out / "training_2"}, train, out / "edges", progress);
  GRASPOSE_CHECK_ARG(!trained.interrupted, "cloth demo: training was interrupted; rerun");
  clock.Done("train the edge detectors");

  // 3. Table 4.5 on the unseen cloths.
  const cloth::EdgeClassifier model = cloth::EdgeClassifier::Load(out / "edges" / "model");
  cloth::EdgeEvalOptions eval;
  eval.threads = options.threads;
  const std::vector<cloth::EdgeDatasetEval> evals =
      cloth::EvaluateEdgeModel(model, {out / "A", out / "B", out / "C", out / "D"}, eval, progress);
  const std::string table_45 = cloth::EdgeEvalTable(evals);
  io::WriteFileAtomically(out / "eval" / "edge_eval.md", table_45);
  const cv::Mat examples = cloth::EdgeExamplesImage(evals);
  if (!examples.empty()) io::WriteImage(out / "eval" / "edge_examples.png", examples);
  clock.Done("score the edges (Table 4.5)");

  // 4. Unfold: the classifier on every cloth, both baselines on the training cloth.
  if (settings.workers > 1) at::set_num_threads(1);
  const auto unfold = [&](const std::string& cloth_name, cloth::UnfoldPerception perception,
                          int attempts) {
    cloth::UnfoldConfig config;
    config.world.cloth = cloth::BuiltinCloth(cloth_name);
    if (plan.max_actions > 0) {
      config.max_actions = plan.max_actions;
      config.initial_settle_s = 1.0;
    }
    cloth::UnfoldRunOptions run;
    run.attempts = attempts;
    run.workers = settings.workers;
    run.first_seed = 1;
    run.progress = !options.quiet;
    const std::string folder = cloth_name + "_" + cloth::UnfoldPerceptionName(perception);
    return cloth::RunUnfoldEpisodes(
        config, perception, perception == cloth::UnfoldPerception::kClassifier ? &model : nullptr,
        out / "unfold" / folder, run);
  };
  std::map<std::string, json> unfolded;
  unfolded["classifier"] =
      unfold("training", cloth::UnfoldPerception::kClassifier, plan.training_attempts);
  unfolded["exact"] =
      unfold("training", cloth::UnfoldPerception::kExactLabels, plan.baseline_attempts);
  unfolded["extreme"] =
      unfold("training", cloth::UnfoldPerception::kLateralExtreme, plan.baseline_attempts);
  std::map<std::string, json> unseen;
  for (const std::string& name : {"A", "B", "C", "D"})
    unseen[name] = unfold(name, cloth::UnfoldPerception::kClassifier, plan.unseen_attempts);
  clock.Done("unfold (Tables 4.3 and 4.4)");

  // 5. The report.
  static const std::map<std::string, std::pair<int, int>> kThesis44 = {
      {"A", {100, 85}}, {"B", {85, 80}}, {"C", {95, 95}}, {"D", {95, 85}}};
  std::ostringstream report;
  report << "# graspose cloth demo\n\n"
         << "Corner classification: the lateral corners typed from the classified edges as from "
            "the simulator's exact labels, in every step of the episode (thesis: \"correct in all "
            "the steps\"). Unfolding: two consecutive corners held and the cloth spread, judged "
            "by the simulator (docs/user_guide.md, cloth unfold).\n\n"
         << "## Table 4.3: outcomes on the training cloth\n\n"
         << "| perception | attempts | O/O | X/O | O/X | X/X | unfolded | corners right, steps |\n"
         << "|---|---|---|---|---|---|---|---|\n"
         << CasesRow("classifier (the method)", unfolded["classifier"])
         << CasesRow("exact labels (upper bound)", unfolded["exact"])
         << CasesRow("lateral extreme (no classes)", unfolded["extreme"])
         << "| thesis (20 attempts) | 20 | 75 | 10 | 15 | 0 | 85 | 85.7 |\n\n"
         << "Causes of the failures: classifier " << CausesText(unfolded["classifier"])
         << "; exact " << CausesText(unfolded["exact"]) << "; extreme "
         << CausesText(unfolded["extreme"]) << ".\n\n"
         << "## Table 4.4: the unseen cloths (classifier)\n\n"
         << "| cloth | attempts | corner classification | unfolding | thesis corner classif. | "
            "thesis unfolding | causes of failures |\n|---|---|---|---|---|---|---|\n";
  for (const auto& [name, s] : unseen) {
    const int n = s.at("attempts").get<int>();
    const int right = s.at("cases").at("O_O").get<int>() + s.at("cases").at("O_X").get<int>();
    report << "| " << name << " | " << n << " | " << core::Percent(double(right) / n) << "% | "
           << Ratio(s, "successes", "attempts") << " | " << kThesis44.at(name).first << "% | "
           << kThesis44.at(name).second << "% | " << CausesText(s) << " |\n";
  }
  report << "\n## Table 4.5: edge pixel accuracy on the unseen cloths\n\n"
         << table_45 << "\n## Time on this machine\n\n"
         << clock.Markdown();
  io::WriteFileAtomically(out / "cloth_demo_report.md", report.str());

  CommandResult result;
  result.data = {{"out", out.string()},
                 {"report", (out / "cloth_demo_report.md").string()},
                 {"training", unfolded},
                 {"unseen", unseen}};
  result.text = report.str();
  return result;
}

}  // namespace

void RegisterClothDemoCommands(CLI::App& cloth, GlobalOptions& options,
                               std::vector<ClothSubcommand>* subcommands) {
  auto* settings = new DemoOptions();
  CLI::App* demo = cloth.add_subcommand(
      "demo",
      "The cloth pipeline end to end: film the training and unseen cloths, train the edge "
      "detectors, score them (Table 4.5) and unfold each cloth with the classifier and the two "
      "baselines (Tables 4.3, 4.4); about 45 minutes on 2 cores");
  demo->footer(
      "Example:\n"
      "  graspose cloth demo --out out/cloth_demo\n"
      "Writes cloth_demo_report.md under --out, with each stage's folder beside it (datasets,\n"
      "edges/, eval/, unfold/). Every stage resumes: rerun the same command after a stop.");
  demo->add_option("--out", settings->out, "Output folder")->capture_default_str();
  demo->add_flag("--quick", settings->quick,
                 "A few frames, steps and episodes: checks the wiring in a few minutes");
  demo->add_option("--workers", settings->workers,
                   "Datasets filmed and episodes run at once (one core each)")
      ->check(IntRange(1, 64))
      ->capture_default_str();
  AddGlobalFlags(*demo, options);
  DescribeThreads(*demo, "libtorch threads for training and scoring (0: one per core)");
  subcommands->push_back({demo, [settings, &options] { return RunDemo(*settings, options); }});
}

}  // namespace graspose::app
