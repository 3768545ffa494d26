#include "graspose/rigid/augment/augment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/rigid/augment/backgrounds.h"
#include "support/common/geometry_matchers.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// ---------------------------------------------------------------------------------------------
// Tolerances

// OpenCV's Poisson solver works in float and truncates (does not round) its result to 8 bits,
// so a pixel it reproduces exactly can come out one level low; float error adds well under a
// level. Two levels bound every case below (the largest seen is 1).
constexpr double kSolverTolerance = 2.0;
// Mixed gradients keep the stronger of two gradients per pixel and channel. OpenCV 4.6
// compares |gx - gy| rather than the magnitude, so where the object's gx equals its gy (about 1%
// of the pixel channels of a random texture) a flat background's zero gradient wins and the
// solution is dented around that pixel by up to the texture's contrast (~55 levels seen).
// Mixed results are therefore bounded in distribution: over a region the mean absolute error
// stays below kMixedMeanTolerance (~3 seen) and 90% of the values within kMixedP90Tolerance
// (~6 seen).
constexpr double kMixedMeanTolerance = 4.0;
constexpr double kMixedP90Tolerance = 8.0;
// Where the Poisson boundary runs across a smooth background gradient, the colour shift of the
// object is a smooth membrane: its slope (levels per pixel) stays below the background's
// (here at most ~2 levels per pixel), plus the truncation of two neighbouring pixels.
constexpr double kMembraneSlopeTolerance = 4.0;
// Poses go through BOP text (shortest round-trip decimals, mm) and a projection onto SO(3) on
// each read; the output must match the input's to the last few bits.
constexpr double kPoseAngleTolerance_rad = 1e-12;
constexpr double kPoseTranslationTolerance_m = 1e-12;

// ---------------------------------------------------------------------------------------------
// Synthetic images

// The capture table: one flat colour (BGR), as a sheet of paper under a diffuse light.
const cv::Scalar kTable(90, 150, 70);

// An image of `size` with the flat table and, inside `object`, a random texture with values in
// [60, 180] (so that offsets of up to +-60 levels never saturate).
cv::Mat CaptureImage(cv::Size size, const cv::Rect& object, uint64_t seed) {
  cv::Mat image(size, CV_8UC3, kTable);
  core::Rng rng(seed);
  for (int r = object.y; r < object.br().y; ++r) {
    for (int c = object.x; c < object.br().x; ++c) {
      cv::Vec3b& pixel = image.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) pixel[k] = static_cast<uint8_t>(rng.UniformInt(60, 180));
    }
  }
  return image;
}

cv::Mat RectMask(cv::Size size, const cv::Rect& rect, int margin_px = 0) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  const cv::Rect grown(rect.x - margin_px, rect.y - margin_px, rect.width + 2 * margin_px,
                       rect.height + 2 * margin_px);
  mask(grown & cv::Rect(0, 0, size.width, size.height)).setTo(255);
  return mask;
}

// A CV_8UC1 mask as a single-channel mask for the interleaved channels of a 3-channel image
// reshaped to one channel (each pixel's value three times in a row).
cv::Mat InterleavedMask(const cv::Mat& where) {
  cv::Mat mask3;
  cv::merge(std::vector<cv::Mat>{where, where, where}, mask3);
  return mask3.reshape(1);
}

// The largest absolute difference of `a` and `b` over the pixels where `where` is non-zero
// (everywhere when it is empty), over all channels.
double MaxAbsDifference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where = cv::Mat()) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  double max_value = 0;
  if (where.empty()) {
    cv::minMaxLoc(difference.reshape(1), nullptr, &max_value);
  } else {
    cv::minMaxLoc(difference.reshape(1), nullptr, &max_value, nullptr, nullptr,
                  InterleavedMask(where));
  }
  return max_value;
}

// Mean absolute difference over the pixels where `where` is non-zero (all channels).
double MeanAbsDifference(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  const cv::Scalar mean = cv::mean(difference, where);
  return (mean[0] + mean[1] + mean[2]) / 3.0;
}

// out - image - offset per pixel (signed, CV_32FC3).
cv::Mat Residual(const cv::Mat& out, const cv::Mat& image, const cv::Scalar& offset) {
  cv::Mat a, b;
  out.convertTo(a, CV_32FC3);
  image.convertTo(b, CV_32FC3);
  cv::Mat residual = a - b;
  residual -= offset;
  return residual;
}

double MaxAbs(const cv::Mat& values, const cv::Mat& where) {
  double low = 0, high = 0;
  cv::minMaxLoc(values.reshape(1), &low, &high, nullptr, nullptr, InterleavedMask(where));
  return std::max(-low, high);
}

// The q-quantile (q in [0, 1]) of |values| over the pixels where `where` is non-zero.
double QuantileAbs(const cv::Mat& values, const cv::Mat& where, double q) {
  std::vector<float> magnitudes;
  const cv::Mat flat = values.reshape(1);
  const cv::Mat mask = InterleavedMask(where);
  for (int r = 0; r < flat.rows; ++r) {
    for (int c = 0; c < flat.cols; ++c) {
      if (mask.at<uint8_t>(r, c) != 0) magnitudes.push_back(std::abs(flat.at<float>(r, c)));
    }
  }
  if (magnitudes.empty()) return 0.0;
  const size_t index = std::min(magnitudes.size() - 1, static_cast<size_t>(q * magnitudes.size()));
  std::nth_element(magnitudes.begin(), magnitudes.begin() + static_cast<std::ptrdiff_t>(index),
                   magnitudes.end());
  return magnitudes[index];
}

double MeanAbs(const cv::Mat& values, const cv::Mat& where) {
  const cv::Scalar mean = cv::mean(cv::Mat(cv::abs(values)), where);
  return (mean[0] + mean[1] + mean[2]) / 3.0;
}

cv::Mat Erode(const cv::Mat& mask, int radius_px) {
  cv::Mat out;
  cv::erode(
      mask, out,
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * radius_px + 1, 2 * radius_px + 1)),
      cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  return out;
}

const std::vector<BlendMode> kModes = {BlendMode::kNormal, BlendMode::kMixed};

// Expects `residual` (signed levels, CV_32FC3) to be zero within the tolerance of `mode` over
// the pixels where `where` is non-zero.
void ExpectResidualSmall(const cv::Mat& residual, const cv::Mat& where, BlendMode mode,
                         const std::string& what) {
  if (mode == BlendMode::kNormal) {
    EXPECT_LE(MaxAbs(residual, where), kSolverTolerance) << what;
  } else {
    EXPECT_LE(MeanAbs(residual, where), kMixedMeanTolerance) << what;
    EXPECT_LE(QuantileAbs(residual, where, 0.9), kMixedP90Tolerance) << what;
  }
}

// ---------------------------------------------------------------------------------------------
// BlendObject

TEST(BlendObject, PlacesTheObjectAtZeroOffsetForOddAndEvenSizes) {
  const cv::Size size(160, 120);
  for (int width : {31, 32}) {
    for (int height : {23, 24}) {
      for (int margin : {0, 5}) {
        for (BlendMode mode : kModes) {
          SCOPED_TRACE(std::to_string(width) + "x" + std::to_string(height) + " margin " +
                       std::to_string(margin) + " " + BlendModeName(mode));
          const cv::Rect object(47, 38, width, height);
          const cv::Mat image = CaptureImage(size, object, width * 100 + height);
          // Blending an image onto itself reproduces it only if the patch lands at zero
          // offset: one pixel off, the random texture would differ by ~40 levels on average.
          const cv::Mat out = BlendObject(image, RectMask(size, object, margin), image, mode);
          EXPECT_LE(MaxAbsDifference(out, image), kSolverTolerance);
        }
      }
    }
  }
}

