#include "capture_summary_internal.h"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string FramesCsv(const std::vector<CaptureFrameRecord>& records) {
  std::ostringstream out;
  out << "index,name,status,reason,markers,markers_used,reprojection_rms_px,estimator\n";
  for (const CaptureFrameRecord& record : records) {
    out << record.index << "," << CsvField(record.name) << ","
        << CaptureFrameStatusName(record.status) << ","
        << (record.reason ? CaptureRejectionName(*record.reason) : "") << ","
        << record.markers_detected << "," << record.markers_used << ",";
    if (record.reprojection_rms_px) {
      char rms[32];
      std::snprintf(rms, sizeof(rms), "%.4f", *record.reprojection_rms_px);
      out << rms;
    }
    out << "," << (record.estimator ? BoardPoseMethodName(*record.estimator) : "") << "\n";
  }
  return out.str();
}

std::string DictionaryName(const BoardConfig& board) {
  return board.dictionary_file.empty() ? board.dictionary
                                       : "dictionary file " + board.dictionary_file.string();
}

}  // namespace

json ToJson(const CaptureSummary& summary) {
  json by_reason = json::object();
  for (const auto& [reason, count] : summary.rejected_by_reason) {
    by_reason[CaptureRejectionName(reason)] = count;
  }
  json by_estimator = json::object();
  for (const auto& [method, count] : summary.labelled_by_estimator) {
    by_estimator[BoardPoseMethodName(method)] = count;
  }
  json counts = json::array();
  for (int e = 0; e < summary.coverage.elevation_bins; ++e) {
    json row = json::array();
    for (int a = 0; a < summary.coverage.azimuth_bins; ++a) {
      row.push_back(summary.coverage.Count(e, a));
    }
    counts.push_back(row);
  }
  json document = {{"frames_read", summary.frames_read},
                   {"labelled", summary.labelled},
                   {"duplicates_skipped", summary.duplicates},
                   {"rejected", summary.rejected},
                   {"rejected_by_reason", by_reason},
                   {"frames_with_markers", summary.frames_with_markers},
                   {"foreign_markers", summary.foreign_markers},
                   {"estimator", BoardPoseMethodName(summary.estimator)},
                   {"labelled_by_estimator", by_estimator},
                   {"complete", summary.complete},
                   {"interrupted", summary.interrupted},
                   {"coverage",
                    {{"azimuth_bins", summary.coverage.azimuth_bins},
                     {"elevation_bins", summary.coverage.elevation_bins},
                     {"cells_filled", summary.coverage.CellsFilled()},
                     {"cells_total", summary.coverage.counts.size()},
                     {"counts", counts}}},
                   {"run",
                    {{"start_index", summary.run_start_index},
                     {"frames", summary.run_frames},
                     {"elapsed_s", summary.run_elapsed_s},
                     {"frames_per_s", summary.run_frames_per_s}}}};
  if (summary.no_markers_hint) document["no_markers_hint"] = *summary.no_markers_hint;
  return document;
}

namespace internal {

CaptureSummary Summarise(const CaptureState& state, const CaptureConfig& config,
                         const BoardConfig& board) {
  CaptureSummary summary;
  summary.estimator = config.board_pose.method;
  summary.labelled_by_estimator = {{BoardPoseMethod::kMarkerAverage, 0},
                                   {BoardPoseMethod::kJointPnP, 0}};
  for (CaptureRejection reason : AllCaptureRejections()) {
    if (reason != CaptureRejection::kDuplicateView) summary.rejected_by_reason[reason] = 0;
  }
  int64_t corrupt = 0;
  for (const CaptureFrameRecord& record : state.records) {
    ++summary.frames_read;
    switch (record.status) {
      case CaptureFrameStatus::kLabelled:
        ++summary.labelled;
        ++summary.labelled_by_estimator[*record.estimator];
        break;
      case CaptureFrameStatus::kDuplicate:
        ++summary.duplicates;
        break;
      case CaptureFrameStatus::kRejected:
        ++summary.rejected;
        ++summary.rejected_by_reason[*record.reason];
        if (*record.reason == CaptureRejection::kCorruptFrame) ++corrupt;
        break;
    }
  }
  summary.frames_with_markers = state.frames_with_markers;
  summary.foreign_markers = state.foreign_markers;
  const int64_t readable = summary.frames_read - corrupt;
  if (readable > 0 && state.frames_with_markers == 0) {
    std::ostringstream hint;
    if (state.foreign_markers > 0) {
      hint << "no markers of the board (ids " << board.first_marker_id << " to "
           << board.first_marker_id + board.MarkerCount() - 1 << " of " << DictionaryName(board)
           << ") found in " << readable << " frames, but " << state.foreign_markers
           << " markers with other ids were: check the board file's first_marker_id and size";
    } else {
      hint << "no markers of " << DictionaryName(board) << " found in " << readable
           << " frames: check the board file's dictionary";
    }
    summary.no_markers_hint = hint.str();
  }
  summary.coverage.azimuth_bins = config.coverage_azimuth_bins;
  summary.coverage.elevation_bins = config.coverage_elevation_bins;
  summary.coverage.counts = state.coverage_counts;
  summary.frames = state.records;
  return summary;
}

void WriteOutputs(const fs::path& out_dir, const CaptureSummary& summary) {
  io::WriteFileAtomically(out_dir / kCaptureFramesFile, FramesCsv(summary.frames));
  io::WriteJsonFile(out_dir / kCaptureSummaryFile, ToJson(summary));
  io::WriteImage(out_dir / kCaptureCoverageImage, DrawCoverageImage(summary.coverage));
}

}  // namespace internal
}  // namespace graspose::rigid
