#include "graspose/rigid/augment/backgrounds.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"

namespace graspose::rigid {
namespace {

constexpr core::EnumName<ProceduralBackgroundKind> kProceduralBackgroundKindNames[] = {
    {ProceduralBackgroundKind::kValueNoise, "value_noise"},
    {ProceduralBackgroundKind::kLinearGradient, "linear_gradient"},
    {ProceduralBackgroundKind::kRadialGradient, "radial_gradient"},
    {ProceduralBackgroundKind::kShapeClutter, "shape_clutter"},
    {ProceduralBackgroundKind::kStripes, "stripes"},
    {ProceduralBackgroundKind::kChecker, "checker"},
    {ProceduralBackgroundKind::kWood, "wood"}};

namespace fs = std::filesystem;
using Colour = cv::Vec3f;  // BGR, grey levels in [0, 255]

using core::kPi;

// Two colours of a pattern are redrawn (a few times) until they are at least this far apart in
// BGR (grey levels), so that no pattern comes out nearly flat.
constexpr float kMinColourDistance = 60.0f;
constexpr int kDistinctColourTries = 16;

// Value-noise octaves with cells smaller than this (px) are left out of fractal noise.
constexpr double kMinOctaveCellPx = 2.0;

// A folder image is cropped to between this fraction and all of the largest crop that has the
// target's aspect ratio (in width), so that the same file gives many different backgrounds.
constexpr double kMinCropFraction = 0.5;

double LogUniform(core::Rng& rng, double low, double high) {
  return std::exp(rng.Uniform(std::log(low), std::log(high)));
}

// A random colour, uniform in hue, with any saturation and a value that is not near black.
Colour RandomColour(core::Rng& rng) {
  const double hue = rng.Uniform(0.0, 6.0);  // sector units: 60 degrees each
  const double saturation = rng.Uniform01();
  const double value = rng.Uniform(0.12, 1.0) * 255.0;
  const int sector = std::min(5, static_cast<int>(hue));
  const double f = hue - sector;
  const double p = value * (1.0 - saturation);
  const double q = value * (1.0 - saturation * f);
  const double t = value * (1.0 - saturation * (1.0 - f));
  double r = value, g = t, b = p;
  switch (sector) {
    case 0:
      r = value, g = t, b = p;
      break;
    case 1:
      r = q, g = value, b = p;
      break;
    case 2:
      r = p, g = value, b = t;
      break;
    case 3:
      r = p, g = q, b = value;
      break;
    case 4:
      r = t, g = p, b = value;
      break;
    default:
      r = value, g = p, b = q;
      break;
  }
  return Colour(static_cast<float>(b), static_cast<float>(g), static_cast<float>(r));
}

// A colour at least kMinColourDistance from every colour in `others` (best effort).
Colour DistinctColour(core::Rng& rng, const std::vector<Colour>& others) {
  Colour best = RandomColour(rng);
  for (int attempt = 0; attempt < kDistinctColourTries; ++attempt) {
    bool far_enough = true;
    for (const Colour& other : others) {
      if (cv::norm(best - other) < kMinColourDistance) far_enough = false;
    }
    if (far_enough) break;
    best = RandomColour(rng);
  }
  return best;
}

std::vector<Colour> DistinctColours(core::Rng& rng, int count) {
  std::vector<Colour> colours;
  for (int i = 0; i < count; ++i) colours.push_back(DistinctColour(rng, colours));
  return colours;
}

// One octave of value noise: uniform values on a grid of `cell_px` cells, bicubically
// interpolated, at a random sub-cell offset. CV_32FC1, roughly in [0, 1].
cv::Mat ValueNoiseOctave(cv::Size size, double cell_px, core::Rng& rng) {
  cell_px = std::max(cell_px, 1.0);
  const int grid_width = static_cast<int>(std::ceil(size.width / cell_px)) + 2;
  const int grid_height = static_cast<int>(std::ceil(size.height / cell_px)) + 2;
  // Grids of fine octaves have ~10^5 values: cv::RNG, seeded from `rng`, fills them several
  // times faster than drawing each from core::Rng (and as reproducibly for one OpenCV version).
  cv::Mat grid(grid_height, grid_width, CV_32FC1);
  cv::RNG grid_rng(rng.engine()());
  grid_rng.fill(grid, cv::RNG::UNIFORM, 0.0f, 1.0f);
  const cv::Size fine(static_cast<int>(std::ceil(grid_width * cell_px)),
                      static_cast<int>(std::ceil(grid_height * cell_px)));
  cv::Mat interpolated;
  cv::resize(grid, interpolated, fine, 0, 0, cv::INTER_CUBIC);
  const int offset_x = static_cast<int>(rng.UniformInt(0, fine.width - size.width));
  const int offset_y = static_cast<int>(rng.UniformInt(0, fine.height - size.height));
  return interpolated(cv::Rect(offset_x, offset_y, size.width, size.height)).clone();
}

// Stretches `values` (CV_32FC1) to [0, 1]; a constant image becomes 0.5.
void NormalizeToUnit(cv::Mat* values) {
  double low = 0, high = 0;
  cv::minMaxLoc(*values, &low, &high);
  if (high - low < 1e-9) {
    values->setTo(0.5);
    return;
  }
  *values = (*values - low) / (high - low);
}

// Fractal value noise in [0, 1]: `octaves` octaves, each with half the cell size of the one
// before and `persistence` times its amplitude.
cv::Mat FractalNoise(cv::Size size, double cell_px, int octaves, double persistence,
                     core::Rng& rng) {
  cv::Mat sum = cv::Mat::zeros(size, CV_32FC1);
  double amplitude = 1.0;
  // Octaves finer than kMinOctaveCellPx add only pixel noise (the grain does that): skip them.
  for (int octave = 0; octave < octaves && cell_px >= kMinOctaveCellPx; ++octave) {
    sum += amplitude * ValueNoiseOctave(size, cell_px, rng);
    amplitude *= persistence;
    cell_px /= 2.0;
  }
  NormalizeToUnit(&sum);
  return sum;
}

// Maps t in [0, 1] (CV_32FC1) through colour stops at `positions` (ascending, first 0, last 1):
// piecewise linear. Returns CV_32FC3.
cv::Mat ColourMap(const cv::Mat& t, const std::vector<Colour>& colours,
                  const std::vector<float>& positions) {
  cv::Mat out(t.size(), CV_32FC3);
  for (int r = 0; r < t.rows; ++r) {
    const float* in = t.ptr<float>(r);
    Colour* row = out.ptr<Colour>(r);
    for (int c = 0; c < t.cols; ++c) {
      const float value = std::clamp(in[c], 0.0f, 1.0f);
      size_t stop = 1;
      while (stop + 1 < positions.size() && value > positions[stop]) ++stop;
      const float span = std::max(positions[stop] - positions[stop - 1], 1e-6f);
      const float w = std::clamp((value - positions[stop - 1]) / span, 0.0f, 1.0f);
      row[c] = colours[stop - 1] * (1.0f - w) + colours[stop] * w;
    }
  }
  return out;
}

// `count` distinct colours at sorted random positions spanning [0, 1].
void RandomStops(core::Rng& rng, int count, std::vector<Colour>* colours,
                 std::vector<float>* positions) {
  *colours = DistinctColours(rng, count);
  positions->assign(1, 0.0f);
  for (int i = 1; i + 1 < count; ++i) positions->push_back(static_cast<float>(rng.Uniform01()));
  positions->push_back(1.0f);
  std::sort(positions->begin(), positions->end());
}

// Adds fine value-noise grain of up to `max_amplitude` grey levels (same on every channel).
void AddGrain(cv::Mat* image, double max_amplitude, core::Rng& rng) {
  const double amplitude = rng.Uniform(0.0, max_amplitude);
  cv::Mat grain = ValueNoiseOctave(image->size(), rng.Uniform(1.0, 3.0), rng);
  grain = (grain - 0.5) * (2.0 * amplitude);
  cv::Mat grain3;
  cv::cvtColor(grain, grain3, cv::COLOR_GRAY2BGR);
  *image += grain3;
}

cv::Mat ToBgr8(const cv::Mat& image_float) {
  cv::Mat out;
  image_float.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat RenderValueNoise(cv::Size size, core::Rng& rng) {
  const double cell_px = LogUniform(rng, 6.0, 200.0);
  const int octaves = static_cast<int>(rng.UniformInt(3, 5));
  const double persistence = rng.Uniform(0.35, 0.7);
  cv::Mat t = FractalNoise(size, cell_px, octaves, persistence, rng);
  cv::pow(t, LogUniform(rng, 0.5, 2.0), t);
  std::vector<Colour> colours;
  std::vector<float> positions;
  RandomStops(rng, static_cast<int>(rng.UniformInt(2, 3)), &colours, &positions);
  cv::Mat image = ColourMap(t, colours, positions);
  // Independent low-amplitude noise per channel varies the hue across the texture.
  const double tint = rng.Uniform(0.0, 25.0);
  std::vector<cv::Mat> channels(3);
  for (cv::Mat& channel : channels) {
    channel = (ValueNoiseOctave(size, cell_px, rng) - 0.5) * (2.0 * tint);
  }
  cv::Mat tint_image;
  cv::merge(channels, tint_image);
  image += tint_image;
  return ToBgr8(image);
}

// A gradient's parameter t in [0, 1] along direction `angle` (rad) over the image.
cv::Mat LinearRamp(cv::Size size, double angle) {
  const float cos_a = static_cast<float>(std::cos(angle));
  const float sin_a = static_cast<float>(std::sin(angle));
  cv::Mat t(size, CV_32FC1);
  for (int r = 0; r < size.height; ++r) {
    float* row = t.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) row[c] = c * cos_a + r * sin_a;
  }
  NormalizeToUnit(&t);
  return t;
}

cv::Mat RenderLinearGradient(cv::Size size, core::Rng& rng) {
  const cv::Mat t = LinearRamp(size, rng.Uniform(0.0, 2.0 * kPi));
  std::vector<Colour> colours;
  std::vector<float> positions;
  RandomStops(rng, static_cast<int>(rng.UniformInt(2, 4)), &colours, &positions);
  cv::Mat image = ColourMap(t, colours, positions);
  AddGrain(&image, 8.0, rng);
  return ToBgr8(image);
}

cv::Mat RenderRadialGradient(cv::Size size, core::Rng& rng) {
  const double diagonal = std::hypot(size.width, size.height);
  const float centre_x = static_cast<float>(rng.Uniform(-0.25, 1.25) * size.width);
  const float centre_y = static_cast<float>(rng.Uniform(-0.25, 1.25) * size.height);
  const float radius = static_cast<float>(std::max(rng.Uniform(0.3, 1.2) * diagonal, 1.0));
  // Some gradients repeat as rings; most run once from the centre outwards.
  const bool rings = rng.Bernoulli(0.3);
  const float ring_count = static_cast<float>(rng.Uniform(2.0, 6.0));
  cv::Mat t(size, CV_32FC1);
  for (int r = 0; r < size.height; ++r) {
    float* row = t.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) {
      const float dx = c - centre_x;
      const float dy = r - centre_y;
      const float d = std::sqrt(dx * dx + dy * dy) / radius;
      row[c] = rings ? 0.5f + 0.5f * std::cos(2.0f * static_cast<float>(kPi) * ring_count * d)
                     : std::min(d, 1.0f);
    }
  }
  std::vector<Colour> colours;
  std::vector<float> positions;
  RandomStops(rng, static_cast<int>(rng.UniformInt(2, 4)), &colours, &positions);
  cv::Mat image = ColourMap(t, colours, positions);
  AddGrain(&image, 8.0, rng);
  return ToBgr8(image);
}

cv::Scalar ToScalar(const Colour& colour) { return cv::Scalar(colour[0], colour[1], colour[2]); }

cv::Point2f RandomPoint(cv::Size size, core::Rng& rng) {
  return cv::Point2f(static_cast<float>(rng.Uniform(-0.1, 1.1) * size.width),
                     static_cast<float>(rng.Uniform(-0.1, 1.1) * size.height));
}

cv::Mat RenderShapeClutter(cv::Size size, core::Rng& rng) {
  cv::Mat image;
  const int64_t base = rng.UniformInt(0, 2);
  if (base == 0) {
    image = cv::Mat(size, CV_8UC3, ToScalar(RandomColour(rng)));
  } else if (base == 1) {
    image = RenderLinearGradient(size, rng);
  } else {
    image = RenderValueNoise(size, rng);
  }
  // cv::Point coordinates carry kShift fractional bits so that anti-aliased edges land at
  // sub-pixel positions.
  constexpr int kShift = 4;
  constexpr float kScale = 1 << kShift;
  const auto fixed = [&](const cv::Point2f& p) {
    return cv::Point(cvRound(p.x * kScale), cvRound(p.y * kScale));
  };
  const double min_side = std::min(size.width, size.height);
  const int count = static_cast<int>(rng.UniformInt(15, 80));
  for (int i = 0; i < count; ++i) {
    const cv::Scalar colour = ToScalar(RandomColour(rng));
    const float extent = static_cast<float>(std::max(LogUniform(rng, 0.03, 0.4) * min_side, 1.0));
    const cv::Point2f centre = RandomPoint(size, rng);
    const float angle = static_cast<float>(rng.Uniform(0.0, 2.0 * kPi));
    switch (rng.UniformInt(0, 4)) {
      case 0: {  // rotated rectangle
        const cv::Size2f sides(extent * static_cast<float>(rng.Uniform(0.3, 1.0)),
                               extent * static_cast<float>(rng.Uniform(0.3, 1.0)));
        cv::Point2f corners[4];
        cv::RotatedRect(centre, sides, angle * 180.0f / static_cast<float>(kPi)).points(corners);
        std::vector<cv::Point> polygon;
        for (const cv::Point2f& corner : corners) polygon.push_back(fixed(corner));
        cv::fillConvexPoly(image, polygon, colour, cv::LINE_AA, kShift);
        break;
      }
      case 1:  // circle
        cv::circle(image, fixed(centre), cvRound(extent * 0.5f * kScale), colour, cv::FILLED,
                   cv::LINE_AA, kShift);
        break;
      case 2: {  // ellipse
        const cv::Size axes(
            cvRound(extent * 0.5f * kScale),
            cvRound(extent * 0.5f * static_cast<float>(rng.Uniform(0.2, 1.0)) * kScale));
        cv::ellipse(image, fixed(centre), axes, angle * 180.0 / kPi, 0.0, 360.0, colour, cv::FILLED,
                    cv::LINE_AA, kShift);
        break;
      }
      case 3: {  // star-shaped polygon with 3 to 8 vertices
        const int vertices = static_cast<int>(rng.UniformInt(3, 8));
        std::vector<double> angles;
        for (int v = 0; v < vertices; ++v) angles.push_back(rng.Uniform(0.0, 2.0 * kPi));
        std::sort(angles.begin(), angles.end());
        std::vector<cv::Point> polygon;
        for (double a : angles) {
          const float radius = extent * 0.5f * static_cast<float>(rng.Uniform(0.3, 1.0));
          polygon.push_back(fixed(centre + cv::Point2f(radius * static_cast<float>(std::cos(a)),
                                                       radius * static_cast<float>(std::sin(a)))));
        }
        cv::fillPoly(image, std::vector<std::vector<cv::Point>>{polygon}, colour, cv::LINE_AA,
                     kShift);
        break;
      }
      default: {  // line
        const cv::Point2f end =
            centre + cv::Point2f(extent * std::cos(angle), extent * std::sin(angle));
        cv::line(image, fixed(centre), fixed(end), colour, static_cast<int>(rng.UniformInt(1, 10)),
                 cv::LINE_AA, kShift);
        break;
      }
    }
  }
  return image;
}

cv::Mat RenderStripes(cv::Size size, core::Rng& rng) {
  const double angle = rng.Uniform(0.0, kPi);
  const float period = static_cast<float>(LogUniform(rng, 4.0, 120.0));
  const float duty = static_cast<float>(rng.Uniform(0.2, 0.8));
  const float phase = static_cast<float>(rng.Uniform01());
  const bool soft = rng.Bernoulli(0.4);
  const std::vector<Colour> colours = DistinctColours(rng, 2);
  const float cos_a = static_cast<float>(std::cos(angle));
  const float sin_a = static_cast<float>(std::sin(angle));
  cv::Mat image(size, CV_32FC3);
  for (int r = 0; r < size.height; ++r) {
    Colour* row = image.ptr<Colour>(r);
    for (int c = 0; c < size.width; ++c) {
      const float u = (c * cos_a + r * sin_a) / period + phase;
      const float fraction = u - std::floor(u);
      const float w = soft ? 0.5f + 0.5f * std::cos(2.0f * static_cast<float>(kPi) * fraction)
                           : (fraction < duty ? 1.0f : 0.0f);
      row[c] = colours[0] * w + colours[1] * (1.0f - w);
    }
  }
  AddGrain(&image, 6.0, rng);
  return ToBgr8(image);
}

cv::Mat RenderChecker(cv::Size size, core::Rng& rng) {
  const double angle = rng.Uniform(0.0, kPi / 2.0);
  const float cell = static_cast<float>(LogUniform(rng, 6.0, 120.0));
  const float offset_u = static_cast<float>(rng.Uniform01());
  const float offset_v = static_cast<float>(rng.Uniform01());
  const std::vector<Colour> colours = DistinctColours(rng, 2);
  const float cos_a = static_cast<float>(std::cos(angle));
  const float sin_a = static_cast<float>(std::sin(angle));
  cv::Mat image(size, CV_32FC3);
  for (int r = 0; r < size.height; ++r) {
    Colour* row = image.ptr<Colour>(r);
    for (int c = 0; c < size.width; ++c) {
      const float u = (c * cos_a + r * sin_a) / cell + offset_u;
      const float v = (-c * sin_a + r * cos_a) / cell + offset_v;
      const int parity = (static_cast<int>(std::floor(u)) + static_cast<int>(std::floor(v))) & 1;
      row[c] = colours[parity];
    }
  }
  AddGrain(&image, 6.0, rng);
  return ToBgr8(image);
}

// A wood-like colour: mostly browns and tans, sometimes a painted or stained wood of any hue.
Colour WoodColour(core::Rng& rng) {
  const bool painted = rng.Bernoulli(0.2);
  const double hue = painted ? rng.Uniform(0.0, 360.0) : rng.Uniform(18.0, 42.0);
  const double saturation = rng.Uniform(0.3, 0.8);
  const double value = rng.Uniform(0.45, 0.95);
  // HSV to BGR with the hue in degrees.
  const double h = hue / 60.0;
  const int sector = std::min(5, static_cast<int>(h));
  const double f = h - sector;
  const double v = value * 255.0;
  const double p = v * (1.0 - saturation);
  const double q = v * (1.0 - saturation * f);
  const double t = v * (1.0 - saturation * (1.0 - f));
  const std::array<std::array<double, 3>, 6> rgb = {
      {{v, t, p}, {q, v, p}, {p, v, t}, {p, q, v}, {t, p, v}, {v, p, q}}};
  return Colour(static_cast<float>(rgb[sector][2]), static_cast<float>(rgb[sector][1]),
                static_cast<float>(rgb[sector][0]));
}

cv::Mat RenderWood(cv::Size size, core::Rng& rng) {
  const double diagonal = std::hypot(size.width, size.height);
  // The tree's centre lies far outside the image so that the rings look like a plank's grain.
  const double direction = rng.Uniform(0.0, 2.0 * kPi);
  const double distance = rng.Uniform(0.5, 3.0) * diagonal;
  const float centre_x = static_cast<float>(size.width / 2.0 + distance * std::cos(direction));
  const float centre_y = static_cast<float>(size.height / 2.0 + distance * std::sin(direction));
  const float stretch = static_cast<float>(rng.Uniform(1.0, 6.0));
  const float axis = static_cast<float>(rng.Uniform(0.0, kPi));
  const float period = static_cast<float>(LogUniform(rng, 4.0, 40.0));
  const float sharpness = static_cast<float>(LogUniform(rng, 0.4, 3.0));
  const float turbulence_px = static_cast<float>(rng.Uniform(2.0, 25.0));
  const cv::Mat turbulence = FractalNoise(size, LogUniform(rng, 20.0, 150.0), 3, 0.5, rng);
  const Colour light = WoodColour(rng);
  const Colour dark = light * static_cast<float>(rng.Uniform(0.4, 0.75));
  const float cos_a = std::cos(axis);
  const float sin_a = std::sin(axis);
  // The ring profile w = fraction^sharpness, tabulated: std::pow per pixel would dominate.
  constexpr int kProfileSize = 1024;
  std::array<float, kProfileSize + 1> profile;
  for (int i = 0; i <= kProfileSize; ++i) {
    profile[i] = std::pow(static_cast<float>(i) / kProfileSize, sharpness);
  }
  cv::Mat image(size, CV_32FC3);
  for (int r = 0; r < size.height; ++r) {
    Colour* row = image.ptr<Colour>(r);
    const float* noise = turbulence.ptr<float>(r);
    for (int c = 0; c < size.width; ++c) {
      const float dx = c - centre_x;
      const float dy = r - centre_y;
      const float u = (dx * cos_a + dy * sin_a) / stretch;
      const float v = -dx * sin_a + dy * cos_a;
      const float d = std::sqrt(u * u + v * v) + turbulence_px * (noise[c] - 0.5f) * 2.0f;
      const float ring = d / period;
      const float w = profile[static_cast<int>((ring - std::floor(ring)) * kProfileSize)];
      row[c] = light * (1.0f - w) + dark * w;
    }
  }
  AddGrain(&image, 12.0, rng);
  return ToBgr8(image);
}

void CheckSize(cv::Size size, const char* what) {
  GRASPOSE_CHECK_ARG(size.width > 0 && size.height > 0, what << ": the background size ("
                                                             << size.width << " x " << size.height
                                                             << " px) must be positive");
}

}  // namespace

