// graspose predict: estimate the object's pose in images, videos, live cameras or a BOP split
// with a trained APE model; JSON lines, overlays, grasps and a BOP results CSV.
#include <Eigen/Core>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/core/progress.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"
#include "graspose/rigid/ape/ape_estimator.h"
#include "graspose/rigid/eval/pose_eval.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct PredictOptions {
  std::string model;
  std::string input;
  std::string camera;
  std::string out;
  std::string robot_from_camera;
  std::string device = "auto";
  bool overlay = false;
  bool stream = false;
  double min_score = 0.1;
  int64_t max_frames = 0;
};

// X_RC from a JSON file: {"R": [9 numbers, row-major], "t_m": [x, y, z]} or
// {"matrix": [16 numbers, row-major 4x4, metres]}.
geometry::RigidTransform ReadHandEye(const fs::path& path) {
  const json document = io::ReadJsonFile(path);
  return io::ReadPoseFields(io::JsonFields(document, path.string()));
}

// One frame's JSON line.
json FrameJson(const std::string& name, int64_t index,
               const std::optional<rigid::ApeEstimate>& estimate, double min_score,
               const rigid::ObjectConfig& object,
               const std::optional<geometry::RigidTransform>& X_RC) {
  json line = {{"frame", index}, {"name", name}};
  const bool found = estimate.has_value() && estimate->pose.score >= min_score;
  line["found"] = found;
  if (!estimate.has_value()) return line;
  const io::PoseEstimate& pose = estimate->pose;
  line["obj_id"] = pose.obj_id;
  line["score"] = pose.score;
  line["box"] = {pose.box.x_min, pose.box.y_min, pose.box.x_max, pose.box.y_max};
  line["X_CO"] = io::PoseToJson(pose.X_CO);
  line["centre_px"] = {estimate->centre_px.x(), estimate->centre_px.y()};
  line["tz_m"] = estimate->tz_m;
  line["time_s"] = estimate->total_time_s;
  if (!found) return line;
  json grasps = json::array();
  for (const rigid::GraspPose& grasp : rigid::GraspPosesInFrame(object, pose.X_CO)) {
    json g = {{"name", grasp.name},
              {"p_C", io::Vector3ToJson(grasp.p_CG)},
              {"approach_C", io::Vector3ToJson(grasp.approach_C)},
              {"pregrasp_C", io::Vector3ToJson(grasp.p_CPregrasp)}};
    grasps.push_back(g);
  }
  if (X_RC.has_value()) {
    line["X_RO"] = io::PoseToJson(*X_RC * pose.X_CO);
    const std::vector<rigid::GraspPose> in_robot =
        rigid::GraspPosesInFrame(object, *X_RC * pose.X_CO);
    for (size_t i = 0; i < in_robot.size(); ++i) {
      grasps[i]["p_R"] = io::Vector3ToJson(in_robot[i].p_CG);
      grasps[i]["approach_R"] = io::Vector3ToJson(in_robot[i].approach_C);
      grasps[i]["pregrasp_R"] = io::Vector3ToJson(in_robot[i].p_CPregrasp);
    }
  }
  line["grasps"] = grasps;
  return line;
}

cv::Mat DrawOverlay(const cv::Mat& image, const camera::PinholeCamera& camera,
                    const std::optional<rigid::ApeEstimate>& estimate, double min_score,
                    const rigid::ObjectConfig& object) {
  if (!estimate.has_value() || estimate->pose.score < min_score) return image.clone();
  return rigid::DrawApeEstimate(image, camera, object, *estimate);
}

// Streams JSON lines into <out>/predictions.jsonl (written as a .partial file, renamed when
// complete) and, with --stream, to stdout.
class LineWriter {
 public:
  LineWriter(const fs::path& out_dir, bool stream) : stream_(stream) {
    if (!out_dir.empty()) {
      path_ = out_dir / "predictions.jsonl";
      partial_ = out_dir / "predictions.jsonl.partial";
      file_.open(partial_);
      GRASPOSE_CHECK_RUNTIME(file_.good(), "cannot write " << core::Quote(partial_.string()));
    }
  }
  void Write(const json& line) {
    const std::string text = line.dump();
    if (file_.is_open()) file_ << text << '\n';
    if (stream_) std::cout << text << std::endl;
  }
  void Close() {
    if (!file_.is_open()) return;
    file_.close();
    GRASPOSE_CHECK_RUNTIME(!file_.fail(), "cannot write " << core::Quote(partial_.string()));
    fs::rename(partial_, path_);
  }

 private:
  bool stream_;
  fs::path path_, partial_;
  std::ofstream file_;
};

