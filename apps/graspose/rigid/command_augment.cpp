// graspose augment: Poisson-blend captured objects onto new backgrounds (thesis 3.3.1).
#include <nlohmann/json.hpp>

#include "command.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/augment/augment.h"

namespace graspose::app {
namespace {

struct AugmentOptions {
  std::string input;
  std::string out;
  std::string config;
  std::string backgrounds;
  int variants = 0;
  int64_t seed = -1;
};

}  // namespace

Command RegisterAugmentCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new AugmentOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "augment",
      "Blend the labelled object of every image of a BOP split onto new backgrounds (Poisson "
      "image editing), N variants per image, with colour, blur and noise jitter; labels are "
      "copied unchanged because the object stays where it was");
  command.app->footer(
      "Example:\n"
      "  graspose augment --input out/capture/train --out out/augmented/train --variants 4\n"
      "Without --backgrounds the built-in procedural backgrounds are used. Rerunning with the\n"
      "same --out continues an interrupted run. Config fields (--config FILE): see\n"
      "rigid/augment.h AugmentConfig (variants_per_frame, blend_mode, mask_source, ...).");
  command.app->add_option("--input", settings->input, "Input BOP split folder (NNNNNN scenes)")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--out", settings->out, "Output BOP split folder")->required();
  command.app->add_option("--config", settings->config, "JSON config (AugmentConfig fields)")
      ->check(CLI::ExistingFile);
  command.app->add_option("--backgrounds", settings->backgrounds,
                          "Folder of background images (default: procedural backgrounds)");
  command.app->add_option("--variants", settings->variants, "Augmented images per input image");
  command.app->add_option("--seed", settings->seed, "Seed of every random choice");
  AddGlobalFlags(*command.app, options);
  command.run = [settings, &options] {
    rigid::AugmentConfig config;
    if (!settings->config.empty()) {
      config = rigid::AugmentConfigFromJson(io::ReadJsonFile(settings->config), settings->config);
    }
    if (!settings->backgrounds.empty()) config.backgrounds_dir = settings->backgrounds;
    if (settings->variants != 0) config.variants_per_frame = settings->variants;
    if (settings->seed >= 0) config.seed = settings->seed;
    if (options.threads > 0) config.threads = options.threads;
    config.ValidateOrThrow();
    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    const rigid::AugmentSummary summary =
        rigid::AugmentDataset(settings->input, settings->out, config, progress);
    CommandResult result;
    result.data = rigid::ToJson(summary);
    result.data["out"] = settings->out;
    result.text = summary.Describe();
    if (summary.interrupted) result.text += "\ninterrupted: rerun the same command to continue";
    return result;
  };
  return command;
}

}  // namespace graspose::app
