// The pinhole camera in OpenCV's terms: K and the distortion coefficients as cv::Mat, for
// solvePnP, projectPoints, initUndistortRectifyMap and calibration files. The one place where
// graspose's Intrinsics become OpenCV matrices.
#pragma once

#include <opencv2/core/mat.hpp>

#include "graspose/camera/pinhole_camera.h"

namespace graspose::camera {

/// K = [fx 0 cx; 0 fy cy; 0 0 1] as a 3x3 CV_64F matrix.
cv::Mat CvCameraMatrix(const Intrinsics& intrinsics);

/// The distortion coefficients in OpenCV's order (k1 k2 p1 p2 k3 [k4 k5 k6]) as a 1 x count
/// CV_64F row. `count` 0 (the default) gives calibrateCamera's usual 5 unless the rational
/// part (k4, k5, k6) is used, then 8; 5 or 8 force that length. Throws std::invalid_argument
/// for another count, or 5 with a rational part (it would be lost).
cv::Mat CvDistortion(const Distortion& distortion, int count = 0);

}  // namespace graspose::camera
