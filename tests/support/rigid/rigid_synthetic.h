// Synthetic board images for rigid-pipeline tests (header-only; include it from tests that link
// graspose::rigid): a fiducial board's texture warped into a pinhole image at a known pose X_CB,
// camera poses aimed at the board, sensor noise, and the OpenCV tutorial's boards.
//
//   const SyntheticBoardTexture texture = MakeBoardTexture(board);
//   cv::Mat image = RenderBoard(texture, SyntheticIntrinsics(), X_CB);
//   AddNoise(2.0, seed, &image);
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/board/board.h"
#include "support/common/camera_fixtures.h"

namespace graspose::testing {

/// A distortion-free camera of `width` x `height` px with focal length `f` (px) and the
/// principal point at the image centre.
inline camera::Intrinsics SyntheticIntrinsics(int width = 640, int height = 480, double f = 600.0) {
  return SquarePixels(width, height, f, (width - 1) / 2.0, (height - 1) / 2.0);
}

/// The OpenCV aruco tutorial's 5 x 7 grid board: 40 mm markers 10 mm apart, DICT_6X6_250.
inline rigid::BoardConfig TutorialGridBoard() {
  rigid::BoardConfig board;
  board.type = rigid::BoardType::kGrid;
  board.markers_x = 5;
  board.markers_y = 7;
  board.marker_length_m = 0.04;
  board.marker_separation_m = 0.01;
  board.dictionary = "DICT_6X6_250";
  return board;
}

/// The OpenCV aruco tutorial's 5 x 7 ChArUco board: 40 mm squares, 20 mm markers, DICT_6X6_250.
inline rigid::BoardConfig TutorialCharucoBoard() {
  rigid::BoardConfig board;
  board.type = rigid::BoardType::kCharuco;
  board.squares_x = 5;
  board.squares_y = 7;
  board.square_length_m = 0.04;
  board.marker_length_m = 0.02;
  board.dictionary = "DICT_6X6_250";
  return board;
}

/// The board's texture, the scales that map it to board metres (px/m in x and y), and its
/// margin (m).
struct SyntheticBoardTexture {
  cv::Mat image;
  double scale_x, scale_y, margin_m;
};

/// The texture of `board` at 4000 px/m with a 15 mm margin.
inline SyntheticBoardTexture MakeBoardTexture(const rigid::BoardConfig& board) {
  // 4000 px/m keeps the texture finer than the 3x supersampled image at the nearest distance.
  constexpr double kPxPerM = 4000.0;
  constexpr double kMarginM = 0.015;
  SyntheticBoardTexture texture{rigid::BoardTexture(board, kPxPerM, kMarginM), 0, 0, kMarginM};
  const Eigen::Vector2d size = rigid::BoardSize(board) + Eigen::Vector2d::Constant(2 * kMarginM);
  texture.scale_x = texture.image.cols / size.x();
  texture.scale_y = texture.image.rows / size.y();
  return texture;
}

/// Renders the board seen by a distortion-free camera at X_CB: the texture is warped into a
/// 3x supersampled image through the exact plane homography, then area-averaged down, which is
/// what a sensor integrating light over its pixels does. Background: mid grey. CV_8UC1.
inline cv::Mat RenderBoard(const SyntheticBoardTexture& texture, const camera::Intrinsics& in,
                           const geometry::RigidTransform& X_CB) {
  constexpr int kSupersample = 3;
  // Pixel centres: high-res pixel i covers low-res coordinate (i + 0.5) / k - 0.5.
  Eigen::Matrix3d K_high;
  K_high << kSupersample * in.fx, 0, kSupersample * (in.cx + 0.5) - 0.5, 0, kSupersample * in.fy,
      kSupersample * (in.cy + 0.5) - 0.5, 0, 0, 1;
  // Texture pixel (u, v) -> board (x, y, 1).
  Eigen::Matrix3d A;
  A << 1.0 / texture.scale_x, 0, 0.5 / texture.scale_x - texture.margin_m, 0, 1.0 / texture.scale_y,
      0.5 / texture.scale_y - texture.margin_m, 0, 0, 1;
  Eigen::Matrix3d plane;
  plane << X_CB.rotation().col(0), X_CB.rotation().col(1), X_CB.translation();
  const Eigen::Matrix3d H = K_high * plane * A;
  cv::Mat H_cv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) H_cv.at<double>(r, c) = H(r, c);
  }
  cv::Mat high;
  cv::warpPerspective(texture.image, high, H_cv,
                      cv::Size(in.width_px * kSupersample, in.height_px * kSupersample),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(128));
  cv::Mat image;
  cv::resize(high, image, cv::Size(in.width_px, in.height_px), 0, 0, cv::INTER_AREA);
  return image;
}

