// Training data of the APE pose network: which labelled images a BOP dataset offers for an
// object, and the sampler that turns a labelled image into one training sample (online background
// blending, crop and detector jitter, photometric jitter). Free of torch: samples are OpenCV images
// and numbers; ape_network.h stacks them into tensors.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/core/random.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/ape/crop_geometry.h"
#include "graspose/rigid/augment/backgrounds.h"

namespace graspose::rigid {

// ---------------------------------------------------------------------------------------------
// Labelled images

/// One labelled image of the object.
struct ApeImageRecord {
  int scene_id = 0;
  int image_id = 0;
  /// The colour image and the object's mask (mask_visib, mask, or none: then the 2D box is
  /// the blend region).
  std::filesystem::path rgb_path;
  std::optional<std::filesystem::path> mask_path;
  camera::Intrinsics intrinsics;
  /// The object's pose in the camera (m).
  geometry::RigidTransform X_CO;
  /// The object's 2D box in the image (px, clipped to the image): the visible box of
  /// scene_gt_info.json, else the projection of the object's 3D box.
  geometry::Box2 box;
};

/// The images of object `obj_id` in the BOP splits `split_dirs` (each holding scenes NNNNNN/):
/// every image with exactly one instance of the object whose box is non-empty and whose
/// colour image exists, in (split, scene, image) order. `box_O` is the object's 3D box, used
/// when a scene has no scene_gt_info.json. The image size is that of the scene's first colour
/// image (a BOP scene has one camera); ApeSampler checks every image against it. Throws
/// std::invalid_argument for a split that is not a folder or has no scenes (naming it) or bad
/// scene files, std::runtime_error for an unreadable first image.
std::vector<ApeImageRecord> ListApeImages(const std::vector<std::filesystem::path>& split_dirs,
                                          int obj_id, const geometry::Box3& box_O,
                                          MaskSource mask_source);

/// Splits `records` into training and validation: of each scene, the last val_fraction of its
/// images (at least one when val_fraction > 0 and the scene has two or more) go to validation.
void SplitTrainVal(const std::vector<ApeImageRecord>& records, double val_fraction,
                   std::vector<ApeImageRecord>* train, std::vector<ApeImageRecord>* val);

/// A fingerprint of the records (their paths, poses and boxes), to tell datasets apart in
/// model manifests.
std::string FingerprintRecords(const std::vector<ApeImageRecord>& records);

// ---------------------------------------------------------------------------------------------
// Samples

/// One training sample: the inputs of the four networks and their targets.
struct ApeSample {
  /// Detector input, detector_height_px x detector_width_px CV_8UC3 BGR.
  cv::Mat detector_image;
  /// Target box centre (x, y) and size (w, h) in detector-input pixels.
  Eigen::Vector2d detector_centre_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d detector_size_px = Eigen::Vector2d::Zero();
  /// The crop, crop_size_px square CV_8UC3 BGR, and the rotation network's crop (cut with
  /// rotation_window), masked unless mask_outside_box is false outside the box the estimator
  /// would have cut it around: centred, with the object's size, the object off centre by the
  /// window's jitter (the detector's error).
  cv::Mat crop;
  cv::Mat rotation_crop;
  /// The crop's window in the image (whole pixels).
  CropWindow window;
  /// The rotation crop's window: in training another jitter (ApeDataConfig::rotation_crop_*),
  /// otherwise `window`.
  CropWindow rotation_window;
  /// The object origin's image position in crop pixels (the position network's target), turned
  /// with the crop when a training crop is rolled (ApeDataConfig::crop_rotation_deg).
  Eigen::Vector2d origin_in_crop_px = Eigen::Vector2d::Zero();
  /// The object's 2D box in crop pixels (the depth network's box target; may extend beyond
  /// the crop). For a rolled crop, the box of the rolled object mask.
  geometry::Box2 box_in_crop;
  /// NormalisedDepth() of the object origin.
  double normalised_depth = 0.0;
  /// RotationTarget() of R_CO, times Rz(-roll) for a rolled training crop.
  Eigen::Matrix3d rotation_target = Eigen::Matrix3d::Identity();
};

/// Where `anchor` lies in the object frame (m): zero for kOrigin, the centre of `box_O` (the
/// object's 3D box in O) for kBoxCentre.
Eigen::Vector3d PoseAnchorInObject(PoseAnchor anchor, const geometry::Box3& box_O);

/// Makes samples from labelled images. Thread-safe: Make() may run on several threads; the
/// image cache fills under a lock.
class ApeSampler {
 public:
  /// `training`: random crop/detector/photometric jitter and blending; otherwise validation:
  /// the same draws for an index every time, from `seed`. `backgrounds` are those of the
  /// split (training or validation). The position and depth targets are those of the point
  /// `anchor_O` of the object frame (PoseAnchorInObject(network.anchor, box); zero: the
  /// origin). Throws std::invalid_argument for an invalid config or no records.
  ApeSampler(std::vector<ApeImageRecord> records, const ApeNetworkConfig& network,
             const ApeDataConfig& data, BackgroundSource backgrounds, double diameter_m,
             bool training, const Eigen::Vector3d& anchor_O = Eigen::Vector3d::Zero());
  ~ApeSampler();
  ApeSampler(const ApeSampler&) = delete;
  ApeSampler& operator=(const ApeSampler&) = delete;

  /// Reads every image into the cache now (when data.cache_images), with a progress bar.
  /// Throws std::runtime_error naming a file that does not decode.
  void Preload(const core::ProgressOptions& progress = {});

  /// The sample of record `index` drawn with `rng`. Throws std::runtime_error naming the file
  /// when an image or mask cannot be read, std::invalid_argument when the image's size
  /// differs from the record's intrinsics.
  ApeSample Make(int64_t index, core::Rng& rng) const;

  /// Number of records.
  int64_t size() const;
  /// The records.
  const std::vector<ApeImageRecord>& records() const;
  /// The anchor in the camera of record `index`'s image: X_CO anchor_O (m).
  Eigen::Vector3d AnchorInCamera(int64_t index) const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace graspose::rigid
