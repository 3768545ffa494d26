// The depth sensor model (depth_sensor.h): noise that grows with distance, the working range,
// missing and flying pixels at silhouettes, millimetres, determinism.
#include "graspose/cloth/world/depth_sensor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace graspose::cloth {
namespace {

// Standard deviation (m) of the readings of a flat plane at z (m), away from silhouettes.
double PlaneNoise(float z, const DepthSensorConfig& config) {
  const cv::Mat depth(100, 100, CV_32FC1, cv::Scalar(z));
  const cv::Mat reading = SimulateDepthSensor(depth, config, 3);
  cv::Mat metres;
  reading(cv::Rect(5, 5, 90, 90)).convertTo(metres, CV_64F, 1e-3);
  cv::Scalar mean, stddev;
  cv::meanStdDev(metres, mean, stddev);
  EXPECT_NEAR(mean[0], z, 0.001);
  return stddev[0];
}

TEST(SimulateDepthSensor, NoiseGrowsWithDistanceAsTheModelSays) {
  DepthSensorConfig config;
  const double at1 = PlaneNoise(1.0f, config);
  const double at3 = PlaneNoise(3.0f, config);
  // sigma(1) = 1.2 + 1.9 * 0.36 = 1.88 mm, sigma(3) = 14.0 mm; mm rounding adds ~0.3 mm.
  EXPECT_NEAR(at1, 0.00188, 0.0004);
  EXPECT_NEAR(at3, 0.0140, 0.0015);
}

TEST(SimulateDepthSensor, SilhouettesLosePixelsAndTheRangeIsKept) {
  cv::Mat depth(60, 60, CV_32FC1, cv::Scalar(0));
  depth(cv::Rect(20, 20, 20, 20)).setTo(1.0f);  // a square at 1 m on nothing
  depth.at<float>(0, 0) = 0.3f;                 // too near
  DepthSensorConfig config;
  config.edge_missing_probability = 1.0;
  config.edge_flying_probability = 0.0;
  const cv::Mat reading = SimulateDepthSensor(depth, config, 1);
  ASSERT_EQ(reading.type(), CV_16UC1);
  EXPECT_EQ(reading.at<uint16_t>(0, 0), 0);
  EXPECT_EQ(reading.at<uint16_t>(20, 30), 0) << "the square's border pixels are dropped";
  EXPECT_NEAR(reading.at<uint16_t>(30, 30), 1000, 10);
  EXPECT_EQ(cv::countNonZero(reading), 18 * 18);
}

TEST(SimulateDepthSensor, FlyingPixelsLieBetweenTheTwoSurfaces) {
  cv::Mat depth(40, 40, CV_32FC1, cv::Scalar(2.0f));
  depth(cv::Rect(10, 10, 20, 20)).setTo(1.0f);
  DepthSensorConfig config;
  config.noise_base_m = 0.0;
  config.noise_quadratic_per_m = 0.0;
  config.edge_missing_probability = 0.0;
  config.edge_flying_probability = 1.0;
  const cv::Mat reading = SimulateDepthSensor(depth, config, 2);
  int between = 0;
  for (int r = 10; r < 30; ++r) {
    const uint16_t v = reading.at<uint16_t>(r, 10);
    if (v > 1005 && v < 1995) ++between;
  }
  EXPECT_GT(between, 15);
  EXPECT_EQ(reading.at<uint16_t>(20, 20), 1000);
}

TEST(SimulateDepthSensor, IsTheSameForASeedAndRejectsOtherImages) {
  const cv::Mat depth(30, 30, CV_32FC1, cv::Scalar(1.2f));
  const DepthSensorConfig config;
  EXPECT_EQ(cv::norm(SimulateDepthSensor(depth, config, 5), SimulateDepthSensor(depth, config, 5),
                     cv::NORM_INF),
            0.0);
  EXPECT_GT(cv::norm(SimulateDepthSensor(depth, config, 5), SimulateDepthSensor(depth, config, 6),
                     cv::NORM_INF),
            0.0);
  EXPECT_THROW(SimulateDepthSensor(cv::Mat(4, 4, CV_8UC1), config, 1), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::cloth