TEST(BlendObject, ShiftsObjectColoursByTheBoundaryDifferenceOnAFlatBackground) {
  const cv::Size size(160, 120);
  const cv::Scalar new_table(130, 110, 120);  // table + (40, -40, 50)
  const cv::Scalar shift = new_table - kTable;
  const cv::Mat background(size, CV_8UC3, new_table);
  for (int width : {40, 41}) {
    for (int height : {30, 33}) {
      const cv::Rect object(50, 40, width, height);
      const cv::Mat image = CaptureImage(size, object, 7);
      const cv::Mat object_mask = RectMask(size, object);
      const cv::Mat mask = RectMask(size, object, 8);
      for (BlendMode mode : kModes) {
        SCOPED_TRACE(std::to_string(width) + "x" + std::to_string(height) + " " +
                     BlendModeName(mode));
        const cv::Mat out = BlendObject(image, mask, background, mode);
        ExpectResidualSmall(Residual(out, image, shift), object_mask, mode, "object");
        // Around the object the table is replaced by the new one.
        ExpectResidualSmall(Residual(out, background, cv::Scalar::all(0)), 255 - object_mask, mode,
                            "around the object");
      }
    }
  }
}

TEST(BlendObject, KeepsObjectsThatTouchTheImageBorder) {
  const cv::Size size(160, 120);
  const cv::Scalar new_table(40, 190, 30);
  const cv::Scalar shift = new_table - kTable;
  const cv::Mat background(size, CV_8UC3, new_table);
  const std::vector<std::pair<std::string, cv::Rect>> cases = {
      {"left", cv::Rect(0, 40, 30, 31)},          {"top", cv::Rect(60, 0, 31, 30)},
      {"right", cv::Rect(131, 50, 29, 30)},       {"bottom", cv::Rect(20, 95, 40, 25)},
      {"top-left", cv::Rect(0, 0, 25, 26)},       {"bottom-right", cv::Rect(137, 99, 23, 21)},
      {"full width", cv::Rect(0, 50, 160, 20)},   {"1 px from left", cv::Rect(1, 30, 30, 30)},
      {"2 px from top", cv::Rect(70, 2, 21, 22)}, {"4 px from right", cv::Rect(100, 40, 56, 30)},
  };
  for (const auto& [name, object] : cases) {
    const cv::Mat image = CaptureImage(size, object, object.area());
    const cv::Mat object_mask = RectMask(size, object);
    for (int margin : {0, 6}) {
      const cv::Mat mask = RectMask(size, object, margin);
      for (BlendMode mode : kModes) {
        SCOPED_TRACE(name + " margin " + std::to_string(margin) + " " + BlendModeName(mode));
        EXPECT_LE(MaxAbsDifference(BlendObject(image, mask, image, mode), image), kSolverTolerance);
        const cv::Mat out = BlendObject(image, mask, background, mode);
        ExpectResidualSmall(Residual(out, image, shift), object_mask, mode, "object");
        ExpectResidualSmall(Residual(out, background, cv::Scalar::all(0)), 255 - mask, mode,
                            "outside the mask");
      }
    }
  }
}

TEST(BlendObject, KeepsTheTextureOfAnObjectCoveringTheWholeImage) {
  // Nothing of the capture table is left: the whole image is the region, its boundary lies on
  // the object's mirror images, and the colours follow a smooth membrane pulled towards the
  // background. The texture (the gradients) must still be the image's.
  const cv::Size size(96, 64);
  const cv::Rect all(0, 0, size.width, size.height);
  const cv::Mat image = CaptureImage(size, all, 3);
  const cv::Mat background(size, CV_8UC3, cv::Scalar(120, 120, 120));
  const cv::Mat out = BlendObject(image, RectMask(size, all), background, BlendMode::kNormal);
  const cv::Mat residual = Residual(out, image, cv::Scalar::all(0));
  cv::Mat dx, dy;
  cv::Sobel(residual, dx, CV_32F, 1, 0, 1);
  cv::Sobel(residual, dy, CV_32F, 0, 1, 1);
  const cv::Mat inner = Erode(RectMask(size, all), 1);
  // A central difference spans two pixels: each may be truncated by a level.
  EXPECT_LE(MaxAbs(dx, inner), 2.0 * kSolverTolerance);
  EXPECT_LE(MaxAbs(dy, inner), 2.0 * kSolverTolerance);
}

TEST(BlendObject, ColourShiftIsASmoothMembraneOnAGradientBackground) {
  const cv::Size size(160, 120);
  // A diagonal ramp of 1 level per pixel on every channel (plus a different offset each).
  cv::Mat background(size, CV_8UC3);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      background.at<cv::Vec3b>(r, c) =
          cv::Vec3b(static_cast<uint8_t>(20 + (c + r) / 2), static_cast<uint8_t>(90 + c / 2),
                    static_cast<uint8_t>(60 + r));
    }
  }
  const cv::Rect object(45, 35, 50, 40);
  const cv::Mat image = CaptureImage(size, object, 11);
  const cv::Mat mask = RectMask(size, object, 8);
  const cv::Mat out = BlendObject(image, mask, background, BlendMode::kNormal);
  const cv::Mat residual = Residual(out, image, cv::Scalar::all(0));
  cv::Mat dx, dy;
  cv::Sobel(residual, dx, CV_32F, 1, 0, 1, 0.5);
  cv::Sobel(residual, dy, CV_32F, 0, 1, 1, 0.5);
  const cv::Mat inner = Erode(RectMask(size, object), 1);
  EXPECT_LE(MaxAbs(dx, inner), kMembraneSlopeTolerance);
  EXPECT_LE(MaxAbs(dy, inner), kMembraneSlopeTolerance);
}

TEST(BlendObject, OutsideItsRegionTheResultIsTheBackgroundExactly) {
  const cv::Size size(200, 150);
  core::Rng rng(2024);
  for (int trial = 0; trial < 12; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    // A random ellipse anywhere, sometimes cut by the border, on a textured background.
    cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
    const cv::Point centre(static_cast<int>(rng.UniformInt(0, size.width - 1)),
                           static_cast<int>(rng.UniformInt(0, size.height - 1)));
    const cv::Size axes(static_cast<int>(rng.UniformInt(5, 50)),
                        static_cast<int>(rng.UniformInt(5, 50)));
    cv::ellipse(mask, centre, axes, rng.Uniform(0, 180), 0, 360, cv::Scalar(255), cv::FILLED);
    const cv::Rect box = cv::boundingRect(mask);
    const cv::Mat image = CaptureImage(size, box, static_cast<uint64_t>(trial));
    const cv::Mat background =
        RenderProceduralBackground(ProceduralBackgroundKind::kShapeClutter, size, rng);
    const BlendMode mode = kModes[static_cast<size_t>(trial % 2)];
    const cv::Mat out = BlendObject(image, mask, background, mode);

    const cv::Rect region = BlendRegion(mask);
    const cv::Rect image_rect(0, 0, size.width, size.height);
    const cv::Rect grown(box.x - kBlendMarginPx, box.y - kBlendMarginPx,
                         box.width + 2 * kBlendMarginPx, box.height + 2 * kBlendMarginPx);
    EXPECT_EQ(region & grown, grown & image_rect) << "region " << region << " box " << box;
    if (region.x > 0 && region.br().x < size.width) {
      EXPECT_EQ(cv::getOptimalDFTSize(2 * region.width - 2), 2 * region.width - 2);
    }
    cv::Mat outside = cv::Mat::ones(size, CV_8UC1) * 255;
    outside(region).setTo(0);
    if (cv::countNonZero(outside) > 0) {
      EXPECT_EQ(MaxAbsDifference(out, background, outside), 0.0);
    }
    // Between the mask and the region the capture table is gone: the result is far closer to
    // the new background than to the input.
    const cv::Mat band = 255 - mask;
    EXPECT_LT(MeanAbsDifference(out, background, band), 0.25 * MeanAbsDifference(out, image, band));
  }
}

