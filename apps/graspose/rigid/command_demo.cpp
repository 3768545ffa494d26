// graspose demo: the README's main job. For each built-in object: a simulated capture session,
// automatic labels from the marker board, training the APE network with the cpu preset, and
// evaluation on a separate simulated session (other table, lights and camera path) with
// overlays; then the per-object tables of thesis 4.1 (Table 4.1: 5cm/5deg; Table 4.2: mean
// position and orientation errors). Every stage resumes: rerun the same command after Ctrl-C.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/ape/ape_estimator.h"
#include "graspose/rigid/ape/ape_train.h"
#include "graspose/rigid/augment/augment.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/capture/capture.h"
#include "graspose/rigid/eval/pose_eval.h"
#include "graspose/rigid/sim/sim_capture.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct DemoOptions {
  std::string out = "out/demo";
  std::vector<std::string> objects = {"drill", "pliers", "tool"};
  int frames = 600;
  int sessions = 6;
  int test_frames = 120;
  int64_t steps = 1600;
  int64_t seed = 1;
  std::string config;
  int overlays = 12;
  int workspace_frames = 200;
};

using core::SecondsSince;

// Objects on the table of the held-out session.
constexpr int kHeldOutClutter = 6;
// Objects on the table of the workspace pictures training blends onto, and the share of
// procedural backgrounds drawn beside them (docs/BENCHMARKS.md, "Rigid objects IX").
constexpr int kWorkspaceClutter = 8;
constexpr double kWorkspaceProceduralShare = 0.5;
// The two protocols every report names.
constexpr const char* kNewSession = "new session, no board";
constexpr const char* kSameSession = "same session, unseen backgrounds";

// A training session (hand-held, the default path) or the held-out one: another seed (table,
// lights, hand shake) and another path through the same range of views.
rigid::SimCaptureConfig SessionConfig(int frames, int64_t seed, bool held_out) {
  rigid::SimCaptureConfig config;
  config.frames = frames;
  config.seed = seed;
  if (!held_out) {
    // Film all around at several heights: 4 orbits and 6.5 up-and-down sweeps cover the view
    // sphere's band more evenly than the default 2 and 3 (see coverage.png).
    config.loops = 4.0;
    config.elevation_cycles = 6.5;
    config.distance_cycles = 3.0;
  } else {
    config.loops = 1.5;
    config.elevation_cycles = 2.0;
    config.distance_cycles = 3.0;
    config.roll_deg = 10.0;
    // The honest test world: no board (a cue the networks could learn inside the blended
    // region), other objects on the table.
    config.board = false;
    config.clutter_objects = kHeldOutClutter;
    config.write_ground_truth_rgb = true;
    config.frame_format = rigid::SimFrameFormat::kNone;
    config.video_file = "session.avi";
  }
  return config;
}

// Pictures of the workspace without the object (another table, lights and clutter, no board),
// as a user would film their table before putting the object on it: training backgrounds.
rigid::SimCaptureConfig WorkspaceConfig(int frames, int64_t seed) {
  rigid::SimCaptureConfig config;
  config.frames = frames;
  config.seed = seed;
  config.board = false;
  config.draw_object = false;
  config.clutter_objects = kWorkspaceClutter;
  config.frame_format = rigid::SimFrameFormat::kJpg;
  return config;
}

// The backgrounds folder a model folder's training was given ("" for the procedural ones);
// nullopt before its training began.
std::optional<std::string> TrainedBackgroundsDir(const fs::path& model) {
  if (!fs::exists(model / rigid::kApeTrainConfigFile)) return std::nullopt;
  return io::ReadJsonFile(model / rigid::kApeTrainConfigFile)
      .value("data", json::object())
      .value("backgrounds_dir", std::string());
}

void RunSession(const rigid::SimCaptureConfig& config, const std::string& object,
                const fs::path& dir, const core::ProgressOptions& progress) {
  if (fs::exists(dir / "session.json")) return;
  if (fs::exists(dir)) fs::remove_all(dir);  // An interrupted session: it is deterministic.
  const rigid::SimCaptureSummary summary = rigid::RunSimCapture(
      rigid::BoardConfig{}, rigid::BuiltinSimObject(object), config, dir, progress);
  GRASPOSE_CHECK_RUNTIME(!summary.interrupted, "interrupted during the simulated session in "
                                                   << core::Quote(dir.string())
                                                   << "; rerun to continue");
}

