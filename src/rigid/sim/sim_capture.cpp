#include "graspose/rigid/sim/sim_capture.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/core/random.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"
#include "graspose/rigid/eval/label_eval.h"
#include "graspose/sim/camera_view.h"
#include "graspose/sim/mjcf_text.h"
#include "graspose/sim/renderer.h"
#include "graspose/sim/world.h"

namespace graspose::rigid {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// The session

nlohmann::json ToJson(const SimCaptureSummary& summary) {
  const camera::Intrinsics& k = summary.intrinsics;
  return {{"frames", summary.frames},
          {"intrinsics",
           {{"width_px", k.width_px},
            {"height_px", k.height_px},
            {"fx", k.fx},
            {"fy", k.fy},
            {"cx", k.cx},
            {"cy", k.cy}}},
          {"out_dir", summary.out_dir.string()},
          {"frames_dir", summary.frames_dir.string()},
          {"video", summary.video_path.string()},
          {"ground_truth_scene_dir", summary.ground_truth_scene_dir.string()},
          {"visible_markers",
           {{"min", summary.visible_markers_min},
            {"max", summary.visible_markers_max},
            {"mean", summary.visible_markers_mean},
            {"frames_with_4_or_more", summary.frames_with_4_markers}}},
          {"frames_with_object", summary.frames_with_object},
          {"render_time_s", summary.render_time_s},
          {"render_time_per_frame_s", summary.render_time_per_frame_s},
          {"mujoco_warnings", summary.mujoco_warnings},
          {"interrupted", summary.interrupted}};
}

namespace {

nlohmann::json ToJson(const SimSessionAppearance& look) {
  auto vector = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  return {{"key_light_direction_W", vector(look.key_light_direction_W)},
          {"fill_light_direction_W", vector(look.fill_light_direction_W)},
          {"light_intensity", look.light_intensity},
          {"light_temperature_k", look.light_temperature_k},
          {"ambient", look.ambient},
          {"table_rgb", vector(look.table_rgb)},
          {"table_pattern", look.table_pattern},
          {"sky_top_rgb", vector(look.sky_top_rgb)},
          {"sky_bottom_rgb", vector(look.sky_bottom_rgb)}};
}

}  // namespace

SimCaptureSummary RunSimCapture(const BoardConfig& board, const ObjectConfig& object,
                                const SimCaptureConfig& config, const fs::path& out_dir,
                                const core::ProgressOptions& progress) {
  config.ValidateOrThrow();
  return RunSimCapture(board, SimObjectFromConfig(object), config, out_dir, progress);
}

SimCaptureSummary RunSimCapture(const BoardConfig& board, const SimObject& object,
                                const SimCaptureConfig& config, const fs::path& out_dir,
                                const core::ProgressOptions& progress) {
  config.ValidateOrThrow();
  const fs::path ground_truth = out_dir / "ground_truth";
  const fs::path scene_dir = io::BopSceneDir(ground_truth, 0);
  GRASPOSE_CHECK_ARG(!fs::exists(scene_dir / io::kBopSceneCameraFile),
                     "sim-capture: " << core::Quote(out_dir.string())
                                     << " already holds a ground-truth scene ("
                                     << core::Quote((scene_dir / io::kBopSceneCameraFile).string())
                                     << "); choose another output folder or remove it");
  SimCaptureScene scene(board, object, config);
  fs::create_directories(out_dir);

  SimCaptureSummary summary;
  summary.intrinsics = scene.intrinsics();
  summary.out_dir = out_dir;
  summary.ground_truth_scene_dir = scene_dir;
  const std::string frame_extension = config.frame_format == SimFrameFormat::kJpg ? ".jpg" : ".png";
  if (config.frame_format != SimFrameFormat::kNone) {
    summary.frames_dir = out_dir / "frames";
    fs::create_directories(summary.frames_dir);
  }
  if (!config.video_file.empty()) {
    const fs::path video(config.video_file);
    summary.video_path = video.is_absolute() ? video : out_dir / video;
  }

  // The files that describe the session, so that `graspose capture` can run on it at once.
  io::WriteCameraFile(out_dir / "camera.yml", summary.intrinsics);
  WriteBoardFile(out_dir / "board.json", board);
  ObjectConfig object_file = object.config;
  const fs::path models_dir = ground_truth / "models";
  if (object.mesh) {
    const std::string model_name = io::BopModelFileName(object.config.obj_id);
    io::WritePlyMesh(models_dir / model_name, *object.mesh, 1e-3);
    object_file.mesh = fs::path("ground_truth") / "models" / model_name;
    object_file.mesh_scale_to_m = 1e-3;
  }
  WriteObjectFile(out_dir / "object.json", object_file);
  io::WriteJsonFile(out_dir / "sim_capture_config.json", ToJson(config));
  io::WriteBopModelsInfo(models_dir / "models_info.json",
                         {{object.config.obj_id, SimObjectModelInfo(object)}});
  io::WriteBopCameraJson(ground_truth / "camera.json", io::BopCamera{summary.intrinsics, 1.0});

  io::BopSceneWriter writer = io::BopSceneWriter::Create(scene_dir);
  std::unique_ptr<io::VideoFileWriter> video;
  if (!summary.video_path.empty()) {
    video = std::make_unique<io::VideoFileWriter>(
        summary.video_path, cv::Size(config.width_px, config.height_px), config.fps);
  }
  nlohmann::json visible_markers = nlohmann::json::object();
  const fs::path visible_markers_path = scene_dir / kVisibleMarkersFile;
  auto flush = [&] {
    writer.Flush();
    io::WriteJsonFile(visible_markers_path, visible_markers);
  };
  constexpr int kFlushEvery = 100;

  core::ProgressBar bar("sim-capture", config.frames, progress);
  double render_time_s = 0.0;
  int64_t marker_total = 0;
  summary.visible_markers_min = std::numeric_limits<int>::max();
  for (int f = 0; f < config.frames; ++f) {
    if (core::InterruptRequested()) {
      summary.interrupted = true;
      GRASPOSE_LOG(kWarning) << "sim-capture interrupted after " << f << " frames";
      break;
    }
    const auto start = std::chrono::steady_clock::now();
    const SimFrame frame = scene.Render(scene.FramePose(f));
    render_time_s += core::SecondsSince(start);

    if (!summary.frames_dir.empty()) {
      io::WriteImage(summary.frames_dir / (io::BopIdString(f) + frame_extension), frame.rgb);
    }
    if (video) video->Write(frame.rgb);
    if (config.write_ground_truth_rgb) io::WriteImage(writer.RgbPath(f), frame.rgb);
    io::WriteMask(writer.MaskPath(f, 0), frame.mask);
    io::WriteMask(writer.MaskVisibPath(f, 0), frame.mask_visib);

    io::BopImageEntry entry;
    entry.camera = io::BopCameraEntry::FromIntrinsics(summary.intrinsics);
    entry.camera.X_CW = frame.X_CW;
    entry.gt = {io::BopGtEntry{object.config.obj_id, frame.X_CO}};
    entry.gt_info = std::vector<io::BopGtInfo>{frame.gt_info};
    writer.AddImage(f, std::move(entry));

    const int markers = static_cast<int>(frame.visible_marker_ids.size());
    visible_markers[std::to_string(f)] = markers;
    marker_total += markers;
    summary.visible_markers_min = std::min(summary.visible_markers_min, markers);
    summary.visible_markers_max = std::max(summary.visible_markers_max, markers);
    if (markers >= 4) ++summary.frames_with_4_markers;
    if (frame.gt_info.px_count_visib > 0) ++summary.frames_with_object;
    ++summary.frames;
    if ((f + 1) % kFlushEvery == 0) flush();
    bar.Advance();
  }
  flush();
  bar.Finish();
  if (video && !summary.interrupted) video->Close();
  if (summary.interrupted) summary.video_path.clear();
  if (summary.frames == 0) summary.visible_markers_min = 0;

  summary.visible_markers_mean =
      summary.frames > 0 ? static_cast<double>(marker_total) / summary.frames : 0.0;
  summary.render_time_s = render_time_s;
  summary.render_time_per_frame_s = summary.frames > 0 ? render_time_s / summary.frames : 0.0;
  summary.mujoco_warnings = scene.warning_count();

  // Deterministic facts only (no timings), so that a session's files repeat for its seed.
  const nlohmann::json session = {
      {"graspose_version", core::Version()},
      {"seed", config.seed},
      {"mode", SimCaptureModeName(config.mode)},
      {"object", object.config.name},
      {"obj_id", object.config.obj_id},
      {"frames_written", summary.frames},
      {"interrupted", summary.interrupted},
      {"appearance", ToJson(scene.appearance())},
      {"X_WB_at_turntable_angle_0", io::PoseToJson(scene.X_WB(0.0), "R_row_major")},
      {"visible_markers",
       {{"min", summary.visible_markers_min},
        {"max", summary.visible_markers_max},
        {"mean", summary.visible_markers_mean},
        {"frames_with_4_or_more", summary.frames_with_4_markers}}},
      {"frames_with_object", summary.frames_with_object},
      {"mujoco_warnings", summary.mujoco_warnings}};
  io::WriteJsonFile(out_dir / "session.json", session);
  GRASPOSE_LOG(kInfo) << "sim-capture: " << summary.frames << " frames into "
                      << core::Quote(out_dir.string()) << ", " << summary.frames_with_4_markers
                      << " with >= 4 fully visible markers, "
                      << 1e3 * summary.render_time_per_frame_s << " ms per frame";
  return summary;
}

}  // namespace graspose::rigid
