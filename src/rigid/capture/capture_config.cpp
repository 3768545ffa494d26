// CaptureConfig and the names of the capture enums.
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "capture_progress_internal.h"
#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/capture/capture.h"

namespace graspose::rigid {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr core::EnumName<CaptureRejection> kRejectionNames[] = {
    {CaptureRejection::kNoMarkers, "no_markers"},
    {CaptureRejection::kTooFewMarkers, "too_few_markers"},
    {CaptureRejection::kEstimationFailed, "estimation_failed"},
    {CaptureRejection::kHighReprojection, "high_reprojection"},
    {CaptureRejection::kObjectOutOfView, "object_out_of_view"},
    {CaptureRejection::kPoseJump, "pose_jump"},
    {CaptureRejection::kDuplicateView, "duplicate_view"},
    {CaptureRejection::kCorruptFrame, "corrupt_frame"},
};
constexpr core::EnumName<CaptureFrameStatus> kFrameStatusNames[] = {
    {CaptureFrameStatus::kLabelled, "labelled"},
    {CaptureFrameStatus::kRejected, "rejected"},
    {CaptureFrameStatus::kDuplicate, "duplicate"}};
constexpr core::EnumName<CaptureMaskMode> kMaskModeNames[] = {{CaptureMaskMode::kBox, "box"},
                                                              {CaptureMaskMode::kMesh, "mesh"}};
constexpr core::EnumName<CaptureImageFormat> kImageFormatNames[] = {
    {CaptureImageFormat::kPng, "png"}, {CaptureImageFormat::kJpg, "jpg"}};

}  // namespace

namespace internal {

CaptureFrameStatus ParseCaptureFrameStatus(const std::string& text) {
  return core::ParseEnumName(kFrameStatusNames, text, "capture frame status");
}

}  // namespace internal

std::string CaptureMaskModeName(CaptureMaskMode mode) {
  return core::EnumNameOf(kMaskModeNames, mode, "CaptureMaskMode");
}

CaptureMaskMode ParseCaptureMaskMode(const std::string& text) {
  return core::ParseEnumName(kMaskModeNames, text, "mask mode");
}

std::string CaptureImageFormatName(CaptureImageFormat format) {
  return core::EnumNameOf(kImageFormatNames, format, "CaptureImageFormat");
}

CaptureImageFormat ParseCaptureImageFormat(const std::string& text) {
  return core::ParseEnumName(kImageFormatNames, text, "image format");
}

std::string CaptureRejectionName(CaptureRejection reason) {
  return core::EnumNameOf(kRejectionNames, reason, "CaptureRejection");
}

CaptureRejection ParseCaptureRejection(const std::string& text) {
  return core::ParseEnumName(kRejectionNames, text, "rejection reason");
}

const std::vector<CaptureRejection>& AllCaptureRejections() {
  static const std::vector<CaptureRejection> reasons = core::EnumValues(kRejectionNames);
  return reasons;
}

std::string CaptureFrameStatusName(CaptureFrameStatus status) {
  return core::EnumNameOf(kFrameStatusNames, status, "CaptureFrameStatus");
}

// ---------------------------------------------------------------------------------------------
// Config

