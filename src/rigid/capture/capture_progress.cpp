#include "capture_progress_internal.h"

#include <Eigen/Core>
#include <exception>
#include <set>

#include "graspose/core/error.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"
#include "graspose/io/run_folder.h"

namespace graspose::rigid::internal {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Progress file format tag: a file with another tag is not resumed.
constexpr const char* kProgressFormat = "graspose capture progress 1";
// Config fields that may change between an interrupted run and its continuation: they do not
// change what any frame's result is.
const char* const kResumeVolatileFields[] = {"max_frames", "flush_every", "threads"};

json PoseToJson(int64_t index, const geometry::RigidTransform& X) {
  return {{"index", index}, {"X_CO", io::Matrix4ToJson(X)}};
}

json RecordToJson(const CaptureFrameRecord& record) {
  return json::array(
      {record.index, record.name, CaptureFrameStatusName(record.status),
       record.reason ? json(CaptureRejectionName(*record.reason)) : json(nullptr),
       record.markers_detected, record.markers_used,
       record.reprojection_rms_px ? json(*record.reprojection_rms_px) : json(nullptr),
       record.estimator ? json(BoardPoseMethodName(*record.estimator)) : json(nullptr)});
}

CaptureFrameRecord RecordFromJson(const json& value, const std::string& source) {
  GRASPOSE_CHECK_ARG(value.is_array() && value.size() == 8,
                     source << ": a frame record must be an array of 8 values, got "
                            << io::JsonValueForMessage(value));
  try {
    CaptureFrameRecord record;
    record.index = value[0].get<int64_t>();
    record.name = value[1].get<std::string>();
    record.status = ParseCaptureFrameStatus(value[2].get<std::string>());
    if (!value[3].is_null()) record.reason = ParseCaptureRejection(value[3].get<std::string>());
    record.markers_detected = value[4].get<int>();
    record.markers_used = value[5].get<int>();
    if (!value[6].is_null()) record.reprojection_rms_px = value[6].get<double>();
    if (!value[7].is_null()) record.estimator = ParseBoardPoseMethod(value[7].get<std::string>());
    return record;
  } catch (const std::exception& error) {
    GRASPOSE_THROW_ARG(source << ": bad frame record " << io::JsonValueForMessage(value) << ": "
                              << error.what());
  }
}

std::optional<GatePose> GatePoseFromJson(const json& value, const std::string& source) {
  if (value.is_null()) return std::nullopt;
  try {
    return GatePose{value.at("index").get<int64_t>(), io::Matrix4FromJson(value.at("X_CO"))};
  } catch (const std::exception& error) {
    GRASPOSE_THROW_ARG(source << ": bad gate pose " << io::JsonValueForMessage(value) << ": "
                              << error.what());
  }
}

// Settings as compared between runs: everything but the fields that may change.
json ComparableSettings(json settings) {
  for (const char* field : kResumeVolatileFields) settings["capture"].erase(field);
  return settings;
}

}  // namespace

json StateToJson(const CaptureState& state, const json& settings) {
  json frames = json::array();
  for (const CaptureFrameRecord& record : state.records) frames.push_back(RecordToJson(record));
  const auto pose = [](const std::optional<GatePose>& p) {
    return p ? PoseToJson(p->index, p->X_CO) : json(nullptr);
  };
  return {{"format", kProgressFormat},
          {"settings", settings},
          {"next_index", state.next_index},
          {"end_of_input", state.end_of_input},
          {"frames_with_markers", state.frames_with_markers},
          {"foreign_markers", state.foreign_markers},
          {"gate",
           {{"previous", pose(state.previous)},
            {"before_previous", pose(state.before_previous)},
            {"last_labelled", pose(state.last_labelled)}}},
          {"coverage_counts", state.coverage_counts},
          {"frames", frames}};
}

CaptureState StateFromJson(const json& document, const json& settings, const fs::path& path) {
  const std::string source = path.string();
  try {
    GRASPOSE_CHECK_ARG(document.is_object() && document.value("format", "") == kProgressFormat,
                       source << " is not a graspose capture progress file (format tag "
                              << core::Quote(kProgressFormat) << " missing)");
    if (auto difference = io::FirstJsonDifference(ComparableSettings(document.at("settings")),
                                                  ComparableSettings(settings))) {
      GRASPOSE_THROW_ARG("output folder " << path.parent_path()
                                          << " holds a capture started with other settings ("
                                          << *difference
                                          << "); rerun with the same settings to continue it, "
                                             "or choose another --out");
    }
    CaptureState state;
    state.next_index = document.at("next_index").get<int64_t>();
    state.end_of_input = document.at("end_of_input").get<bool>();
    state.frames_with_markers = document.at("frames_with_markers").get<int64_t>();
    state.foreign_markers = document.at("foreign_markers").get<int64_t>();
    const json& gate = document.at("gate");
    state.previous = GatePoseFromJson(gate.at("previous"), source);
    state.before_previous = GatePoseFromJson(gate.at("before_previous"), source);
    state.last_labelled = GatePoseFromJson(gate.at("last_labelled"), source);
    state.coverage_counts = document.at("coverage_counts").get<std::vector<int64_t>>();
    for (const json& record : document.at("frames")) {
      state.records.push_back(RecordFromJson(record, source));
    }
    return state;
  } catch (const nlohmann::json::exception& error) {
    GRASPOSE_THROW_ARG(source << ": damaged capture progress file (" << error.what()
                              << "); choose another --out");
  }
}

}  // namespace graspose::rigid::internal
