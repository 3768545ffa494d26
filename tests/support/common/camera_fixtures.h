// Camera intrinsics for tests (header-only; include it from tests that link graspose::camera).
#pragma once

#include "graspose/camera/pinhole_camera.h"

namespace graspose::testing {

/// Distortion-free intrinsics of a `width` x `height` px image with square pixels: focal
/// length `f` and principal point (`cx`, `cy`), all in px.
inline camera::Intrinsics SquarePixels(int width, int height, double f, double cx, double cy) {
  camera::Intrinsics k;
  k.width_px = width;
  k.height_px = height;
  k.fx = f;
  k.fy = f;
  k.cx = cx;
  k.cy = cy;
  return k;
}

/// LINEMOD's camera (BOP lm/camera.json): 640 x 480 px, no distortion.
inline camera::Intrinsics LinemodCamera() {
  camera::Intrinsics intrinsics;
  intrinsics.width_px = 640;
  intrinsics.height_px = 480;
  intrinsics.fx = 572.4114;
  intrinsics.fy = 573.57043;
  intrinsics.cx = 325.2611;
  intrinsics.cy = 242.04899;
  return intrinsics;
}

}  // namespace graspose::testing
