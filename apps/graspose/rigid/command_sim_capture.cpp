// graspose sim-capture: a simulated capture session with exact ground truth (thesis 3.3.1).
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/sim/sim_capture.h"

namespace graspose::app {
namespace {

struct SimCaptureOptions {
  std::string out = "out/sim_capture";
  std::string object = "drill";
  std::string board;
  std::string config;
  std::string mode;
  std::string video;
  std::string frame_format;
  int frames = 0;
  int width_px = 0;
  int height_px = 0;
  int64_t seed = -1;
  bool no_board = false;
  bool no_object = false;
  int clutter = -1;
};

}  // namespace

Command RegisterSimCaptureCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new SimCaptureOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "sim-capture",
      "Simulate a capture session in MuJoCo: the marker board and an object on a table, filmed "
      "by a hand-held camera (or on a turntable), written as frames or a video with the "
      "intrinsics, board and object files and the exact ground truth as a BOP dataset");
  command.app->footer(
      "Example:\n"
      "  graspose sim-capture --out out/sim_drill --object drill --frames 600 --seed 1 --json\n"
      "  graspose capture --input out/sim_drill/frames --camera out/sim_drill/camera.yml \\\n"
      "      --board out/sim_drill/board.json --object out/sim_drill/object.json --out out/labels\n"
      "Output: frames/NNNNNN.png, camera.yml (no distortion), board.json, object.json,\n"
      "sim_capture_config.json, session.json, ground_truth/ (BOP: camera.json,\n"
      "models/models_info.json, 000000/ with scene_camera/scene_gt/scene_gt_info.json, mask/,\n"
      "mask_visib/ and visible_markers.json).\n"
      "Built-in objects: drill (obj_id 1), pliers (2), tool (3). Without --board the board is\n"
      "OpenCV's tutorial grid: 5 x 7 markers of 40 mm, 10 mm apart, DICT_6X6_250, ids 0-34.\n"
      "Config fields (--config FILE, flags override): frames, width_px, height_px, fov_y_deg,\n"
      "fps, seed, mode, distance_range_m, elevation_range_deg, loops, elevation_cycles,\n"
      "distance_cycles, turntable_azimuth_range_deg, target_wander_m, roll_deg,\n"
      "shake_position_mm, shake_rotation_deg, shake_frequency_range_hz, look_away_fraction,\n"
      "look_away_distance_m, light_elevation_range_deg, light_intensity_range,\n"
      "light_temperature_range_k, ambient_range, shadows, vary_table, board, clutter_objects,\n"
      "draw_object, board_texture_px_per_m,\n"
      "board_margin_m, board_specular, noise_stddev, multisamples, frame_format, video_file,\n"
      "write_ground_truth_rgb. No motion blur is simulated.");
  command.app->add_option("--out", settings->out, "Output folder (created)")->capture_default_str();
  command.app
      ->add_option("--object", settings->object,
                   "Built-in object (drill, pliers, tool) or an object file (FILE.json)")
      ->capture_default_str();
  command.app
      ->add_option("--board", settings->board,
                   "Board file (JSON); default: the 5x7 DICT_6X6_250 tutorial grid")
      ->check(CLI::ExistingFile);
  command.app->add_option("--config", settings->config, "JSON config (SimCaptureConfig fields)")
      ->check(CLI::ExistingFile);
  command.app->add_option("--frames", settings->frames, "Number of frames")
      ->check(IntRange(1, rigid::kSimMaxFrames));
  command.app->add_option("--width", settings->width_px, "Image width (px)")
      ->check(IntRange(rigid::kSimMinImageSide, rigid::kSimMaxImageSide));
  command.app->add_option("--height", settings->height_px, "Image height (px)")
      ->check(IntRange(rigid::kSimMinImageSide, rigid::kSimMaxImageSide));
  command.app->add_option("--seed", settings->seed, "Seed of every random draw (>= 0)")
      ->check(AtLeast(0));
  command.app->add_flag("--no-board", settings->no_board,
                        "No marker board: the object stands on the bare table (a test world in "
                        "which the board is no cue; capture cannot label it)");
  command.app->add_flag("--no-object", settings->no_object,
                        "Hide the object: pictures of the workspace alone, as training "
                        "backgrounds (train --backgrounds)");
  command.app->add_option("--clutter", settings->clutter,
                          "Other objects standing on the table around the object (0-30)");
  command.app->add_option("--mode", settings->mode, "handheld or turntable")
      ->check(CLI::IsMember({"handheld", "turntable"}));
  command.app->add_option("--video", settings->video,
                          "Also write a video (.mp4 or .avi; relative: inside --out)");
  command.app
      ->add_option("--frame-format", settings->frame_format,
                   "Image folder format: png, jpg or none")
      ->check(CLI::IsMember({"png", "jpg", "none"}));
  AddGlobalFlags(*command.app, options);
  command.run = [settings, &options] {
    rigid::SimCaptureConfig config;
    if (!settings->config.empty()) {
      config =
          rigid::SimCaptureConfigFromJson(io::ReadJsonFile(settings->config), settings->config);
    }
    if (settings->frames != 0) config.frames = settings->frames;
    if (settings->width_px != 0) config.width_px = settings->width_px;
    if (settings->height_px != 0) config.height_px = settings->height_px;
    if (settings->seed >= 0) config.seed = settings->seed;
    if (!settings->mode.empty()) config.mode = rigid::ParseSimCaptureMode(settings->mode);
    if (!settings->video.empty()) config.video_file = settings->video;
    if (settings->no_board) config.board = false;
    if (settings->no_object) config.draw_object = false;
    if (settings->clutter >= 0) config.clutter_objects = settings->clutter;
    if (!settings->frame_format.empty()) {
      config.frame_format = rigid::ParseSimFrameFormat(settings->frame_format);
    }
    config.ValidateOrThrow();
    const rigid::BoardConfig board =
        settings->board.empty() ? rigid::BoardConfig{} : rigid::ReadBoardFile(settings->board);
    const rigid::SimObject object = rigid::LoadSimObject(settings->object);

    core::ProgressOptions progress;
    progress.quiet = options.quiet;
    const rigid::SimCaptureSummary summary =
        rigid::RunSimCapture(board, object, config, settings->out, progress);

    CommandResult result;
    result.data = rigid::ToJson(summary);
    result.data["config"] = rigid::ToJson(config);
    result.data["object"] = object.config.name;
    result.data["obj_id"] = object.config.obj_id;
    std::ostringstream text;
    text << "simulated " << summary.frames << " frames of " << object.config.name << " ("
         << rigid::SimCaptureModeName(config.mode) << ", " << config.width_px << "x"
         << config.height_px << ", seed " << config.seed << ") into " << settings->out << "\n"
         << "  fully visible markers per frame: min " << summary.visible_markers_min << ", mean "
         << summary.visible_markers_mean << ", max " << summary.visible_markers_max << "; "
         << summary.frames_with_4_markers << " frames with 4 or more\n"
         << "  object visible in " << summary.frames_with_object << " frames; "
         << 1e3 * summary.render_time_per_frame_s << " ms rendering per frame\n"
         << "  ground truth: " << summary.ground_truth_scene_dir.string() << "\n";
    if (summary.interrupted) text << "  interrupted: the ground truth covers the frames written\n";
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