void RunLabels(const fs::path& session, const fs::path& dir,
               const core::ProgressOptions& progress) {
  // capture writes its summary also when interrupted; only a finished run is skipped.
  if (fs::exists(dir / rigid::kCaptureSummaryFile) &&
      !io::ReadJsonFile(dir / rigid::kCaptureSummaryFile).value("interrupted", true)) {
    return;
  }
  const std::unique_ptr<io::FrameSource> source =
      io::OpenFrameSource((session / "frames").string(), {});
  const camera::Intrinsics intrinsics = io::ReadCameraFile(session / "camera.yml");
  const rigid::CaptureSummary summary = rigid::RunCapture(
      *source, intrinsics, rigid::ReadBoardFile(session / "board.json"),
      rigid::ReadObjectFile(session / "object.json"), rigid::CaptureConfig{}, dir, progress);
  GRASPOSE_CHECK_RUNTIME(!summary.interrupted, "interrupted while labelling; rerun to continue");
}

// The thesis's test (Table 4.2): the views of the training sessions that training held out
// (the last data.val_fraction of each), blended onto backgrounds training never drew, in one
// BOP split `dir`/ground_truth with a scene per session (scene k from labels split k).
fs::path MakeSameSessionSplit(const std::vector<fs::path>& label_splits, double val_fraction,
                              int64_t seed, const fs::path& dir,
                              const core::ProgressOptions& progress) {
  const fs::path split = dir / "ground_truth";
  for (size_t k = 0; k < label_splits.size(); ++k) {
    const fs::path scene = io::BopSceneDir(split, static_cast<int>(k));
    if (fs::exists(scene / io::kBopSceneGtFile)) continue;
    const fs::path part = dir / ("part_" + std::to_string(k));
    rigid::AugmentConfig augment;
    augment.variants_per_frame = 1;
    augment.tail_fraction = val_fraction;
    augment.seed = seed + static_cast<int64_t>(k);
    const rigid::AugmentSummary summary =
        rigid::AugmentDataset(label_splits[k], part, augment, progress);
    GRASPOSE_CHECK_RUNTIME(!summary.interrupted,
                           "interrupted while blending the held-out views; rerun to continue");
    const std::vector<int> scenes = io::ListBopSceneIds(part);
    GRASPOSE_CHECK_RUNTIME(scenes.size() == 1, core::Quote(part.string())
                                                   << " has " << scenes.size()
                                                   << " scenes, expected 1");
    fs::create_directories(split);
    fs::rename(io::BopSceneDir(part, scenes[0]), scene);
    fs::remove_all(part);
  }
  const fs::path models = split / "models" / "models_info.json";
  if (!fs::exists(models)) {
    fs::create_directories(models.parent_path());
    fs::copy_file(label_splits[0].parent_path() / "models" / "models_info.json", models);
  }
  return split;
}

// The model's poses on a BOP split, scored; overlays of every `every`-th image into
// `out`/overlays (none when `every` is 0).
rigid::PoseEvalResult EvaluateOn(rigid::ApeEstimator& estimator, const rigid::ObjectConfig& object,
                                 const std::string& name, const fs::path& split,
                                 const fs::path& out, int every,
                                 const core::ProgressOptions& progress) {
  int seen = 0;
  const std::vector<io::PosePrediction> predictions = rigid::PredictBopSplit(
      estimator, split, {},
      [&](const rigid::BopImageResult& image) {
        if (every == 0 || seen++ % every != 0 || !image.estimate->has_value()) return;
        io::WriteImage(
            out / "overlays" / (io::BopIdString(image.image_id) + ".jpg"),
            rigid::DrawApeEstimate(*image.image, *image.camera, object, **image.estimate));
      },
      progress);
  io::WriteBopResultsCsv(out / "results_ape.csv", predictions);
  rigid::PoseEvalConfig eval_config;
  eval_config.obj_ids = {object.obj_id};
  const rigid::PoseEvalResult evaluation = rigid::EvaluatePoses(split, predictions, eval_config);
  rigid::WritePoseEvalReport(out, evaluation, {{object.obj_id, name}});
  return evaluation;
}