struct RunStats {
  int64_t frames = 0;
  int64_t found = 0;
  double total_time_s = 0.0;
};

void Count(RunStats* stats, const std::optional<rigid::ApeEstimate>& estimate, double min_score) {
  ++stats->frames;
  if (estimate.has_value()) {
    stats->total_time_s += estimate->total_time_s;
    if (estimate->pose.score >= min_score) ++stats->found;
  }
}

// Every image of a BOP split, with the cameras of its scene files.
RunStats PredictBop(const PredictOptions& settings, rigid::ApeEstimator& estimator,
                    const std::optional<geometry::RigidTransform>& X_RC, LineWriter& lines,
                    const core::ProgressOptions& progress) {
  RunStats stats;
  const rigid::ObjectConfig& object = estimator.object();
  rigid::BopPredictOptions bop_options;
  bop_options.max_images = settings.max_frames;
  bop_options.min_score = settings.min_score;
  const std::vector<io::PosePrediction> predictions = rigid::PredictBopSplit(
      estimator, settings.input, bop_options,
      [&](const rigid::BopImageResult& image) {
        Count(&stats, *image.estimate, settings.min_score);
        json line = FrameJson(image.rgb_path.filename().string(), image.image_id, *image.estimate,
                              settings.min_score, object, X_RC);
        line["scene_id"] = image.scene_id;
        lines.Write(line);
        if (settings.overlay && !settings.out.empty()) {
          io::WriteImage(fs::path(settings.out) / "overlays" /
                             (io::BopIdString(image.scene_id) + "_" +
                              io::BopIdString(image.image_id) + ".jpg"),
                         DrawOverlay(*image.image, *image.camera, *image.estimate,
                                     settings.min_score, object));
        }
      },
      progress);
  if (!settings.out.empty()) {
    io::WriteBopResultsCsv(fs::path(settings.out) / "results_ape.csv", predictions);
  }
  return stats;
}

bool IsImageFile(const fs::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return fs::is_regular_file(path) &&
         (extension == ".png" || extension == ".jpg" || extension == ".jpeg" ||
          extension == ".bmp" || extension == ".tif" || extension == ".tiff");
}

// A video, an image folder, one image or a live camera.
RunStats PredictFrames(const PredictOptions& settings, rigid::ApeEstimator& estimator,
                       const std::optional<geometry::RigidTransform>& X_RC, LineWriter& lines,
                       const core::ProgressOptions& progress) {
  GRASPOSE_CHECK_ARG(!settings.camera.empty(), "--camera is required for "
                                                   << core::Quote(settings.input)
                                                   << " (only BOP splits carry their intrinsics)");
  std::unique_ptr<io::FrameSource> source;
  fs::path single_image;
  if (IsImageFile(settings.input)) {
    single_image = settings.input;
  } else {
    source = io::OpenFrameSource(settings.input, {});
  }
  const rigid::ObjectConfig& object = estimator.object();
  std::optional<camera::PinholeCamera> camera;
  std::unique_ptr<io::VideoFileWriter> video;
  const bool is_folder = fs::is_directory(settings.input) || !single_image.empty();
  RunStats stats;
  std::optional<int64_t> count = source ? source->FrameCount() : std::optional<int64_t>(1);
  if (count.has_value() && settings.max_frames > 0) count = std::min(*count, settings.max_frames);
  core::ProgressBar bar("predicting", count.value_or(0), progress);
  while (!core::InterruptRequested()) {
    if (settings.max_frames > 0 && stats.frames >= settings.max_frames) break;
    io::Frame frame;
    if (source) {
      std::optional<io::Frame> next = source->Next();
      if (!next.has_value()) break;
      frame = std::move(*next);
    } else {
      if (stats.frames > 0) break;
      frame.image = io::ReadColorImage(single_image);
      frame.name = single_image.filename().string();
    }
    if (!camera.has_value()) {
      camera.emplace(io::ReadCameraFile(settings.camera, frame.image.cols, frame.image.rows));
    }
    io::CheckImageSize(
        camera->intrinsics(), frame.image.cols, frame.image.rows,
        "frame " + std::to_string(frame.index) + " of " + core::Quote(settings.input));
    const std::optional<rigid::ApeEstimate> estimate = estimator.EstimateFull(frame.image, *camera);
    Count(&stats, estimate, settings.min_score);
    lines.Write(FrameJson(frame.name, frame.index, estimate, settings.min_score, object, X_RC));
    if (settings.overlay && !settings.out.empty()) {
      const cv::Mat overlay =
          DrawOverlay(frame.image, *camera, estimate, settings.min_score, object);
      if (is_folder) {
        io::WriteImage(
            fs::path(settings.out) / "overlays" / (fs::path(frame.name).stem().string() + ".jpg"),
            overlay);
      } else {
        if (!video) {
          video = std::make_unique<io::VideoFileWriter>(fs::path(settings.out) / "overlay.mp4",
                                                        overlay.size(), 30.0);
        }
        video->Write(overlay);
      }
    }
    bar.Advance();
  }
  bar.Finish();
  if (video) video->Close();
  return stats;
}

}  // namespace

