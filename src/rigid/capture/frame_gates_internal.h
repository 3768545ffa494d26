// Private to rigid/capture: the in-order decisions. Frames come back from the workers in input
// order; a candidate is kept unless its pose jumps away from both neighbours while they agree
// (a glitch, not camera motion), or its view is too close to the last labelled one (a
// duplicate). Kept frames are written into the BOP scene and counted in the coverage map.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <optional>

#include "capture_progress_internal.h"
#include "frame_labeller_internal.h"
#include "graspose/camera/pinhole_camera.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/rigid/capture/capture.h"

namespace graspose::rigid::internal {

/// Decides frames in input order and writes the labelled ones; keeps the state up to date.
class Decider {
 public:
  Decider(const CaptureConfig& config, const camera::Intrinsics& output_intrinsics, int obj_id,
          CaptureState* state, io::BopSceneWriter* writer, std::function<void()> flush)
      : config_(config),
        camera_entry_(io::BopCameraEntry::FromIntrinsics(output_intrinsics)),
        obj_id_(obj_id),
        state_(state),
        writer_(writer),
        flush_(std::move(flush)) {}

  void Push(FrameResult result) { pending_.push_back(std::move(result)); }

  // Decides the frames at the front of the queue whose neighbours are known; with `at_end`,
  // the input has ended and every frame is decided with the neighbours there are.
  void Decide(bool at_end);

  int64_t decided_this_run() const { return decided_this_run_; }

 private:
  // The k-th candidate after the front (k >= 1), or null.
  const FrameResult* NextCandidate(int k) const;

  // True if the poses of frames a and b are consistent with camera motion between them.
  bool Consistent(int64_t index_a, const geometry::RigidTransform& X_a, int64_t index_b,
                  const geometry::RigidTransform& X_b) const;

  bool IsPoseJump(const FrameResult& frame, const FrameResult* next,
                  const FrameResult* after_next) const;

  bool IsDuplicate(const geometry::RigidTransform& X_CO) const;

  void DecideCandidate(FrameResult* frame, const FrameResult* next, const FrameResult* after_next);

  void Write(const FrameResult& frame);

  void Log(const FrameResult& frame, CaptureFrameStatus status,
           std::optional<CaptureRejection> reason);

  const CaptureConfig& config_;
  io::BopCameraEntry camera_entry_;
  int obj_id_;
  CaptureState* state_;
  io::BopSceneWriter* writer_;
  std::function<void()> flush_;
  std::deque<FrameResult> pending_;
  int64_t decided_this_run_ = 0;
  int labelled_since_flush_ = 0;
};

}  // namespace graspose::rigid::internal
