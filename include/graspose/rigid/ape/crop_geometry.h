// The crop geometry of the APE networks, shared by the training sampler (ape_data.h) and the
// estimator (ape_estimator.h) so that both cut, mask and read crops the same way: square
// windows around boxes or at the object's scale from its depth, crops of whole pixels, masks
// outside the box or the inscribed disc, the depth normalisation, the rotation frames, the
// heatmap-pixel mapping and the box encoding of the depth network. Torch-free.
//
// Pixels follow camera/pinhole_camera.h: pixel centres at integers, a pixel covering
// [c - 0.5, c + 0.5); boxes are edges in those coordinates.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/ape/ape_config.h"

namespace graspose::rigid {

/// A square window of an image (px, the pixel convention of camera/pinhole_camera.h): centre
/// and side. Crops are resized to crop_size_px; parts outside the image are black.
struct CropWindow {
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  double side_px = 1.0;

  /// Image point -> crop point for a crop resized to `crop_size` px.
  Eigen::Vector2d ImageToCrop(const Eigen::Vector2d& image_px, int crop_size) const;
  /// Crop point -> image point.
  Eigen::Vector2d CropToImage(const Eigen::Vector2d& crop_px, int crop_size) const;
  /// The same maps for boxes, whose edges follow geometry::Box2's convention (the image's left
  /// edge is x = 0) where points follow the pixel-centre one.
  geometry::Box2 BoxToCrop(const geometry::Box2& image_box, int crop_size) const;
  geometry::Box2 BoxToImage(const geometry::Box2& crop_box, int crop_size) const;
};

/// The window of side `context` x the longer side of `box`, centred on the box. Throws
/// std::invalid_argument for an empty box or context <= 0.
CropWindow CropAroundBox(const geometry::Box2& box, double context);

/// `window` moved to whole pixels: its left and top edges on pixel boundaries and its side a
/// whole number of pixels (>= 1), the centre moving by at most half a pixel. CropImage works
/// on such windows; use the rounded window for the geometry of what it cut.
CropWindow RoundToPixels(const CropWindow& window);

/// Cuts the image region `region` (whole pixels; may extend beyond the image, which is black
/// there) and resizes it to `size`: area averaging when shrinking, bilinear when enlarging,
/// nearest neighbour when `nearest` (for masks). Any image type.
cv::Mat ResizeRegion(const cv::Mat& image, const cv::Rect& region, cv::Size size, bool nearest);

/// ResizeRegion() of RoundToPixels(window) to crop_size x crop_size.
cv::Mat CropImage(const cv::Mat& image, const CropWindow& window, int crop_size,
                  bool nearest = false);

/// `crop` (cut with `window` and resized to its size) with every pixel outside the image box
/// `box` set to zero: the rotation network's input (ApeNetworkConfig::mask_outside_box).
cv::Mat MaskOutsideBox(const cv::Mat& crop, const CropWindow& window, const geometry::Box2& box);

/// Maps image pixels to the pixels of `region` resized to `size` (pixels as areas).
Eigen::Vector2d ImageToRegion(const Eigen::Vector2d& image_px, const cv::Rect& region,
                              cv::Size size);
/// The inverse of ImageToRegion().
Eigen::Vector2d RegionToImage(const Eigen::Vector2d& region_px, const cv::Rect& region,
                              cv::Size size);

/// The normalised depth target of the depth network (ape_config.h): Tz * side_px / f / D with
/// f = sqrt(fx fy) and D the object's diameter (m).
double NormalisedDepth(double tz_m, const CropWindow& window, const camera::Intrinsics& K,
                       double diameter_m);
/// Its inverse: Tz (m) from the network's normalised depth.
double DepthFromNormalised(double normalised, const CropWindow& window, const camera::Intrinsics& K,
                           double diameter_m);

/// The rotation network's window for RotationCrop::kDepth: centred on `centre_px`, with side
/// context x D f / Tz (the object's diameter D as seen at depth tz_m, f = sqrt(fx fy)),
/// clamped to [4, 4 x the image's longer side]. Its NormalisedDepth() is `context`. Throws
/// std::invalid_argument for a depth, diameter or context that is not positive.
CropWindow CropAtDepth(const Eigen::Vector2d& centre_px, double tz_m, const camera::Intrinsics& K,
                       double diameter_m, double context);

/// `crop` with every pixel whose centre lies farther than `radius_px` from the crop's centre
/// set to zero: the mask of a RotationCrop::kDepth crop (radius: half the crop's side).
cv::Mat MaskOutsideDisc(const cv::Mat& crop, double radius_px);

/// R_CV: the smallest rotation taking the camera's z axis onto the viewing ray through
/// `pixel` (distortion removed), the frame of RotationFrame::kViewingRay.
Eigen::Matrix3d ViewingRayRotation(const camera::PinholeCamera& camera,
                                   const Eigen::Vector2d& pixel);
/// The rotation target of the network: R_CO itself (kCamera) or R_CV^T R_CO (kViewingRay),
/// with V the ray frame of the crop centre.
Eigen::Matrix3d RotationTarget(RotationFrame frame, const Eigen::Matrix3d& R_CO,
                               const camera::PinholeCamera& camera,
                               const Eigen::Vector2d& crop_centre_px);
/// Its inverse: R_CO from the network's rotation.
Eigen::Matrix3d RotationFromTarget(RotationFrame frame, const Eigen::Matrix3d& R_target,
                                   const camera::PinholeCamera& camera,
                                   const Eigen::Vector2d& crop_centre_px);

/// A CV_8UC1 mask of `size`, 255 on the pixels the box touches (its edges rounded outwards),
/// clipped to the image; all 0 for a box outside it.
cv::Mat BoxMask(cv::Size size, const geometry::Box2& box);

/// `crop` with every pixel outside `box_in_crop` (crop pixels) set to zero.
cv::Mat MaskOutsideCropBox(const cv::Mat& crop, const geometry::Box2& box_in_crop);

/// Pixel coordinates of an input image -> those of its stride-4 heatmap (pixels as areas:
/// (xy + 0.5) / 4 - 0.5), and back.
Eigen::Vector2d InputToHeatmapPixels(const Eigen::Vector2d& xy);
Eigen::Vector2d HeatmapToInputPixels(const Eigen::Vector2d& xy);

/// A box in crop pixels (edges; crop of side `crop_size`) as the depth network's box outputs:
/// (centre x, centre y) minus the crop's centre, width, height, all over the crop side.
Eigen::Vector4d EncodeCropBox(const geometry::Box2& box_in_crop, int crop_size);
/// The inverse of EncodeCropBox(); the width and height are kept >= 1/64 of the crop side.
geometry::Box2 DecodeCropBox(const Eigen::Vector4d& encoded, int crop_size);

/// The 2D bound of the object's 3D box `box_O` seen at X_CO (px, Box2 edges), clipped to the
/// image; empty when a corner lies behind the camera.
geometry::Box2 ProjectedBox(const camera::PinholeCamera& camera, const geometry::Box3& box_O,
                            const geometry::RigidTransform& X_CO);

/// The depth (m) of the anchor `anchor_O` (a point of O) on the ray through `anchor_px` at
/// which the object's 3D box `box_O`, turned by R_CO, projects (ProjectedBox) to a box the
/// size of `box`: least squares in log width and log height, searched over [tz_min, tz_max]
/// (0 < tz_min < tz_max; `box` is clipped to the image as the projection is). The pose
/// networks' box outputs learn the box of their training labels: with `capture`'s labels
/// (masks that are the hull of the projected 3D box) the projected 3D box's bound, so with a
/// good rotation this reads the depth from the box and the object's known size. Boxes of
/// visible silhouettes (BOP datasets, occlusion) are smaller and read too far: train such
/// models with box_depth_weight 0. nullopt when the clipped box is empty or no depth in the
/// range keeps every corner in front of the camera.
std::optional<double> DepthFromBox(const camera::PinholeCamera& camera, const Eigen::Matrix3d& R_CO,
                                   const geometry::Box3& box_O, const Eigen::Vector3d& anchor_O,
                                   const Eigen::Vector2d& anchor_px, const geometry::Box2& box,
                                   double tz_min, double tz_max);

}  // namespace graspose::rigid
