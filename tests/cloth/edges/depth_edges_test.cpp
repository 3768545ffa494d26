// Depth band and edges (depth_edges.h) on synthetic depth: the band keeps the cloth, Canny
// finds its silhouette and a fold's step, the same at another distance, and bad input is a
// clear error.
#include "graspose/cloth/edges/depth_edges.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "support/common/error_messages.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

// A 60 x 80 px "cloth" at z m (a 4 cm step down its middle, like a fold) before a wall at 3 m.
cv::Mat SyntheticDepthMm(double z) {
  cv::Mat depth(200, 200, CV_16UC1, cv::Scalar(3000));
  const auto mm = [](double m) { return static_cast<uint16_t>(std::lround(m * 1000)); };
  depth(cv::Rect(60, 50, 30, 80)).setTo(mm(z));
  depth(cv::Rect(90, 50, 30, 80)).setTo(mm(z + 0.04));
  return depth;
}

TEST(ExtractDepthEdges, KeepsTheClothAndFindsItsSilhouetteAndAFold) {
  const DepthEdges edges = ExtractDepthEdges(SyntheticDepthMm(1.0), 1.0, DepthEdgeConfig{});
  EXPECT_EQ(cv::countNonZero(edges.band), 60 * 80);
  const auto near = [&](int x, int y) {
    for (const cv::Point& p : edges.pixels) {
      if (std::abs(p.x - x) <= 1 && std::abs(p.y - y) <= 1) return true;
    }
    return false;
  };
  EXPECT_TRUE(near(60, 90)) << "left silhouette";
  EXPECT_TRUE(near(119, 90)) << "right silhouette";
  EXPECT_TRUE(near(75, 50)) << "top";
  EXPECT_TRUE(near(90, 90)) << "the fold's step";
  EXPECT_FALSE(near(75, 90)) << "inside a flat part";
  EXPECT_EQ(static_cast<int>(edges.pixels.size()), cv::countNonZero(edges.edges));
}

TEST(ExtractDepthEdges, FindsTheSameEdgesAtAnotherDistance) {
  const DepthEdges near = ExtractDepthEdges(SyntheticDepthMm(1.0), 1.0, DepthEdgeConfig{});
  const DepthEdges far = ExtractDepthEdges(SyntheticDepthMm(2.0), 2.0, DepthEdgeConfig{});
  EXPECT_EQ(cv::countNonZero(near.edges != far.edges), 0);
}

TEST(ExtractDepthEdges, BadInputIsAClearError) {
  const DepthEdgeConfig config;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { ExtractDepthEdges(cv::Mat(10, 10, CV_8UC1, cv::Scalar(5)), 1.0, config); }),
              HasSubstr("8-bit grey; depth must be 16-bit"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { ExtractDepthEdges(cv::Mat(10, 10, CV_8UC3), 1.0, config); }),
              HasSubstr("8-bit colour"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                ExtractDepthEdges(cv::Mat(10, 10, CV_16UC1, cv::Scalar(0)), 1.0, config);
              }),
              HasSubstr("every pixel is 0"));
  cv::Mat nan(10, 10, CV_32FC1, cv::Scalar(1.0f));
  nan.at<float>(3, 4) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ExtractDepthEdges(nan, 1.0, config); }),
              HasSubstr("non-finite value at pixel (4, 3)"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { ExtractDepthEdges(SyntheticDepthMm(1.0), 2.2, config); }),
              HasSubstr("the depth band is empty"));
  const cv::Mat flat(50, 50, CV_16UC1, cv::Scalar(1000));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ExtractDepthEdges(flat, 1.0, config); }),
              HasSubstr("no edges"));
}

}  // namespace
}  // namespace graspose::cloth