/// RenderBoard() through `camera`'s intrinsics (its distortion is ignored).
inline cv::Mat RenderBoard(const SyntheticBoardTexture& texture,
                           const camera::PinholeCamera& camera,
                           const geometry::RigidTransform& X_CB) {
  return RenderBoard(texture, camera.intrinsics(), X_CB);
}

/// Renders through a camera with lens distortion: every (2x supersampled) pixel's ray is
/// undistorted and intersected with the board plane, and the texture is sampled there.
inline cv::Mat RenderBoardDistorted(const SyntheticBoardTexture& texture,
                                    const camera::PinholeCamera& camera,
                                    const geometry::RigidTransform& X_CB) {
  constexpr int kSupersample = 2;
  const int width = camera.width_px() * kSupersample;
  const int height = camera.height_px() * kSupersample;
  cv::Mat map_x(height, width, CV_32F), map_y(height, width, CV_32F);
  const geometry::RigidTransform X_BC = X_CB.inverse();
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const Eigen::Vector2d pixel((c + 0.5) / kSupersample - 0.5, (r + 0.5) / kSupersample - 0.5);
      const Eigen::Vector3d ray_B = X_BC.rotation() * camera.Unproject(pixel);
      const Eigen::Vector3d& origin_B = X_BC.translation();
      float u = -1.0f, v = -1.0f;
      if (ray_B.z() * origin_B.z() < 0.0) {
        const Eigen::Vector3d p_B = origin_B - origin_B.z() / ray_B.z() * ray_B;
        u = static_cast<float>((p_B.x() + texture.margin_m) * texture.scale_x - 0.5);
        v = static_cast<float>((p_B.y() + texture.margin_m) * texture.scale_y - 0.5);
      }
      map_x.at<float>(r, c) = u;
      map_y.at<float>(r, c) = v;
    }
  }
  cv::Mat high;
  cv::remap(texture.image, high, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(128));
  cv::Mat image;
  cv::resize(high, image, cv::Size(camera.width_px(), camera.height_px()), 0, 0, cv::INTER_AREA);
  return image;
}

/// X_CB of the camera at `distance_m` from the board point `target_B`, its optical axis
/// `tilt_deg` from the board normal towards azimuth `azimuth_deg` (in B), rolled by `roll_deg`
/// about the optical axis.
inline geometry::RigidTransform CameraLookingAtBoard(const Eigen::Vector3d& target_B,
                                                     double distance_m, double tilt_deg,
                                                     double azimuth_deg, double roll_deg) {
  constexpr double kRadToDeg = 180.0 / M_PI;
  const double tilt = tilt_deg / kRadToDeg;
  const double azimuth = azimuth_deg / kRadToDeg;
  // The camera sits on the printed side, z_B < 0.
  const Eigen::Vector3d direction(std::sin(tilt) * std::cos(azimuth),
                                  std::sin(tilt) * std::sin(azimuth), -std::cos(tilt));
  const Eigen::Vector3d p_BC = target_B + distance_m * direction;
  const Eigen::Vector3d forward = -direction;
  // Image "down" roughly along board +y (the board appears upright), then rolled.
  Eigen::Vector3d right = Eigen::Vector3d(0, 1, 0).cross(forward);
  if (right.norm() < 1e-6) right = Eigen::Vector3d(1, 0, 0);
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d R_BC;
  R_BC << right, down, forward;
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(roll_deg / kRadToDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return geometry::RigidTransform(R_BC * roll, p_BC).inverse();
}

/// Adds seeded Gaussian noise of `sigma` grey levels to a CV_8U `image` (saturating).
inline void AddNoise(double sigma, uint64_t seed, cv::Mat* image) {
  cv::RNG rng(seed);
  cv::Mat noise(image->size(), CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat noisy;
  image->convertTo(noisy, CV_32F);
  noisy += noise;
  noisy.convertTo(*image, CV_8U);
}

}  // namespace graspose::testing
