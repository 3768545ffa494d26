#include "graspose/sim/studio.h"

#include <cmath>

#include "graspose/core/math.h"
#include "graspose/sim/mjcf_text.h"

namespace graspose::sim {

namespace {

using core::kPi;
constexpr double kDegToRad = kPi / 180.0;

double Draw(core::Rng& rng, const std::array<double, 2>& range) {
  return range[0] == range[1] ? range[0] : rng.Uniform(range[0], range[1]);
}

}  // namespace

StudioLook DrawStudioLook(const StudioLookRanges& ranges, core::Rng rng) {
  StudioLook look;
  const double key_azimuth = rng.Uniform(0.0, 2.0 * kPi);
  const double key_elevation = Draw(rng, ranges.light_elevation_range_deg) * kDegToRad;
  look.key_light_direction_W =
      -Eigen::Vector3d(std::cos(key_elevation) * std::cos(key_azimuth),
                       std::cos(key_elevation) * std::sin(key_azimuth), std::sin(key_elevation));
  // The fill light comes from the other side, fairly high.
  const double fill_azimuth = key_azimuth + kPi + rng.Uniform(-0.5, 0.5);
  const double fill_elevation = rng.Uniform(45.0, 75.0) * kDegToRad;
  look.fill_light_direction_W =
      -Eigen::Vector3d(std::cos(fill_elevation) * std::cos(fill_azimuth),
                       std::cos(fill_elevation) * std::sin(fill_azimuth), std::sin(fill_elevation));
  look.light_intensity = Draw(rng, ranges.light_intensity_range);
  look.light_temperature_k = Draw(rng, ranges.light_temperature_range_k);
  look.ambient = Draw(rng, ranges.ambient_range);

  // Tables seen in labs and homes: wood, light wood, white, grey, dark, a green cutting mat.
  static const std::array<Eigen::Vector3d, 6> kTableColours = {
      Eigen::Vector3d(0.55, 0.38, 0.22), Eigen::Vector3d(0.76, 0.61, 0.42),
      Eigen::Vector3d(0.86, 0.86, 0.84), Eigen::Vector3d(0.45, 0.46, 0.48),
      Eigen::Vector3d(0.17, 0.17, 0.19), Eigen::Vector3d(0.20, 0.40, 0.30)};
  static const std::array<const char*, 3> kPatterns = {"plain", "speckled", "checkered"};
  if (ranges.vary_table) {
    const Eigen::Vector3d base = kTableColours[rng.UniformInt(0, kTableColours.size() - 1)];
    const Eigen::Vector3d jitter(rng.Uniform(-0.05, 0.05), rng.Uniform(-0.05, 0.05),
                                 rng.Uniform(-0.05, 0.05));
    look.table_rgb = (base + jitter).cwiseMax(0.0).cwiseMin(1.0);
    look.table_pattern = kPatterns[rng.UniformInt(0, kPatterns.size() - 1)];
  }
  const double sky_level = rng.Uniform(0.45, 0.8);
  look.sky_top_rgb = Eigen::Vector3d(sky_level * rng.Uniform(0.9, 1.0),
                                     sky_level * rng.Uniform(0.9, 1.0), sky_level);
  look.sky_bottom_rgb = 0.4 * look.sky_top_rgb;
  return look;
}

Eigen::Vector3d ColourOfTemperature(double temperature_k) {
  const double t = temperature_k / 100.0;
  double r = 255.0, g = 0.0, b = 255.0;
  if (t > 66.0) {
    r = 329.698727446 * std::pow(t - 60.0, -0.1332047592);
    g = 288.1221695283 * std::pow(t - 60.0, -0.0755148492);
  } else {
    g = 99.4708025861 * std::log(t) - 161.1195681661;
  }
  if (t < 66.0) b = t <= 19.0 ? 0.0 : 138.5177312231 * std::log(t - 10.0) - 305.0447927307;
  Eigen::Vector3d rgb = Eigen::Vector3d(r, g, b).cwiseMax(0.0).cwiseMin(255.0) / 255.0;
  return rgb / rgb.maxCoeff();
}

Eigen::Vector3d WhiteBalancedLightColour(double temperature_k, double kept_tint) {
  const Eigen::Vector3d tint = ColourOfTemperature(temperature_k);
  const Eigen::Vector3d balanced = kept_tint * tint + (1.0 - kept_tint) * Eigen::Vector3d::Ones();
  return balanced / balanced.maxCoeff();
}

void AddStudio(SceneBuilder& scene, const StudioLook& look, const StudioOptions& options) {
  const Eigen::Vector3d key =
      look.light_intensity * WhiteBalancedLightColour(look.light_temperature_k);
  const Eigen::Vector3d fill = options.fill_ratio * key;
  const Eigen::Vector3d& centre = options.centre_W;

  scene.statistic().Set("extent", options.extent_m).Set("center", centre);
  scene.visual()
      .Add("headlight")
      .Set("active", "1")
      .Set("ambient", Eigen::Vector3d::Constant(look.ambient).eval())
      .Set("diffuse", "0.05 0.05 0.05")
      .Set("specular", "0 0 0");
  scene.visual().Add("quality").Set("shadowsize", options.shadow_size_px);

  MjcfElement& asset = scene.asset();
  asset.Add("texture")
      .Set("name", "sky")
      .Set("type", "skybox")
      .Set("builtin", "gradient")
      .Set("rgb1", look.sky_top_rgb)
      .Set("rgb2", look.sky_bottom_rgb)
      .Set("width", 256)
      .Set("height", 256);
  asset.Add("texture")
      .Set("name", "floor")
      .Set("type", "2d")
      .Set("builtin", "checker")
      .Set("rgb1", "0.42 0.42 0.40")
      .Set("rgb2", "0.34 0.34 0.33")
      .Set("width", 256)
      .Set("height", 256);
  asset.Add("material")
      .Set("name", "floor")
      .Set("texture", "floor")
      .Set("texrepeat", "12 12")
      .Set("specular", "0.1");
  const Eigen::Vector3d& table = look.table_rgb;
  if (!options.table) {
    // No table material.
  } else if (look.table_pattern == "speckled") {
    asset.Add("texture")
        .Set("name", "table")
        .Set("type", "2d")
        .Set("builtin", "flat")
        .Set("rgb1", table)
        .Set("mark", "random")
        .Set("random", "0.3")
        .Set("markrgb", (0.75 * table).eval())
        .Set("width", 512)
        .Set("height", 512);
    asset.Add("material")
        .Set("name", "table")
        .Set("texture", "table")
        .Set("texrepeat", "4 3")
        .Set("specular", "0.15");
  } else if (look.table_pattern == "checkered") {
    asset.Add("texture")
        .Set("name", "table")
        .Set("type", "2d")
        .Set("builtin", "checker")
        .Set("rgb1", table)
        .Set("rgb2", (0.7 * table).eval())
        .Set("width", 64)
        .Set("height", 64);
    asset.Add("material")
        .Set("name", "table")
        .Set("texture", "table")
        .Set("texrepeat", "16 10")
        .Set("specular", "0.15");
  } else {
    asset.Add("material")
        .Set("name", "table")
        .Set("rgba", MjcfNumbers({table.x(), table.y(), table.z()}) + " 1")
        .Set("specular", "0.15");
  }

  MjcfElement& world = scene.worldbody();
  // Directional lights: the position only centres the shadow map.
  world.Add("light")
      .Set("name", "key")
      .SetBool("directional", true)
      .Set("pos", (centre - 2.0 * look.key_light_direction_W).eval())
      .Set("dir", look.key_light_direction_W)
      .Set("diffuse", key)
      .Set("specular", (0.3 * key).eval())
      .SetBool("castshadow", options.shadows);
  world.Add("light")
      .Set("name", "fill")
      .SetBool("directional", true)
      .Set("pos", (centre - 2.0 * look.fill_light_direction_W).eval())
      .Set("dir", look.fill_light_direction_W)
      .Set("diffuse", fill)
      .Set("specular", "0 0 0")
      .SetBool("castshadow", false);
  world.Add("geom")
      .Set("name", "floor")
      .Set("type", "plane")
      .Set("size", "6 6 0.1")
      .Set("material", "floor");
  if (!options.table) return;
  MjcfElement& table_body = world.Add("body").Set("name", "table");
  table_body.Add("geom")
      .Set("name", "table_top")
      .Set("type", "box")
      .Set("material", "table")
      .Set("pos", {0.0, 0.0, options.table_top_z_m - options.table_half_thickness_m})
      .Set("size",
           {options.table_half_x_m, options.table_half_y_m, options.table_half_thickness_m});
  const double leg_half_length =
      0.5 * (options.table_top_z_m - 2.0 * options.table_half_thickness_m);
  int leg = 0;
  for (double sx : {-1.0, 1.0}) {
    for (double sy : {-1.0, 1.0}) {
      table_body.Add("geom")
          .Set("name", "table_leg_" + std::to_string(leg++))
          .Set("type", "cylinder")
          .Set("rgba", "0.3 0.3 0.3 1")
          .Set("pos", {sx * (options.table_half_x_m - 0.06), sy * (options.table_half_y_m - 0.06),
                       leg_half_length})
          .Set("size", {0.025, leg_half_length});
    }
  }
}

void AddImageNoise(cv::Mat& bgr, double stddev, uint64_t seed) {
  if (stddev <= 0.0) return;
  cv::RNG cv_rng(seed);
  cv::Mat noisy;
  bgr.convertTo(noisy, CV_32FC3);
  cv::Mat noise(noisy.size(), CV_32FC3);
  cv_rng.fill(noise, cv::RNG::NORMAL, 0.0, stddev);
  noisy += noise;
  noisy.convertTo(bgr, CV_8UC3);
}

}  // namespace graspose::sim
