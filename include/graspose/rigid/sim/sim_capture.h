// The simulated capture session (thesis 3.3.1, `graspose sim-capture`): a MuJoCo world that
// stands in for a real capture, the test bench that the real-data labelling (`capture`) is
// measured against.
//
// The world: a table (colour and pattern vary per session), the printed marker board lying on
// it (a plane textured with BoardTexture(), white margin, on a 3 mm foam board), the object
// resting on the board (its bottom face on the board's printed surface), a key light with
// shadows and a fill light whose direction, intensity, colour temperature and ambient level
// vary per session, a floor and a sky. No robot. With `board` false the board is left out (the
// object stands on the bare table, where the board frame still defines its pose) and
// `clutter_objects` other objects stand around it: the test world of the "new session, no
// board" protocol, in which no board is a cue. A camera moves like a hand-held video around
// the object (or the board turns on a turntable while the camera stays on one side), and every
// frame is rendered with its exact ground truth.
//
// Frames (docs/notation.md): W is MuJoCo's world (z up; the floor at z = 0, the table top at
// kSimTableTopZ_m). B is the board frame of board.h (origin at the board's top-left corner, x
// right, y down, z INTO the board), O the object frame of object.h (z up), C the OpenCV camera
// frame. The board lies printed side up with R_WB = Rz(turntable angle) * diag(1, -1, -1), so
// X_WO = X_WB * BoardToObject(board) and X_CO = X_WC^-1 * X_WO, exactly as `capture` labels a
// real frame with X_CO = X_CB * X_BO. The texture is placed so that texture pixel (u, v) of
// BoardTexture() lies at the board point of that function's mapping (checked at marker cell
// centres in tests/rigid/sim_capture_test.cpp).
//
// Rendering: MuJoCo through OSMesa (sim/renderer.h): a pinhole camera with fx = fy (from
// fov_y_deg), the principal point at the image centre ((W - 1) / 2, (H - 1) / 2) and zero lens
// distortion (MuJoCo cannot draw distortion); multisampled anti-aliasing; no motion blur, no
// rolling shutter, no auto-exposure: each frame is one instant. Optional Gaussian sensor noise.
//
// Output folder of RunSimCapture():
//   frames/NNNNNN.png|jpg         the colour frames (image id = frame index), unless "none"
//   <video_file>                  optional video of the same frames (mp4 or avi)
//   camera.yml                    intrinsics, OpenCV YAML, zero distortion
//   board.json, object.json       the board and object files, ready for `graspose capture`
//   sim_capture_config.json       the resolved SimCaptureConfig (reads back with --config)
//   session.json                  version, seed, the sampled lights and table, summary
//   ground_truth/                 a BOP split holding scene 000000 and the object model info:
//     camera.json                 BOP camera (intrinsics, depth_scale 1)
//     models/models_info.json     the object: diameter, min and size (mm) from its geometry
//     models/obj_NNNNNN.ply       mesh objects only: the mesh in O, millimetres
//     000000/scene_camera.json    cam_K, depth_scale, cam_R_w2c / cam_t_w2c (X_CW) per image
//     000000/scene_gt.json        obj_id, cam_R_m2c / cam_t_m2c (X_CO) per image
//     000000/scene_gt_info.json   bbox_obj, bbox_visib, px_count_all/valid/visib, visib_fract
//     000000/mask/NNNNNN_000000.png        the object's whole silhouette (rendered alone)
//     000000/mask_visib/NNNNNN_000000.png  its visible pixels
//     000000/visible_markers.json          rigid::kVisibleMarkersFile: fully visible markers
//     000000/rgb/NNNNNN.png                only with write_ground_truth_rgb
// Every file is written atomically; the same inputs and seed give the same files.#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/core/progress.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/object/object.h"
#include "graspose/rigid/sim/sim_config.h"
#include "graspose/rigid/sim/sim_objects.h"
#include "graspose/rigid/sim/sim_scene.h"

namespace graspose::rigid {

/// What RunSimCapture() did.
struct SimCaptureSummary {
  /// Frames rendered and written.
  int frames = 0;
  /// The intrinsics of every frame.
  camera::Intrinsics intrinsics;
  /// The output folder and the main outputs.
  std::filesystem::path out_dir;
  std::filesystem::path frames_dir;              ///< Empty when frame_format is "none".
  std::filesystem::path video_path;              ///< Empty without a video.
  std::filesystem::path ground_truth_scene_dir;  ///< ground_truth/000000
  /// Fully visible markers per frame: smallest, largest and mean count, and the number of
  /// frames with at least 4 (those `capture` should label: label_eval.h).
  int visible_markers_min = 0;
  int visible_markers_max = 0;
  double visible_markers_mean = 0.0;
  int frames_with_4_markers = 0;
  /// Frames where the object is at least partly visible (px_count_visib > 0).
  int frames_with_object = 0;
  /// Wall time spent rendering (s), and per frame (s), for reports (not deterministic).
  double render_time_s = 0.0;
  double render_time_per_frame_s = 0.0;
  /// MuJoCo warnings.
  int64_t mujoco_warnings = 0;
  /// True when the run stopped early on an interrupt (core::InterruptRequested()); the ground
  /// truth then covers the frames written and no video is left behind.
  bool interrupted = false;
};

/// Summary fields as JSON (paths as strings, times in s).
nlohmann::json ToJson(const SimCaptureSummary& summary);

/// Runs a whole session into `out_dir` (created; layout at the top of this file) with a
/// progress bar. The object is SimObjectFromConfig(object) (the overload takes a SimObject).
/// Throws std::invalid_argument as SimCaptureScene, or if `out_dir` already holds a
/// ground-truth scene (ground_truth/000000/scene_camera.json: choose another folder or remove
/// it); std::runtime_error if a write fails.
SimCaptureSummary RunSimCapture(const BoardConfig& board, const ObjectConfig& object,
                                const SimCaptureConfig& config,
                                const std::filesystem::path& out_dir,
                                const core::ProgressOptions& progress = {});
/// The same with a ready SimObject (built-in geoms or a mesh already read).
SimCaptureSummary RunSimCapture(const BoardConfig& board, const SimObject& object,
                                const SimCaptureConfig& config,
                                const std::filesystem::path& out_dir,
                                const core::ProgressOptions& progress = {});

}  // namespace graspose::rigid
