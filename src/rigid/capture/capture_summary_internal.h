// Private to rigid/capture: the summary of a capture (from the progress state) and the files
// written at the end of every run (frames.csv, capture_summary.json, coverage.png).
#pragma once

#include <filesystem>

#include "capture_progress_internal.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/capture/capture.h"

namespace graspose::rigid::internal {

/// The counts of `state` (every frame decided so far, over all runs), with a hint when no
/// marker of the board was found.
CaptureSummary Summarise(const CaptureState& state, const CaptureConfig& config,
                         const BoardConfig& board);

/// Writes frames.csv, capture_summary.json and coverage.png into `out_dir` atomically.
void WriteOutputs(const std::filesystem::path& out_dir, const CaptureSummary& summary);

}  // namespace graspose::rigid::internal