Command RegisterPredictCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new PredictOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "predict",
      "Estimate the object's 6-DoF pose with a trained model in an image, an image folder, a "
      "video, a live camera or a BOP split; grasp poses in the camera or robot frame");
  command.app->footer(
      "Example:\n"
      "  graspose predict --model models/drill --input video.mp4 --camera camera.yml \\\n"
      "      --out predictions/drill --overlay\n"
      "  graspose predict --model models/drill --input camera:0 --camera camera.yml --stream \\\n"
      "      --robot-from-camera X_RC.json\n"
      "  graspose predict --model models/drill --input lm/test --out predictions/lm\n"
      "Writes predictions.jsonl (one line per frame: X_CO, box, score, time_s, grasps), overlay\n"
      "images (folders, BOP) or overlay.mp4 (videos, cameras) with --overlay, and for a BOP split\n"
      "results_ape.csv (scene_id,im_id,obj_id,score,R,t,time) for bop_toolkit or `graspose\n"
      "eval`. X_RC.json: {\"R\": [9 numbers, row-major], \"t_m\": [x, y, z]} or {\"matrix\": "
      "[16]}.");
  command.app->add_option("--model", settings->model, "Model folder (graspose train --out)")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app
      ->add_option("--input", settings->input,
                   "Image, image folder, video, camera:N, or a BOP split (scenes NNNNNN)")
      ->required();
  command.app->add_option("--camera", settings->camera,
                          "Camera intrinsics (OpenCV YAML/XML or BOP camera JSON); not needed "
                          "for BOP splits");
  command.app->add_option("--out", settings->out, "Output folder (created)");
  command.app->add_flag("--overlay", settings->overlay, "Draw the 3D box, axes and grasps");
  command.app->add_flag("--stream", settings->stream,
                        "Print each frame's JSON line on stdout as it is estimated");
  command.app
      ->add_option("--robot-from-camera", settings->robot_from_camera,
                   "Hand-eye transform X_RC (JSON): also report poses and grasps in the "
                   "robot frame")
      ->check(CLI::ExistingFile);
  command.app
      ->add_option("--min-score", settings->min_score,
                   "Detections below this score count as not found")
      ->capture_default_str();
  command.app->add_option("--max-frames", settings->max_frames, "Stop after N frames (0: all)");
  command.app->add_option("--device", settings->device, "auto (default), cpu, cuda or cuda:N");
  AddGlobalFlags(*command.app, options);
  DescribeThreads(*command.app, kInferenceThreadsHelp);
  command.run = [settings, &options] {
    GRASPOSE_CHECK_ARG(!settings->out.empty() || settings->stream,
                       "give --out (predictions.jsonl, overlays, results CSV) or --stream");
    ApplyInferenceThreads(options);
    if (!settings->out.empty()) fs::create_directories(settings->out);
    rigid::ApeEstimator estimator(settings->model, settings->device);
    std::optional<geometry::RigidTransform> X_RC;
    if (!settings->robot_from_camera.empty()) X_RC = ReadHandEye(settings->robot_from_camera);
    core::ProgressOptions progress;
    progress.quiet = options.quiet || settings->stream;
    LineWriter lines(settings->out, settings->stream);
    const bool bop =
        fs::is_directory(settings->input) && !io::ListBopSceneIds(settings->input).empty();
    const RunStats stats = bop ? PredictBop(*settings, estimator, X_RC, lines, progress)
                               : PredictFrames(*settings, estimator, X_RC, lines, progress);
    lines.Close();
    CommandResult result;
    result.data = {{"frames", stats.frames},
                   {"found", stats.found},
                   {"mean_time_s", stats.frames > 0 ? stats.total_time_s / stats.frames : 0.0},
                   {"out", settings->out}};
    std::ostringstream text;
    text.precision(3);
    text << "predict: object found in " << stats.found << " of " << stats.frames << " frames, "
         << (stats.frames > 0 ? 1000.0 * stats.total_time_s / stats.frames : 0.0)
         << " ms per frame";
    if (!settings->out.empty()) text << "; outputs in " << settings->out;
    result.text = settings->stream ? std::string() : text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
