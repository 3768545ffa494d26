// A tiny synthetic BOP dataset for APE tests: a box with differently coloured faces seen at
// random poses by a small camera, with exact poses, masks and boxes, and a tiny network config
// that trains in seconds.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/core/progress.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/object/object.h"
#include "support/common/temp_dir.h"

namespace graspose::testing {

/// The synthetic object: a 10 x 6 x 4 cm box, obj_id 1, one grasp.
rigid::ObjectConfig SyntheticApeObject();

/// The camera of the synthetic images: 96 x 72 px, f = 110 px.
camera::Intrinsics SyntheticApeCamera();

/// Writes scene 000000 of `images` images (ids 0..n-1, seed-driven poses at 0.45-0.7 m) into
/// the split folder `split_dir` with rgb/, mask/, mask_visib/ and the three scene files, and
/// the object's models/models_info.json beside the split (in its parent folder).
void WriteSyntheticApeSplit(const std::filesystem::path& split_dir, int images, uint64_t seed);

/// A dataset laid out as BOP ships LINEMOD and LM-O, written by WriteSyntheticLinemodDataset:
/// root/models/models_info.json and obj_00000N.ply (mm, vertex colours, origin at the box's
/// centre), root/train/000001 and root/test/000002 with rgb/, scene_camera.json, scene_gt.json
/// and scene_gt_info.json but no masks; every image shows all three objects side by side.
struct SyntheticLinemod {
  /// The three objects (ids 1, 2, 3), boxes centred on their origin.
  static constexpr int kObjects = 3;
  /// Their sizes (m).
  static Eigen::Vector3d Size(int obj_id);
  /// The camera: 128 x 96 px, f = 120 px.
  static camera::Intrinsics Camera();
};

/// Writes the dataset of SyntheticLinemod into `root`, with `train_images` and `test_images`
/// images (seed-driven poses at 0.5-0.6 m).
void WriteSyntheticLinemodDataset(const std::filesystem::path& root, int train_images,
                                  int test_images, uint64_t seed);

/// A training config small enough for tests: crop 32 px, detector 64 x 48, ResNet-18 of base
/// width 4, hourglasses of 8 channels; `steps` steps of batch 4 on 1 thread and 1 worker.
rigid::ApeTrainConfig TinyApeTrainConfig(int64_t steps);

/// Progress options that print nothing.
inline core::ProgressOptions QuietProgress() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

/// A fixture whose suite shares one synthetic split of 16 images (seed 7), written once.
class SyntheticApeSplitTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    data_ = new TempDir();
    WriteSyntheticApeSplit(data_->path() / "train", 16, 7);
  }
  static void TearDownTestSuite() {
    delete data_;
    data_ = nullptr;
  }
  static std::filesystem::path Split() { return data_->path() / "train"; }
  inline static TempDir* data_ = nullptr;
};

}  // namespace graspose::testing
