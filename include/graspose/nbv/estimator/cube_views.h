// Rendered views of the cube, the pose estimator's training data (thesis 5.2.1: "a simple pose
// regressor" trained on images of the object; any estimator works).
//
// View i of a set seeded `seed`: a scenario of SampleScenario(world, MixSeed(seed) ^ i) with
// i % 3 occluders, the camera at a random viewpoint round the cube (RandomView's ranges, the
// cube as the centre), aimed at a point within aim_jitter_m of the cube's centre so that the
// cube is not always in the middle; the arm is put there by IK (views it cannot reach, or
// reaches only through something, are skipped and counted). Stored per view: the wrist
// camera's RGB image resized to image_px x image_px, the cube's rotation in the camera frame
// R_CO (OpenCV camera frame, the cube's frame of arm_world.h), the visible fraction and red
// fraction of its surface (reward.h), and the scenario seed.
//
// Folder layout: cube_views.json (the config and counts) and shard_NNNN.bin, shard_size views
// each ("GPCV1": count, image size, then per view the image bytes, 9 doubles of R_CO
// row-major, 2 doubles of fractions, the seed), each written atomically; a rerun resumes at the
// first missing shard.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graspose/core/progress.h"
#include "graspose/nbv/policy/baselines.h"
#include "graspose/nbv/world/arm_world.h"

namespace graspose::nbv {

struct CubeViewsConfig {
  /// Views to keep, in [1, 1000000]. Default 4000.
  int views = 4000;
  /// Side of the stored images (px), in [16, 256]. Default 64.
  int image_px = 64;
  /// Seed of the scenarios and viewpoints, in [0, 2^63).
  uint64_t seed = 1;
  /// Where the camera goes round the cube.
  RandomViewRanges ranges;
  /// The aim's offset from the cube's centre (m), in [0, 0.1]. Default 0.03.
  double aim_jitter_m = 0.03;
  /// Views per shard file, in [1, 100000]. Default 500.
  int shard_size = 500;
  /// The world (its occluders field is ignored: views cycle through 0, 1, 2).
  ArmWorldConfig world;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, CubeViewsConfig& config);
nlohmann::json ToJson(const CubeViewsConfig& config);
CubeViewsConfig CubeViewsConfigFromJson(const nlohmann::json& json, const std::string& source);

/// One view.
struct CubeView {
  cv::Mat image;  ///< CV_8UC3 BGR, image_px square
  Eigen::Matrix3d R_CO = Eigen::Matrix3d::Identity();
  double visible_fraction = 0.0;
  double red_fraction = 0.0;
  uint64_t scenario_seed = 0;
};

struct CubeViewsSummary {
  int views = 0;
  /// Views made by this run (the rest were on disk).
  int views_this_run = 0;
  /// Viewpoints skipped: out of reach, or reached only through an object.
  int unreachable = 0;
  int colliding = 0;
  /// Views that show none of the cube (occluded or out of the image).
  int cube_hidden = 0;
  double seconds = 0.0;
  bool interrupted = false;
};
nlohmann::json ToJson(const CubeViewsSummary& summary);

/// Renders the views into `dir` (a run folder: the config is frozen in cube_views_config.json;
/// another config is refused). Stops after the shard under way on an interrupt.
CubeViewsSummary GenerateCubeViews(const CubeViewsConfig& config, const std::filesystem::path& dir,
                                   const core::ProgressOptions& progress);

/// Every view of a complete folder, in order. Throws std::runtime_error naming the file when a
/// shard is missing or malformed.
std::vector<CubeView> ReadCubeViews(const std::filesystem::path& dir);

}  // namespace graspose::nbv