TEST(BlendObject, MixedModeLetsTheBackgroundTextureThroughFlatObjectParts) {
  const cv::Size size(160, 120);
  const cv::Rect object(40, 30, 60, 50);
  cv::Mat image(size, CV_8UC3, kTable);
  image(object).setTo(cv::Scalar(200, 60, 60));  // a flat, painted object
  cv::Mat background(size, CV_8UC3);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      const bool dark = ((r / 8) + (c / 8)) % 2 == 0;
      background.at<cv::Vec3b>(r, c) = dark ? cv::Vec3b(40, 40, 40) : cv::Vec3b(200, 200, 200);
    }
  }
  const cv::Mat mask = RectMask(size, object, 6);
  const cv::Mat inner = Erode(RectMask(size, object), 4);
  cv::Scalar mean, normal_stddev, mixed_stddev;
  cv::meanStdDev(BlendObject(image, mask, background, BlendMode::kNormal), mean, normal_stddev,
                 inner);
  cv::meanStdDev(BlendObject(image, mask, background, BlendMode::kMixed), mean, mixed_stddev,
                 inner);
  // Normal cloning keeps the flat object flat (a smooth shift only); mixing shows the
  // checkerboard's 160-level edges through it.
  EXPECT_LT(normal_stddev[0], 20.0);
  EXPECT_GT(mixed_stddev[0], 40.0);
}

TEST(BlendObject, WorksOnTinyImages) {
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(2, 2), cv::Size(3, 1), cv::Size(1, 5)}) {
    for (BlendMode mode : kModes) {
      SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height) + " " +
                   BlendModeName(mode));
      const cv::Mat image = CaptureImage(size, cv::Rect(0, 0, size.width, size.height), 9);
      const cv::Mat mask = cv::Mat(size, CV_8UC1, cv::Scalar(255));
      const cv::Mat out = BlendObject(image, mask, image, mode);
      ASSERT_EQ(out.size(), size);
      EXPECT_LE(MaxAbsDifference(out, image), kSolverTolerance);
      EXPECT_EQ(BlendRegion(mask), cv::Rect(0, 0, size.width, size.height));
    }
  }
}

TEST(BlendObject, EmptyMaskReturnsTheBackground) {
  const cv::Size size(64, 48);
  const cv::Mat image = CaptureImage(size, cv::Rect(10, 10, 20, 20), 1);
  cv::Mat background(size, CV_8UC3);
  cv::randu(background, 0, 255);
  const cv::Mat empty = cv::Mat::zeros(size, CV_8UC1);
  for (BlendMode mode : kModes) {
    EXPECT_EQ(MaxAbsDifference(BlendObject(image, empty, background, mode), background), 0.0);
  }
  EXPECT_TRUE(BlendRegion(empty).empty());
}

TEST(BlendObject, AnyNonZeroMaskValueCountsAsInside) {
  const cv::Size size(80, 60);
  const cv::Rect object(20, 15, 25, 20);
  const cv::Mat image = CaptureImage(size, object, 5);
  const cv::Mat background(size, CV_8UC3, cv::Scalar(10, 20, 30));
  const cv::Mat full = RectMask(size, object, 4);
  const cv::Mat ones = full / 255;  // values 0 and 1
  EXPECT_EQ(MaxAbsDifference(BlendObject(image, full, background, BlendMode::kNormal),
                             BlendObject(image, ones, background, BlendMode::kNormal)),
            0.0);
  EXPECT_EQ(BlendRegion(full), BlendRegion(ones));
}