void CaptureConfig::ValidateOrThrow() const {
  try {
    board_pose.ValidateOrThrow();
  } catch (const std::invalid_argument& error) {
    GRASPOSE_THROW_ARG("board_pose: " << error.what());
  }
  GRASPOSE_CHECK_ARG(min_markers >= 1 && min_markers <= 1000,
                     "min_markers (" << min_markers << ") must be in [1, 1000]");
  GRASPOSE_CHECK_ARG(std::isfinite(max_reprojection_rms_px) && max_reprojection_rms_px > 0,
                     "max_reprojection_rms_px (" << max_reprojection_rms_px
                                                 << ") must be a finite, positive value (px)");
  GRASPOSE_CHECK_ARG(
      std::isfinite(max_pose_jump_m) && max_pose_jump_m > 0,
      "max_pose_jump_m (" << max_pose_jump_m << ") must be a finite, positive value (m)");
  GRASPOSE_CHECK_ARG(
      std::isfinite(max_pose_jump_deg) && max_pose_jump_deg > 0 && max_pose_jump_deg <= 180,
      "max_pose_jump_deg (" << max_pose_jump_deg << ") must be in (0, 180] deg");
  GRASPOSE_CHECK_ARG(
      std::isfinite(min_view_change_deg) && min_view_change_deg >= 0 && min_view_change_deg <= 180,
      "min_view_change_deg (" << min_view_change_deg << ") must be in [0, 180] deg (0: off)");
  GRASPOSE_CHECK_ARG(std::isfinite(min_distance_change_ratio) && min_distance_change_ratio >= 0,
                     "min_distance_change_ratio (" << min_distance_change_ratio
                                                   << ") must be a finite value >= 0 (0: off)");
  GRASPOSE_CHECK_ARG(
      image_format == CaptureImageFormat::kPng || image_format == CaptureImageFormat::kJpg,
      "image_format (" << static_cast<int>(image_format) << ") is not a CaptureImageFormat");
  GRASPOSE_CHECK_ARG(jpeg_quality >= 1 && jpeg_quality <= 100,
                     "jpeg_quality (" << jpeg_quality << ") must be in [1, 100]");
  GRASPOSE_CHECK_ARG(png_compression >= -1 && png_compression <= 9,
                     "png_compression (" << png_compression
                                         << ") must be in [-1, 9] (-1: OpenCV's speed setting)");
  GRASPOSE_CHECK_ARG(frame_stride >= 1, "frame_stride (" << frame_stride << ") must be >= 1");
  GRASPOSE_CHECK_ARG(max_frames >= 0,
                     "max_frames (" << max_frames << ") must be >= 0 (0: no limit)");
  GRASPOSE_CHECK_ARG(flush_every >= 1, "flush_every (" << flush_every << ") must be >= 1");
  GRASPOSE_CHECK_ARG(obj_id >= 0 && obj_id <= io::kBopMaxId,
                     "obj_id (" << obj_id << ") must be in [0, " << io::kBopMaxId
                                << "] (0: the object file's obj_id)");
  GRASPOSE_CHECK_ARG(scene_id >= 0 && scene_id <= io::kBopMaxId,
                     "scene_id (" << scene_id << ") must be in [0, " << io::kBopMaxId << "]");
  GRASPOSE_CHECK_ARG(mask_mode == CaptureMaskMode::kBox || mask_mode == CaptureMaskMode::kMesh,
                     "mask_mode (" << static_cast<int>(mask_mode) << ") is not a CaptureMaskMode");
  GRASPOSE_CHECK_ARG(coverage_azimuth_bins >= 1 && coverage_azimuth_bins <= 360,
                     "coverage_azimuth_bins (" << coverage_azimuth_bins << ") must be in [1, 360]");
  GRASPOSE_CHECK_ARG(
      coverage_elevation_bins >= 1 && coverage_elevation_bins <= 360,
      "coverage_elevation_bins (" << coverage_elevation_bins << ") must be in [1, 360]");
  GRASPOSE_CHECK_ARG(threads >= 0 && threads <= 256,
                     "threads (" << threads << ") must be in [0, 256] (0: one per core)");
}

template <typename Archive>
void Serialize(Archive& a, CaptureConfig& c) {
  a.Object("board_pose", c.board_pose);
  a.Field("estimator_fallback", c.estimator_fallback);
  a.Field("min_markers", c.min_markers);
  a.Field("max_reprojection_rms_px", c.max_reprojection_rms_px);
  a.Field("max_pose_jump_m", c.max_pose_jump_m);
  a.Field("max_pose_jump_deg", c.max_pose_jump_deg);
  a.Field("min_view_change_deg", c.min_view_change_deg);
  a.Field("min_distance_change_ratio", c.min_distance_change_ratio);
  a.Enum("image_format", c.image_format, kImageFormatNames, "image format");
  a.Field("jpeg_quality", c.jpeg_quality);
  a.Field("png_compression", c.png_compression);
  a.Field("undistort", c.undistort);
  a.Field("frame_stride", c.frame_stride);
  a.Field("max_frames", c.max_frames);
  a.Field("flush_every", c.flush_every);
  a.Field("obj_id", c.obj_id);
  a.Field("scene_id", c.scene_id);
  a.Enum("mask_mode", c.mask_mode, kMaskModeNames, "mask mode");
  a.Field("coverage_azimuth_bins", c.coverage_azimuth_bins);
  a.Field("coverage_elevation_bins", c.coverage_elevation_bins);
  a.Field("threads", c.threads);
}
GRASPOSE_INSTANTIATE_SERIALIZE(CaptureConfig);

json ToJson(const CaptureConfig& config) { return io::WriteConfig(config); }

CaptureConfig CaptureConfigFromJson(const json& document, const std::string& source) {
  return io::ReadConfig<CaptureConfig>(document, source);
}

CaptureConfig ReadCaptureConfigFile(const fs::path& path) {
  return CaptureConfigFromJson(io::ReadJsonFile(path, "capture config"), path.string());
}

}  // namespace graspose::rigid
