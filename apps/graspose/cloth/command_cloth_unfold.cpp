// graspose cloth unfold: the unfolding planner of thesis 4.2.5 in closed loop on the simulated
// cloth, with the method's perception or a baseline's; writes each episode's JSON, filmstrips
// and a summary (thesis Table 4.3's outcome cases).
#include <ATen/Parallel.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "cloth/cloth_commands.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/unfold/unfold_run.h"
#include "graspose/core/error.h"
#include "graspose/core/process.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct UnfoldOptions {
  std::string cloth;  // empty: the config file's cloth, else the built-in "training"
  std::string perception = "exact";
  std::string model = "out/cloth/edges";
  std::string config;
  int attempts = 1;
  int workers = 1;
  int64_t seed = 1;
  int max_actions = 0;
  std::string out = "out/cloth/unfold";
  std::string video;
};

CommandResult RunUnfold(const UnfoldOptions& settings, const GlobalOptions& options) {
  SetUpClothThreads(options);
  cloth::UnfoldConfig config;
  if (!settings.config.empty()) {
    config = io::ReadConfig<cloth::UnfoldConfig>(io::ReadJsonFile(settings.config), settings.config,
                                                 config);
  }
  config.world.cloth = ClothFromOption(settings.cloth, config.world.cloth);
  if (settings.max_actions != 0) config.max_actions = settings.max_actions;
  config.ValidateOrThrow();
  const cloth::UnfoldPerception perception = cloth::ParseUnfoldPerception(settings.perception);
  std::optional<cloth::EdgeClassifier> classifier;
  if (perception == cloth::UnfoldPerception::kClassifier)
    classifier.emplace(cloth::EdgeClassifier::Load(ClothModelFolder(settings.model)));
  cloth::UnfoldRunOptions run;
  run.first_seed = static_cast<uint64_t>(settings.seed);
  run.attempts = settings.attempts;
  run.workers = settings.workers;
  run.video = settings.video;
  run.progress = !options.quiet;
  run.ValidateOrThrow();
  // Episodes on several workers share the classifier: one libtorch thread each.
  if (settings.workers > 1) at::set_num_threads(1);
  CommandResult result;
  result.data = cloth::RunUnfoldEpisodes(config, perception, classifier ? &*classifier : nullptr,
                                         settings.out, run);
  result.text = cloth::UnfoldSummaryText(result.data);
  return result;
}

}  // namespace

void RegisterClothUnfoldCommands(CLI::App& cloth, GlobalOptions& options,
                                 std::vector<ClothSubcommand>* subcommands) {
  auto* settings = new UnfoldOptions();
  CLI::App* unfold = cloth.add_subcommand(
      "unfold",
      "Unfold the simulated hanging cloth in closed loop (thesis Fig. 4.12): type the lateral "
      "corners from the depth edges, then Grasp, Rotate, Shake, Follow-Edge and Unfold until "
      "two consecutive corners are held and the cloth spreads");
  unfold->footer(
      "Examples:\n"
      "  graspose cloth unfold --cloth training --perception exact --seed 3 --out /tmp/unfold\n"
      "  graspose cloth unfold --cloth A --perception classifier --model out/cloth/edges \\\n"
      "      --attempts 50 --out out/cloth/unfold/A_classifier --json\n"
      "Perception: classifier (the trained edge model), exact (the simulator's hem labels: the\n"
      "upper bound), extreme (no edge classes: grasp the lateral extreme point). Each episode\n"
      "writes episode_SEED.json; filmstrips (PNG) for every episode of a run of at most 5, else\n"
      "for the first success and the first of each failure kind. A rerun skips finished episodes.");
  unfold->add_option("--cloth", settings->cloth,
                     "Built-in cloth (training, A, B, C, D) or a cloth file (FILE.json); default: "
                     "the --config file's cloth, else training");
  unfold->add_option("--perception", settings->perception, "classifier, exact or extreme")
      ->check(CLI::IsMember({"classifier", "exact", "extreme"}))
      ->capture_default_str();
  unfold->add_option("--model", settings->model, "Edge model folder (for --perception classifier)")
      ->capture_default_str();
  unfold->add_option("--config", settings->config, "An UnfoldConfig JSON (unfold_config.json)")
      ->check(CLI::ExistingFile);
  unfold->add_option("--attempts", settings->attempts, "Episodes (seeds --seed, --seed + 1, ...)")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  unfold
      ->add_option("--workers", settings->workers,
                   "Episodes run at once, one cloth world each (results do not depend on it)")
      ->check(IntRange(1, 64))
      ->capture_default_str();
  unfold->add_option("--seed", settings->seed, "First episode's seed (>= 0)")
      ->check(AtLeast(0))
      ->capture_default_str();
  unfold->add_option("--max-actions", settings->max_actions, "Action budget of an episode")
      ->check(IntRange(1, 200));
  unfold->add_option("--out", settings->out, "Output folder")->capture_default_str();
  unfold->add_option("--video", settings->video, "Also write the first episode as a video (.avi)");
  AddGlobalFlags(*unfold, options);
  DescribeThreads(*unfold, "libtorch threads for the classifier (0: one per core)");
  subcommands->push_back({unfold, [settings, &options] { return RunUnfold(*settings, options); }});
}

}  // namespace graspose::app
