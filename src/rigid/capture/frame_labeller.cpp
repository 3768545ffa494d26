#include "frame_labeller_internal.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "graspose/core/error.h"

namespace graspose::rigid::internal {

std::optional<CaptureRejection> FrameProcessor::PoseRejection(const FrameResult& result) const {
  if (!result.estimate.has_value()) {
    return result.markers_detected < config->board_pose.min_markers
               ? CaptureRejection::kTooFewMarkers
               : CaptureRejection::kEstimationFailed;
  }
  if (result.estimate->markers_used < config->min_markers) {
    return CaptureRejection::kTooFewMarkers;
  }
  if (!(result.estimate->reprojection_rms_px <= config->max_reprojection_rms_px)) {
    return CaptureRejection::kHighReprojection;
  }
  return std::nullopt;
}

FrameResult FrameProcessor::Process(const io::Frame& frame) const {
  FrameResult result;
  result.index = frame.index;
  result.name = frame.name;
  const BoardDetection detection = estimator->Detect(frame.image);
  result.markers_detected = static_cast<int>(detection.markers.size());
  result.foreign_markers = detection.foreign_markers;
  if (detection.markers.empty()) {
    result.rejection = CaptureRejection::kNoMarkers;
    return result;
  }
  if (result.markers_detected < config->min_markers) {
    result.rejection = CaptureRejection::kTooFewMarkers;
    return result;
  }
  const BoardPoseMethod primary = config->board_pose.method;
  result.estimate = estimator->EstimateFromDetection(detection, primary);
  result.rejection = PoseRejection(result);
  if (result.rejection.has_value() && config->estimator_fallback) {
    // The other estimator on the same detection; the frame keeps the first one's verdict
    // when this one fails too.
    FrameResult other = result;
    other.estimate = estimator->EstimateFromDetection(
        detection, primary == BoardPoseMethod::kJointPnP ? BoardPoseMethod::kMarkerAverage
                                                         : BoardPoseMethod::kJointPnP);
    other.rejection = PoseRejection(other);
    if (!other.rejection.has_value()) result = std::move(other);
  }
  if (result.rejection.has_value()) return result;
  auto mask = RenderMask(output_intrinsics, shape, result.estimate->X_CO);
  if (!mask.has_value()) {
    result.rejection = CaptureRejection::kObjectOutOfView;
    return result;
  }
  result.files.info = mask->second;
  cv::Mat rgb = frame.image;
  if (!map1.empty()) {
    cv::remap(frame.image, rgb, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
              cv::Scalar::all(0));
  }
  const bool jpg = config->image_format == CaptureImageFormat::kJpg;
  // Without an explicit level OpenCV picks its speed setting (see png_compression).
  std::vector<int> png_params;
  if (config->png_compression >= 0) {
    png_params = {cv::IMWRITE_PNG_COMPRESSION, config->png_compression};
  }
  const std::vector<int> rgb_params =
      jpg ? std::vector<int>{cv::IMWRITE_JPEG_QUALITY, config->jpeg_quality} : png_params;
  GRASPOSE_CHECK_RUNTIME(cv::imencode(jpg ? ".jpg" : ".png", rgb, result.files.rgb, rgb_params),
                         "cannot encode frame " << frame.index << " (" << frame.name << ")");
  GRASPOSE_CHECK_RUNTIME(cv::imencode(".png", mask->first, result.files.mask, png_params),
                         "cannot encode the mask of frame " << frame.index);
  return result;
}

}  // namespace graspose::rigid::internal
