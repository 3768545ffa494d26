#include "graspose/sim/camera_view.h"

#include <Eigen/Geometry>
#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/sim/world.h"

namespace graspose::sim {
namespace {

using core::kPi;

// diag(1, -1, -1): flips y (down <-> up) and z (forward <-> backward). Its own inverse.
const Eigen::Matrix3d& OpenCvToMujocoFlip() {
  static const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  return flip;
}

}  // namespace

void CameraView::ValidateOrThrow() const {
  const camera::Intrinsics& k = camera.intrinsics();
  GRASPOSE_CHECK_ARG(std::abs(k.fx - k.fy) <= kFocalLengthRelativeTolerance * k.fy,
                     "CameraView: fx (" << k.fx << ") and fy (" << k.fy
                                        << ") must be equal: MuJoCo renders square pixels only");
  GRASPOSE_CHECK_ARG(k.distortion.IsZero(),
                     "CameraView: the distortion coefficients must be zero: MuJoCo cannot "
                     "render lens distortion (undistort the intrinsics first)");
  GRASPOSE_CHECK_ARG(
      std::isfinite(near_m) && near_m >= 0.0,
      "CameraView: near_m (" << near_m << ") must be a finite value >= 0 (0: default)");
  GRASPOSE_CHECK_ARG(
      std::isfinite(far_m) && far_m >= 0.0,
      "CameraView: far_m (" << far_m << ") must be a finite value >= 0 (0: default)");
  GRASPOSE_CHECK_ARG(
      near_m == 0.0 || far_m == 0.0 || far_m > near_m,
      "CameraView: far_m (" << far_m << ") must be greater than near_m (" << near_m << ")");
}

geometry::RigidTransform ToMujocoCameraFrame(const geometry::RigidTransform& X_WC) {
  return geometry::RigidTransform(X_WC.rotation() * OpenCvToMujocoFlip(), X_WC.translation());
}

geometry::RigidTransform FromMujocoCameraFrame(const geometry::RigidTransform& X_WCm) {
  return geometry::RigidTransform(X_WCm.rotation() * OpenCvToMujocoFlip(), X_WCm.translation());
}

double FovYDegFromFocalLength(double fy_px, int height_px) {
  GRASPOSE_CHECK_ARG(std::isfinite(fy_px) && fy_px > 0.0,
                     "fy (" << fy_px << ") must be a finite, positive value (px)");
  GRASPOSE_CHECK_ARG(height_px > 0, "height_px (" << height_px << ") must be positive");
  return 2.0 * std::atan(height_px / (2.0 * fy_px)) * 180.0 / kPi;
}

double FocalLengthFromFovY(double fov_y_deg, int height_px) {
  GRASPOSE_CHECK_ARG(std::isfinite(fov_y_deg) && fov_y_deg > 0.0 && fov_y_deg < 180.0,
                     "fov_y_deg (" << fov_y_deg << ") must lie in (0, 180) degrees");
  GRASPOSE_CHECK_ARG(height_px > 0, "height_px (" << height_px << ") must be positive");
  return height_px / (2.0 * std::tan(0.5 * fov_y_deg * kPi / 180.0));
}

camera::Intrinsics IntrinsicsFromFovY(double fov_y_deg, int width_px, int height_px) {
  GRASPOSE_CHECK_ARG(width_px > 0, "width_px (" << width_px << ") must be positive");
  camera::Intrinsics intrinsics;
  intrinsics.width_px = width_px;
  intrinsics.height_px = height_px;
  intrinsics.fy = FocalLengthFromFovY(fov_y_deg, height_px);
  intrinsics.fx = intrinsics.fy;
  intrinsics.cx = 0.5 * (width_px - 1);
  intrinsics.cy = 0.5 * (height_px - 1);
  return intrinsics;
}

CameraView ModelCameraView(const World& world, const std::string& camera_name, int width_px,
                           int height_px) {
  const double fov_y_deg = world.CameraFovYDeg(camera_name);
  return CameraView{camera::PinholeCamera(IntrinsicsFromFovY(fov_y_deg, width_px, height_px)),
                    world.X_WCamera(camera_name)};
}

geometry::RigidTransform LookAt(const Eigen::Vector3d& p_WC, const Eigen::Vector3d& p_WT,
                                const Eigen::Vector3d& up_W) {
  GRASPOSE_CHECK_ARG(p_WC.allFinite() && p_WT.allFinite() && up_W.allFinite(),
                     "LookAt: the camera position, target and up vector must be finite");
  const Eigen::Vector3d forward = p_WT - p_WC;
  GRASPOSE_CHECK_ARG(forward.norm() > 0.0, "LookAt: the camera position ("
                                               << p_WC.transpose()
                                               << ") must differ from the target");
  GRASPOSE_CHECK_ARG(up_W.norm() > 0.0, "LookAt: the up vector must not be zero");
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d right = z.cross(up_W.normalized());
  GRASPOSE_CHECK_ARG(right.norm() > 1e-9, "LookAt: the up vector ("
                                              << up_W.transpose()
                                              << ") must not be parallel to the viewing direction ("
                                              << z.transpose() << ")");
  const Eigen::Vector3d x = right.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R_WC;
  R_WC << x, y, z;
  return geometry::RigidTransform(R_WC, p_WC);
}

}  // namespace graspose::sim
