#include "graspose/rigid/capture/capture.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <future>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "capture_progress_internal.h"
#include "capture_summary_internal.h"
#include "frame_gates_internal.h"
#include "frame_labeller_internal.h"
#include "graspose/camera/opencv_camera.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/core/thread_pool.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/json_config.h"
#include "graspose/io/ply.h"
#include "label_masks_internal.h"

namespace graspose::rigid {
namespace fs = std::filesystem;
using internal::CaptureState;
using internal::FrameProcessor;
using internal::FrameResult;
using nlohmann::json;

namespace {

json IntrinsicsToJson(const camera::Intrinsics& intrinsics) {
  return {{"width_px", intrinsics.width_px},
          {"height_px", intrinsics.height_px},
          {"fx", intrinsics.fx},
          {"fy", intrinsics.fy},
          {"cx", intrinsics.cx},
          {"cy", intrinsics.cy},
          {"distortion", intrinsics.distortion.ToArray()}};
}

bool HasSceneFiles(const fs::path& scene_dir) {
  return fs::exists(scene_dir / io::kBopSceneCameraFile) ||
         fs::exists(scene_dir / io::kBopSceneGtFile) ||
         fs::exists(scene_dir / io::kBopSceneGtInfoFile);
}

// Sets OpenCV's own thread count for the duration of a capture (our workers parallelise
// across frames; nested parallel loops would only compete for the same cores).
class OpenCvThreadsGuard {
 public:
  explicit OpenCvThreadsGuard(int threads) : saved_(cv::getNumThreads()) {
    cv::setNumThreads(threads);
  }
  OpenCvThreadsGuard(const OpenCvThreadsGuard&) = delete;
  OpenCvThreadsGuard& operator=(const OpenCvThreadsGuard&) = delete;
  ~OpenCvThreadsGuard() { cv::setNumThreads(saved_); }