// Thesis Tables 4.1 and 4.2 of one protocol; sets the mean 5cm/5deg rate.
void WriteProtocolTables(std::ostream& md, const std::string& protocol,
                         const std::vector<std::string>& objects,
                         const std::vector<rigid::ObjectPoseEval>& rows, double* mean_rate) {
  md << "## " << protocol << "\n\n"
     << "| Object | Instances | 5cm/5deg (%) | ADD(-S) 10% (%) | 2D 5 px (%) | Position error "
        "(cm) | Orientation error (deg) |\n"
     << "|---|---|---|---|---|---|---|\n";
  double sum_rate = 0.0;
  for (size_t i = 0; i < rows.size(); ++i) {
    md << "| " << objects[i] << " | " << rows[i].instances << " | "
       << core::Percent(rows[i].rate_5cm5deg) << " | " << core::Percent(rows[i].rate_add) << " | "
       << core::Percent(rows[i].rate_proj2d) << " | "
       << core::Fixed(rows[i].mean_position_error_cm, 2) << " | "
       << core::Fixed(rows[i].mean_orientation_error_deg, 2) << " |\n";
    sum_rate += rows[i].rate_5cm5deg;
  }
  *mean_rate = rows.empty() ? 0.0 : sum_rate / static_cast<double>(rows.size());
  md << "| Average |  | " << core::Percent(*mean_rate) << " |  |  |  |  |\n\n";
}

using core::Fixed;
using core::Percent;

}  // namespace

