// Automatic labelling of marker-board video (thesis 3.3.1, eq. 3.1; `graspose capture`).
//
// The object stands on a printed marker board; every frame of a video, an image folder or a
// live camera is labelled with the object pose X_CO = X_CB * X_BO from the board pose X_CB
// (rigid/board_pose.h), and the usable frames are written as a BOP dataset:
//
//   <out>/train/<scene 6 digits>/            BOP scene (io/bop_dataset.h)
//       rgb/NNNNNN.png|jpg                    the frame, undistorted when the camera has lens
//                                             distortion (BOP images have none); same K
//       mask/NNNNNN_000000.png                object silhouette: the filled convex hull of the
//                                             projected 3D box ("box") or the projected mesh
//                                             ("mesh"), clipped to the image
//       mask_visib/NNNNNN_000000.png          the same mask: without depth, occlusion (a hand,
//                                             the object itself) is unknown, so "visible" only
//                                             removes what lies outside the image
//       scene_camera.json, scene_gt.json, scene_gt_info.json
//   <out>/models/models_info.json             the object's 3D box (or mesh bounds) and diameter
//   <out>/camera.json                         BOP camera JSON: the written images' intrinsics
//   <out>/camera.yml                          the original intrinsics (with distortion)
//   <out>/capture_config.json                 the resolved settings (capture, board, object)
//   <out>/capture_frames.csv                  one line per frame processed (see below)
//   <out>/capture_summary.json                counts, rejection reasons and view coverage
//   <out>/coverage.png                        views per (azimuth, elevation) cell
//   <out>/capture_progress.json               resume state (see RunCapture)
//
// Image id = the frame's index in the input (io::Frame::index), so the labels line up with
// the ground truth of a simulated session (`sim-capture`) for `eval-labels`.
//
// Frames and units: C camera (OpenCV), B board, O object (board.h, object.h). Poses in metres,
// angles in the config in degrees where the name says so. Pixel coordinates follow
// camera/pinhole_camera.h (centre of the top-left pixel at (0, 0)).
//
// Gates, in the order they are applied to each frame (the first that fails gives the reason):
//  corrupt_frame       the image did not decode (the frame source's kSkipAndCount policy);
//  no_markers          no marker of the board was detected;
//  too_few_markers     fewer than min_markers board markers were detected or support the pose;
//  estimation_failed   enough markers, but the board pose estimator gave no pose;
//  high_reprojection   the pose's reprojection RMS exceeds max_reprojection_rms_px;
//                      (for these three, the other estimator gets a try first: see
//                      CaptureConfig::estimator_fallback)
//  object_out_of_view  the object's projected 3D box lies entirely outside the image (or
//                      reaches behind the camera);
//  pose_jump           the pose disagrees with both neighbouring frames while they agree with
//                      each other: a one-frame glitch such as a planar flip (see
//                      CaptureConfig::max_pose_jump_m);
//  duplicate_view      the view hardly differs from the last labelled frame (off by default).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/core/progress.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/frame_source.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/board/board_pose.h"
#include "graspose/rigid/capture/coverage_map.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid {

/// Files RunCapture() writes into its output folder (beside the BOP split "train").
inline constexpr const char* kCaptureSplit = "train";
inline constexpr const char* kCaptureConfigFile = "capture_config.json";
inline constexpr const char* kCaptureFramesFile = "capture_frames.csv";
inline constexpr const char* kCaptureSummaryFile = "capture_summary.json";
inline constexpr const char* kCaptureCoverageImage = "coverage.png";
inline constexpr const char* kCaptureProgressFile = "capture_progress.json";
inline constexpr const char* kCaptureCameraJson = "camera.json";
inline constexpr const char* kCaptureCameraYaml = "camera.yml";

/// How object masks are drawn.
enum class CaptureMaskMode {
  kBox,   ///< Filled convex hull of the 8 projected corners of the object's 3D box ("box").
  kMesh,  ///< Union of the object mesh's projected triangles ("mesh"); needs ObjectConfig::mesh.
};
/// "box" or "mesh".
std::string CaptureMaskModeName(CaptureMaskMode mode);
/// Parses "box" or "mesh"; throws std::invalid_argument naming the text and both words.
CaptureMaskMode ParseCaptureMaskMode(const std::string& text);