 private:
  int saved_;
};

// Everything is checked before the first file is written.
void CheckInputs(const camera::Intrinsics& intrinsics, const BoardConfig& board,
                 const ObjectConfig& object, const CaptureConfig& config, const fs::path& out_dir) {
  config.ValidateOrThrow();
  board.ValidateOrThrow();
  object.ValidateOrThrow();
  intrinsics.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(!out_dir.empty(), "RunCapture: the output folder is empty");
  const bool distorted = !intrinsics.distortion.IsZero();
  GRASPOSE_CHECK_ARG(config.undistort || !distorted,
                     "undistort is false but the camera has lens distortion: BOP images have "
                     "none, so the written images would not match their intrinsics (set "
                     "undistort to true, or give a camera file without distortion)");
  GRASPOSE_CHECK_ARG(config.mask_mode != CaptureMaskMode::kMesh || object.mesh.has_value(),
                     "mask_mode \"mesh\" needs an object mesh, but object "
                         << core::Quote(object.name) << " has none (add \"mesh\" to the object "
                         << "file, or use mask_mode \"box\")");
}

// The per-frame work's read-only inputs: the estimator, the written images' camera (the
// input's without distortion), the object's shape and the undistortion maps.
internal::FrameProcessor MakeProcessor(const BoardPoseEstimator& estimator,
                                       const camera::Intrinsics& intrinsics,
                                       const ObjectConfig& object,
                                       const std::optional<io::Mesh>& mesh,
                                       const CaptureConfig& config) {
  FrameProcessor processor;
  processor.estimator = &estimator;
  processor.config = &config;
  processor.output_intrinsics = intrinsics;
  processor.output_intrinsics.distortion = camera::Distortion();
  processor.shape.corners_O = object.Box().Corners();
  if (config.mask_mode == CaptureMaskMode::kMesh) {
    GRASPOSE_CHECK_ARG(mesh->triangles.cols() > 0, "mask_mode \"mesh\": object mesh "
                                                       << *object.mesh
                                                       << " has no triangles (a point cloud)");
    processor.shape.mesh = mesh;
  }
  if (!intrinsics.distortion.IsZero()) {
    // All 8 coefficients: the rational model's are zero unless the camera uses it.
    const cv::Mat K = camera::CvCameraMatrix(intrinsics);
    cv::initUndistortRectifyMap(K, camera::CvDistortion(intrinsics.distortion, 8), cv::Mat(), K,
                                cv::Size(intrinsics.width_px, intrinsics.height_px), CV_16SC2,
                                processor.map1, processor.map2);
  }
  return processor;
}

// The state of an earlier run of the same settings, or a fresh one (refusing a folder that
// holds a scene capture did not write).
CaptureState OpenState(const fs::path& out_dir, const fs::path& scene_dir, const json& settings,
                       const CaptureConfig& config) {
  const fs::path progress_path = out_dir / kCaptureProgressFile;
  CaptureState state;
  if (fs::exists(progress_path)) {
    state = internal::StateFromJson(io::ReadJsonFile(progress_path, "capture progress file"),
                                    settings, progress_path);
    GRASPOSE_CHECK_ARG(
        state.coverage_counts.size() == static_cast<size_t>(config.coverage_azimuth_bins) *
                                            static_cast<size_t>(config.coverage_elevation_bins),
        progress_path << ": coverage grid does not match the config");
    return state;
  }
  GRASPOSE_CHECK_ARG(!HasSceneFiles(scene_dir),
                     "output folder " << out_dir << " already holds the BOP scene " << scene_dir
                                      << " but no " << kCaptureProgressFile
                                      << ": it was not written by capture, or by an older "
                                         "version; choose an empty --out");
  state.coverage_counts.assign(static_cast<size_t>(config.coverage_azimuth_bins) *
                                   static_cast<size_t>(config.coverage_elevation_bins),
                               0);
  return state;
}

// The source positioned where the previous run stopped: the offset to add to its frame
// indices (non-zero when a stream cannot seek and numbers its frames from 0 again).
int64_t SeekSource(io::FrameSource& source, int64_t next_index, const fs::path& out_dir) {
  int64_t index_offset = 0;
  if (next_index > 0 && !source.Seek(next_index)) {
    GRASPOSE_CHECK_RUNTIME(!source.FrameCount().has_value(),
                           source.Describe() << " cannot seek to frame " << next_index
                                             << ", where the capture in " << out_dir
                                             << " stopped; choose another --out to start afresh");
    index_offset = next_index;
    GRASPOSE_LOG(kWarning) << source.Describe() << " cannot seek: its new frames are numbered from "
                           << index_offset << " on";
  }
  return index_offset;
}

// Reads the source, keeping the frames at frame_stride positions and the corrupt ones the
// source skipped before them, numbered as they come.
class FrameReader {
 public:
  FrameReader(io::FrameSource& source, const camera::Intrinsics& intrinsics, int frame_stride,
              int64_t next_index, int64_t index_offset, bool ended)
      : source_(source),
        intrinsics_(intrinsics),
        frame_stride_(frame_stride),
        index_offset_(index_offset),
        skipped_seen_(source.skipped_names().size()),
        last_index_(next_index - 1),
        ended_(ended) {}

  // Reads one frame (or notes the end of the input). Throws std::invalid_argument for a frame
  // of another size than the camera's.
  void Read() {
    std::optional<io::Frame> frame = source_.Next();
    const std::vector<std::string>& skipped = source_.skipped_names();
    for (; skipped_seen_ < skipped.size(); ++skipped_seen_) {
      corrupt.emplace_back(++last_index_, skipped[skipped_seen_]);
    }
    if (!frame.has_value()) {
      ended_ = true;
      return;
    }
    frame->index += index_offset_;
    io::CheckImageSize(intrinsics_, frame->image.cols, frame->image.rows,
                       "frame " + std::to_string(frame->index) + " of " + source_.Describe());
    last_index_ = frame->index;
    if (frame->index % frame_stride_ == 0) frames.push_back(std::move(*frame));
  }
  bool ended() const { return ended_; }

  std::deque<io::Frame> frames;
  std::deque<std::pair<int64_t, std::string>> corrupt;

