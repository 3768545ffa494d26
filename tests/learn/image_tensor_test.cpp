// Images to tensors (image_tensor.h): BGR bytes to normalised RGB, and clear errors.
#include "graspose/learn/image_tensor.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <stdexcept>
#include <vector>

#include "support/common/error_messages.h"

namespace graspose::learn {
namespace {

using graspose::testing::MessageOf;
using ::testing::AllOf;
using ::testing::HasSubstr;

// float32 arithmetic on values of order 1.
constexpr double kFloatTolerance = 1e-5;
const c10::Device kCpu(c10::DeviceType::CPU);

double Scalar(const torch::Tensor& t) { return t.item<double>(); }

TEST(ImagesToTensor, ConvertsBgrToNormalisedRgb) {
  cv::Mat image(2, 3, CV_8UC3, cv::Scalar(0, 0, 0));
  image.at<cv::Vec3b>(1, 2) = cv::Vec3b(10, 128, 255);  // B, G, R.
  cv::Mat other(2, 3, CV_8UC3, cv::Scalar(51, 102, 204));
  const torch::Tensor t = ImagesToTensor({image, other}, kCpu);
  EXPECT_EQ(t.sizes(), (std::vector<int64_t>{2, 3, 2, 3}));
  EXPECT_EQ(t.scalar_type(), torch::kFloat32);
  const auto normalised = [](double v) { return (v / 255.0 - 0.5) / 0.25; };
  EXPECT_NEAR(Scalar(t[0][0][1][2]), normalised(255), kFloatTolerance);  // R = 2.
  EXPECT_NEAR(Scalar(t[0][1][1][2]), normalised(128), kFloatTolerance);
  EXPECT_NEAR(Scalar(t[0][2][1][2]), normalised(10), kFloatTolerance);
  EXPECT_NEAR(Scalar(t[0][0][0][0]), -2.0, kFloatTolerance);  // Black.
  EXPECT_NEAR(Scalar(t[1][0][0][1]), normalised(204), kFloatTolerance);
  EXPECT_NEAR(Scalar(t[1][2][1][0]), normalised(51), kFloatTolerance);
  // A view into a larger image (not continuous) reads its own pixels.
  cv::Mat big(5, 7, CV_8UC3, cv::Scalar(0, 0, 0));
  big.at<cv::Vec3b>(3, 4) = cv::Vec3b(1, 2, 255);
  const cv::Mat view = big(cv::Rect(2, 2, 3, 2));
  ASSERT_FALSE(view.isContinuous());
  const torch::Tensor v = ImagesToTensor({view}, kCpu);
  EXPECT_NEAR(Scalar(v[0][0][1][2]), 2.0, kFloatTolerance);
  EXPECT_NEAR(Scalar(v.sum()), Scalar(ImagesToTensor({view.clone()}, kCpu).sum()), 1e-4);
}

TEST(ImagesToTensor, RejectsMixedSizesTypesAndEmptyLists) {
  const cv::Mat a(4, 6, CV_8UC3, cv::Scalar::all(1));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&a] {
                ImagesToTensor({a, a, cv::Mat(4, 5, CV_8UC3)}, kCpu);
              }),
              AllOf(HasSubstr("image 2"), HasSubstr("5 x 4"), HasSubstr("6 x 4")));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&a] {
                ImagesToTensor({a, cv::Mat(4, 6, CV_8UC1)}, kCpu);
              }),
              HasSubstr("image 1"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ImagesToTensor({}, kCpu); }),
              HasSubstr("no images"));
}

}  // namespace
}  // namespace graspose::learn
