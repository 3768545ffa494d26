// The studio around every simulated world: a key and a fill light with a colour temperature
// (white-balanced as a camera would), an ambient level, a sky standing in for the room, a
// floor, and a table with one of the colours and patterns seen in labs and homes. One look is
// drawn per session from ranges and a seed (DrawStudioLook), then built into a scene
// (AddStudio). The rigid sim-capture world, the cloth world and the arm world share it.
//
// Frames: W is the world, z up; the table top's centre is at (0, 0, table_top_z_m).
// Units: metres, degrees in the ranges, kelvin, colours as linear RGB in [0, 1].
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>

#include "graspose/core/random.h"
#include "graspose/sim/scene_builder.h"

namespace graspose::sim {

/// The appearance of one session.
struct StudioLook {
  /// Direction the key light shines in, in W (unit, pointing down).
  Eigen::Vector3d key_light_direction_W = Eigen::Vector3d(0.0, 0.0, -1.0);
  /// Direction the fill light shines in, in W (unit, pointing down).
  Eigen::Vector3d fill_light_direction_W = Eigen::Vector3d(0.0, 0.0, -1.0);
  /// Key light diffuse intensity in [0, 1] and colour temperature (K).
  double light_intensity = 0.6;
  double light_temperature_k = 5000.0;
  /// Ambient level in [0, 1].
  double ambient = 0.25;
  /// Table colour (r, g, b) in [0, 1] and pattern ("plain", "speckled" or "checkered").
  Eigen::Vector3d table_rgb = Eigen::Vector3d(0.55, 0.38, 0.22);
  std::string table_pattern = "plain";
  /// Sky colours (top, bottom), standing in for the room around.
  Eigen::Vector3d sky_top_rgb = Eigen::Vector3d(0.6, 0.65, 0.7);
  Eigen::Vector3d sky_bottom_rgb = Eigen::Vector3d(0.3, 0.3, 0.3);
};

/// The ranges a StudioLook is drawn from (each [min, max]; min == max fixes the value).
struct StudioLookRanges {
  /// Key light elevation above the horizon (deg), in [5, 90].
  std::array<double, 2> light_elevation_range_deg = {35.0, 80.0};
  /// Key light intensity, in [0, 1].
  std::array<double, 2> light_intensity_range = {0.45, 0.85};
  /// Colour temperature (K), in [1000, 40000].
  std::array<double, 2> light_temperature_range_k = {3000.0, 6500.0};
  /// Ambient level, in [0, 1].
  std::array<double, 2> ambient_range = {0.15, 0.35};
  /// Draw the table's colour and pattern (else the default wood, plain).
  bool vary_table = true;
};

/// Draws a look: key light azimuth uniform, elevation, intensity, temperature and ambient from
/// the ranges; the fill light opposite the key, 45-75 deg high; a table colour (jittered by
/// +-0.05) and pattern when vary_table; a grey-blue sky. Deterministic for `rng`'s state.
StudioLook DrawStudioLook(const StudioLookRanges& ranges, core::Rng rng);

/// An approximation of a black body's colour at `temperature_k` (1000-40000 K) as linear RGB,
/// the largest channel 1 (Tanner Helland's 2012 fits of Planck's law).
Eigen::Vector3d ColourOfTemperature(double temperature_k);

/// The key light's colour after a camera's automatic white balance, which keeps `kept_tint`
/// of the light's tint (webcams and phones keep a slight warm or cool cast; largest channel 1).
Eigen::Vector3d WhiteBalancedLightColour(double temperature_k, double kept_tint = 0.35);

/// Where the studio goes and what it casts.
struct StudioOptions {
  /// The point the lights are aimed through and the shadow map is centred on (W, m).
  Eigen::Vector3d centre_W = Eigen::Vector3d(0.0, 0.0, 0.75);
  /// Extent for MuJoCo's <statistic> (m): directional shadows cover +-extent around the light.
  double extent_m = 0.5;
  /// The key light casts shadows.
  bool shadows = true;
  /// Shadow map size (px).
  int shadow_size_px = 2048;
  /// Whether there is a table (a cloth hangs in front of the robot with none).
  bool table = true;
  /// Table top height (m) and half sizes (m).
  double table_top_z_m = 0.75;
  double table_half_x_m = 0.8;
  double table_half_y_m = 0.5;
  double table_half_thickness_m = 0.02;
  /// Fill light intensity as a fraction of the key's.
  double fill_ratio = 0.3;
};

/// Adds the studio of `look` to `scene`: <statistic>, the headlight (the ambient level) and
/// shadow quality in <visual>; sky, floor and table textures and materials in <asset>; the key
/// and fill lights, the floor plane and the table body (top and four legs) in <worldbody>.
/// Geoms named "floor", "table_top", "table_leg_0..3"; materials "floor", "table".
void AddStudio(SceneBuilder& scene, const StudioLook& look, const StudioOptions& options);

/// Adds zero-mean Gaussian noise of `stddev` grey levels to a CV_8UC3 image in place (values
/// saturate at 0 and 255), drawn from `seed` (deterministic).
void AddImageNoise(cv::Mat& bgr, double stddev, uint64_t seed);

}  // namespace graspose::sim