 private:
  io::FrameSource& source_;
  const camera::Intrinsics& intrinsics_;
  int frame_stride_;
  int64_t index_offset_;
  size_t skipped_seen_;
  int64_t last_index_;
  bool ended_;
};

// The files that are the same on every run: cameras, the model info, the resolved config.
void WriteStaticFiles(const fs::path& out_dir, const camera::Intrinsics& intrinsics,
                      const internal::FrameProcessor& processor, const ObjectConfig& object,
                      const std::optional<io::Mesh>& mesh, int obj_id, const json& settings,
                      const CaptureConfig& config) {
  io::WriteCameraFile(out_dir / kCaptureCameraYaml, intrinsics);
  io::WriteBopCameraJson(out_dir / kCaptureCameraJson, {processor.output_intrinsics, 1.0});
  io::WriteBopModelsInfo(out_dir / "models" / "models_info.json",
                         {{obj_id, internal::ObjectInfo(object, mesh, obj_id)}});
  json resolved = settings;
  resolved["capture"] = ToJson(config);
  resolved["version"] = core::Version();
  io::WriteJsonFile(out_dir / kCaptureConfigFile, resolved);
}

// Every labelled frame of the progress file is in the scene: a folder changed by hand since
// the last run is not continued.
void CheckSceneMatchesState(const CaptureState& state, const io::BopSceneWriter& writer,
                            const fs::path& progress_path, const fs::path& scene_dir) {
  int64_t labelled = 0;
  for (const CaptureFrameRecord& record : state.records) {
    if (record.status == CaptureFrameStatus::kLabelled) ++labelled;
  }
  int64_t written = 0;
  for (const auto& [image_id, image] : writer.images()) {
    if (image_id < state.next_index) ++written;
  }
  GRASPOSE_CHECK_ARG(written == labelled,
                     progress_path << " lists " << labelled << " labelled frames but the scene "
                                   << scene_dir << " holds " << written
                                   << " of them: the folder was changed since; choose another "
                                      "--out");
}

// How the pipeline ended.
struct PipelineEnd {
  bool interrupted = false;
  bool limit_hit = false;
};

// Frames flow through the workers and come back in input order to the decider; corrupt
// frames join as ready results. At most 2 x workers + 2 frames are in flight.
PipelineEnd RunPipeline(FrameReader& reader, const internal::FrameProcessor& processor,
                        internal::Decider& decider, const CaptureConfig& config, int workers,
                        int64_t decided_before, core::ProgressBar& bar) {
  PipelineEnd end;
  int64_t submitted = 0;
  // One worker may as well use OpenCV's own thread pool.
  const OpenCvThreadsGuard opencv_threads(workers > 1 ? 1 : cv::getNumThreads());
  core::ThreadPool pool(workers);
  std::deque<std::future<FrameResult>> in_flight;
  const size_t max_in_flight = static_cast<size_t>(2 * workers + 2);
  const auto may_take = [&]() {
    if (config.max_frames > 0 && decided_before + submitted >= config.max_frames) {
      end.limit_hit = true;
      return false;
    }
    return true;
  };
  while (true) {
    // Queue frames (corrupt ones as ready results) until the pipeline is full.
    while (in_flight.size() < max_in_flight && !end.limit_hit && !end.interrupted) {
      if (!reader.corrupt.empty()) {
        auto [index, name] = std::move(reader.corrupt.front());
        reader.corrupt.pop_front();
        if (index % config.frame_stride != 0) continue;
        if (!may_take()) break;
        FrameResult result;
        result.index = index;
        result.name = std::move(name);
        result.rejection = CaptureRejection::kCorruptFrame;
        std::promise<FrameResult> ready;
        ready.set_value(std::move(result));
        in_flight.push_back(ready.get_future());
        ++submitted;
        continue;
      }
      if (!reader.frames.empty()) {
        if (!may_take()) break;
        auto frame = std::make_shared<io::Frame>(std::move(reader.frames.front()));
        reader.frames.pop_front();
        in_flight.push_back(pool.Submit([&processor, frame] { return processor.Process(*frame); }));
        ++submitted;
        continue;
      }
      if (reader.ended()) break;
      // Ctrl-C: read nothing more; the frames in flight are finished and decided.
      if (core::InterruptRequested()) {
        end.interrupted = true;
        break;
      }
      reader.Read();
    }
    if (in_flight.empty()) break;
    decider.Push(in_flight.front().get());
    in_flight.pop_front();
    decider.Decide(false);
    bar.Set(decided_before + decider.decided_this_run());
  }
  // At the end of the input (or of max_frames) every frame is decided with the neighbours
  // there are. After an interruption, frames still waiting for a neighbour stay undecided:
  // the next run reads them again, so that it decides them as one run would have.
  decider.Decide(!end.interrupted);
  bar.Set(decided_before + decider.decided_this_run());
  return end;
}

}  // namespace

CaptureSummary RunCapture(io::FrameSource& source, const camera::Intrinsics& intrinsics,
                          const BoardConfig& board, const ObjectConfig& object,
                          const CaptureConfig& config, const fs::path& out_dir,
                          const core::ProgressOptions& progress_options) {
  const auto start_time = std::chrono::steady_clock::now();
  CheckInputs(intrinsics, board, object, config, out_dir);
  const int obj_id = config.obj_id != 0 ? config.obj_id : object.obj_id;
  const camera::PinholeCamera camera(intrinsics);
  const BoardPoseEstimator estimator(camera, board, config.board_pose);
  std::optional<io::Mesh> mesh;
  if (object.mesh.has_value()) mesh = io::ReadPlyMesh(*object.mesh, object.mesh_scale_to_m);
  const internal::FrameProcessor processor =
      MakeProcessor(estimator, intrinsics, object, mesh, config);

  // Settings that a resumed run must share.
  json object_json = ToJson(object);
  object_json["obj_id_written"] = obj_id;
  const json settings = {{"capture", ToJson(config)},
                         {"board", ToJson(board)},
                         {"object", object_json},
                         {"camera", IntrinsicsToJson(intrinsics)}};
  const fs::path progress_path = out_dir / kCaptureProgressFile;
  const fs::path scene_dir = io::BopSceneDir(out_dir / kCaptureSplit, config.scene_id);
  const bool resuming = fs::exists(progress_path);
  CaptureState state = OpenState(out_dir, scene_dir, settings, config);
  const int64_t decided_before = static_cast<int64_t>(state.records.size());
  const bool limit_reached = config.max_frames > 0 && decided_before >= config.max_frames;
  const bool nothing_to_do = state.end_of_input || limit_reached;

  // The first frame is read before anything is written, so that a size mismatch leaves no
  // trace.
  const int64_t index_offset = nothing_to_do ? 0 : SeekSource(source, state.next_index, out_dir);
  FrameReader reader(source, intrinsics, config.frame_stride, state.next_index, index_offset,
                     nothing_to_do);
  if (!reader.ended()) reader.Read();
  WriteStaticFiles(out_dir, intrinsics, processor, object, mesh, obj_id, settings, config);
  io::BopSceneWriter writer = resuming ? io::BopSceneWriter::OpenForAppend(scene_dir)
                                       : io::BopSceneWriter::Create(scene_dir);
  CheckSceneMatchesState(state, writer, progress_path, scene_dir);
  const auto flush = [&]() {
    writer.Flush();
    io::WriteJsonFile(progress_path, internal::StateToJson(state, settings), -1);
  };
  internal::Decider decider(config, processor.output_intrinsics, obj_id, &state, &writer, flush);

  const int workers = config.threads > 0 ? config.threads : core::HardwareThreads();
  int64_t total = 0;
  if (const std::optional<int64_t> count = source.FrameCount()) {
    total = (*count + config.frame_stride - 1) / config.frame_stride;
    if (config.max_frames > 0) total = std::min(total, config.max_frames);
  }
  core::ProgressBar bar("capture", total, progress_options);
  bar.Set(decided_before);
  const int64_t start_index = state.next_index;
  PipelineEnd end;
  end.limit_hit = limit_reached;
  try {
    if (!nothing_to_do) {
      end = RunPipeline(reader, processor, decider, config, workers, decided_before, bar);
      state.end_of_input = !end.interrupted && !end.limit_hit && reader.ended();
    }
    flush();
  } catch (...) {
    // Keep what was decided, so that a rerun continues from there; the error is the news.
    try {
      flush();
    } catch (const std::exception& error) {
      GRASPOSE_LOG(kError) << "capture: could not save progress after the error: " << error.what();
    }
    throw;
  }
  bar.Finish();

  CaptureSummary summary = internal::Summarise(state, config, board);
  summary.complete = state.end_of_input || end.limit_hit;
  summary.interrupted = end.interrupted;
  summary.run_start_index = start_index;
  summary.run_frames = decider.decided_this_run();
  summary.run_elapsed_s = core::SecondsSince(start_time);
  summary.run_frames_per_s =
      summary.run_elapsed_s > 0 ? summary.run_frames / summary.run_elapsed_s : 0.0;
  internal::WriteOutputs(out_dir, summary);
  if (end.interrupted) {
    GRASPOSE_LOG(kInfo) << "capture interrupted after frame " << state.next_index - 1
                        << ": rerun with the same --out to continue";
  }
  return summary;
}

}  // namespace graspose::rigid
