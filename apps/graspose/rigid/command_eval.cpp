// graspose eval: score pose estimates on a BOP split (thesis Tables 4.1 and 4.2): from a BOP
// results CSV, or by running a trained model on the split first.
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/rigid/ape/ape_estimator.h"
#include "graspose/rigid/eval/pose_eval.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct EvalOptions {
  std::string ground_truth;
  std::string predictions;
  std::string model;
  std::string out;
  std::string device = "auto";
  std::vector<int> obj_ids;
  bool ground_truth_boxes = false;
  bool refine_boxes = false;
  double min_visib_fract = 0.1;
  int64_t max_images = 0;
  std::string protocol;
};

}  // namespace

fs::path GroundTruthSplitOf(const fs::path& folder) {
  // A sim-capture output folder holds its ground truth in ground_truth/.
  return fs::is_directory(folder / "ground_truth") ? folder / "ground_truth" : folder;
}

Command RegisterEvalCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new EvalOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "eval",
      "Score 6-DoF pose estimates on a BOP split: per object 5cm/5deg, ADD(-S) at 10% of the "
      "diameter, 2D projection at 5 px, mean position and orientation errors");
  command.app->footer(
      "Example:\n"
      "  graspose eval --model models/drill --ground-truth sim/drill_test --out eval/drill\n"
      "  graspose eval --predictions results_ape.csv --ground-truth lm/test --out eval/lm\n"
      "With --model the model runs on every image first (results_ape.csv is written to --out).\n"
      "Writes eval.md (thesis Tables 4.1 and 4.2), eval.json and instances.csv. Without a mesh\n"
      "(models/obj_NNNNNN.ply) ADD uses the 3D box corners, and the tables say so.");
  command.app
      ->add_option("--ground-truth", settings->ground_truth,
                   "BOP split with scene_gt.json (or a sim-capture output folder)")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--predictions", settings->predictions, "BOP results CSV")
      ->check(CLI::ExistingFile);
  command.app->add_option("--model", settings->model, "Model folder: estimate first")
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--out", settings->out, "Folder for the report (created)")->required();
  command.app->add_option("--obj-id", settings->obj_ids, "Objects to evaluate (default: all)");
  command.app->add_option("--protocol", settings->protocol,
                          "What the split tests, for the report's title (default: the split's "
                          "protocol.json, as graspose demo writes it)");
  command.app->add_flag("--ground-truth-boxes", settings->ground_truth_boxes,
                        "With --model: crop around the true 2D boxes (scores the pose networks "
                        "without the detector)");
  command.app
      ->add_flag("--refine-boxes", settings->refine_boxes,
                 "With --ground-truth-boxes: let the model refine the true boxes as it refines "
                 "the detector's (measures the refinement)")
      ->needs("--ground-truth-boxes");
  command.app
      ->add_option("--min-visib-fract", settings->min_visib_fract,
                   "Skip instances less visible than this")
      ->capture_default_str();
  command.app->add_option("--max-images", settings->max_images,
                          "With --model: stop after N images (0: all)");
  command.app->add_option("--device", settings->device, "auto (default), cpu, cuda or cuda:N");
  AddGlobalFlags(*command.app, options);
  DescribeThreads(*command.app, kInferenceThreadsHelp);
  command.run = [settings, &options] {
    ApplyInferenceThreads(options);
    GRASPOSE_CHECK_ARG(settings->predictions.empty() != settings->model.empty(),
                       "give exactly one of --predictions (a BOP results CSV) and --model");
    const fs::path split = GroundTruthSplitOf(settings->ground_truth);
    fs::create_directories(settings->out);
    std::vector<io::PosePrediction> predictions;
    std::map<int, std::string> names;
    rigid::PoseEvalConfig config;
    config.obj_ids = settings->obj_ids;
    config.min_visib_fract = settings->min_visib_fract;
    if (!settings->model.empty()) {
      rigid::ApeEstimator estimator(settings->model, settings->device);
      names[estimator.object().obj_id] = estimator.object().name;
      if (config.obj_ids.empty()) config.obj_ids = {estimator.object().obj_id};
      rigid::BopPredictOptions predict_options;
      predict_options.max_images = settings->max_images;
      predict_options.ground_truth_boxes = settings->ground_truth_boxes;
      predict_options.refine_ground_truth_boxes = settings->refine_boxes;
      core::ProgressOptions progress;
      progress.quiet = options.quiet;
      predictions = rigid::PredictBopSplit(estimator, split, predict_options, {}, progress);
      io::WriteBopResultsCsv(fs::path(settings->out) / "results_ape.csv", predictions);
    } else {
      predictions = io::ReadBopResultsCsv(settings->predictions);
    }
    rigid::PoseEvalResult evaluation = rigid::EvaluatePoses(split, predictions, config);
    if (!settings->protocol.empty()) evaluation.protocol = settings->protocol;
    rigid::WritePoseEvalReport(settings->out, evaluation, names);
    CommandResult result;
    result.data = rigid::ToJson(evaluation);
    result.text = rigid::ToMarkdown(evaluation, names);
    return result;
  };
  return command;
}

}  // namespace graspose::app
