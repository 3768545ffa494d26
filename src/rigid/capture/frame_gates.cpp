#include "frame_gates_internal.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"

namespace graspose::rigid::internal {
namespace {

constexpr double kRadToDeg = 180.0 / core::kPi;

}  // namespace

void Decider::Decide(bool at_end) {
  while (!pending_.empty()) {
    FrameResult& front = pending_.front();
    if (!front.rejection.has_value()) {
      const FrameResult* next = NextCandidate(1);
      const FrameResult* after_next = next ? NextCandidate(2) : nullptr;
      // With a previous frame one following candidate is enough; without, two are needed.
      const bool have_neighbours =
          state_->previous.has_value() ? next != nullptr : after_next != nullptr;
      if (!at_end && !have_neighbours) return;
      DecideCandidate(&front, next, after_next);
    } else {
      Log(front, CaptureFrameStatus::kRejected, front.rejection);
    }
    state_->next_index = front.index + 1;
    pending_.pop_front();
    ++decided_this_run_;
    if (labelled_since_flush_ >= config_.flush_every) {
      flush_();
      labelled_since_flush_ = 0;
    }
  }
}

const FrameResult* Decider::NextCandidate(int k) const {
  for (size_t i = 1; i < pending_.size(); ++i) {
    if (!pending_[i].rejection.has_value() && --k == 0) return &pending_[i];
  }
  return nullptr;
}

bool Decider::Consistent(int64_t index_a, const geometry::RigidTransform& X_a, int64_t index_b,
                         const geometry::RigidTransform& X_b) const {
  const double steps = std::max<double>(
      1.0, std::ceil(static_cast<double>(std::llabs(index_b - index_a)) / config_.frame_stride));
  const double angle_deg = geometry::GeodesicAngle(X_a.rotation(), X_b.rotation()) * kRadToDeg;
  const double distance_m = (X_a.translation() - X_b.translation()).norm();
  return angle_deg <= config_.max_pose_jump_deg * steps &&
         distance_m <= config_.max_pose_jump_m * steps;
}

bool Decider::IsPoseJump(const FrameResult& frame, const FrameResult* next,
                         const FrameResult* after_next) const {
  // The two nearest other poses: previous and next, else the two on the side there is.
  std::optional<GatePose> a, b;
  if (state_->previous && next) {
    a = state_->previous;
    b = GatePose{next->index, next->estimate->X_CO};
  } else if (!state_->previous && next && after_next) {
    a = GatePose{next->index, next->estimate->X_CO};
    b = GatePose{after_next->index, after_next->estimate->X_CO};
  } else if (state_->previous && state_->before_previous && !next) {
    a = state_->before_previous;
    b = state_->previous;
  } else {
    return false;  // Too few neighbours to tell a glitch from motion.
  }
  const geometry::RigidTransform& X = frame.estimate->X_CO;
  return !Consistent(a->index, a->X_CO, frame.index, X) &&
         !Consistent(frame.index, X, b->index, b->X_CO) &&
         Consistent(a->index, a->X_CO, b->index, b->X_CO);
}

bool Decider::IsDuplicate(const geometry::RigidTransform& X_CO) const {
  if (!state_->last_labelled) return false;
  if (config_.min_view_change_deg <= 0 && config_.min_distance_change_ratio <= 0) return false;
  const Eigen::Vector3d p_OC = X_CO.inverse().translation();
  const Eigen::Vector3d p_OC_last = state_->last_labelled->X_CO.inverse().translation();
  const double angle_deg =
      std::atan2(p_OC.cross(p_OC_last).norm(), p_OC.dot(p_OC_last)) * kRadToDeg;
  const double ratio = std::abs(p_OC.norm() / p_OC_last.norm() - 1.0);
  const bool same_direction =
      config_.min_view_change_deg <= 0 || angle_deg < config_.min_view_change_deg;
  const bool same_distance =
      config_.min_distance_change_ratio <= 0 || ratio < config_.min_distance_change_ratio;
  return same_direction && same_distance;
}

void Decider::DecideCandidate(FrameResult* frame, const FrameResult* next,
                              const FrameResult* after_next) {
  if (IsPoseJump(*frame, next, after_next)) {
    Log(*frame, CaptureFrameStatus::kRejected, CaptureRejection::kPoseJump);
    return;
  }
  const GatePose pose{frame->index, frame->estimate->X_CO};
  state_->before_previous = state_->previous;
  state_->previous = pose;
  if (IsDuplicate(pose.X_CO)) {
    Log(*frame, CaptureFrameStatus::kDuplicate, CaptureRejection::kDuplicateView);
    return;
  }
  Write(*frame);
  state_->last_labelled = pose;
  const auto [elevation, azimuth] = CoverageCell(
      ViewAnglesOf(pose.X_CO), config_.coverage_elevation_bins, config_.coverage_azimuth_bins);
  ++state_
        ->coverage_counts[static_cast<size_t>(elevation * config_.coverage_azimuth_bins + azimuth)];
  Log(*frame, CaptureFrameStatus::kLabelled, std::nullopt);
  ++labelled_since_flush_;
}

void Decider::Write(const FrameResult& frame) {
  GRASPOSE_CHECK_ARG(frame.index <= io::kBopMaxId,
                     "frame " << frame.index << " (" << frame.name << ") has an index above "
                              << io::kBopMaxId
                              << ", the largest BOP image id: split the input or raise "
                                 "frame_stride");
  const int image_id = static_cast<int>(frame.index);
  const char* extension = config_.image_format == CaptureImageFormat::kJpg ? ".jpg" : ".png";
  io::WriteFileAtomically(writer_->RgbPath(image_id, extension), frame.files.rgb);
  io::WriteFileAtomically(writer_->MaskPath(image_id, 0), frame.files.mask);
  io::WriteFileAtomically(writer_->MaskVisibPath(image_id, 0), frame.files.mask);
  // An earlier run may have flushed this image and stopped before its progress file said
  // so: the (deterministic) result is the same, so the entry stays as it is.
  if (writer_->HasImage(image_id)) return;
  io::BopImageEntry entry;
  entry.camera = camera_entry_;
  entry.gt.push_back({obj_id_, frame.estimate->X_CO});
  entry.gt_info = std::vector<io::BopGtInfo>{frame.files.info};
  writer_->AddImage(image_id, std::move(entry));
}

void Decider::Log(const FrameResult& frame, CaptureFrameStatus status,
                  std::optional<CaptureRejection> reason) {
  CaptureFrameRecord record;
  record.index = frame.index;
  record.name = frame.name;
  record.status = status;
  record.reason = reason;
  record.markers_detected = frame.markers_detected;
  if (frame.estimate.has_value()) {
    record.markers_used = frame.estimate->markers_used;
    record.reprojection_rms_px = frame.estimate->reprojection_rms_px;
    record.estimator = frame.estimate->estimator;
  }
  if (frame.markers_detected > 0) ++state_->frames_with_markers;
  state_->foreign_markers += frame.foreign_markers;
  state_->records.push_back(std::move(record));
}

}  // namespace graspose::rigid::internal
