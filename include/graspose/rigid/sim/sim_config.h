// The settings of a simulated capture session (sim_capture.h): camera path, lights, table,
// noise, image size and what is written. Field ranges are stated on each field;
// ValidateOrThrow() enforces them and the JSON readers name the file and field they reject.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace graspose::rigid {

/// How the camera sees the object.
enum class SimCaptureMode {
  /// The camera orbits the object like a hand-held video ("handheld").
  kHandheld,
  /// The board and object turn on a turntable; the camera stays on one side ("turntable").
  kTurntable,
};

/// "handheld" or "turntable".
std::string SimCaptureModeName(SimCaptureMode mode);
/// Parses "handheld" or "turntable"; throws std::invalid_argument naming the text otherwise.
SimCaptureMode ParseSimCaptureMode(const std::string& text);

/// How frames are written into the output folder.
enum class SimFrameFormat {
  kPng,   ///< frames/NNNNNN.png, lossless ("png").
  kJpg,   ///< frames/NNNNNN.jpg, OpenCV's default quality 95 ("jpg").
  kNone,  ///< No image folder; use a video ("none").
};

/// "png", "jpg" or "none".
std::string SimFrameFormatName(SimFrameFormat format);
/// Parses "png", "jpg" or "none"; throws std::invalid_argument naming the text otherwise.
SimFrameFormat ParseSimFrameFormat(const std::string& text);

/// Settings of a simulated capture session. Ranges [low, high] need low <= high; a value is
/// drawn from the range once per session (lights, table) or swept by the camera path. The
/// camera path, with the image size and fps, fixes what every frame sees; the seed fixes all
/// random draws.
///
/// Camera path (handheld): the camera orbits the centre of the object's box at azimuth
/// phi(s) = phi_0 + 2 pi loops s (s = frame / frames, plus a slow +-0.2 rad speed variation),
/// elevation and distance swept smoothly through their ranges (sums of sines with
/// elevation_cycles and distance_cycles main periods per session), and looks at the object
/// centre plus a slowly wandering offset (target_wander_m), rolled by up to roll_deg. Hand
/// shake adds position and rotation jitter at frequencies in shake_frequency_range_hz. Now and
/// then (look_away_fraction of the time) the camera pans away by look_away_distance_m at the
/// target, so the board leaves the image partly or wholly. The camera stays at least 2 cm above
/// the table top and outside the object (checked by SimCaptureScene).
/// Turntable: the same, except that the azimuth only sweeps turntable_azimuth_range_deg about
/// phi_0 while the board turns `loops` full turns about its vertical axis through its centre.
/// Limits of SimCaptureConfig's frame count (BOP image ids have 6 digits) and image sides (px).
inline constexpr int kSimMaxFrames = 1000000;
inline constexpr int kSimMinImageSide = 16;
inline constexpr int kSimMaxImageSide = 4096;

struct SimCaptureConfig {
  /// Number of frames, in [1, 1000000] (BOP image ids have 6 digits).
  int frames = 600;
  /// Image width (px), in [16, 4096].
  int width_px = 640;
  /// Image height (px), in [16, 4096].
  int height_px = 480;
  /// Vertical field of view (deg), in [10, 120]; fx = fy = H / (2 tan(fov / 2)).
  double fov_y_deg = 45.0;
  /// Frame rate (frames/s), in (0, 240]: the time base of hand shake and of the video.
  double fps = 30.0;
  /// Seed of every random draw, >= 0.
  int64_t seed = 1;
  /// Hand-held orbit or turntable.
  SimCaptureMode mode = SimCaptureMode::kHandheld;

  /// Distance from the camera to the centre of the object's box (m), 0 < low <= high <= 5.
  std::array<double, 2> distance_range_m = {0.35, 0.8};
  /// Elevation of the camera above the board plane seen from the object (deg), in [5, 85].
  std::array<double, 2> elevation_range_deg = {20.0, 70.0};
  /// Handheld: orbits around the object; turntable: turns of the board. In (0, 100].
  double loops = 2.0;
  /// Main up-and-down sweeps of the elevation per session, in [0, 1000].
  double elevation_cycles = 3.0;
  /// Main in-and-out sweeps of the distance per session, in [0, 1000].
  double distance_cycles = 2.0;
  /// Turntable mode: total azimuth sweep of the camera (deg), in [0, 360].
  double turntable_azimuth_range_deg = 30.0;
  /// Largest offset of the look-at point from the object centre (m), in [0, 0.5].
  double target_wander_m = 0.03;
  /// Largest roll of the camera about its optical axis (deg), in [0, 45].
  double roll_deg = 8.0;
  /// Hand-shake position jitter, peak per axis (mm), in [0, 50].
  double shake_position_mm = 2.0;
  /// Hand-shake rotation jitter, peak per axis (deg), in [0, 10].
  double shake_rotation_deg = 0.4;
  /// Frequencies of the hand-shake components (Hz), 0 < low <= high <= fps / 2.
  std::array<double, 2> shake_frequency_range_hz = {1.0, 6.0};
  /// Fraction of the session spent glancing away (each glance 1.5 s), in [0, 1].
  double look_away_fraction = 0.05;
  /// How far the look-at point moves during a glance (m), in [0, 2].
  double look_away_distance_m = 0.3;

