// graspose eval-labels: compare the labels of `capture` with the ground truth of a simulated
// session (`sim-capture`).
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/format.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/capture/capture.h"
#include "graspose/rigid/eval/label_eval.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct EvalLabelsOptions {
  std::string labels;
  std::string ground_truth;
  std::string out;
  int obj_id = 0;
  int min_visible_markers = 4;
};

// A capture output folder holds its scenes in train/, a sim-capture folder in ground_truth/;
// a split or scene folder is used as it is.
fs::path SplitOf(const fs::path& folder, const char* child) {
  return fs::is_directory(folder / child) ? folder / child : folder;
}

using core::Fixed;
using core::Percent;

}  // namespace

Command RegisterEvalLabelsCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new EvalLabelsOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "eval-labels",
      "Compare automatic labels (graspose capture) with exact ground truth (graspose "
      "sim-capture): labelled fraction and pose errors per frame");
  command.app->footer(
      "Example:\n"
      "  graspose sim-capture --out sim/drill ...\n"
      "  graspose capture --input sim/drill/frames --camera sim/drill/camera.yml \\\n"
      "      --board sim/drill/board.json --object sim/drill/object.json --out labels/drill\n"
      "  graspose eval-labels --labels labels/drill --ground-truth sim/drill --out eval/drill\n"
      "Writes eval_labels.json and frames.csv (one line per ground-truth frame) to --out.");
  command.app
      ->add_option("--labels", settings->labels,
                   "Labels: a capture output folder (its train/ split), a BOP split or a scene")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app
      ->add_option("--ground-truth", settings->ground_truth,
                   "Ground truth: a sim-capture output folder (its ground_truth/ split), a BOP "
                   "split or a scene")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--out", settings->out,
                          "Folder for eval_labels.json and frames.csv (created)");
  command.app
      ->add_option("--obj-id", settings->obj_id,
                   "Object to evaluate (0: the only object in the ground truth)")
      ->check(AtLeast(0));
  command.app
      ->add_option("--min-visible-markers", settings->min_visible_markers,
                   "Frames showing at least this many whole markers should be labelled")
      ->capture_default_str()
      ->check(AtLeast(1));
  AddGlobalFlags(*command.app, options);
  command.run = [settings] {
    rigid::LabelEvalConfig config;
    config.obj_id = settings->obj_id;
    config.min_visible_markers = settings->min_visible_markers;
    const fs::path labels = SplitOf(settings->labels, rigid::kCaptureSplit);
    const fs::path ground_truth = SplitOf(settings->ground_truth, "ground_truth");
    const rigid::LabelEvalResult evaluation = rigid::EvaluateLabels(labels, ground_truth, config);

    CommandResult result;
    result.data = rigid::ToJson(evaluation);
    result.data["labels"] = labels.string();
    result.data["ground_truth"] = ground_truth.string();
    if (!settings->out.empty()) {
      const fs::path out = settings->out;
      io::WriteJsonFile(out / "eval_labels.json", result.data);
      rigid::WriteLabelEvalCsv(out / "frames.csv", evaluation);
      result.data["written"] = {(out / "eval_labels.json").string(), (out / "frames.csv").string()};
    }
    std::ostringstream text;
    text << "object " << evaluation.obj_id << ": labelled " << evaluation.labelled_frames << " of "
         << evaluation.gt_frames << " ground-truth frames ("
         << Percent(evaluation.labelled_fraction) << "%)";
    if (evaluation.eligible_frames) {
      const double eligible_fraction =
          *evaluation.eligible_frames > 0
              ? static_cast<double>(*evaluation.eligible_labelled) / *evaluation.eligible_frames
              : 0.0;
      text << "; " << *evaluation.eligible_labelled << " of " << *evaluation.eligible_frames
           << " frames showing >= " << config.min_visible_markers << " markers ("
           << Percent(eligible_fraction) << "%)";
    }
    text << "\n";
    if (evaluation.translation_mm.count > 0) {
      text << "translation error (mm): median " << Fixed(evaluation.translation_mm.median, 2)
           << ", p95 " << Fixed(evaluation.translation_mm.p95, 2) << ", max "
           << Fixed(evaluation.translation_mm.max, 2) << "\n";
      text << "rotation error (deg):   median " << Fixed(evaluation.rotation_deg.median, 3)
           << ", p95 " << Fixed(evaluation.rotation_deg.p95, 3) << ", max "
           << Fixed(evaluation.rotation_deg.max, 3) << "\n";
    }
    if (evaluation.labelled_without_gt > 0) {
      text << "warning: " << evaluation.labelled_without_gt
           << " labelled frames have no ground truth (do the two folders belong together?)\n";
    }
    if (!settings->out.empty()) {
      text << "written: " << (fs::path(settings->out) / "eval_labels.json").string() << ", "
           << (fs::path(settings->out) / "frames.csv").string();
    }
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
