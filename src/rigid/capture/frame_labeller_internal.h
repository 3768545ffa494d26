// Private to rigid/capture: the work on one frame, which runs on the worker threads: detect
// the board, estimate its pose (with the other estimator as a fallback), apply the per-frame
// gates, render the label mask and encode the files. The in-order gates (pose jumps,
// duplicates) are frame_gates_internal.h's.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/io/frame_source.h"
#include "graspose/rigid/board/board_pose.h"
#include "graspose/rigid/capture/capture.h"
#include "label_masks_internal.h"

namespace graspose::rigid::internal {

/// What the per-frame work found.
struct FrameResult {
  int64_t index = 0;
  std::string name;
  // Nullopt: the frame passed every per-frame gate and is a candidate for the in-order gates.
  std::optional<CaptureRejection> rejection;
  int markers_detected = 0;
  int foreign_markers = 0;
  std::optional<BoardPoseEstimate> estimate;
  LabelFiles files;
};

/// Everything a worker needs, read-only while the workers run.
struct FrameProcessor {
  const BoardPoseEstimator* estimator = nullptr;
  const CaptureConfig* config = nullptr;
  camera::Intrinsics output_intrinsics;
  ObjectShape shape;
  /// Undistortion maps (empty when the frames are written as they are).
  cv::Mat map1, map2;

  /// The pose gates: why the estimate is not good enough, or nullopt.
  std::optional<CaptureRejection> PoseRejection(const FrameResult& result) const;
  /// Labels one frame. Thread-safe (const).
  FrameResult Process(const io::Frame& frame) const;
};

}  // namespace graspose::rigid::internal
