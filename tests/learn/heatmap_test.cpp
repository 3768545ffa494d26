#include "graspose/learn/heatmap.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "graspose/core/random.h"
#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::HasSubstr;

// The log-parabola fit is exact for a Gaussian; in float32 the logs of values near the peak
// carry ~1e-7 absolute error, which moves the vertex by ~1e-7 * sigma^2 px: 1e-3 px is ample.
// (The brief's bar is 0.05 px.)
constexpr double kExactFitTolerancePx = 1e-3;

TEST(RenderGaussianHeatmaps, ShapesValuesAndDtype) {
  const torch::Tensor centres = torch::tensor({3.0f, 2.0f, 10.25f, 7.5f}).reshape({2, 2});
  const torch::Tensor heatmaps = RenderGaussianHeatmaps(centres, 12, 16, 1.5);
  ASSERT_EQ(heatmaps.sizes(), (std::vector<int64_t>{2, 1, 12, 16}));
  EXPECT_EQ(heatmaps.scalar_type(), torch::kFloat32);
  // A centre on a pixel centre: value 1 there, symmetric neighbours. Row = y, column = x.
  EXPECT_FLOAT_EQ(heatmaps[0][0][2][3].item<float>(), 1.0f);
  EXPECT_FLOAT_EQ(heatmaps[0][0][2][4].item<float>(), heatmaps[0][0][2][2].item<float>());
  EXPECT_FLOAT_EQ(heatmaps[0][0][3][3].item<float>(), heatmaps[0][0][1][3].item<float>());
  // The closed form at an arbitrary pixel of the sub-pixel centre.
  const double dx = 12 - 10.25, dy = 5 - 7.5;
  EXPECT_NEAR(heatmaps[1][0][5][12].item<float>(), std::exp(-(dx * dx + dy * dy) / (2 * 1.5 * 1.5)),
              1e-6);
  EXPECT_LE(heatmaps.max().item<float>(), 1.0f);
  EXPECT_GE(heatmaps.min().item<float>(), 0.0f);

  const torch::Tensor keypoints = torch::zeros({3, 5, 2}, torch::kFloat64);
  const torch::Tensor many = RenderGaussianHeatmaps(keypoints, 4, 6, 1.0);
  EXPECT_EQ(many.sizes(), (std::vector<int64_t>{3, 5, 4, 6}));
  EXPECT_EQ(many.scalar_type(), torch::kFloat64);
}

TEST(RenderGaussianHeatmaps, CentresOutsideTheGridGiveTails) {
  const torch::Tensor far = RenderGaussianHeatmaps(torch::tensor({{-100.0f, -100.0f}}), 8, 8, 2.0);
  EXPECT_EQ(far.max().item<float>(), 0.0f);
  const torch::Tensor near = RenderGaussianHeatmaps(torch::tensor({{-1.0f, 3.0f}}), 8, 8, 2.0);
  EXPECT_NEAR(near[0][0][3][0].item<float>(), std::exp(-1.0 / 8.0), 1e-6);
}

TEST(RenderGaussianHeatmaps, RejectsBadArguments) {
  const torch::Tensor centres = torch::zeros({2, 2});
  EXPECT_THAT(
      LearnMessageOf<std::invalid_argument>([&] { RenderGaussianHeatmaps(centres, 8, 8, 0.0); }),
      HasSubstr("sigma_px (0)"));
  EXPECT_THROW(RenderGaussianHeatmaps(centres, 0, 8, 1.0), std::invalid_argument);
  EXPECT_THROW(RenderGaussianHeatmaps(torch::zeros({2, 3}), 8, 8, 1.0), std::invalid_argument);
  EXPECT_THROW(RenderGaussianHeatmaps(torch::zeros({2, 2}, torch::kInt64), 8, 8, 1.0),
               std::invalid_argument);
  EXPECT_THROW(RenderGaussianHeatmaps(torch::full({1, 2}, NAN), 8, 8, 1.0), std::invalid_argument);
}

TEST(SubpixelPeak, RecoversRandomSubpixelCentresOfRenderedGaussians) {
  core::Rng rng(1);
  constexpr int64_t kCount = 200;
  constexpr int64_t kHeight = 48, kWidth = 64;
  std::vector<float> centres;
  std::vector<double> sigmas;
  double worst = 0;
  for (int64_t i = 0; i < kCount; ++i) {
    // Away from the border by more than half a pixel, so the arg-max has both neighbours.
    const double x = rng.Uniform(1.0, kWidth - 2.0), y = rng.Uniform(1.0, kHeight - 2.0);
    const double sigma = rng.Uniform(0.8, 6.0);
    const torch::Tensor centre = torch::tensor({static_cast<float>(x), static_cast<float>(y)});
    const torch::Tensor heatmap =
        RenderGaussianHeatmaps(centre.reshape({1, 2}), kHeight, kWidth, sigma);
    const torch::Tensor peak = SubpixelPeak(heatmap);
    ASSERT_EQ(peak.sizes(), (std::vector<int64_t>{1, 2}));
    const double error = (peak[0] - centre).abs().max().item<double>();
    worst = std::max(worst, error);
    EXPECT_LT(error, kExactFitTolerancePx) << "centre (" << x << ", " << y << "), sigma " << sigma;
  }
  RecordProperty("worst_error_px", std::to_string(worst));
}

