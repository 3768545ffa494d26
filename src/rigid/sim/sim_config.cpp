#include "graspose/rigid/sim/sim_config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {

namespace {

constexpr core::EnumName<SimCaptureMode> kSimCaptureModeNames[] = {
    {SimCaptureMode::kHandheld, "handheld"}, {SimCaptureMode::kTurntable, "turntable"}};
constexpr core::EnumName<SimFrameFormat> kSimFrameFormatNames[] = {
    {SimFrameFormat::kPng, "png"}, {SimFrameFormat::kJpg, "jpg"}, {SimFrameFormat::kNone, "none"}};

}  // namespace
namespace fs = std::filesystem;

namespace {

// Config limits (documented on SimCaptureConfig).
constexpr int kMaxFrames = kSimMaxFrames;
constexpr int kMinImageSize = kSimMinImageSide;
constexpr int kMaxImageSize = kSimMaxImageSide;
constexpr double kMaxFps = 240.0;

void CheckRange(const std::array<double, 2>& range, double low, double high, bool open_low,
                const char* field) {
  const bool low_ok = open_low ? range[0] > low : range[0] >= low;
  GRASPOSE_CHECK_ARG(std::isfinite(range[0]) && std::isfinite(range[1]) && low_ok &&
                         range[1] <= high && range[0] <= range[1],
                     "SimCaptureConfig: " << field << " ([" << range[0] << ", " << range[1]
                                          << "]) must be [low, high] with " << low
                                          << (open_low ? " < " : " <= ")
                                          << "low <= high <= " << high);
}

void CheckValue(double value, double low, double high, bool open_low, const char* field) {
  const bool low_ok = open_low ? value > low : value >= low;
  GRASPOSE_CHECK_ARG(std::isfinite(value) && low_ok && value <= high,
                     "SimCaptureConfig: " << field << " (" << value << ") must lie in "
                                          << (open_low ? "(" : "[") << low << ", " << high << "]");
}

std::string LowerExtension(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Names

std::string SimCaptureModeName(SimCaptureMode mode) {
  return core::EnumNameOf(kSimCaptureModeNames, mode, "SimCaptureMode");
}

SimCaptureMode ParseSimCaptureMode(const std::string& text) {
  return core::ParseEnumName(kSimCaptureModeNames, text, "sim-capture mode");
}

std::string SimFrameFormatName(SimFrameFormat format) {
  return core::EnumNameOf(kSimFrameFormatNames, format, "SimFrameFormat");
}

SimFrameFormat ParseSimFrameFormat(const std::string& text) {
  return core::ParseEnumName(kSimFrameFormatNames, text, "frame format");
}

// ---------------------------------------------------------------------------------------------
// Config

void SimCaptureConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(frames >= 1 && frames <= kMaxFrames, "SimCaptureConfig: frames ("
                                                              << frames << ") must lie in [1, "
                                                              << kMaxFrames << "]");
  GRASPOSE_CHECK_ARG(width_px >= kMinImageSize && width_px <= kMaxImageSize,
                     "SimCaptureConfig: width_px (" << width_px << ") must lie in ["
                                                    << kMinImageSize << ", " << kMaxImageSize
                                                    << "]");
  GRASPOSE_CHECK_ARG(height_px >= kMinImageSize && height_px <= kMaxImageSize,
                     "SimCaptureConfig: height_px (" << height_px << ") must lie in ["
                                                     << kMinImageSize << ", " << kMaxImageSize
                                                     << "]");
  CheckValue(fov_y_deg, 10.0, 120.0, false, "fov_y_deg");
  CheckValue(fps, 0.0, kMaxFps, true, "fps");
  GRASPOSE_CHECK_ARG(seed >= 0, "SimCaptureConfig: seed (" << seed << ") must be >= 0");
  CheckRange(distance_range_m, 0.0, 5.0, true, "distance_range_m");
  CheckRange(elevation_range_deg, 5.0, 85.0, false, "elevation_range_deg");
  CheckValue(loops, 0.0, 100.0, true, "loops");
  CheckValue(elevation_cycles, 0.0, 1000.0, false, "elevation_cycles");
  CheckValue(distance_cycles, 0.0, 1000.0, false, "distance_cycles");
  CheckValue(turntable_azimuth_range_deg, 0.0, 360.0, false, "turntable_azimuth_range_deg");
  CheckValue(target_wander_m, 0.0, 0.5, false, "target_wander_m");
  CheckValue(roll_deg, 0.0, 45.0, false, "roll_deg");
  CheckValue(shake_position_mm, 0.0, 50.0, false, "shake_position_mm");
  CheckValue(shake_rotation_deg, 0.0, 10.0, false, "shake_rotation_deg");
  if (std::isfinite(fps)) {
    CheckRange(shake_frequency_range_hz, 0.0, 0.5 * fps, true,
               "shake_frequency_range_hz (at most fps / 2)");
  }
  CheckValue(look_away_fraction, 0.0, 1.0, false, "look_away_fraction");
  CheckValue(look_away_distance_m, 0.0, 2.0, false, "look_away_distance_m");
  CheckRange(light_elevation_range_deg, 10.0, 90.0, false, "light_elevation_range_deg");
  CheckRange(light_intensity_range, 0.0, 1.0, false, "light_intensity_range");
  CheckRange(light_temperature_range_k, 1500.0, 12000.0, false, "light_temperature_range_k");
  CheckRange(ambient_range, 0.0, 1.0, false, "ambient_range");
  GRASPOSE_CHECK_ARG(
      clutter_objects >= 0 && clutter_objects <= 30,
      "SimCaptureConfig: clutter_objects (" << clutter_objects << ") must lie in [0, 30]");
  CheckValue(board_texture_px_per_m, 1000.0, 20000.0, false, "board_texture_px_per_m");
  CheckValue(board_margin_m, 0.0, 0.2, false, "board_margin_m");
  CheckValue(board_specular, 0.0, 1.0, false, "board_specular");
  CheckValue(noise_stddev, 0.0, 50.0, false, "noise_stddev");
  GRASPOSE_CHECK_ARG(multisamples >= 0 && multisamples <= 16,
                     "SimCaptureConfig: multisamples (" << multisamples << ") must lie in [0, 16]");
  if (!video_file.empty()) {
    const std::string extension = LowerExtension(video_file);
    GRASPOSE_CHECK_ARG(
        extension == ".mp4" || extension == ".avi",
        "SimCaptureConfig: video_file " << core::Quote(video_file) << " must end in .mp4 or .avi");
  }
  GRASPOSE_CHECK_ARG(frame_format != SimFrameFormat::kNone || !video_file.empty(),
                     "SimCaptureConfig: frame_format is \"none\" and video_file is empty: the "
                     "session would write no images");
}

template <typename Archive>
void Serialize(Archive& a, SimCaptureConfig& c) {
  a.Field("frames", c.frames);
  a.Field("width_px", c.width_px);
  a.Field("height_px", c.height_px);
  a.Field("fov_y_deg", c.fov_y_deg);
  a.Field("fps", c.fps);
  a.Field("seed", c.seed);
  a.Enum("mode", c.mode, kSimCaptureModeNames, "sim-capture mode");
  a.Field("distance_range_m", c.distance_range_m);
  a.Field("elevation_range_deg", c.elevation_range_deg);
  a.Field("loops", c.loops);
  a.Field("elevation_cycles", c.elevation_cycles);
  a.Field("distance_cycles", c.distance_cycles);
  a.Field("turntable_azimuth_range_deg", c.turntable_azimuth_range_deg);
  a.Field("target_wander_m", c.target_wander_m);
  a.Field("roll_deg", c.roll_deg);
  a.Field("shake_position_mm", c.shake_position_mm);
  a.Field("shake_rotation_deg", c.shake_rotation_deg);
  a.Field("shake_frequency_range_hz", c.shake_frequency_range_hz);
  a.Field("look_away_fraction", c.look_away_fraction);
  a.Field("look_away_distance_m", c.look_away_distance_m);
  a.Field("light_elevation_range_deg", c.light_elevation_range_deg);
  a.Field("light_intensity_range", c.light_intensity_range);
  a.Field("light_temperature_range_k", c.light_temperature_range_k);
  a.Field("ambient_range", c.ambient_range);
  a.Field("shadows", c.shadows);
  a.Field("vary_table", c.vary_table);
  a.Field("board", c.board);
  a.Field("clutter_objects", c.clutter_objects);
  a.Field("draw_object", c.draw_object);
  a.Field("board_texture_px_per_m", c.board_texture_px_per_m);
  a.Field("board_margin_m", c.board_margin_m);
  a.Field("board_specular", c.board_specular);
  a.Field("noise_stddev", c.noise_stddev);
  a.Field("multisamples", c.multisamples);
  a.Enum("frame_format", c.frame_format, kSimFrameFormatNames, "frame format");
  a.Field("video_file", c.video_file);
  a.Field("write_ground_truth_rgb", c.write_ground_truth_rgb);
}
GRASPOSE_INSTANTIATE_SERIALIZE(SimCaptureConfig);

nlohmann::json ToJson(const SimCaptureConfig& config) { return io::WriteConfig(config); }

SimCaptureConfig SimCaptureConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<SimCaptureConfig>(json, source);
}

}  // namespace graspose::rigid
