// graspose calibrate: camera intrinsics and lens distortion from views of a marker board.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/core/progress.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/board/calibration.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct CalibrateOptions {
  std::string input;
  std::string board;
  std::string out;
  std::string bop_camera;
  std::string config;
  std::string model;
  int max_views = 0;
  int frame_step = 1;
  int64_t max_frames = 0;
};

// Report files beside the camera file: camera.yml -> camera_calibration.json, camera_coverage.png.
fs::path BesideOut(const fs::path& out, const std::string& suffix) {
  return out.parent_path() / (out.stem().string() + suffix);
}

}  // namespace

Command RegisterCalibrateCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new CalibrateOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "calibrate",
      "Calibrate a camera (intrinsics and lens distortion) from photos, a video or a live camera "
      "of a ChArUco or grid board, for capture, predict and eval");
  command.app->footer(
      "Example:\n"
      "  graspose board --type charuco --out board.json ...   (print it, measure a square)\n"
      "  graspose calibrate --input photos/ --board board.json --out camera.yml\n"
      "  graspose calibrate --input camera:0 --board board.json --out camera.yml --max-frames 300\n"
      "Writes the OpenCV YAML (or .xml) that capture reads, and beside it <name>_calibration.json\n"
      "(every frame's status and reprojection errors) and <name>_coverage.png (where the corners\n"
      "fell; light red cells had none: film the board there too). --bop-camera also writes a BOP\n"
      "camera.json with the same K and no distortion, for images undistorted as capture writes\n"
      "them. Frames are left out when the board is not found, blurred, a duplicate, not needed\n"
      "for coverage, or an outlier. Config fields (--config FILE): see rigid/board/calibration.h\n"
      "CalibrationConfig (detection, min_points_per_view, min_views, max_views, blur_fraction,\n"
      "duplicate_px, coverage_cells_x/y, outlier_factor, model). Ctrl-C on a live camera stops\n"
      "collecting and solves with the frames so far.");
  command.app
      ->add_option("--input", settings->input, "Image folder, video file, or camera:N (live)")
      ->required();
  command.app->add_option("--board", settings->board, "Board file (JSON; see 'graspose board')")
      ->required()
      ->check(CLI::ExistingFile);
  command.app->add_option("--out", settings->out, "Camera file to write (.yml, .yaml or .xml)")
      ->required();
  command.app->add_option("--bop-camera", settings->bop_camera,
                          "Also write a BOP camera.json (K of the undistorted images)");
  command.app->add_option("--config", settings->config, "JSON config (CalibrationConfig fields)")
      ->check(CLI::ExistingFile);
  command.app
      ->add_option("--model", settings->model,
                   "Lens model: standard (k1 k2 p1 p2 k3, default), radial, k1k2 or rational")
      ->check(CLI::IsMember({"standard", "radial", "k1k2", "rational"}));
  command.app->add_option("--max-views", settings->max_views,
                          "Most views the solve uses, picked for coverage (default 40)");
  command.app->add_option("--frame-step", settings->frame_step, "Use every N-th frame of the input")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  command.app
      ->add_option("--max-frames", settings->max_frames,
                   "Stop reading after this many frames (0: all; a live camera needs it or "
                   "Ctrl-C)")
      ->check(CLI::Range(int64_t{0}, int64_t{100000000}));
  AddGlobalFlags(*command.app, options);
  command.run = [settings, &options] {
    rigid::CalibrationConfig config;
    if (!settings->config.empty()) {
      config =
          rigid::CalibrationConfigFromJson(io::ReadJsonFile(settings->config), settings->config);
    }
    if (!settings->model.empty()) config.model = rigid::ParseLensModel(settings->model);
    if (settings->max_views > 0) config.max_views = settings->max_views;
    config.ValidateOrThrow();
    const fs::path out = settings->out;
    const std::string extension = out.extension().string();
    GRASPOSE_CHECK_ARG(extension == ".yml" || extension == ".yaml" || extension == ".xml",
                       "--out " << core::Quote(settings->out)
                                << ": expected an OpenCV camera file (.yml, .yaml or .xml)");
    const rigid::BoardConfig board = rigid::ReadBoardFile(settings->board);
    rigid::CameraCalibrator calibrator(board, config);

    io::FrameSourceOptions source_options;
    source_options.on_corrupt_image = io::CorruptImagePolicy::kSkipAndCount;
    const std::unique_ptr<io::FrameSource> source =
        io::OpenFrameSource(settings->input, source_options);
    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    core::ProgressBar bar("reading frames", settings->max_frames > 0 ? settings->max_frames : 0,
                          progress);
    int64_t read = 0;
    while (settings->max_frames == 0 || read < settings->max_frames) {
      if (core::InterruptRequested()) break;
      std::optional<io::Frame> frame = source->Next();
      if (!frame.has_value()) break;
      ++read;
      if (frame->index % settings->frame_step != 0) continue;
      calibrator.AddFrame(frame->image, frame->name, frame->index);
      bar.Set(read);
      bar.SetStatus(std::to_string(calibrator.frames_with_board()) + " with the board");
    }
    bar.Finish();
    GRASPOSE_CHECK_RUNTIME(calibrator.frames() > 0, source->Describe()
                                                        << " gave no frames (or none that decode)");
    const rigid::CalibrationResult result = calibrator.Solve();

    io::WriteCameraFile(out, result.intrinsics);
    nlohmann::json report = rigid::ToJson(result);
    report["input"] = settings->input;
    report["board"] = settings->board;
    report["config"] = rigid::ToJson(config);
    const fs::path report_file = BesideOut(out, "_calibration.json");
    const fs::path coverage_file = BesideOut(out, "_coverage.png");
    io::WriteJsonFile(report_file, report);
    io::WriteImage(coverage_file, rigid::DrawCalibrationCoverage(result, config));
    if (!settings->bop_camera.empty()) {
      io::BopCamera bop;
      bop.intrinsics = result.intrinsics;
      bop.intrinsics.distortion = camera::Distortion();
      io::WriteBopCameraJson(settings->bop_camera, bop);
    }

    CommandResult command_result;
    command_result.data = report;
    command_result.data["camera_file"] = out.string();
    command_result.data["report_file"] = report_file.string();
    command_result.data["coverage_image"] = coverage_file.string();
    const camera::Intrinsics& K = result.intrinsics;
    std::ostringstream text;
    text << "calibrated " << K.width_px << " x " << K.height_px << " from "
         << result.counts.at("used") << " views of " << result.views.size() << " frames: RMS "
         << core::Fixed(result.rms_px, 3) << " px; fx " << core::Fixed(K.fx, 1) << " +- "
         << core::Fixed(result.fx_std, 1) << ", fy " << core::Fixed(K.fy, 1) << " +- "
         << core::Fixed(result.fy_std, 1) << ", cx " << core::Fixed(K.cx, 1) << ", cy "
         << core::Fixed(K.cy, 1) << " px\n";
    text << "left out:";
    bool any = false;
    for (const auto& [status, count] : result.counts) {
      if (status == "used" || count == 0) continue;
      text << " " << count << " " << status << ";";
      any = true;
    }
    if (!any) text << " none;";
    text << " per-view errors in " << report_file.string() << ", coverage in "
         << coverage_file.string() << "\nwrote " << out.string();
    if (!settings->bop_camera.empty()) text << " and " << settings->bop_camera;
    command_result.text = text.str();
    return command_result;
  };
  return command;
}

}  // namespace graspose::app
