// graspose capture: label every usable frame of a marker-board video with the object's pose
// and write a BOP dataset (thesis 3.3.1).
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <utility>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/board/board_pose.h"
#include "graspose/rigid/capture/capture.h"
#include "graspose/rigid/object/object.h"

namespace graspose::app {
namespace {

struct CaptureOptions {
  std::string input;
  std::string camera;
  std::string board;
  std::string object;
  std::string out;
  std::string config;
  std::string estimator;
  int64_t max_frames = -1;
};

// Hands out a frame read ahead of time (to learn the image size for a camera file without
// one) before the rest of the source; a Seek() drops it.
class PeekedFrameSource : public io::FrameSource {
 public:
  PeekedFrameSource(io::FrameSource* inner, io::Frame first)
      : inner_(inner), first_(std::move(first)) {
    ForwardSkipped();
  }
  std::optional<io::Frame> Next() override {
    if (first_.has_value()) {
      std::optional<io::Frame> frame = std::move(first_);
      first_.reset();
      return frame;
    }
    std::optional<io::Frame> frame = inner_->Next();
    ForwardSkipped();
    return frame;
  }
  std::optional<int64_t> FrameCount() const override { return inner_->FrameCount(); }
  bool Seek(int64_t index) override {
    if (!inner_->Seek(index)) return false;
    first_.reset();
    return true;
  }
  std::string Describe() const override { return inner_->Describe(); }

 private:
  void ForwardSkipped() {
    for (; forwarded_ < inner_->skipped_names().size(); ++forwarded_) {
      RecordSkipped(inner_->skipped_names()[forwarded_]);
    }
  }

  io::FrameSource* inner_;
  std::optional<io::Frame> first_;
  size_t forwarded_ = 0;
};

std::string RejectionText(const rigid::CaptureSummary& summary) {
  std::ostringstream text;
  bool first = true;
  for (const auto& [reason, count] : summary.rejected_by_reason) {
    if (count == 0) continue;
    text << (first ? "" : ", ") << rigid::CaptureRejectionName(reason) << " " << count;
    first = false;
  }
  return first ? "none" : text.str();
}

}  // namespace

Command RegisterCaptureCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new CaptureOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "capture",
      "Label every usable frame of a video, an image folder or a live camera showing the object "
      "on a marker board with the object's 6-DoF pose, and write a BOP dataset");
  command.app->footer(
      "Example:\n"
      "  graspose capture --input session.mp4 --camera camera.yml --board board.json \\\n"
      "      --object drill.json --out data/drill\n"
      "Rerun the same command to continue an interrupted capture (Ctrl-C stops it cleanly).\n"
      "Writes out/train/000000 (rgb, mask, mask_visib, scene_*.json), models/models_info.json,\n"
      "camera.json, capture_frames.csv, capture_summary.json and coverage.png (where to film\n"
      "more). Config fields (--config FILE, flags override): see rigid/capture.h CaptureConfig:\n"
      "board_pose, estimator_fallback, min_markers, max_reprojection_rms_px, max_pose_jump_m,\n"
      "max_pose_jump_deg, min_view_change_deg, min_distance_change_ratio, image_format,\n"
      "jpeg_quality, png_compression, undistort, frame_stride, max_frames, flush_every, obj_id,\n"
      "scene_id, mask_mode, coverage_azimuth_bins, coverage_elevation_bins, threads.");
  command.app
      ->add_option("--input", settings->input, "Video file, image folder, or camera:N (live)")
      ->required();
  command.app
      ->add_option("--camera", settings->camera,
                   "Camera intrinsics (OpenCV YAML/XML or BOP camera JSON); a file without an "
                   "image size takes the frames' size")
      ->required()
      ->check(CLI::ExistingFile);
  command.app->add_option("--board", settings->board, "Board file (JSON; see 'graspose board')")
      ->required()
      ->check(CLI::ExistingFile);
  command.app->add_option("--object", settings->object, "Object file (JSON: name, dimensions_m)")
      ->required()
      ->check(CLI::ExistingFile);
  command.app->add_option("--out", settings->out, "Output folder (created; rerun to resume)")
      ->required();
  command.app->add_option("--config", settings->config, "JSON config (CaptureConfig fields)")
      ->check(CLI::ExistingFile);
  command.app
      ->add_option("--estimator", settings->estimator,
                   "Board pose estimator: joint_pnp (default) or marker_average")
      ->check(CLI::IsMember({"joint_pnp", "marker_average"}));
  command.app
      ->add_option("--max-frames", settings->max_frames,
                   "Stop after this many processed frames (0: all)")
      ->check(AtLeast(0));
  AddGlobalFlags(*command.app, options);
  command.run = [settings, &options] {
    rigid::CaptureConfig config;
    if (!settings->config.empty()) config = rigid::ReadCaptureConfigFile(settings->config);
    if (!settings->estimator.empty()) {
      config.board_pose.method = rigid::ParseBoardPoseMethod(settings->estimator);
    }
    if (settings->max_frames >= 0) config.max_frames = settings->max_frames;
    if (options.threads != 0) config.threads = options.threads;
    config.ValidateOrThrow();
    const rigid::BoardConfig board = rigid::ReadBoardFile(settings->board);
    const rigid::ObjectConfig object = rigid::ReadObjectFile(settings->object);

    io::FrameSourceOptions source_options;
    source_options.on_corrupt_image = io::CorruptImagePolicy::kSkipAndCount;
    const std::unique_ptr<io::FrameSource> source =
        io::OpenFrameSource(settings->input, source_options);
    std::optional<io::Frame> first = source->Next();
    GRASPOSE_CHECK_RUNTIME(first.has_value(), source->Describe()
                                                  << " has no frames (or none that decode)");
    const camera::Intrinsics intrinsics =
        io::ReadCameraFile(settings->camera, first->image.cols, first->image.rows);
    PeekedFrameSource peeked(source.get(), std::move(*first));
    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    const rigid::CaptureSummary summary =
        rigid::RunCapture(peeked, intrinsics, board, object, config, settings->out, progress);
    // Not one marker anywhere: a wrong dictionary or board file, not a bad video. Exit 1.
    GRASPOSE_CHECK_RUNTIME(!summary.no_markers_hint.has_value(), *summary.no_markers_hint);

    CommandResult result;
    result.data = rigid::ToJson(summary);
    result.data["out"] = settings->out;
    std::ostringstream text;
    text << (summary.interrupted ? "capture interrupted: " : "") << "labelled " << summary.labelled
         << " of " << summary.frames_read << " frames into " << settings->out << " ("
         << summary.rejected << " rejected: " << RejectionText(summary) << "; "
         << summary.duplicates << " near-duplicates skipped)\n";
    text << "coverage: " << summary.coverage.CellsFilled() << " of "
         << summary.coverage.counts.size() << " azimuth x elevation cells filled; see "
         << settings->out << "/" << rigid::kCaptureCoverageImage << " for where to film more\n";
    text << "this run: " << summary.run_frames << " frames at "
         << core::Fixed(summary.run_frames_per_s, 1) << " frames/s";
    if (summary.interrupted) text << "; rerun the same command to continue";
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