  /// Elevation of the key light above the horizon (deg), in [10, 90]; its azimuth is uniform.
  std::array<double, 2> light_elevation_range_deg = {35.0, 80.0};
  /// Diffuse intensity of the key light, in [0, 1] (the fill light gets 30% of it).
  std::array<double, 2> light_intensity_range = {0.45, 0.85};
  /// Colour temperature of the lights (K), in [1500, 12000] (warm bulbs ~2700, daylight ~6500);
  /// the camera's automatic white balance is taken to remove 65% of the tint.
  std::array<double, 2> light_temperature_range_k = {3000.0, 6500.0};
  /// Ambient light level, in [0, 1].
  std::array<double, 2> ambient_range = {0.15, 0.35};
  /// The key light casts shadows (of the object onto the board, for one).
  bool shadows = true;
  /// Draw the table's colour and pattern (plain, speckled, checkered) per session; false: a
  /// plain wooden table.
  bool vary_table = true;

  /// Draw the marker board under the object. False: the object stands on the bare table (the
  /// board frame B stays where the board would lie, so the object's pose is defined the same
  /// way), the honest test world in which no board is a cue: `capture` cannot label such
  /// frames, the ground truth comes from the simulator alone.
  bool board = true;
  /// Other objects standing on the table around the object (boxes and cylinders of random size
  /// and colour, drawn per session; none touches the object's footprint), in [0, 30]. They
  /// occlude the object now and then.
  int clutter_objects = 0;
  /// Draw the object in the colour image. False: the same world with the object hidden (its
  /// ground truth is still written, with nothing visible), so the frames are pictures of the
  /// workspace without it: training backgrounds (`train --backgrounds`), as a user would film
  /// their own table before putting the object on it.
  bool draw_object = true;

  /// Resolution of the board texture (px per metre of board), in [1000, 20000]; the texture's
  /// longer side must stay <= 8192 px. 5000 px/m keeps the cell edges crisp at 0.35 m with a
  /// 640x480, 45 deg camera (~1650 px/m on the image).
  double board_texture_px_per_m = 5000.0;
  /// White paper margin around the board (m), in [0, 0.2].
  double board_margin_m = 0.015;
  /// Specular reflectance of the printed board, in [0, 1] (matte paper ~0.05).
  double board_specular = 0.05;
  /// Standard deviation of Gaussian sensor noise added to each colour channel (grey levels),
  /// in [0, 50]; 0 disables it.
  double noise_stddev = 1.0;
  /// Multisamples per pixel (anti-aliasing), in [0, 16].
  int multisamples = 4;

  /// Image folder format ("png", "jpg" or "none").
  SimFrameFormat frame_format = SimFrameFormat::kPng;
  /// Video file to write besides (or instead of) the frames: a path ending in .mp4 or .avi
  /// (relative paths are inside the output folder), or "" for none. Lossy (MPEG-4 or MJPEG).
  std::string video_file;
  /// Also write the frames into the BOP scene (ground_truth/000000/rgb/NNNNNN.png).
  bool write_ground_truth_rgb = false;

  /// Throws std::invalid_argument naming the field, its value and the accepted range, e.g.
  /// "SimCaptureConfig: fps (-3) must lie in (0, 240]", or if no images would be written
  /// (frame_format "none" and no video_file).
  void ValidateOrThrow() const;
};

/// Names every field of a SimCaptureConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, SimCaptureConfig& config);
/// Every field of `config` (field names as in the struct; enums as their names).
nlohmann::json ToJson(const SimCaptureConfig& config);
/// Reads a SimCaptureConfig; absent fields keep their defaults. Throws std::invalid_argument
/// naming `source` and the field for a wrong type, an unknown field or an invalid value.
SimCaptureConfig SimCaptureConfigFromJson(const nlohmann::json& json, const std::string& source);

}  // namespace graspose::rigid