/// Encoding of the rgb/ images.
enum class CaptureImageFormat {
  kPng,  ///< Lossless PNG ("png").
  kJpg,  ///< JPEG ("jpg"), at CaptureConfig::jpeg_quality.
};
/// "png" or "jpg".
std::string CaptureImageFormatName(CaptureImageFormat format);
/// Parses "png" or "jpg"; throws std::invalid_argument naming the text.
CaptureImageFormat ParseCaptureImageFormat(const std::string& text);

/// Why a frame was not labelled (see the gates at the top of this file).
enum class CaptureRejection {
  kNoMarkers,         ///< "no_markers"
  kTooFewMarkers,     ///< "too_few_markers"
  kEstimationFailed,  ///< "estimation_failed"
  kHighReprojection,  ///< "high_reprojection"
  kObjectOutOfView,   ///< "object_out_of_view"
  kPoseJump,          ///< "pose_jump"
  kDuplicateView,     ///< "duplicate_view" (the frame's status is kDuplicate)
  kCorruptFrame,      ///< "corrupt_frame"
};
/// The snake_case name above.
std::string CaptureRejectionName(CaptureRejection reason);
/// Parses a name above; throws std::invalid_argument naming the text and the valid names.
CaptureRejection ParseCaptureRejection(const std::string& text);
/// Every reason, in the order of the enum (the order gates are applied).
const std::vector<CaptureRejection>& AllCaptureRejections();

/// What happened to one frame.
enum class CaptureFrameStatus {
  kLabelled,   ///< Written to the dataset ("labelled").
  kRejected,   ///< Failed a gate ("rejected").
  kDuplicate,  ///< A near-duplicate of the last labelled view, skipped ("duplicate").
};
/// "labelled", "rejected" or "duplicate".
std::string CaptureFrameStatusName(CaptureFrameStatus status);

/// Settings of RunCapture(). JSON (ToJson() writes every field; absent fields keep the
/// defaults, unknown fields are rejected, also inside "board_pose"):
///   {"board_pose": {"method": "joint_pnp", "detection": {...}, ...},
///    "estimator_fallback": true, "min_markers": 4,
///    "max_reprojection_rms_px": 2, "max_pose_jump_m": 0.05, "max_pose_jump_deg": 10,
///    "min_view_change_deg": 0, "min_distance_change_ratio": 0, "image_format": "png",
///    "jpeg_quality": 95, "png_compression": -1, "undistort": true, "frame_stride": 1,
///    "max_frames": 0, "flush_every": 200, "obj_id": 0, "scene_id": 0, "mask_mode": "box",
///    "coverage_azimuth_bins": 12, "coverage_elevation_bins": 6, "threads": 0}
struct CaptureConfig {
  /// Board pose estimation: board_pose.method is the estimator (default kJointPnP, the more
  /// accurate on the board engineer's synthetic sweep: see BoardPoseOptions::method), and
  /// board_pose.detection the marker detection and corner refinement.
  BoardPoseOptions board_pose;
  /// When board_pose.method gives no pose, or one that fails the min_markers or reprojection
  /// gate, try the other estimator on the same detection (CaptureFrameRecord::estimator and
  /// the summary say which estimator labelled each frame).
  bool estimator_fallback = true;
  /// Fewest board markers that must be detected and support the pose, in [1, 1000]. Four
  /// markers spread over the board keep the pose well conditioned and clear of the planar flip.
  int min_markers = 4;
  /// Largest accepted RMS reprojection error of the pose (px); finite, > 0. Correct poses on
  /// real 640x480 photos reproject within 1 px.
  double max_reprojection_rms_px = 2.0;
  /// Largest plausible change of X_CO between two consecutive processed frames: translation
  /// (m; finite, > 0) and rotation (deg; finite, in (0, 180]). Between frames k steps of
  /// frame_stride apart the limits are k times these. A frame that exceeds them against both
  /// of its neighbouring frames (the previous accepted one and the next candidate, or the two
  /// nearest on one side at the start and end of the input) while those two agree with each
  /// other is rejected as a pose_jump. The defaults allow a hand-held camera moving 1.5 m/s
  /// and turning 300 deg/s at 30 frames/s; a planar flip moves the pose by tens of degrees.
  double max_pose_jump_m = 0.05;
  double max_pose_jump_deg = 10.0;
  /// Near-duplicate skip: a frame whose viewing direction (the camera position in O, as a
  /// direction) differs from the last labelled frame's by less than min_view_change_deg (deg;
  /// finite, in [0, 180]) and whose distance to the object differs by less than
  /// min_distance_change_ratio (relative; finite, >= 0) is skipped as duplicate_view. A zero
  /// threshold disables its test; both zero (default) keeps every usable frame.
  double min_view_change_deg = 0.0;
  double min_distance_change_ratio = 0.0;
  /// Encoding of the rgb/ images (PNG by default).
  CaptureImageFormat image_format = CaptureImageFormat::kPng;
  /// JPEG quality, in [1, 100] (image_format kJpg).
  int jpeg_quality = 95;
  /// PNG compression (rgb and masks): -1 (default) is OpenCV's speed setting (zlib level 1,
  /// the SUB filter only, RLE strategy), which on camera frames encoded about twice as fast as
  /// an explicit level 1 (adaptive filters) and came out smaller; 0-9 set the zlib level with
  /// adaptive filtering (9: smallest, slowest). In [-1, 9].
  int png_compression = -1;
  /// When the camera has lens distortion, undistort the frames with the same K before writing
  /// them (BOP images have no distortion). The labels are computed on the original frame with
  /// the distortion honoured either way. False with a distorted camera is rejected by
  /// RunCapture(): the dataset's images would not match its intrinsics.
  bool undistort = true;
  /// Process every frame_stride-th frame of the input (index % frame_stride == 0), >= 1.
  int frame_stride = 1;
  /// Stop after this many processed frames in total, across resumed runs; 0 = no limit; >= 0.
  int64_t max_frames = 0;
  /// Flush the BOP files and the progress file after every flush_every labelled images, >= 1.
  int flush_every = 200;
  /// BOP object id written to scene_gt.json and models_info.json, in [0, 999999]; 0 takes
  /// ObjectConfig::obj_id.
  int obj_id = 0;
  /// BOP scene id (the folder train/NNNNNN), in [0, 999999]. Match the ground truth's scene
  /// when comparing with a simulated session.
  int scene_id = 0;
  /// How masks are drawn (default: the object's 3D box).
  CaptureMaskMode mask_mode = CaptureMaskMode::kBox;
  /// View coverage grid: bins of azimuth (the camera's direction around the object's z axis,
  /// [0, 360) deg) and of elevation (above the board, [0, 90] deg), each in [1, 360].
  int coverage_azimuth_bins = 12;
  int coverage_elevation_bins = 6;
  /// Worker threads for detection and encoding, in [0, 256]; 0 = one per hardware core.
  int threads = 0;