TEST(BlendObject, RejectsBadInputsNamingTheArgument) {
  const cv::Size size(40, 30);
  const cv::Mat image(size, CV_8UC3, cv::Scalar::all(100));
  const cv::Mat mask = RectMask(size, cv::Rect(10, 10, 10, 10));
  const auto message_of = [](auto call) -> std::string {
    try {
      call();
    } catch (const std::invalid_argument& error) {
      return error.what();
    }
    return "no exception";
  };
  EXPECT_THAT(message_of([&] { BlendObject(cv::Mat(), mask, image, BlendMode::kNormal); }),
              HasSubstr("image_bgr"));
  EXPECT_THAT(message_of([&] {
                BlendObject(cv::Mat(size, CV_8UC1, cv::Scalar(0)), mask, image, BlendMode::kNormal);
              }),
              HasSubstr("image_bgr must be a non-empty CV_8UC3 image, got CV_8UC1"));
  EXPECT_THAT(message_of([&] {
                BlendObject(image, cv::Mat(size, CV_8UC3, cv::Scalar::all(1)), image,
                            BlendMode::kNormal);
              }),
              HasSubstr("mask must be CV_8UC1"));
  EXPECT_THAT(message_of([&] {
                BlendObject(image, RectMask(cv::Size(41, 30), cv::Rect(1, 1, 3, 3)), image,
                            BlendMode::kMixed);
              }),
              HasSubstr("41 x 30"));
  EXPECT_THAT(message_of([&] {
                BlendObject(image, mask, cv::Mat(cv::Size(40, 31), CV_8UC3), BlendMode::kNormal);
              }),
              HasSubstr("background must be CV_8UC3 of the image's size (40 x 30)"));
  EXPECT_THROW(BlendRegion(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(BlendRegion(image), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Photometric jitter

cv::Mat RandomImage(cv::Size size, uint64_t seed) {
  cv::Mat image(size, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(image, cv::RNG::UNIFORM, 30, 220);
  return image;
}

TEST(PhotometricJitter, IdentityLeavesTheImageUnchanged) {
  const cv::Mat image = RandomImage(cv::Size(50, 40), 1);
  EXPECT_EQ(MaxAbsDifference(ApplyPhotometricJitter(image, PhotometricJitter()), image), 0.0);
}

TEST(PhotometricJitter, BrightnessAndContrastActAboutTheMean) {
  const cv::Mat image = RandomImage(cv::Size(64, 48), 2);
  PhotometricJitter brighter;
  brighter.brightness_offset = 20.0;
  cv::Mat expected;
  image.convertTo(expected, CV_8UC3, 1.0, 20.0);
  // cv::transform rounds a float product: a level at most.
  EXPECT_LE(MaxAbsDifference(ApplyPhotometricJitter(image, brighter), expected), 1.0);

  PhotometricJitter contrast;
  contrast.contrast_gain = 0.5;
  const cv::Mat out = ApplyPhotometricJitter(image, contrast);
  cv::Scalar mean_in, stddev_in, mean_out, stddev_out;
  cv::meanStdDev(image, mean_in, stddev_in);
  cv::meanStdDev(out, mean_out, stddev_out);
  for (int k = 0; k < 3; ++k) {
    // Per channel the mean moves towards the overall mean; rounding adds < 0.5 on average.
    const double overall = (mean_in[0] + mean_in[1] + mean_in[2]) / 3.0;
    EXPECT_NEAR(mean_out[k], overall + 0.5 * (mean_in[k] - overall), 0.5);
    EXPECT_NEAR(stddev_out[k], 0.5 * stddev_in[k], 0.5);
  }
}

TEST(PhotometricJitter, HueRotationCyclesPrimariesAndKeepsGreys) {
  cv::Mat image(1, 4, CV_8UC3);
  image.at<cv::Vec3b>(0, 0) = cv::Vec3b(0, 0, 200);   // red
  image.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 200, 0);   // green
  image.at<cv::Vec3b>(0, 2) = cv::Vec3b(200, 0, 0);   // blue
  image.at<cv::Vec3b>(0, 3) = cv::Vec3b(77, 77, 77);  // grey
  PhotometricJitter jitter;
  jitter.hue_shift_rad = 2.0 * M_PI / 3.0;
  const cv::Mat out = ApplyPhotometricJitter(image, jitter);
  // The rotation matrix is computed in double and applied in float: within a level.
  constexpr double kLevel = 1.0;
  const auto near = [&](const cv::Vec3b& actual, const cv::Vec3b& expected) {
    return cv::norm(cv::Vec3d(actual) - cv::Vec3d(expected), cv::NORM_INF) <= kLevel;
  };
  EXPECT_TRUE(near(out.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 200, 0))) << out;  // red -> green
  EXPECT_TRUE(near(out.at<cv::Vec3b>(0, 1), cv::Vec3b(200, 0, 0))) << out;  // green -> blue
  EXPECT_TRUE(near(out.at<cv::Vec3b>(0, 2), cv::Vec3b(0, 0, 200))) << out;  // blue -> red
  EXPECT_TRUE(near(out.at<cv::Vec3b>(0, 3), cv::Vec3b(77, 77, 77))) << out;

  // Rotating back restores a random image up to rounding twice.
  const cv::Mat random = RandomImage(cv::Size(30, 20), 3);
  jitter.hue_shift_rad = 0.4;
  PhotometricJitter back;
  back.hue_shift_rad = -0.4;
  const cv::Mat round_trip = ApplyPhotometricJitter(ApplyPhotometricJitter(random, jitter), back);
  EXPECT_LE(MaxAbsDifference(round_trip, random), 2.0 * kLevel);
  EXPECT_GT(MaxAbsDifference(ApplyPhotometricJitter(random, jitter), random), 20.0);
}

TEST(PhotometricJitter, ZeroSaturationGivesEachPixelItsGrey) {
  const cv::Mat image = RandomImage(cv::Size(20, 10), 4);
  PhotometricJitter jitter;
  jitter.saturation_gain = 0.0;
  const cv::Mat out = ApplyPhotometricJitter(image, jitter);
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) {
      const cv::Vec3b in = image.at<cv::Vec3b>(r, c);
      const double grey = (in[0] + in[1] + in[2]) / 3.0;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(out.at<cv::Vec3b>(r, c)[k], grey, 1.0);
    }
  }
}

TEST(PhotometricJitter, NoiseHasTheRequestedStddevAndSeedAndBlurSmooths) {
  const cv::Mat grey(200, 200, CV_8UC3, cv::Scalar::all(128));
  PhotometricJitter jitter;
  jitter.noise_stddev = 5.0;
  jitter.noise_seed = 99;
  const cv::Mat noisy = ApplyPhotometricJitter(grey, jitter);
  cv::Scalar mean, stddev;
  cv::meanStdDev(noisy.reshape(1), mean, stddev);
  // 120000 samples: the sample stddev is within ~1% of 5; rounding to levels adds 1/12 in
  // variance (+0.04 in stddev).
  EXPECT_NEAR(stddev[0], 5.0, 0.15);
  EXPECT_NEAR(mean[0], 128.0, 0.1);
  EXPECT_EQ(MaxAbsDifference(noisy, ApplyPhotometricJitter(grey, jitter)), 0.0);
  jitter.noise_seed = 100;
  EXPECT_GT(MaxAbsDifference(noisy, ApplyPhotometricJitter(grey, jitter)), 5.0);

  const cv::Mat random = RandomImage(cv::Size(100, 100), 5);
  PhotometricJitter blur;
  blur.blur_sigma_px = 1.5;
  cv::Scalar stddev_before, stddev_after;
  cv::meanStdDev(random, mean, stddev_before);
  cv::meanStdDev(ApplyPhotometricJitter(random, blur), mean, stddev_after);
  // White noise blurred with sigma 1.5 keeps 1 / (2 sqrt(pi) sigma) ~ 19% of its stddev.
  EXPECT_LT(stddev_after[0], 0.3 * stddev_before[0]);
}

TEST(PhotometricJitter, RejectsInvalidValuesAndImages) {
  const cv::Mat image = RandomImage(cv::Size(8, 8), 6);
  PhotometricJitter jitter;
  jitter.contrast_gain = 0.0;
  EXPECT_THROW(ApplyPhotometricJitter(image, jitter), std::invalid_argument);
  jitter = PhotometricJitter();
  jitter.noise_stddev = -1.0;
  EXPECT_THROW(ApplyPhotometricJitter(image, jitter), std::invalid_argument);
  jitter = PhotometricJitter();
  jitter.hue_shift_rad = NAN;
  EXPECT_THROW(ApplyPhotometricJitter(image, jitter), std::invalid_argument);
  EXPECT_THROW(ApplyPhotometricJitter(cv::Mat(8, 8, CV_8UC1), PhotometricJitter()),
               std::invalid_argument);
}

TEST(SamplePhotometricJitter, StaysInTheConfiguredRanges) {
  AugmentConfig config;
  config.brightness_jitter = 0.2;
  config.contrast_jitter = 0.3;
  config.hue_jitter_deg = 10.0;
  config.saturation_jitter = 0.4;
  config.blur_probability = 0.25;
  config.blur_max_sigma_px = 2.0;
  config.noise_max_stddev = 4.0;
  core::Rng rng(17);
  constexpr int kDraws = 2000;
  int blurred = 0;
  std::vector<uint64_t> seeds;
  for (int i = 0; i < kDraws; ++i) {
    const PhotometricJitter jitter = SamplePhotometricJitter(config, rng);
    EXPECT_LE(std::abs(jitter.brightness_offset), 0.2 * 255.0);
    EXPECT_LE(std::abs(jitter.contrast_gain - 1.0), 0.3);
    EXPECT_LE(std::abs(jitter.hue_shift_rad), 10.0 * M_PI / 180.0);
    EXPECT_LE(std::abs(jitter.saturation_gain - 1.0), 0.4);
    EXPECT_GE(jitter.blur_sigma_px, 0.0);
    EXPECT_LE(jitter.blur_sigma_px, 2.0);
    EXPECT_GE(jitter.noise_stddev, 0.0);
    EXPECT_LE(jitter.noise_stddev, 4.0);
    blurred += jitter.blur_sigma_px > 0;
    seeds.push_back(jitter.noise_seed);
  }
  // Binomial(2000, 0.25): stddev ~19.4; +-100 is over 5 sigma.
  EXPECT_NEAR(blurred, kDraws / 4, 100);
  std::sort(seeds.begin(), seeds.end());
  EXPECT_EQ(std::unique(seeds.begin(), seeds.end()), seeds.end());

  // Zero ranges give the identity.
  AugmentConfig off;
  off.brightness_jitter = off.contrast_jitter = off.hue_jitter_deg = off.saturation_jitter = 0;
  off.blur_probability = 0;
  off.noise_max_stddev = 0;
  const cv::Mat image = RandomImage(cv::Size(16, 16), 7);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(
        MaxAbsDifference(ApplyPhotometricJitter(image, SamplePhotometricJitter(off, rng)), image),
        0.0);
  }
}

