// graspose train: train the APE pose network on labelled images (thesis 4.1).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/ape/ape_train.h"
#include "graspose/rigid/object/object.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct TrainOptions {
  std::vector<std::string> inputs;
  std::string object;
  std::string out;
  std::string config;
  std::string preset;
  std::string backgrounds;
  std::string device;
  int64_t steps = 0;
  int batch_size = 0;
  int64_t seed = -1;
  learn::DistributedConfig distributed;
};

}  // namespace

fs::path TrainingSplitOf(const fs::path& folder) {
  // A capture output folder holds its labels in train/; a split is used as it is.
  return fs::is_directory(folder / "train") ? folder / "train" : folder;
}

Command RegisterTrainCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new TrainOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "train",
      "Train the APE pose network (detector, centre heatmap, depth, rotation through an SVD "
      "layer) on labelled images of one object, blending new backgrounds on the fly");
  command.app->footer(
      "Example:\n"
      "  graspose capture ... --out labels/drill\n"
      "  graspose train --input labels/drill --object drill.json --out models/drill\n"
      "Rerunning with the same --out resumes an interrupted run exactly. The model folder holds\n"
      "model/ (best weights), checkpoint/, metrics.jsonl and training_curve.png. Config fields\n"
      "(--config FILE): see rigid/ape_config.h ApeTrainConfig (preset, network, loss, data,\n"
      "steps, batch_size, micro_batches, schedule, ...).\n"
      "Data-parallel training over N processes or machines (each with the data and its own\n"
      "--out; rank 0's holds the model), e.g. on two machines:\n"
      "  host-a$ graspose train ... --out models/drill --world-size 2 --rank 0 --master "
      "host-a:29500\n"
      "  host-b$ graspose train ... --out models/drill --world-size 2 --rank 1 --master "
      "host-a:29500\n"
      "--batch-size is per rank: a step learns from N x batch_size samples.");
  command.app
      ->add_option("--input", settings->inputs,
                   "Labelled data: capture output folders (their train/ split) or BOP splits; "
                   "repeat for several")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--object", settings->object, "Object file (JSON)")
      ->required()
      ->check(CLI::ExistingFile);
  command.app->add_option("--out", settings->out, "Model folder (created; resumed if present)")
      ->required();
  command.app->add_option("--config", settings->config, "JSON config (ApeTrainConfig fields)")
      ->check(CLI::ExistingFile);
  command.app->add_option("--preset", settings->preset,
                          "Network sizes and schedule: cpu (default), long (the cpu networks for 2 "
                          "hours: 32000 steps) or thesis");
  command.app->add_option("--steps", settings->steps, "Optimizer steps");
  command.app->add_option("--batch-size", settings->batch_size, "Samples per step");
  command.app->add_option("--backgrounds", settings->backgrounds,
                          "Folder of background images (default: procedural backgrounds)");
  command.app->add_option("--device", settings->device, "auto (default), cpu, cuda or cuda:N");
  command.app->add_option("--seed", settings->seed, "Seed of the weights and data draws");
  command.app
      ->add_option("--world-size", settings->distributed.world_size,
                   "Processes of a data-parallel run (default 1: this one alone)")
      ->check(CLI::Range(1, 1024));
  command.app->add_option("--rank", settings->distributed.rank,
                          "This process's rank in [0, world size); rank 0 hosts the rendezvous");
  command.app
      ->add_option("--master", settings->distributed.master,
                   "HOST:PORT of rank 0 as the other ranks reach it (rank 0 listens on PORT)")
      ->capture_default_str();
  command.app
      ->add_option("--timeout", settings->distributed.timeout_s,
                   "Seconds to wait for the other ranks to join and to answer")
      ->capture_default_str();
  AddGlobalFlags(*command.app, options);
  DescribeThreads(*command.app, kTrainingThreadsHelp);
  command.run = [settings, &options] {
    nlohmann::json document = nlohmann::json::object();
    if (!settings->config.empty()) document = io::ReadJsonFile(settings->config);
    if (!settings->preset.empty()) document["preset"] = settings->preset;
    if (settings->steps > 0) document["steps"] = settings->steps;
    const std::string source = settings->config.empty() ? "--preset/--steps" : settings->config;
    rigid::ApeTrainConfig config = rigid::ApeTrainConfigFromJson(document, source);
    if (settings->batch_size > 0) config.batch_size = settings->batch_size;
    if (!settings->backgrounds.empty()) config.data.backgrounds_dir = settings->backgrounds;
    if (!settings->device.empty()) config.device = settings->device;
    if (settings->seed >= 0) config.seed = settings->seed;
    if (options.threads > 0) config.threads = options.threads;
    config.ValidateOrThrow();
    std::vector<fs::path> splits;
    for (const std::string& input : settings->inputs) splits.push_back(TrainingSplitOf(input));
    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    settings->distributed.ValidateOrThrow();
    const rigid::ApeTrainSummary summary =
        rigid::TrainApe(splits, rigid::ReadObjectFile(settings->object), config, settings->out,
                        progress, settings->distributed);
    CommandResult result;
    result.data = rigid::ToJson(summary);
    std::ostringstream text;
    text.precision(3);
    text << "trained " << summary.steps << " steps (" << summary.steps_this_run << " in this run, "
         << summary.stop_reason << ") on " << summary.train_images
         << " images; best validation at step " << summary.best.step << ": position "
         << summary.best.position_error_cm << " cm, rotation " << summary.best.rotation_error_deg
         << " deg, 5cm/5deg " << 100.0 * summary.best.rate_5cm5deg << "%; model in "
         << (fs::path(settings->out) / rigid::kApeModelDir).string();
    if (settings->distributed.enabled()) {
      text << "\nrank " << settings->distributed.rank << " of " << settings->distributed.world_size
           << (settings->distributed.rank == 0 ? " (the model is here)"
                                               : " (rank 0's folder holds the model)");
    }
    if (summary.stop_reason == "interrupted") {
      text << "\ninterrupted: rerun the same command to continue";
    }
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
