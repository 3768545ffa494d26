#include "graspose/camera/opencv_camera.h"

#include <array>

#include "graspose/core/error.h"

namespace graspose::camera {

cv::Mat CvCameraMatrix(const Intrinsics& intrinsics) {
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  K.at<double>(0, 0) = intrinsics.fx;
  K.at<double>(1, 1) = intrinsics.fy;
  K.at<double>(0, 2) = intrinsics.cx;
  K.at<double>(1, 2) = intrinsics.cy;
  return K;
}

cv::Mat CvDistortion(const Distortion& distortion, int count) {
  const bool rational = distortion.k4 != 0.0 || distortion.k5 != 0.0 || distortion.k6 != 0.0;
  if (count == 0) count = rational ? 8 : 5;
  GRASPOSE_CHECK_ARG(count == 5 || count == 8,
                     "CvDistortion: count (" << count << ") must be 0, 5 or 8");
  GRASPOSE_CHECK_ARG(count == 8 || !rational,
                     "CvDistortion: 5 coefficients would drop the rational part (k4 "
                         << distortion.k4 << ", k5 " << distortion.k5 << ", k6 " << distortion.k6
                         << ")");
  const std::array<double, 8> all = distortion.ToArray();
  cv::Mat coefficients(1, count, CV_64F);
  for (int i = 0; i < count; ++i) coefficients.at<double>(0, i) = all[static_cast<size_t>(i)];
  return coefficients;
}

}  // namespace graspose::camera