// ---------------------------------------------------------------------------------------------
// AugmentConfig

std::string InvalidArgumentMessage(const std::function<void()>& call) {
  try {
    call();
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "no std::invalid_argument";
}

TEST(AugmentConfig, DefaultsAreValidAndRoundTripThroughJson) {
  const AugmentConfig defaults;
  EXPECT_NO_THROW(defaults.ValidateOrThrow());
  EXPECT_EQ(defaults.variants_per_frame, 4);
  EXPECT_EQ(defaults.blend_mode, BlendModeChoice::kRandom);
  EXPECT_TRUE(defaults.backgrounds_dir.empty());
  EXPECT_EQ(ToJson(AugmentConfigFromJson(json::object(), "empty")), ToJson(defaults));
  EXPECT_EQ(ToJson(AugmentConfigFromJson(ToJson(defaults), "defaults")), ToJson(defaults));
}

TEST(AugmentConfig, EveryFieldRoundTrips) {
  AugmentConfig config;
  config.variants_per_frame = 7;
  config.tail_fraction = 0.25;
  config.backgrounds_dir = "/data/coco/val2017";
  config.blend_mode = BlendModeChoice::kMixed;
  config.mask_source = MaskSource::kBox;
  config.mask_dilation_px = 3;
  config.brightness_jitter = 0.05;
  config.contrast_jitter = 0.15;
  config.hue_jitter_deg = 12.5;
  config.saturation_jitter = 0.33;
  config.blur_probability = 0.6;
  config.blur_max_sigma_px = 2.25;
  config.noise_max_stddev = 1.5;
  config.seed = 123456789012345;
  config.image_format = "jpg";
  config.jpg_quality = 80;
  config.flush_every = 17;
  config.threads = 3;
  const json written = ToJson(config);
  const AugmentConfig read = AugmentConfigFromJson(written, "config.json");
  EXPECT_EQ(ToJson(read), written);
  EXPECT_EQ(read.mask_source, MaskSource::kBox);
  EXPECT_EQ(read.seed, 123456789012345);
  EXPECT_EQ(written.at("blend_mode"), "mixed");
  EXPECT_EQ(written.at("mask_source"), "bbox");
  // Every field is written, and each differs from its default (so each was read back).
  const json defaults = ToJson(AugmentConfig());
  EXPECT_EQ(written.size(), defaults.size());
  for (const auto& item : defaults.items()) {
    EXPECT_NE(written.at(item.key()), item.value()) << item.key();
  }
}

TEST(AugmentConfig, RejectsUnknownKeysBadNamesAndBadTypes) {
  EXPECT_THAT(
      InvalidArgumentMessage([] {
        AugmentConfigFromJson(json{{"variants_per_frame", 2}, {"blur_sigma", 1}}, "aug.json");
      }),
      HasSubstr("aug.json: unknown field \"blur_sigma\""));
  EXPECT_THAT(InvalidArgumentMessage([] {
                AugmentConfigFromJson(json{{"blend_mode", "poisson"}}, "aug.json");
              }),
              HasSubstr("field \"blend_mode\": blend mode \"poisson\" is not known; expected "
                        "\"normal\", \"mixed\" or \"random\""));
  EXPECT_THAT(InvalidArgumentMessage([] {
                AugmentConfigFromJson(json{{"mask_source", "visible"}}, "aug.json");
              }),
              HasSubstr("\"auto\", \"mask_visib\", \"mask\" or \"bbox\""));
  EXPECT_THAT(InvalidArgumentMessage([] {
                AugmentConfigFromJson(json{{"variants_per_frame", "4"}}, "aug.json");
              }),
              HasSubstr("field \"variants_per_frame\": expected an integer"));
  EXPECT_THAT(InvalidArgumentMessage([] {
                AugmentConfigFromJson(json{{"variants_per_frame", 0}}, "aug.json");
              }),
              HasSubstr("aug.json: AugmentConfig: variants_per_frame (0) must be in [1, 1000]"));
}

TEST(AugmentConfig, ValidateNamesTheFieldAndValue) {
  const std::vector<std::pair<std::string, std::function<void(AugmentConfig*)>>> cases = {
      {"variants_per_frame (1001)", [](AugmentConfig* c) { c->variants_per_frame = 1001; }},
      {"mask_dilation_px (-1)", [](AugmentConfig* c) { c->mask_dilation_px = -1; }},
      {"brightness_jitter (1.5)", [](AugmentConfig* c) { c->brightness_jitter = 1.5; }},
      {"contrast_jitter (1)", [](AugmentConfig* c) { c->contrast_jitter = 1.0; }},
      {"hue_jitter_deg (181)", [](AugmentConfig* c) { c->hue_jitter_deg = 181; }},
      {"saturation_jitter (-0.1)", [](AugmentConfig* c) { c->saturation_jitter = -0.1; }},
      {"blur_probability (nan)", [](AugmentConfig* c) { c->blur_probability = NAN; }},
      {"blur_max_sigma_px (21)", [](AugmentConfig* c) { c->blur_max_sigma_px = 21; }},
      {"noise_max_stddev (inf)", [](AugmentConfig* c) { c->noise_max_stddev = INFINITY; }},
      {"seed (-5)", [](AugmentConfig* c) { c->seed = -5; }},
      {"image_format (\"tiff\")", [](AugmentConfig* c) { c->image_format = "tiff"; }},
      {"jpg_quality (0)", [](AugmentConfig* c) { c->jpg_quality = 0; }},
      {"flush_every (0)", [](AugmentConfig* c) { c->flush_every = 0; }},
      {"threads (-2)", [](AugmentConfig* c) { c->threads = -2; }},
  };
  for (const auto& [expected, change] : cases) {
    AugmentConfig config;
    change(&config);
    EXPECT_THAT(InvalidArgumentMessage([&] { config.ValidateOrThrow(); }), HasSubstr(expected));
  }
}

// ---------------------------------------------------------------------------------------------
// AugmentDataset on a synthetic capture split

const cv::Size kImageSize(160, 120);
constexpr int kObjectSide = 30;

// The object's square in input image `image_id` (it moves from image to image).
cv::Rect ObjectRect(int image_id) {
  return cv::Rect(20 + 35 * image_id, 25 + 20 * image_id, kObjectSide, kObjectSide);
}

io::BopImageEntry LabelOf(int image_id) {
  io::BopImageEntry entry;
  entry.camera.K << 500.0, 0.0, 80.0, 0.0, 500.0, 60.0, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3 + 0.2 * image_id, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  entry.gt.push_back({1, geometry::RigidTransform(
                             R, Eigen::Vector3d(0.01 * image_id, -0.02, 0.6 + 0.05 * image_id))});
  const cv::Rect box = ObjectRect(image_id);
  io::BopGtInfo info;
  info.bbox_obj = info.bbox_visib = {box.x, box.y, box.width, box.height};
  info.px_count_all = info.px_count_valid = info.px_count_visib = box.area();
  info.visib_fract = 1.0;
  entry.gt_info = std::vector<io::BopGtInfo>{info};
  return entry;
}

// A capture split: scene 1 with images 0, 1, 2 and scene 4 with image 0; each image shows a
// textured square on the flat table, with mask/ and mask_visib/ files and full labels.
void WriteCaptureSplit(const fs::path& split_dir) {
  for (const auto& [scene_id, count] : std::vector<std::pair<int, int>>{{1, 3}, {4, 1}}) {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(split_dir, scene_id));
    for (int image_id = 0; image_id < count; ++image_id) {
      const cv::Rect box = ObjectRect(image_id);
      io::WriteImage(
          writer.RgbPath(image_id),
          CaptureImage(kImageSize, box, static_cast<uint64_t>(10 * scene_id + image_id)));
      io::WriteMask(writer.MaskPath(image_id, 0), RectMask(kImageSize, box));
      io::WriteMask(writer.MaskVisibPath(image_id, 0), RectMask(kImageSize, box));
      writer.AddImage(image_id, LabelOf(image_id));
    }
    writer.Flush();
  }
}

