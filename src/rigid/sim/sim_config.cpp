#include "graspose/rigid/sim/sim_config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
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

nlohmann::json ToJson(const SimCaptureConfig& config) {
  return {{"frames", config.frames},
          {"width_px", config.width_px},
          {"height_px", config.height_px},
          {"fov_y_deg", config.fov_y_deg},
          {"fps", config.fps},
          {"seed", config.seed},
          {"mode", SimCaptureModeName(config.mode)},
          {"distance_range_m", config.distance_range_m},
          {"elevation_range_deg", config.elevation_range_deg},
          {"loops", config.loops},
          {"elevation_cycles", config.elevation_cycles},
          {"distance_cycles", config.distance_cycles},
          {"turntable_azimuth_range_deg", config.turntable_azimuth_range_deg},
          {"target_wander_m", config.target_wander_m},
          {"roll_deg", config.roll_deg},
          {"shake_position_mm", config.shake_position_mm},
          {"shake_rotation_deg", config.shake_rotation_deg},
          {"shake_frequency_range_hz", config.shake_frequency_range_hz},
          {"look_away_fraction", config.look_away_fraction},
          {"look_away_distance_m", config.look_away_distance_m},
          {"light_elevation_range_deg", config.light_elevation_range_deg},
          {"light_intensity_range", config.light_intensity_range},
          {"light_temperature_range_k", config.light_temperature_range_k},
          {"ambient_range", config.ambient_range},
          {"shadows", config.shadows},
          {"vary_table", config.vary_table},
          {"board_texture_px_per_m", config.board_texture_px_per_m},
          {"board_margin_m", config.board_margin_m},
          {"board_specular", config.board_specular},
          {"noise_stddev", config.noise_stddev},
          {"multisamples", config.multisamples},
          {"frame_format", SimFrameFormatName(config.frame_format)},
          {"video_file", config.video_file},
          {"write_ground_truth_rgb", config.write_ground_truth_rgb}};
}

SimCaptureConfig SimCaptureConfigFromJson(const nlohmann::json& json, const std::string& source) {
  SimCaptureConfig config;
  io::JsonFields fields(json, source);
  fields.ReadIfPresent("frames", &config.frames);
  fields.ReadIfPresent("width_px", &config.width_px);
  fields.ReadIfPresent("height_px", &config.height_px);
  fields.ReadIfPresent("fov_y_deg", &config.fov_y_deg);
  fields.ReadIfPresent("fps", &config.fps);
  fields.ReadIfPresent("seed", &config.seed);
  io::ReadParsedIfPresent(fields, "mode", ParseSimCaptureMode, &config.mode);
  fields.ReadIfPresent("distance_range_m", &config.distance_range_m);
  fields.ReadIfPresent("elevation_range_deg", &config.elevation_range_deg);
  fields.ReadIfPresent("loops", &config.loops);
  fields.ReadIfPresent("elevation_cycles", &config.elevation_cycles);
  fields.ReadIfPresent("distance_cycles", &config.distance_cycles);
  fields.ReadIfPresent("turntable_azimuth_range_deg", &config.turntable_azimuth_range_deg);
  fields.ReadIfPresent("target_wander_m", &config.target_wander_m);
  fields.ReadIfPresent("roll_deg", &config.roll_deg);
  fields.ReadIfPresent("shake_position_mm", &config.shake_position_mm);
  fields.ReadIfPresent("shake_rotation_deg", &config.shake_rotation_deg);
  fields.ReadIfPresent("shake_frequency_range_hz", &config.shake_frequency_range_hz);
  fields.ReadIfPresent("look_away_fraction", &config.look_away_fraction);
  fields.ReadIfPresent("look_away_distance_m", &config.look_away_distance_m);
  fields.ReadIfPresent("light_elevation_range_deg", &config.light_elevation_range_deg);
  fields.ReadIfPresent("light_intensity_range", &config.light_intensity_range);
  fields.ReadIfPresent("light_temperature_range_k", &config.light_temperature_range_k);
  fields.ReadIfPresent("ambient_range", &config.ambient_range);
  fields.ReadIfPresent("shadows", &config.shadows);
  fields.ReadIfPresent("vary_table", &config.vary_table);
  fields.ReadIfPresent("board_texture_px_per_m", &config.board_texture_px_per_m);
  fields.ReadIfPresent("board_margin_m", &config.board_margin_m);
  fields.ReadIfPresent("board_specular", &config.board_specular);
  fields.ReadIfPresent("noise_stddev", &config.noise_stddev);
  fields.ReadIfPresent("multisamples", &config.multisamples);
  io::ReadParsedIfPresent(fields, "frame_format", ParseSimFrameFormat, &config.frame_format);
  fields.ReadIfPresent("video_file", &config.video_file);
  fields.ReadIfPresent("write_ground_truth_rgb", &config.write_ground_truth_rgb);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(config, source);
  return config;
}

}  // namespace graspose::rigid