Command RegisterDemoCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new DemoOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "demo",
      "The whole rigid-object pipeline on simulated sessions: capture, automatic labels, "
      "training with the cpu preset, evaluation on a held-out session, overlays and tables");
  command.app->footer(
      "Example:\n"
      "  graspose demo --out out/demo\n"
      "  graspose demo --out out/quick --objects drill --frames 120 --test-frames 40 --steps 200\n"
      "Per object, <out>/<object>/ holds session/, session_2/, ... (training sessions, each with\n"
      "its own table and lights), labels/, labels_2/, ... (capture), workspace/ (the table\n"
      "without the object: training backgrounds), model/ (graspose train),\n"
      "test_session/ (a new session without the board, exact ground truth), eval/ (eval.md,\n"
      "overlays: 'new session, no board'), same_session/ and eval_same_session/ (the training\n"
      "sessions' held-out views on unseen backgrounds: 'same session, unseen backgrounds').\n"
      "<out>/demo_report.md holds the tables of both. Rerun to resume.");
  command.app->add_option("--out", settings->out, "Output folder")->capture_default_str();
  command.app->add_option("--objects", settings->objects, "Built-in objects")
      ->delimiter(',')
      ->capture_default_str();
  command.app
      ->add_option("--frames", settings->frames,
                   "Training frames of each object, shared among its training sessions")
      ->capture_default_str()
      ->check(IntRange(2, 100000));
  command.app
      ->add_option("--sessions", settings->sessions,
                   "Training sessions of each object (each with another table, lights and hand "
                   "shake): new lighting generalises better than more frames of one")
      ->capture_default_str()
      ->check(IntRange(1, 9));
  command.app->add_option("--test-frames", settings->test_frames, "Frames of each held-out session")
      ->capture_default_str()
      ->check(IntRange(1, 100000));
  command.app->add_option("--steps", settings->steps, "Training steps")->capture_default_str();
  command.app->add_option("--config", settings->config, "Training config (ApeTrainConfig JSON)")
      ->check(CLI::ExistingFile);
  command.app->add_option("--seed", settings->seed, "Seed of the sessions and of training")
      ->capture_default_str();
  command.app
      ->add_option("--overlays", settings->overlays, "Overlay images written per held-out session")
      ->capture_default_str();
  command.app
      ->add_option("--workspace-frames", settings->workspace_frames,
                   "Pictures of each object's workspace without it (another table, lights, "
                   "clutter), blended behind it in training beside the procedural backgrounds "
                   "(0: procedural backgrounds only; a config's data.backgrounds_dir wins)")
      ->capture_default_str()
      ->check(IntRange(0, 100000));
  AddGlobalFlags(*command.app, options);
  DescribeThreads(*command.app, kTrainingThreadsHelp);
  command.run = [settings, &options] {
    const auto start = std::chrono::steady_clock::now();
    for (const std::string& name : settings->objects) {
      rigid::BuiltinObject(name);  // Throws naming the built-in objects for a typo.
    }
    GRASPOSE_CHECK_ARG(settings->workspace_frames == 0 || settings->workspace_frames >= 5,
                       "--workspace-frames " << settings->workspace_frames
                                             << ": give 0 (none) or at least 5 (every 5th "
                                                "picture is kept for validation)");
    const int session_frames = settings->frames / settings->sessions;
    GRASPOSE_CHECK_ARG(session_frames >= 2, "--frames " << settings->frames << " gives "
                                                        << session_frames << " frames to each of "
                                                        << settings->sessions
                                                        << " sessions; each needs at least 2");
    json document = json::object();
    if (!settings->config.empty()) document = io::ReadJsonFile(settings->config);
    if (settings->steps > 0) document["steps"] = settings->steps;
    rigid::ApeTrainConfig train_config = rigid::ApeTrainConfigFromJson(
        document, settings->config.empty() ? "--steps" : settings->config);
    train_config.seed = settings->seed;
    if (options.threads > 0) train_config.threads = options.threads;
    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    const fs::path out = settings->out;
    fs::create_directories(out);

    json report = json::object();
    std::map<int, std::string> names;
    std::vector<rigid::ObjectPoseEval> rows;       // new session, no board
    std::vector<rigid::ObjectPoseEval> same_rows;  // same session, unseen backgrounds
    std::map<std::string, double> stage_s;
    std::set<int64_t> trained_steps;
    size_t workspace_models = 0;  // Models trained on their workspace pictures.
    for (size_t k = 0; k < settings->objects.size(); ++k) {
      const std::string& name = settings->objects[k];
      const fs::path dir = out / name;
      // Sessions of one object take seeds seed .. seed + 8 (--sessions <= 9).
      const int64_t seed = settings->seed + 10 * static_cast<int64_t>(k);
      std::vector<fs::path> splits;
      std::chrono::steady_clock::time_point t;
      for (int session = 0; session < settings->sessions; ++session) {
        const std::string suffix = session == 0 ? "" : "_" + std::to_string(session + 1);
        GRASPOSE_LOG(kInfo) << "demo: " << name << ": simulated capture session " << session + 1
                            << " of " << settings->sessions;
        t = std::chrono::steady_clock::now();
        RunSession(SessionConfig(session_frames, seed + session, false), name,
                   dir / ("session" + suffix), progress);
        stage_s["sessions"] += SecondsSince(t);
        GRASPOSE_LOG(kInfo) << "demo: " << name << ": labelling the frames from the marker board";
        t = std::chrono::steady_clock::now();
        RunLabels(dir / ("session" + suffix), dir / ("labels" + suffix), progress);
        stage_s["labels"] += SecondsSince(t);
        splits.push_back(dir / ("labels" + suffix) / "train");
      }

      GRASPOSE_LOG(kInfo) << "demo: " << name << ": training the pose network";
      t = std::chrono::steady_clock::now();
      const rigid::ObjectConfig object = rigid::ReadObjectFile(dir / "session" / "object.json");
      names[object.obj_id] = name;
      const fs::path model = dir / "model";
      bool trained = false;
      if (fs::exists(model / rigid::kApeSummaryFile)) {
        const json summary = io::ReadJsonFile(model / rigid::kApeSummaryFile);
        trained = summary.value("stop_reason", "") != "interrupted";
      }
      // A model folder started without the workspace pictures (an earlier run, or one from
      // before them) goes on as it began.
      const std::optional<std::string> begun_with = TrainedBackgroundsDir(model);
      const bool started_without = begun_with.has_value() && begun_with->empty();
      rigid::ApeTrainConfig object_config = train_config;
      if (!trained && !started_without && settings->workspace_frames > 0 &&
          object_config.data.backgrounds_dir.empty()) {
        GRASPOSE_LOG(kInfo) << "demo: " << name << ": pictures of the workspace without it";
        const auto t_workspace = std::chrono::steady_clock::now();
        RunSession(WorkspaceConfig(settings->workspace_frames, seed + 3000), name,
                   dir / "workspace", progress);
        stage_s["sessions"] += SecondsSince(t_workspace);
        object_config.data.backgrounds_dir = (dir / "workspace" / "frames").string();
        if (!document.contains("data") ||
            !document["data"].contains("procedural_background_probability")) {
          object_config.data.procedural_background_probability = kWorkspaceProceduralShare;
        }
      }
      if (!trained) {
        const rigid::ApeTrainSummary summary =
            rigid::TrainApe(splits, object, object_config, model, progress);
        GRASPOSE_CHECK_RUNTIME(summary.stop_reason != "interrupted",
                               "interrupted while training " << name << "; rerun to continue");
      }
      stage_s["training"] += SecondsSince(t);

      GRASPOSE_LOG(kInfo) << "demo: " << name << ": held-out session and evaluation";
      t = std::chrono::steady_clock::now();
      RunSession(SessionConfig(settings->test_frames, seed + 1000, true), name,
                 dir / "test_session", progress);
      stage_s["sessions"] += SecondsSince(t);
      GRASPOSE_LOG(kInfo) << "demo: " << name
                          << ": the training sessions' held-out views on unseen backgrounds";
      t = std::chrono::steady_clock::now();
      const fs::path same_split = MakeSameSessionSplit(splits, train_config.data.val_fraction,
                                                       seed + 2000, dir / "same_session", progress);
      stage_s["sessions"] += SecondsSince(t);
      t = std::chrono::steady_clock::now();
      rigid::ApeEstimator estimator(model, train_config.device);
      rigid::WritePoseEvalProtocol(dir / "test_session" / "ground_truth", kNewSession);
      rigid::WritePoseEvalProtocol(same_split, kSameSession);
      const int every = std::max(1, settings->test_frames / std::max(1, settings->overlays));
      const rigid::PoseEvalResult evaluation =
          EvaluateOn(estimator, object, name, dir / "test_session" / "ground_truth", dir / "eval",
                     settings->overlays > 0 ? every : 0, progress);
      const rigid::PoseEvalResult same_session =
          EvaluateOn(estimator, object, name, same_split, dir / "eval_same_session", 0, progress);
      stage_s["evaluation"] += SecondsSince(t);
      rows.push_back(evaluation.overall);
      rows.back().obj_id = object.obj_id;
      same_rows.push_back(same_session.overall);
      same_rows.back().obj_id = object.obj_id;
      json entry = rigid::ToJson(evaluation);
      entry["protocol"] = kNewSession;
      entry["same_session"] = rigid::ToJson(same_session);
      entry["same_session"]["protocol"] = kSameSession;
      entry["model"] = io::ReadJsonFile(model / rigid::kApeSummaryFile);
      // What the model was trained on (a folder reused from an earlier run may differ).
      workspace_models += TrainedBackgroundsDir(model) == (dir / "workspace" / "frames").string();
      trained_steps.insert(entry["model"].value("steps", int64_t{0}));
      report[name] = entry;
    }

    // The steps the models were trained for: a folder trained by an earlier run with other
    // settings is reused as it is.
    std::string steps_text = std::to_string(train_config.steps);
    if (!trained_steps.empty()) {
      steps_text = std::to_string(*trained_steps.begin());
      if (trained_steps.size() > 1) steps_text += " to " + std::to_string(*trained_steps.rbegin());
    }

    // Thesis Tables 4.1 and 4.2 for the built-in objects, under both protocols.
    std::ostringstream md;
    md << "# graspose demo: APE pose network on held-out simulated views\n\n"
       << "Each object: " << settings->frames << " training frames in " << settings->sessions
       << " sessions labelled by `capture`, " << steps_text << " training steps (preset "
       << train_config.preset << ")"
       << (workspace_models == 0
               ? std::string(", blended onto procedural backgrounds")
               : std::string(workspace_models < settings->objects.size() ? ", for some objects"
                                                                         : "") +
                     ", blended onto pictures of its workspace without it "
                     "(another table, lights and " +
                     std::to_string(kWorkspaceClutter) +
                     " other objects; `workspace/`) and onto procedural "
                     "backgrounds")
       << ". Two tests:\n\n"
       << "- **" << kNewSession << "**: " << settings->test_frames
       << " frames of a new simulated session (other table, lights and camera path, no marker "
          "board, "
       << kHeldOutClutter << " other objects on the table): what real use will see.\n"
       << "- **" << kSameSession
       << "**: the views of the training sessions that training held "
          "out (the last "
       << Percent(train_config.data.val_fraction)
       << "% of each), blended onto backgrounds training never drew: the thesis's Table 4.2 "
          "protocol.\n\n";
    double mean_rate = 0.0;
    double same_mean_rate = 0.0;
    WriteProtocolTables(md, kNewSession, settings->objects, rows, &mean_rate);
    WriteProtocolTables(md, kSameSession, settings->objects, same_rows, &same_mean_rate);
    const double total_s = SecondsSince(start);
    md << "\nTime: " << Fixed(total_s / 60.0, 1) << " min in this run (";
    bool first = true;
    for (const auto& [stage, seconds] : stage_s) {
      md << (first ? "" : ", ") << stage << " " << Fixed(seconds / 60.0, 1) << " min";
      first = false;
    }
    md << ").\n";
    io::WriteFileAtomically(out / "demo_report.md", md.str());
    report["average_5cm5deg"] = mean_rate;
    report["average_5cm5deg_same_session"] = same_mean_rate;
    report["elapsed_s"] = total_s;
    report["stage_s"] = stage_s;
    io::WriteJsonFile(out / "demo_report.json", report);
    CommandResult result;
    result.data = report;
    result.text = md.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