// Relative path -> contents of every file under `root`.
std::map<std::string, std::string> ReadTree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) {
      files[fs::relative(entry.path(), root).string()] = io::ReadFileToString(entry.path());
    }
  }
  return files;
}

// A fast config for tests: 2 variants, one thread.
AugmentConfig TestConfig() {
  AugmentConfig config;
  config.variants_per_frame = 2;
  config.threads = 1;
  return config;
}

core::ProgressOptions Quiet() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

// Clears core's interrupt flag when a test that set it ends, whatever happens.
struct InterruptGuard {
  ~InterruptGuard() { core::ClearInterrupt(); }
};

TEST(AugmentDataset, WritesVariantsWithTheInputsLabelsAndMasks) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  AugmentConfig config = TestConfig();
  config.variants_per_frame = 3;
  const AugmentSummary summary = AugmentDataset(dir / "train", dir / "aug", config, Quiet());
  EXPECT_EQ(summary.scenes, 2);
  EXPECT_EQ(summary.input_images, 4);
  EXPECT_EQ(summary.images_read, 4);
  EXPECT_EQ(summary.images_written, 12);
  EXPECT_EQ(summary.images_skipped, 0);
  EXPECT_TRUE(summary.failures.empty());
  EXPECT_FALSE(summary.interrupted);
  EXPECT_THAT(summary.Describe(), HasSubstr("wrote 12 images"));

  EXPECT_THAT(io::ListBopSceneIds(dir / "aug"), ElementsAre(1, 4));
  for (int scene_id : {1, 4}) {
    const io::BopScene input = io::ReadBopScene(io::BopSceneDir(dir / "train", scene_id));
    const io::BopScene output = io::ReadBopScene(io::BopSceneDir(dir / "aug", scene_id));
    EXPECT_EQ(output.size(), 3 * input.size());
    ASSERT_TRUE(output.has_gt_info());
    for (int image_id : input.image_ids()) {
      const io::BopImageEntry& in = input.image(image_id);
      for (int k = 0; k < 3; ++k) {
        const int output_id = 3 * image_id + k;
        SCOPED_TRACE("scene " + std::to_string(scene_id) + " output " + std::to_string(output_id));
        ASSERT_TRUE(output.HasImage(output_id));
        const io::BopImageEntry& out = output.image(output_id);
        EXPECT_EQ(out.camera.K, in.camera.K);
        EXPECT_EQ(out.camera.depth_scale_mm, in.camera.depth_scale_mm);
        ASSERT_EQ(out.gt.size(), in.gt.size());
        EXPECT_EQ(out.gt[0].obj_id, in.gt[0].obj_id);
        EXPECT_THAT(out.gt[0].X_CO, testing::IsNearTransform(in.gt[0].X_CO, kPoseAngleTolerance_rad,
                                                             kPoseTranslationTolerance_m));
        EXPECT_EQ(*out.gt_info, *in.gt_info);
        EXPECT_EQ(io::ReadFileToString(*output.FindMask(output_id, 0)),
                  io::ReadFileToString(*input.FindMask(image_id, 0)));
        EXPECT_EQ(io::ReadFileToString(*output.FindMaskVisib(output_id, 0)),
                  io::ReadFileToString(*input.FindMaskVisib(image_id, 0)));
        const cv::Mat rgb = io::ReadColorImage(*output.FindColorImage(output_id));
        EXPECT_EQ(rgb.size(), kImageSize);
      }
    }
  }
  const AugmentConfig written =
      AugmentConfigFromJson(io::ReadJsonFile(dir / "aug" / kAugmentConfigFile), kAugmentConfigFile);
  EXPECT_EQ(ToJson(written), ToJson(config));
}

TEST(AugmentDataset, TailFractionTakesTheViewsTrainingHoldsOut) {
  // The counts of training's validation split: floor, but one of a scene of two or more.
  EXPECT_EQ(HeldOutTailCount(100, 0.1), 10);
  EXPECT_EQ(HeldOutTailCount(9, 0.1), 1);
  EXPECT_EQ(HeldOutTailCount(1, 0.1), 0);
  EXPECT_EQ(HeldOutTailCount(5, 0.0), 0);
  EXPECT_EQ(HeldOutTailCount(5, 1.0), 5);
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  AugmentConfig config = TestConfig();
  config.variants_per_frame = 1;
  config.tail_fraction = 0.1;
  const AugmentSummary summary = AugmentDataset(dir / "train", dir / "aug", config, Quiet());
  // Scene 1 has three images: its last one is held out; scene 4's one image is not.
  EXPECT_EQ(summary.input_images, 1);
  EXPECT_EQ(summary.images_written, 1);
  const io::BopScene input = io::ReadBopScene(io::BopSceneDir(dir / "train", 1));
  ASSERT_EQ(input.size(), 3u);
  EXPECT_THAT(io::ReadBopScene(io::BopSceneDir(dir / "aug", 1)).image_ids(),
              ElementsAre(input.image_ids().back()));
  EXPECT_EQ(io::ReadBopScene(io::BopSceneDir(dir / "aug", 4)).size(), 0u);
  config.tail_fraction = 0.0;
  EXPECT_THROW(config.ValidateOrThrow(), std::invalid_argument);
}

// Normalised cross-correlation of two equally sized CV_8UC3 patches (all channels).
double Correlation(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat result;
  cv::matchTemplate(a, b, result, cv::TM_CCOEFF_NORMED);
  return result.at<float>(0, 0);
}