const std::vector<ProceduralBackgroundKind>& AllProceduralBackgroundKinds() {
  static const std::vector<ProceduralBackgroundKind> kinds = {
      ProceduralBackgroundKind::kValueNoise,     ProceduralBackgroundKind::kLinearGradient,
      ProceduralBackgroundKind::kRadialGradient, ProceduralBackgroundKind::kShapeClutter,
      ProceduralBackgroundKind::kStripes,        ProceduralBackgroundKind::kChecker,
      ProceduralBackgroundKind::kWood,
  };
  return kinds;
}

const char* ProceduralBackgroundKindName(ProceduralBackgroundKind kind) {
  return core::EnumNameOf(kProceduralBackgroundKindNames, kind, "ProceduralBackgroundKind");
}

cv::Mat RenderProceduralBackground(ProceduralBackgroundKind kind, cv::Size size, core::Rng& rng) {
  CheckSize(size, "RenderProceduralBackground");
  switch (kind) {
    case ProceduralBackgroundKind::kValueNoise:
      return RenderValueNoise(size, rng);
    case ProceduralBackgroundKind::kLinearGradient:
      return RenderLinearGradient(size, rng);
    case ProceduralBackgroundKind::kRadialGradient:
      return RenderRadialGradient(size, rng);
    case ProceduralBackgroundKind::kShapeClutter:
      return RenderShapeClutter(size, rng);
    case ProceduralBackgroundKind::kStripes:
      return RenderStripes(size, rng);
    case ProceduralBackgroundKind::kChecker:
      return RenderChecker(size, rng);
    case ProceduralBackgroundKind::kWood:
      return RenderWood(size, rng);
  }
  GRASPOSE_THROW_ARG("RenderProceduralBackground: unknown kind " << static_cast<int>(kind));
}

