#include "graspose/cloth/world/cloth_texture.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"

namespace graspose::cloth {

namespace {

cv::Vec3b Bgr(const std::array<double, 3>& rgb, double scale = 1.0) {
  const auto channel = [scale](double v) {
    return static_cast<uint8_t>(std::clamp(std::lround(255.0 * v * scale), 0L, 255L));
  };
  return cv::Vec3b(channel(rgb[2]), channel(rgb[1]), channel(rgb[0]));
}

}  // namespace

cv::Mat ClothTexture(const ClothSpec& spec, double pixels_per_m) {
  spec.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(pixels_per_m >= 100.0 && pixels_per_m <= 5000.0,
                     "ClothTexture: pixels_per_m (" << pixels_per_m << ") must be in [100, 5000]");
  const int width = std::max(64, static_cast<int>(std::lround(spec.width_m * pixels_per_m)));
  const int height = std::max(64, static_cast<int>(std::lround(spec.height_m * pixels_per_m)));
  const double texel_m_x = spec.width_m / width;
  const double texel_m_y = spec.height_m / height;
  const cv::Vec3b base = Bgr(spec.base_rgb);
  const cv::Vec3b darker = Bgr(spec.base_rgb, 0.6);
  const cv::Vec3b lighter =
      Bgr({std::min(1.0, spec.base_rgb[0] * 0.5 + 0.5), std::min(1.0, spec.base_rgb[1] * 0.5 + 0.5),
           std::min(1.0, spec.base_rgb[2] * 0.5 + 0.5)});
  const cv::Vec3b hem = Bgr(spec.hem_rgb);
  constexpr double kPatternPeriod_m = 0.05;
  cv::Mat texture(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    const double y = (r + 0.5) * texel_m_y;
    for (int c = 0; c < width; ++c) {
      const double x = (c + 0.5) * texel_m_x;
      const double border = std::min({x, y, spec.width_m - x, spec.height_m - y});
      cv::Vec3b colour = base;
      if (border < spec.hem_width_m) {
        colour = hem;
      } else if (spec.pattern == "stripes") {
        if (static_cast<int>(std::floor(y / kPatternPeriod_m)) % 2 == 1) colour = darker;
      } else if (spec.pattern == "checker") {
        const int cell = static_cast<int>(std::floor(x / kPatternPeriod_m)) +
                         static_cast<int>(std::floor(y / kPatternPeriod_m));
        if (cell % 2 == 1) colour = lighter;
      }
      texture.at<cv::Vec3b>(r, c) = colour;
    }
  }
  return texture;
}

}  // namespace graspose::cloth