TEST(AugmentDataset, TheObjectStaysWhereTheLabelsSayAndTheBackgroundChanges) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  for (BlendModeChoice mode : {BlendModeChoice::kNormal, BlendModeChoice::kMixed}) {
    SCOPED_TRACE(BlendModeChoiceName(mode));
    AugmentConfig config = TestConfig();
    config.variants_per_frame = 4;
    config.blend_mode = mode;
    // Blur would decorrelate the one-pixel random texture by itself (tested in
    // PhotometricJitter); colour jitter and noise stay on.
    config.blur_probability = 0;
    const fs::path out_dir = dir / (std::string("aug_") + BlendModeChoiceName(mode));
    AugmentDataset(dir / "train", out_dir, config, Quiet());
    const io::BopScene input = io::ReadBopScene(io::BopSceneDir(dir / "train", 1));
    const io::BopScene output = io::ReadBopScene(io::BopSceneDir(out_dir, 1));
    for (const auto& [output_id, entry] : output.images()) {
      SCOPED_TRACE("output image " + std::to_string(output_id));
      const int image_id = output_id / 4;
      const io::BopBoxPx& box = (*entry.gt_info)[0].bbox_obj;
      const cv::Rect rect(box.x, box.y, box.width, box.height);
      const cv::Mat original = io::ReadColorImage(*input.FindColorImage(image_id));
      const cv::Mat augmented = io::ReadColorImage(*output.FindColorImage(output_id));
      // The object's texture is found at the labelled box, and not one or two pixels off: a
      // shift by one pixel decorrelates the random texture completely.
      const cv::Rect inner(rect.x + 2, rect.y + 2, rect.width - 4, rect.height - 4);
      const cv::Mat template_patch = original(inner);
      cv::Mat scores;
      cv::matchTemplate(
          augmented(cv::Rect(inner.x - 2, inner.y - 2, inner.width + 4, inner.height + 4)),
          template_patch, scores, cv::TM_CCOEFF_NORMED);
      cv::Point best;
      double best_score = 0;
      cv::minMaxLoc(scores, nullptr, &best_score, nullptr, &best);
      EXPECT_EQ(best, cv::Point(2, 2)) << "score " << best_score;
      // Colour jitter, noise and the smooth colour shift lower the correlation a little
      // (>= 0.87 seen); mixed gradients let strong background edges through the texture
      // (>= 0.52 seen). An unrelated patch scores ~0.
      EXPECT_GT(Correlation(augmented(inner), template_patch),
                mode == BlendModeChoice::kNormal ? 0.8 : 0.4);
      // Away from the object (beyond the dilation) the flat table is gone.
      const cv::Mat far_away = 255 - RectMask(kImageSize, rect, config.mask_dilation_px + 4);
      EXPECT_GT(MeanAbsDifference(augmented, original, far_away), 15.0);
    }
  }
}

TEST(AugmentDataset, ResumingAfterInterruptionsGivesTheFilesOfOneRun) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  const AugmentConfig config = TestConfig();
  AugmentDataset(dir / "train", dir / "once", config, Quiet());

  {
    InterruptGuard guard;
    // An interrupt that is already pending stops each run after one input image.
    core::RequestInterrupt();
    const AugmentSummary first = AugmentDataset(dir / "train", dir / "resumed", config, Quiet());
    EXPECT_TRUE(first.interrupted);
    EXPECT_EQ(first.images_written, 2);
    EXPECT_THAT(first.Describe(), HasSubstr("interrupted"));
    const AugmentSummary second = AugmentDataset(dir / "train", dir / "resumed", config, Quiet());
    EXPECT_TRUE(second.interrupted);
    EXPECT_EQ(second.images_written, 2);
    EXPECT_EQ(second.images_skipped, 2);
    EXPECT_EQ(second.images_read, 1);
  }
  const AugmentSummary last = AugmentDataset(dir / "train", dir / "resumed", config, Quiet());
  EXPECT_FALSE(last.interrupted);
  EXPECT_EQ(last.images_written, 4);
  EXPECT_EQ(last.images_skipped, 4);
  EXPECT_EQ(ReadTree(dir / "once"), ReadTree(dir / "resumed"));

  // Two threads and other checkpoints give the same images and labels too.
  AugmentConfig parallel = config;
  parallel.threads = 2;
  parallel.flush_every = 3;
  AugmentDataset(dir / "train", dir / "parallel", parallel, Quiet());
  std::map<std::string, std::string> once = ReadTree(dir / "once");
  std::map<std::string, std::string> threaded = ReadTree(dir / "parallel");
  once.erase(kAugmentConfigFile);
  threaded.erase(kAugmentConfigFile);
  EXPECT_EQ(once, threaded);

  // A complete output is skipped entirely.
  const AugmentSummary again = AugmentDataset(dir / "train", dir / "once", config, Quiet());
  EXPECT_EQ(again.images_read, 0);
  EXPECT_EQ(again.images_written, 0);
  EXPECT_EQ(again.images_skipped, 8);
}

TEST(AugmentDataset, ImagesWithoutMaskOrWithACorruptFileAreCountedNotDropped) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  const fs::path scene = io::BopSceneDir(dir / "train", 1);
  fs::remove(io::BopMaskPath(scene, 1, 0));
  fs::remove(io::BopMaskVisibPath(scene, 1, 0));
  io::WriteFileAtomically(io::BopRgbPath(scene, 2), "not a png at all");
  const AugmentSummary summary = AugmentDataset(dir / "train", dir / "aug", TestConfig(), Quiet());
  EXPECT_EQ(summary.images_read, 4);
  EXPECT_EQ(summary.images_written, 4);  // scene 1 image 0 and scene 4 image 0, 2 variants each
  ASSERT_EQ(summary.failures.size(), 2u);
  EXPECT_EQ(summary.FailureCount(AugmentFailureReason::kMissingMask), 1);
  EXPECT_EQ(summary.FailureCount(AugmentFailureReason::kUnreadableImage), 1);
  const AugmentFailure& missing = summary.failures[0];
  EXPECT_EQ(missing.scene_id, 1);
  EXPECT_EQ(missing.image_id, 1);
  EXPECT_THAT(missing.message, HasSubstr("scene 1, image 1"));
  EXPECT_THAT(missing.message, HasSubstr(io::BopMaskVisibPath(scene, 1, 0).string()));
  const AugmentFailure& corrupt = summary.failures[1];
  EXPECT_EQ(corrupt.image_id, 2);
  EXPECT_THAT(corrupt.message, HasSubstr(io::BopRgbPath(scene, 2).string()));
  EXPECT_THAT(summary.Describe(), HasSubstr("missing_mask 1"));
  const json report = ToJson(summary);
  EXPECT_EQ(report.at("failures_by_reason").at("unreadable_image"), 1);
  EXPECT_EQ(report.at("failures").size(), 2u);
  const io::BopScene output = io::ReadBopScene(io::BopSceneDir(dir / "aug", 1));
  EXPECT_THAT(output.image_ids(), ElementsAre(0, 1));

  // With the thesis' 2D boxes the image without mask files blends too (its outputs have no
  // masks to copy); the corrupt image still fails.
  AugmentConfig boxes = TestConfig();
  boxes.mask_source = MaskSource::kBox;
  const AugmentSummary with_boxes = AugmentDataset(dir / "train", dir / "aug_box", boxes, Quiet());
  EXPECT_EQ(with_boxes.images_written, 6);
  EXPECT_EQ(with_boxes.FailureCount(AugmentFailureReason::kUnreadableImage), 1);
  const io::BopScene boxed = io::ReadBopScene(io::BopSceneDir(dir / "aug_box", 1));
  EXPECT_THAT(boxed.image_ids(), ElementsAre(0, 1, 2, 3));
  EXPECT_FALSE(boxed.FindMask(2, 0).has_value());
}

