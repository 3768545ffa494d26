// Private to rigid/capture: what survives between runs, kept in capture_progress.json (one
// line, rewritten atomically at every flush). A rerun with the same --out compares its
// settings with the stored ones (all but the fields that may change between runs) and goes
// on from next_index, deciding every frame as one uninterrupted run would have.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/capture/capture.h"

namespace graspose::rigid::internal {

/// A frame's pose as the in-order gates remember it.
struct GatePose {
  int64_t index = 0;
  geometry::RigidTransform X_CO;
};

/// Everything that survives between runs.
struct CaptureState {
  /// Index of the next frame to read: one past the last decided frame.
  int64_t next_index = 0;
  /// The input was read to its end.
  bool end_of_input = false;
  int64_t frames_with_markers = 0;
  int64_t foreign_markers = 0;
  /// Pose-jump gate: the last two frames that passed it; duplicate gate: the last labelled.
  std::optional<GatePose> previous;
  std::optional<GatePose> before_previous;
  std::optional<GatePose> last_labelled;
  std::vector<int64_t> coverage_counts;
  std::vector<CaptureFrameRecord> records;
};

/// The progress file: {"format", "settings", "next_index", "end_of_input", ..., "frames"}.
nlohmann::json StateToJson(const CaptureState& state, const nlohmann::json& settings);

/// Reads a progress file written with StateToJson() at `path`. Throws std::invalid_argument
/// naming the folder and the first differing field when its settings differ from `settings`
/// (max_frames, flush_every and threads may change), and naming the file when it is not a
/// progress file or is damaged.
CaptureState StateFromJson(const nlohmann::json& document, const nlohmann::json& settings,
                           const std::filesystem::path& path);

/// The text of a capture frame status ("labelled", "rejected", "duplicate"); throws
/// std::invalid_argument for another text.
CaptureFrameStatus ParseCaptureFrameStatus(const std::string& text);

}  // namespace graspose::rigid::internal