TEST(SubpixelPeak, NoisyGaussiansStayWithinATenthOfAPixel) {
  torch::manual_seed(2);
  core::Rng rng(2);
  for (int i = 0; i < 50; ++i) {
    const double x = rng.Uniform(5.0, 27.0), y = rng.Uniform(5.0, 27.0);
    const torch::Tensor centre = torch::tensor({static_cast<float>(x), static_cast<float>(y)});
    // A network-like prediction: a sigma 2 px Gaussian plus noise of 0.5% of the peak. The
    // vertex then moves by ~2 sqrt(2) * 0.005 / 0.88 = 0.016 px (1 sd), so 0.1 px is 6 sd.
    const torch::Tensor heatmap = RenderGaussianHeatmaps(centre.reshape({1, 2}), 32, 32, 2.0) +
                                  0.005f * torch::randn({1, 1, 32, 32});
    EXPECT_LT((SubpixelPeak(heatmap)[0] - centre).abs().max().item<double>(), 0.1);
  }
}

TEST(SubpixelPeak, NonPositiveNeighboursUseTheRawParabola) {
  // 2 G - 1.5 is negative one pixel away for sigma 0.7 (G = 0.36): no logarithm possible.
  const torch::Tensor centre = torch::tensor({{10.3f, 6.8f}});
  const torch::Tensor heatmap = 2.0f * RenderGaussianHeatmaps(centre, 16, 20, 0.7) - 1.5f;
  const torch::Tensor peak = SubpixelPeak(heatmap);
  ASSERT_TRUE(torch::isfinite(peak).all().item<bool>());
  EXPECT_LT((peak - centre).abs().max().item<double>(), 0.5);
  // The offset points towards the true centre from the arg-max pixel (10, 7).
  EXPECT_GT(peak[0][0].item<float>(), 10.0f);
  EXPECT_LT(peak[0][1].item<float>(), 7.0f);
}

TEST(SubpixelPeak, BordersAndFlatMapsGiveTheArgMaxPixel) {
  const torch::Tensor corner = RenderGaussianHeatmaps(torch::tensor({{0.0f, 0.0f}}), 8, 8, 1.0);
  EXPECT_TRUE(torch::equal(SubpixelPeak(corner), torch::tensor({{0.0f, 0.0f}})));
  // On the right border x keeps the pixel, y is still refined.
  const torch::Tensor edge = RenderGaussianHeatmaps(torch::tensor({{7.0f, 3.3f}}), 8, 8, 1.0);
  const torch::Tensor edge_peak = SubpixelPeak(edge);
  EXPECT_EQ(edge_peak[0][0].item<float>(), 7.0f);
  EXPECT_NEAR(edge_peak[0][1].item<float>(), 3.3f, kExactFitTolerancePx);
  // A flat map: the first pixel, no offset, nothing NaN.
  EXPECT_TRUE(torch::equal(SubpixelPeak(torch::zeros({1, 1, 5, 5})), torch::zeros({1, 2})));
  // A single row or column.
  const torch::Tensor row = RenderGaussianHeatmaps(torch::tensor({{4.4f, 0.0f}}), 1, 9, 1.0);
  EXPECT_NEAR(SubpixelPeak(row)[0][0].item<float>(), 4.4f, kExactFitTolerancePx);
}

TEST(FindHeatmapPeaks, SeveralKeypointsAndValues) {
  const torch::Tensor centres = torch::tensor({2.5f, 3.25f, 12.0f, 9.75f}).reshape({1, 2, 2});
  const torch::Tensor heatmaps = 0.5f * RenderGaussianHeatmaps(centres, 16, 16, 1.2);
  const HeatmapPeaks peaks = FindHeatmapPeaks(heatmaps);
  ASSERT_EQ(peaks.xy.sizes(), (std::vector<int64_t>{1, 2, 2}));
  ASSERT_EQ(peaks.value.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_LT((peaks.xy - centres).abs().max().item<double>(), kExactFitTolerancePx);
  EXPECT_FLOAT_EQ(peaks.value[0][1].item<float>(), heatmaps[0][1][10][12].item<float>());
}

TEST(ScalePixelCoordinates, RoundTripThroughAStrideFourHeatmap) {
  // An image point, mapped to a 1/4-resolution heatmap, rendered, found and mapped back.
  const torch::Tensor image_xy = torch::tensor({{101.3f, 57.8f}});
  const torch::Tensor heatmap_xy = ScalePixelCoordinates(image_xy, 0.25);
  EXPECT_NEAR(heatmap_xy[0][0].item<float>(), (101.3 + 0.5) / 4 - 0.5, 1e-5);
  const torch::Tensor heatmap = RenderGaussianHeatmaps(heatmap_xy, 40, 40, 1.5);
  const torch::Tensor back = ScalePixelCoordinates(SubpixelPeak(heatmap), 4.0);
  EXPECT_LT((back - image_xy).abs().max().item<double>(), 4 * kExactFitTolerancePx);
  EXPECT_THROW(ScalePixelCoordinates(image_xy, 0.0), std::invalid_argument);
}

TEST(SubpixelPeak, RejectsBadShapes) {
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                SubpixelPeak(torch::zeros({2, 3, 8, 8}));
              }),
              HasSubstr("[2, 3, 8, 8]"));
  EXPECT_THROW(SubpixelPeak(torch::zeros({8, 8})), std::invalid_argument);
  EXPECT_THROW(FindHeatmapPeaks(torch::zeros({1, 1, 0, 8})), std::invalid_argument);
  EXPECT_THROW(FindHeatmapPeaks(torch::zeros({1, 1, 4, 4}, torch::kInt32)), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::learn
