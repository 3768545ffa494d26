// graspose cloth: the cloth pipeline (thesis 3.3.2 and 4.2). `cloth generate` films a dataset
// of the simulated hanging cloth; train, edges and eval are in command_cloth_edges.cpp.
#include <nlohmann/json.hpp>
#include <sstream>

#include "cloth/cloth_commands.h"
#include "command.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::app {
namespace {

struct GenerateOptions {
  std::string out = "out/cloth/training";
  std::string cloth;  // empty: the config file's cloth, else the built-in "training"
  std::string config;
  int rounds = 0;
  int frames_per_turn = 0;
  int64_t seed = -1;
};

CommandResult RunGenerate(const GenerateOptions& settings, const GlobalOptions& options) {
  cloth::ClothDatasetConfig config;
  config.world.cloth = cloth::BuiltinCloth("training");
  if (!settings.config.empty()) {
    config = io::ReadConfig<cloth::ClothDatasetConfig>(io::ReadJsonFile(settings.config),
                                                       settings.config, config);
  }
  config.world.cloth = ClothFromOption(settings.cloth, config.world.cloth);
  if (settings.rounds > 0) config.rounds = settings.rounds;
  if (settings.frames_per_turn > 0) config.frames_per_turn = settings.frames_per_turn;
  if (settings.seed >= 0) config.seed = settings.seed;
  config.ValidateOrThrow();
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  const cloth::ClothDatasetSummary summary =
      cloth::GenerateClothDataset(config, settings.out, progress);
  CommandResult result;
  result.data = cloth::ToJson(summary);
  result.data["cloth"] = config.world.cloth.name;
  std::ostringstream text;
  text << "filmed cloth " << config.world.cloth.name << ": " << summary.frames << " frames in "
       << summary.rounds << " rounds (" << summary.frames_this_run << " this run) into "
       << settings.out << "\n"
       << "  regrasped point a corner in " << summary.corner_regrasps << " of " << summary.rounds
       << " rounds (within one particle: " << summary.near_corner_regrasps << ")\n"
       << "  colour vs exact physical-edge labels: mean IoU "
       << core::Fixed(summary.mean_label_iou, 3) << "\n";
  if (summary.skipped_frames > 0) {
    text << "  " << summary.skipped_frames << " frames skipped (no cloth or no edges in view)\n";
  }
  if (summary.interrupted) text << "  interrupted: rerun the same command to continue\n";
  result.text = text.str();
  return result;
}

}  // namespace

Command RegisterClothCommand(CLI::App& parent, GlobalOptions& options) {
  Command command;
  command.app = parent.add_subcommand(
      "cloth",
      "Cloth from depth (thesis 4.2): film datasets of a simulated hanging cloth, train the edge "
      "detectors, classify edges of real or simulated depth images");
  command.app->require_subcommand(1);
  command.app->footer(
      "Example:\n"
      "  graspose cloth generate --cloth training --rounds 4 --out out/cloth/training --json\n"
      "  graspose cloth train --data out/cloth/training --out out/cloth/edges\n"
      "Commands: generate, train, edges, eval, unfold, demo. Options of every command: --json, "
      "--quiet, "
      "--threads, --log-level.");

  auto* generate_settings = new GenerateOptions();  // Lives as long as the process.
  CLI::App* generate = command.app->add_subcommand(
      "generate",
      "Film a dataset: the held cloth turns about the vertical while the depth camera films it; "
      "after each turn it is regrasped into a new shape (thesis 4.2.1). Writes sensor depth, "
      "colour, colour labels and exact labels per frame");
  generate->footer(
      "Example:\n"
      "  graspose cloth generate --cloth A --rounds 10 --frames-per-turn 24 --seed 2 \\\n"
      "      --out out/cloth/A --json\n"
      "Output: cloth_dataset.json (camera, poses, per-frame border and corners in the camera),\n"
      "cloth_dataset_config.json, frames/NNNNNN_{depth,rgb,labels,exact}.png (depth 16-bit mm;\n"
      "labels 0 background, 1 fold edge, 2 physical edge). Rerun to resume.\n"
      "Built-in cloths: training, A, B, C, D (thesis 4.2.6), or a ClothSpec JSON file.");
  generate
      ->add_option("--out", generate_settings->out, "Output folder (a run folder: rerun to resume)")
      ->capture_default_str();
  generate->add_option(
      "--cloth", generate_settings->cloth,
      "Built-in cloth (training, A, B, C, D) or a cloth file (FILE.json); default: "
      "the --config file's cloth, else training");
  generate
      ->add_option("--config", generate_settings->config, "JSON config (ClothDatasetConfig fields)")
      ->check(CLI::ExistingFile);
  generate->add_option("--rounds", generate_settings->rounds, "Regrasps (shapes), each a full turn")
      ->check(IntRange(1, 10000));
  generate
      ->add_option("--frames-per-turn", generate_settings->frames_per_turn, "Frames per full turn")
      ->check(IntRange(1, 360));
  generate->add_option("--seed", generate_settings->seed, "Seed of every draw (>= 0)")
      ->check(AtLeast(0));
  AddGlobalFlags(*generate, options);
  auto* subcommands = new std::vector<ClothSubcommand>();
  subcommands->push_back({generate, [generate_settings, &options] {
                            return RunGenerate(*generate_settings, options);
                          }});
  RegisterClothEdgeCommands(*command.app, options, subcommands);
  RegisterClothUnfoldCommands(*command.app, options, subcommands);
  RegisterClothDemoCommands(*command.app, options, subcommands);
  AddGlobalFlags(*command.app, options);
  command.run = [subcommands] {
    for (const ClothSubcommand& subcommand : *subcommands) {
      if (subcommand.app->parsed()) return subcommand.run();
    }
    GRASPOSE_CHECK_INTERNAL(false, "cloth: no subcommand ran");
    return CommandResult{};
  };
  return command;
}

}  // namespace graspose::app