  /// Throws std::invalid_argument naming the field, its value and the valid range (also for
  /// board_pose).
  void ValidateOrThrow() const;
};

/// Names every field of a CaptureConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, CaptureConfig& config);
/// Every field of `config` (enums by name, board_pose as an object). Does not validate.
nlohmann::json ToJson(const CaptureConfig& config);
/// Reads a CaptureConfig (format above): absent fields keep their defaults, unknown fields and
/// wrong types throw std::invalid_argument naming `source` and the field, and the result is
/// validated (messages prefixed by `source`).
CaptureConfig CaptureConfigFromJson(const nlohmann::json& json, const std::string& source);
/// Reads a capture config file (JSON). Throws std::runtime_error if it cannot be read and
/// std::invalid_argument (naming the file) for bad content.
CaptureConfig ReadCaptureConfigFile(const std::filesystem::path& path);

/// One processed frame, as logged in capture_frames.csv.
struct CaptureFrameRecord {
  /// Index in the input (io::Frame::index) = BOP image id when labelled.
  int64_t index = 0;
  /// The frame's name (file name for image folders, "frame_000123" otherwise).
  std::string name;
  /// Labelled, rejected or duplicate.
  CaptureFrameStatus status = CaptureFrameStatus::kRejected;
  /// Why it was not labelled (kDuplicateView for duplicates); nullopt when labelled.
  std::optional<CaptureRejection> reason;
  /// Board markers detected in the frame.
  int markers_detected = 0;
  /// Markers supporting the pose (BoardPoseEstimate::markers_used); 0 without a pose.
  int markers_used = 0;
  /// RMS reprojection error of the pose (px); nullopt without a pose.
  std::optional<double> reprojection_rms_px;
  /// The estimator that produced the pose; nullopt without a pose.
  std::optional<BoardPoseMethod> estimator;
};