TEST(AugmentDataset, EmptyOrMismatchedMasksAndMissingObjectsAreCounted) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  const fs::path scene = io::BopSceneDir(dir / "train", 1);
  io::WriteMask(io::BopMaskVisibPath(scene, 0, 0), cv::Mat::zeros(kImageSize, CV_8UC1));
  io::WriteMask(io::BopMaskPath(scene, 2, 0), cv::Mat::zeros(cv::Size(80, 60), CV_8UC1));
  AugmentConfig config = TestConfig();
  config.mask_source = MaskSource::kMask;  // image 0's full mask is fine, image 2's is not
  AugmentSummary summary = AugmentDataset(dir / "train", dir / "a", config, Quiet());
  EXPECT_EQ(summary.FailureCount(AugmentFailureReason::kMaskSizeMismatch), 1);
  EXPECT_EQ(summary.images_written, 6);
  config.mask_source = MaskSource::kMaskVisib;
  summary = AugmentDataset(dir / "train", dir / "b", config, Quiet());
  EXPECT_EQ(summary.FailureCount(AugmentFailureReason::kEmptyMask), 1);
  EXPECT_EQ(summary.failures[0].image_id, 0);
  EXPECT_EQ(summary.images_written, 6);

  // An image that lists no object has nothing to blend.
  {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(dir / "train", 7));
    io::WriteImage(writer.RgbPath(5), CaptureImage(kImageSize, ObjectRect(0), 1));
    io::BopImageEntry empty = LabelOf(0);
    empty.gt.clear();
    empty.gt_info->clear();
    writer.AddImage(5, empty);
    writer.Flush();
  }
  summary = AugmentDataset(dir / "train", dir / "c", TestConfig(), Quiet());
  EXPECT_EQ(summary.FailureCount(AugmentFailureReason::kNoGroundTruth), 1);
  EXPECT_THAT(summary.failures.back().message, HasSubstr("scene 7, image 5"));
}

TEST(AugmentDataset, UsesAFolderOfBackgrounds) {
  testing::TempDir dir;
  WriteCaptureSplit(dir / "train");
  const cv::Scalar magenta(255, 0, 255);
  io::WriteImage(dir / "backgrounds" / "magenta.png", cv::Mat(300, 400, CV_8UC3, magenta));
  AugmentConfig config = TestConfig();
  config.backgrounds_dir = (dir / "backgrounds").string();
  config.brightness_jitter = config.contrast_jitter = config.hue_jitter_deg = 0;
  config.saturation_jitter = config.blur_probability = config.noise_max_stddev = 0;
  config.image_format = "jpg";
  config.jpg_quality = 100;
  AugmentDataset(dir / "train", dir / "aug", config, Quiet());
  const io::BopScene output = io::ReadBopScene(io::BopSceneDir(dir / "aug", 1));
  const cv::Mat augmented = io::ReadColorImage(output.scene_dir() / "rgb" / "000002.jpg");
  const cv::Mat mask = io::ReadMask(*output.FindMask(2, 0));
  cv::Mat dilated;
  cv::dilate(
      mask, dilated,
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * config.mask_dilation_px + 1,
                                                            2 * config.mask_dilation_px + 1)));
  cv::Mat outside = cv::Mat::ones(kImageSize, CV_8UC1) * 255;
  outside(BlendRegion(dilated)).setTo(0);
  // JPEG at quality 100 keeps a flat colour within a few levels once 8 x 8 blocks (16 x 16
  // for subsampled chroma) no longer reach the blended region.
  EXPECT_LE(MaxAbsDifference(augmented, cv::Mat(kImageSize, CV_8UC3, magenta), Erode(outside, 16)),
            4.0);
}

TEST(AugmentDataset, RejectsBadInputAndOutputFolders) {
  testing::TempDir dir;
  fs::create_directories(dir / "empty");
  EXPECT_THAT(InvalidArgumentMessage(
                  [&] { AugmentDataset(dir / "empty", dir / "out", TestConfig(), Quiet()); }),
              HasSubstr("has no scenes"));
  EXPECT_THROW(AugmentDataset(dir / "missing", dir / "out", TestConfig(), Quiet()),
               std::invalid_argument);

  WriteCaptureSplit(dir / "train");
  EXPECT_THAT(InvalidArgumentMessage(
                  [&] { AugmentDataset(dir / "train", dir / "train", TestConfig(), Quiet()); }),
              HasSubstr("is the input folder"));

  AugmentConfig config = TestConfig();
  config.backgrounds_dir = (dir / "empty").string();
  try {
    AugmentDataset(dir / "train", dir / "out", config, Quiet());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("has no images"));
    EXPECT_THAT(error.what(), HasSubstr((dir / "empty").string()));
  }
  EXPECT_FALSE(fs::exists(dir / "out"));

  // Resuming with another config would mix two datasets.
  AugmentDataset(dir / "train", dir / "out", TestConfig(), Quiet());
  config = TestConfig();
  config.seed = 2;
  EXPECT_THAT(
      InvalidArgumentMessage([&] { AugmentDataset(dir / "train", dir / "out", config, Quiet()); }),
      HasSubstr("holds an augmentation made with other settings (seed: 1 then, now 2)"));
  // An existing BOP split that is not an augmentation output is not written into.
  EXPECT_THAT(
      InvalidArgumentMessage([&] { AugmentDataset(dir / "out", dir / "train", config, Quiet()); }),
      HasSubstr("holds no augment_config.json: it is not an augmentation"));

  config = TestConfig();
  config.variants_per_frame = 0;
  EXPECT_THROW(AugmentDataset(dir / "train", dir / "other", config, Quiet()),
               std::invalid_argument);
}

TEST(AugmentDataset, RejectsImageIdsThatOverflowTheBopIdRange) {
  testing::TempDir dir;
  io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(dir / "train", 0));
  const int image_id = 250000;  // * 4 variants + 3 > 999999
  const cv::Rect box(10, 10, 20, 20);
  io::WriteImage(writer.RgbPath(image_id), CaptureImage(kImageSize, box, 1));
  io::WriteMask(writer.MaskPath(image_id, 0), RectMask(kImageSize, box));
  writer.AddImage(image_id, LabelOf(0));
  writer.Flush();
  AugmentConfig config = TestConfig();
  config.variants_per_frame = 4;
  EXPECT_THAT(
      InvalidArgumentMessage([&] { AugmentDataset(dir / "train", dir / "out", config, Quiet()); }),
      HasSubstr("output image id 1000003"));
  config.variants_per_frame = 3;
  EXPECT_EQ(AugmentDataset(dir / "train", dir / "out3", config, Quiet()).images_written, 3);
}

}  // namespace
}  // namespace graspose::rigid