BackgroundSource BackgroundSource::Procedural() { return BackgroundSource(); }

BackgroundSource BackgroundSource::FromFolder(const fs::path& folder) {
  GRASPOSE_CHECK_RUNTIME(fs::is_directory(folder), "background folder "
                                                       << core::Quote(folder.string())
                                                       << " does not exist or is not a folder");
  BackgroundSource source;
  source.folder_ = folder;
  source.image_files_ = io::ListImageFiles(folder);
  GRASPOSE_CHECK_RUNTIME(!source.image_files_.empty(),
                         "background folder " << core::Quote(folder.string())
                                              << " has no images (looked for .png, .jpg, .jpeg, "
                                                 ".bmp, .tif, .tiff files)");
  return source;
}

BackgroundSource BackgroundSource::FromFiles(const fs::path& folder, std::vector<fs::path> files) {
  GRASPOSE_CHECK_ARG(!files.empty(), "background folder " << core::Quote(folder.string())
                                                          << ": no images selected");
  BackgroundSource source;
  source.folder_ = folder;
  source.image_files_ = std::move(files);
  return source;
}

BackgroundSource BackgroundSource::FromFolderOrProcedural(const fs::path& folder) {
  return folder.empty() ? Procedural() : FromFolder(folder);
}

cv::Mat BackgroundSource::Next(cv::Size size, core::Rng& rng) const {
  CheckSize(size, "BackgroundSource::Next");
  if (is_procedural() || (procedural_share_ > 0.0 && rng.Bernoulli(procedural_share_))) {
    const auto& kinds = AllProceduralBackgroundKinds();
    const auto index = rng.UniformInt(0, static_cast<int64_t>(kinds.size()) - 1);
    return RenderProceduralBackground(kinds[static_cast<size_t>(index)], size, rng);
  }
  const fs::path& file = image_files_[static_cast<size_t>(
      rng.UniformInt(0, static_cast<int64_t>(image_files_.size()) - 1))];
  cv::Mat image;
  try {
    image = io::ReadColorImage(file);
  } catch (const std::runtime_error& error) {
    GRASPOSE_THROW_RUNTIME("background folder " << core::Quote(folder_.string()) << ": "
                                                << error.what());
  }
  const bool flip = rng.Bernoulli(0.5);
  // The largest crop with the target's aspect ratio, then a random fraction of it.
  const double aspect = static_cast<double>(size.width) / size.height;
  double crop_width = image.cols;
  double crop_height = image.cols / aspect;
  if (crop_height > image.rows) {
    crop_height = image.rows;
    crop_width = image.rows * aspect;
  }
  const double fraction = rng.Uniform(kMinCropFraction, 1.0);
  const int width = std::clamp(static_cast<int>(std::lround(crop_width * fraction)), 1, image.cols);
  const int height =
      std::clamp(static_cast<int>(std::lround(crop_height * fraction)), 1, image.rows);
  const int x = static_cast<int>(rng.UniformInt(0, image.cols - width));
  const int y = static_cast<int>(rng.UniformInt(0, image.rows - height));
  cv::Mat crop = image(cv::Rect(x, y, width, height));
  if (flip) cv::flip(crop, crop, 1);
  cv::Mat out;
  const bool shrinking = width >= size.width && height >= size.height;
  cv::resize(crop, out, size, 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

BackgroundSource BackgroundSource::WithProceduralShare(double share) const {
  GRASPOSE_CHECK_ARG(share >= 0.0 && share <= 1.0,
                     "BackgroundSource: procedural share (" << share << ") must lie in [0, 1]");
  BackgroundSource source = *this;
  source.procedural_share_ = share;
  return source;
}

std::string BackgroundSource::Describe() const {
  const std::string procedural = "procedural backgrounds (" +
                                 std::to_string(AllProceduralBackgroundKinds().size()) + " kinds)";
  if (is_procedural()) return procedural;
  std::string text = "background folder " + core::Quote(folder_.string()) + " (" +
                     std::to_string(image_files_.size()) + " images)";
  if (procedural_share_ > 0.0) {
    text += " and " + core::Percent(procedural_share_) + "% " + procedural;
  }
  return text;
}

}  // namespace graspose::rigid