/// The result of RunCapture(), cumulative over resumed runs except for the `run_*` fields.
struct CaptureSummary {
  /// Frames processed (at frame_stride positions, corrupt ones included).
  int64_t frames_read = 0;
  /// Frames written to the dataset.
  int64_t labelled = 0;
  /// Near-duplicate frames skipped.
  int64_t duplicates = 0;
  /// Frames rejected by a gate (duplicates not included).
  int64_t rejected = 0;
  /// Rejected frames per reason (every reason but kDuplicateView is listed, zeros included).
  std::map<CaptureRejection, int64_t> rejected_by_reason;
  /// Frames in which at least one board marker was detected.
  int64_t frames_with_markers = 0;
  /// Markers of the board's dictionary with ids not on the board, summed over frames.
  int64_t foreign_markers = 0;
  /// Set when frames were read but not one board marker was found in any of them: what to
  /// check, e.g. "no markers of DICT_6X6_250 found in 600 frames: check the board file's
  /// dictionary".
  std::optional<std::string> no_markers_hint;
  /// The configured estimator (CaptureConfig::board_pose.method).
  BoardPoseMethod estimator = BoardPoseMethod::kJointPnP;
  /// Labelled frames per estimator that produced their pose (both estimators listed); the
  /// other one only labels frames through CaptureConfig::estimator_fallback.
  std::map<BoardPoseMethod, int64_t> labelled_by_estimator;
  /// Labelled views per direction.
  CaptureCoverage coverage;
  /// True when the input was read to its end (or to max_frames): rerunning adds nothing.
  bool complete = false;
  /// True when this run stopped on core::InterruptRequested(); rerun to continue.
  bool interrupted = false;
  /// This run: the frame index it started from (0 for a fresh capture), the frames it
  /// processed, its wall time (s) and frames processed per second.
  int64_t run_start_index = 0;
  int64_t run_frames = 0;
  double run_elapsed_s = 0;
  double run_frames_per_s = 0;
  /// Every processed frame so far, in input order.
  std::vector<CaptureFrameRecord> frames;
};

/// The summary as written to capture_summary.json (no per-frame list): frames_read, labelled,
/// duplicates_skipped, rejected, rejected_by_reason, frames_with_markers, foreign_markers,
/// estimator, labelled_by_estimator, complete, interrupted, coverage {azimuth_bins, elevation_bins,
/// cells_filled, cells_total, counts [elevation][azimuth]}, no_markers_hint (when set), and run
/// {start_index, frames, elapsed_s, frames_per_s}.
nlohmann::json ToJson(const CaptureSummary& summary);

/// Labels the frames of `source` and writes the dataset into `out_dir` (layout at the top of
/// this file). `intrinsics` are the camera's (with its distortion); `source` delivers frames of
/// that size (checked on the first frame read, io::CheckImageSize(), before anything is
/// written). Frames are detected and encoded on CaptureConfig::threads workers and decided in
/// frame order.
///
/// Resuming: the progress file, rewritten atomically with each flush, holds the index of the
/// next undecided frame, the per-frame log so far and the gate state. Rerunning with the same
/// `out_dir` continues there (io::FrameSource::Seek(); a source that cannot seek and has no
/// frame count, a camera, numbers its new frames on from there), and gives the same files as
/// one uninterrupted run. When core::InterruptRequested() turns true (Ctrl-C) it stops reading,
/// finishes the frames in flight, flushes and returns with `interrupted` set; it does not
/// clear the flag. Corrupt images are logged as corrupt_frame when `source` skips them
/// (io::CorruptImagePolicy::kSkipAndCount); a source that throws instead ends the run after a
/// flush, rethrowing its error.
///
/// Throws std::invalid_argument for invalid arguments (also: mask_mode kMesh without an object
/// mesh; undistort false with a distorted camera), for frames of another size than the
/// intrinsics, when `out_dir` holds a capture started with other settings (naming the first
/// field that differs; max_frames, flush_every and threads may change between runs) or a BOP
/// scene that capture did not write; std::runtime_error when a file cannot be written or the
/// source cannot seek to where a resumed capture stopped.
CaptureSummary RunCapture(io::FrameSource& source, const camera::Intrinsics& intrinsics,
                          const BoardConfig& board, const ObjectConfig& object,
                          const CaptureConfig& config, const std::filesystem::path& out_dir,
                          const core::ProgressOptions& progress = {});

}  // namespace graspose::rigid
