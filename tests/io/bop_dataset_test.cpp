#include "graspose/io/bop_dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "support/common/camera_fixtures.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using geometry::RigidTransform;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::MessageOf;
using json = nlohmann::json;

// Writing a pose and reading it back goes through mm text with round-trip digits and an SVD
// projection of an already orthonormal matrix: both lose a few ulps (~1e-16), far below these.
constexpr double kRoundTripTranslationTolerance_m = 1e-9;
constexpr double kRoundTripAngleTolerance_rad = 1e-9;
// A projected rotation is orthonormal to double precision (a few ulps per entry).
constexpr double kOrthonormalityTolerance = 1e-12;
// LINEMOD stores rotations with 6-8 decimals: the nearest rotation moves each entry by about
// the rounding error (5e-7) or less; 1e-5 leaves margin and still catches a wrong projection.
constexpr double kSixDecimalEntryTolerance = 1e-5;
// mm -> m of values such as -105.3577515: one rounding of a division.
constexpr double kMillimetreConversionTolerance_m = 1e-15;

double AngleBetween(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  // AngleAxis goes through a quaternion and atan2: accurate for tiny angles, unlike acos.
  return Eigen::AngleAxisd(R_a.transpose() * R_b).angle();
}

void ExpectPosesNear(const RigidTransform& expected, const RigidTransform& actual,
                     const std::string& what) {
  EXPECT_LE(AngleBetween(expected.rotation(), actual.rotation()), kRoundTripAngleTolerance_rad)
      << what;
  EXPECT_LE((expected.translation() - actual.translation()).norm(),
            kRoundTripTranslationTolerance_m)
      << what;
}

Eigen::Matrix3d RandomRotation(core::Rng& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  q.normalize();
  return q.toRotationMatrix();
}

RigidTransform RandomPose(core::Rng& rng) {
  const Eigen::Vector3d p(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(0.2, 3.0));
  return RigidTransform(RandomRotation(rng), p);
}

// Rotations that stress the text round trip and the projection: identity, exactly pi, just
// below pi, tiny angles, and axis-aligned quarter turns (entries exactly 0 and +-1).
std::vector<RigidTransform> EdgeCasePoses() {
  const auto about = [](double angle, const Eigen::Vector3d& axis) {
    return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  };
  return {
      RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1)),
      RigidTransform(about(M_PI, Eigen::Vector3d::UnitX()), Eigen::Vector3d(0.1, -0.2, 0.7)),
      RigidTransform(about(M_PI - 1e-7, Eigen::Vector3d(1, 2, 3)), Eigen::Vector3d(1e-6, 0, 5)),
      RigidTransform(about(1e-8, Eigen::Vector3d(0, 1, 1)), Eigen::Vector3d(-3, 4, 12.5)),
      RigidTransform(about(M_PI / 2, Eigen::Vector3d::UnitZ()), Eigen::Vector3d(0, 0, 0)),
  };
}

BopCameraEntry RandomCamera(core::Rng& rng, bool with_pose) {
  BopCameraEntry camera;
  camera.K << rng.Uniform(300, 1200), 0.0, rng.Uniform(200, 400), 0.0, rng.Uniform(300, 1200),
      rng.Uniform(150, 300), 0.0, 0.0, 1.0;
  camera.depth_scale_mm = rng.Bernoulli(0.5) ? 1.0 : 0.1;
  if (with_pose) camera.X_CW = RandomPose(rng);
  if (rng.Bernoulli(0.3)) camera.view_level = static_cast<int>(rng.UniformInt(0, 3));
  return camera;
}

BopGtInfo RandomGtInfo(core::Rng& rng) {
  BopGtInfo info;
  info.bbox_obj = {
      static_cast<int>(rng.UniformInt(-20, 600)), static_cast<int>(rng.UniformInt(-20, 400)),
      static_cast<int>(rng.UniformInt(1, 200)), static_cast<int>(rng.UniformInt(1, 200))};
  info.bbox_visib = rng.Bernoulli(0.2) ? BopBoxPx{} : info.bbox_obj;
  info.px_count_all = static_cast<int>(rng.UniformInt(0, 40000));
  info.px_count_valid = static_cast<int>(rng.UniformInt(0, info.px_count_all));
  info.px_count_visib = static_cast<int>(rng.UniformInt(0, info.px_count_all));
  info.visib_fract =
      info.px_count_all == 0 ? 0.0 : static_cast<double>(info.px_count_visib) / info.px_count_all;
  return info;
}

// A scene of `count` images with ids 0, 3, 6, ... (gaps on purpose), 0-4 instances each.
std::map<int, BopImageEntry> RandomImages(uint64_t seed, int count, bool with_gt_info) {
  core::Rng rng(seed);
  const std::vector<RigidTransform> edge_cases = EdgeCasePoses();
  size_t next_edge_case = 0;
  std::map<int, BopImageEntry> images;
  for (int i = 0; i < count; ++i) {
    BopImageEntry image;
    image.camera = RandomCamera(rng, /*with_pose=*/i % 2 == 0);
    const int instances = static_cast<int>(rng.UniformInt(0, 4));
    for (int k = 0; k < instances; ++k) {
      BopGtEntry gt;
      gt.obj_id = static_cast<int>(rng.UniformInt(1, 30));
      gt.X_CO = next_edge_case < edge_cases.size() ? edge_cases[next_edge_case++] : RandomPose(rng);
      image.gt.push_back(gt);
    }
    if (with_gt_info) {
      image.gt_info.emplace();
      for (int k = 0; k < instances; ++k) image.gt_info->push_back(RandomGtInfo(rng));
    }
    images.emplace(3 * i, std::move(image));
  }
  return images;
}

void ExpectImagesEqual(const std::map<int, BopImageEntry>& expected,
                       const std::map<int, BopImageEntry>& actual) {
  ASSERT_EQ(expected.size(), actual.size());
  for (const auto& [image_id, want] : expected) {
    ASSERT_EQ(actual.count(image_id), 1u) << "image " << image_id;
    const BopImageEntry& got = actual.at(image_id);
    const std::string what = "image " + std::to_string(image_id);
    // Numbers are written with round-trip digits: K and depth_scale come back bit-exact.
    EXPECT_EQ(want.camera.K, got.camera.K) << what;
    EXPECT_EQ(want.camera.depth_scale_mm, got.camera.depth_scale_mm) << what;
    EXPECT_EQ(want.camera.view_level, got.camera.view_level) << what;
    ASSERT_EQ(want.camera.X_CW.has_value(), got.camera.X_CW.has_value()) << what;
    if (want.camera.X_CW) {
      ExpectPosesNear(*want.camera.X_CW, *got.camera.X_CW, what + " X_CW");
    }
    ASSERT_EQ(want.gt.size(), got.gt.size()) << what;
    for (size_t k = 0; k < want.gt.size(); ++k) {
      EXPECT_EQ(want.gt[k].obj_id, got.gt[k].obj_id) << what;
      ExpectPosesNear(want.gt[k].X_CO, got.gt[k].X_CO, what + " gt " + std::to_string(k));
    }
    ASSERT_EQ(want.gt_info.has_value(), got.gt_info.has_value()) << what;
    if (want.gt_info) {
      EXPECT_EQ(*want.gt_info, *got.gt_info) << what;
    }
  }
}

void WriteScene(const fs::path& scene_dir, const std::map<int, BopImageEntry>& images) {
  BopSceneWriter writer = BopSceneWriter::Create(scene_dir);
  for (const auto& [image_id, image] : images) writer.AddImage(image_id, image);
  writer.Flush();
}

// LINEMOD test scene 1, image 0, in the published format: 6-8 decimal rotations, translations in
// mm, integer-valued numbers written either way, extra keys that older releases carry.
constexpr const char* kLinemodSceneCamera = R"({
  "0": {"cam_K": [572.4114, 0.0, 325.2611, 0.0, 573.57043, 242.04899, 0.0, 0.0, 1.0], "depth_scale": 1.0},
  "1": {"cam_K": [572.4114, 0, 325.2611, 0, 573.57043, 242.04899, 0, 0, 1], "depth_scale": 1, "elev": 45, "mode": 0}
})";
constexpr const char* kLinemodSceneGt = R"({
  "0": [{"cam_R_m2c": [0.0963063, 0.99404401, 0.0510079, 0.57332098, -0.0135081, -0.81922001, -0.81365103, 0.10814, -0.57120699], "cam_t_m2c": [-105.3577515, -117.52119142, 1014.8770132], "obj_id": 1}],
  "1": [{"cam_R_m2c": [1, 0, 0, 0, 1, 0, 0, 0, 1], "cam_t_m2c": [0, 0, 1000], "obj_id": 1, "obj_bb": [244, 150, 44, 58]},
        {"cam_R_m2c": [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0], "cam_t_m2c": [10.5, -3.25, 800.0], "obj_id": 5}]
})";
constexpr const char* kLinemodSceneGtInfo = R"({
  "0": [{"bbox_obj": [244, 150, 44, 58], "bbox_visib": [244, 150, 44, 58], "px_count_all": 1875, "px_count_valid": 1875, "px_count_visib": 1875, "visib_fract": 1.0}],
  "1": [{"bbox_obj": [300, 200, 50, 60], "bbox_visib": [300, 200, 40, 60], "px_count_all": 2000, "px_count_valid": 1990, "px_count_visib": 1500, "visib_fract": 0.75},
        {"bbox_obj": [-1, -1, -1, -1], "bbox_visib": [-1, -1, -1, -1], "px_count_all": 0, "px_count_valid": 0, "px_count_visib": 0, "visib_fract": 0}]
})";

// ---------------------------------------------------------------------------------------------

TEST(BopIdString, PadsToSixDigitsAndChecksTheRange) {
  EXPECT_EQ(BopIdString(0), "000000");
  EXPECT_EQ(BopIdString(42), "000042");
  EXPECT_EQ(BopIdString(999999), "999999");
  EXPECT_THROW(BopIdString(-1), std::invalid_argument);
  EXPECT_THROW(BopIdString(1000000), std::invalid_argument);
}

TEST(BopPaths, FollowTheFormat) {
  const fs::path scene = "/data/lm/test/000002";
  EXPECT_EQ(BopRgbPath(scene, 7), scene / "rgb" / "000007.png");
  EXPECT_EQ(BopRgbPath(scene, 7, ".jpg"), scene / "rgb" / "000007.jpg");
  EXPECT_EQ(BopDepthPath(scene, 12), scene / "depth" / "000012.png");
  EXPECT_EQ(BopMaskPath(scene, 12, 3), scene / "mask" / "000012_000003.png");
  EXPECT_EQ(BopMaskVisibPath(scene, 12, 0), scene / "mask_visib" / "000012_000000.png");
  EXPECT_EQ(BopSceneDir("/data/lm/test", 2), scene);
  EXPECT_THROW(BopRgbPath(scene, 7, ".bmp"), std::invalid_argument);
  EXPECT_THROW(BopMaskPath(scene, 7, -1), std::invalid_argument);
}

TEST(BopSceneWriter, WriteThenReadRoundTripsSeededRandomScenes) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    testing::TempDir dir;
    const fs::path scene_dir = BopSceneDir(dir / "train", 5);
    const auto images = RandomImages(seed, 25, /*with_gt_info=*/true);
    WriteScene(scene_dir, images);
    const BopScene scene = ReadBopScene(scene_dir);
    EXPECT_EQ(scene.scene_id(), 5);
    EXPECT_TRUE(scene.has_gt());
    EXPECT_TRUE(scene.has_gt_info());
    ExpectImagesEqual(images, scene.images());
    // No temporary files are left beside the three scene files.
    int files = 0;
    for ([[maybe_unused]] const auto& entry : fs::directory_iterator(scene_dir)) ++files;
    EXPECT_EQ(files, 3);
  }
}

TEST(BopSceneWriter, ReadRotationsAreExactlyOrthonormal) {
  testing::TempDir dir;
  const fs::path scene_dir = dir / "000001";
  const auto images = RandomImages(11, 10, false);
  WriteScene(scene_dir, images);
  const BopScene scene = ReadBopScene(scene_dir);
  for (const auto& [image_id, image] : scene.images()) {
    for (const BopGtEntry& gt : image.gt) {
      const Eigen::Matrix3d& R = gt.X_CO.rotation();
      EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
                kOrthonormalityTolerance);
      EXPECT_NEAR(R.determinant(), 1.0, kOrthonormalityTolerance);
    }
  }
}

TEST(BopSceneWriter, WritesBopToolkitStyleFilesInNumericImageOrder) {
  testing::TempDir dir;
  const fs::path scene_dir = dir / "000001";
  BopSceneWriter writer = BopSceneWriter::Create(scene_dir);
  BopImageEntry image;
  image.camera.K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  image.gt.push_back({3, RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0, 1))});
  writer.AddImage(10, image);
  writer.AddImage(2, image);
  writer.Flush();
  const std::string gt_text = ReadFileToString(scene_dir / "scene_gt.json");
  // One image per line, ids in numeric (not lexicographic) order, translation in mm.
  EXPECT_EQ(gt_text,
            "{\n"
            "  \"2\": [{\"cam_R_m2c\":[1.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,1.0],"
            "\"cam_t_m2c\":[100.0,0.0,1000.0],\"obj_id\":3}],\n"
            "  \"10\": [{\"cam_R_m2c\":[1.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,1.0],"
            "\"cam_t_m2c\":[100.0,0.0,1000.0],\"obj_id\":3}]\n"
            "}\n");
  const std::string camera_text = ReadFileToString(scene_dir / "scene_camera.json");
  EXPECT_THAT(camera_text,
              HasSubstr("\"2\": {\"cam_K\":[500.0,0.0,320.0,0.0,500.0,240.0,0.0,0.0,1.0],"
                        "\"depth_scale\":1.0}"));
  // No gt_info was given: no scene_gt_info.json.
  EXPECT_FALSE(fs::exists(scene_dir / "scene_gt_info.json"));
  const BopScene scene = ReadBopScene(scene_dir);
  EXPECT_FALSE(scene.has_gt_info());
  EXPECT_THAT(scene.image_ids(), ElementsAre(2, 10));
}

TEST(BopSceneWriter, EmptySceneRoundTrips) {
  testing::TempDir dir;
  BopSceneWriter writer = BopSceneWriter::Create(dir / "000000");
  EXPECT_EQ(writer.NextImageId(), 0);
  writer.Flush();
  EXPECT_EQ(ReadFileToString(dir / "000000" / "scene_gt.json"), "{}\n");
  EXPECT_EQ(ReadBopScene(dir / "000000").size(), 0u);
}

TEST(BopSceneWriter, AppendingAfterReopenEqualsWritingAllAtOnce) {
  testing::TempDir dir;
  const auto images = RandomImages(7, 12, /*with_gt_info=*/true);
  const fs::path all_at_once = dir / "a" / "000003";
  const fs::path resumed = dir / "b" / "000003";
  WriteScene(all_at_once, images);

  {
    BopSceneWriter writer = BopSceneWriter::Create(resumed);
    int added = 0;
    for (const auto& [image_id, image] : images) {
      if (added++ == 6) break;
      writer.AddImage(image_id, image);
      // A checkpoint after every other image, as a capture would after each batch.
      if (added % 2 == 0) writer.Flush();
    }
  }  // the job stops here
  BopSceneWriter writer = BopSceneWriter::OpenForAppend(resumed);
  ASSERT_EQ(writer.size(), 6u);
  const int first_missing = std::next(images.begin(), 6)->first;
  EXPECT_EQ(writer.NextImageId(), std::next(images.begin(), 5)->first + 1);
  EXPECT_FALSE(writer.HasImage(first_missing));
  EXPECT_FALSE(writer.has_unflushed_images());
  for (const auto& [image_id, image] : images) {
    if (!writer.HasImage(image_id)) writer.AddImage(image_id, image);
  }
  writer.Flush();

  for (const char* file : {"scene_camera.json", "scene_gt.json", "scene_gt_info.json"}) {
    EXPECT_EQ(ReadFileToString(all_at_once / file), ReadFileToString(resumed / file)) << file;
  }
  ExpectImagesEqual(images, ReadBopScene(resumed).images());
}

TEST(BopSceneWriter, UnflushedImagesAreNotOnDisk) {
  testing::TempDir dir;
  const auto images = RandomImages(8, 4, false);
  BopSceneWriter writer = BopSceneWriter::Create(dir / "000001");
  auto it = images.begin();
  writer.AddImage(it->first, it->second);
  writer.Flush();
  ++it;
  writer.AddImage(it->first, it->second);
  EXPECT_TRUE(writer.has_unflushed_images());
  EXPECT_EQ(ReadBopScene(dir / "000001").size(), 1u);
  writer.Flush();
  EXPECT_FALSE(writer.has_unflushed_images());
  EXPECT_EQ(ReadBopScene(dir / "000001").size(), 2u);
}

TEST(BopSceneWriter, OpenForAppendRecoversFromAnInterruptedFlush) {
  // Flush() renames scene_gt_info.json, scene_gt.json, then scene_camera.json. A flush of seven
  // images that died after the first or the second rename leaves ground truth for images 6, 7
  // that scene_camera.json does not list.
  for (const std::vector<std::string>& renamed :
       {std::vector<std::string>{"scene_gt_info.json"},
        std::vector<std::string>{"scene_gt_info.json", "scene_gt.json"}}) {
    SCOPED_TRACE("renamed before the interruption: " + std::to_string(renamed.size()));
    testing::TempDir dir;
    const auto images = RandomImages(9, 8, /*with_gt_info=*/true);
    const fs::path scene_dir = dir / "x" / "000001";
    const fs::path more = dir / "y" / "000001";
    WriteScene(scene_dir, {images.begin(), std::next(images.begin(), 5)});
    WriteScene(more, {images.begin(), std::next(images.begin(), 7)});
    for (const std::string& file : renamed) {
      fs::copy_file(more / file, scene_dir / file, fs::copy_options::overwrite_existing);
    }

    const int sixth_id = std::next(images.begin(), 5)->first;
    const std::string newer = renamed.back();
    EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadBopScene(scene_dir); }),
                HasSubstr(newer + ": image " + std::to_string(sixth_id) + " has no entry in"));

    BopSceneWriter writer = BopSceneWriter::OpenForAppend(scene_dir);
    EXPECT_EQ(writer.size(), 5u);
    for (const auto& [image_id, image] : images) {
      if (!writer.HasImage(image_id)) writer.AddImage(image_id, image);
    }
    writer.Flush();
    ExpectImagesEqual(images, ReadBopScene(scene_dir).images());
  }
}

TEST(BopSceneWriter, RecoversFromAnInterruptedFirstFlush) {
  testing::TempDir dir;
  const fs::path scene_dir = dir / "000001";
  // The first flush died before scene_camera.json existed: only ground truth is on disk.
  WriteScene(dir / "other" / "000001", RandomImages(5, 3, /*with_gt_info=*/true));
  fs::create_directories(scene_dir);
  for (const char* file : {"scene_gt_info.json", "scene_gt.json"}) {
    fs::copy_file(dir / "other" / "000001" / file, scene_dir / file);
  }
  BopSceneWriter writer = BopSceneWriter::OpenForAppend(scene_dir);
  EXPECT_EQ(writer.size(), 0u);
  // The job is rerun without gt_info: the orphaned scene_gt_info.json must go.
  const auto images = RandomImages(6, 2, /*with_gt_info=*/false);
  for (const auto& [image_id, image] : images) writer.AddImage(image_id, image);
  writer.Flush();
  EXPECT_FALSE(fs::exists(scene_dir / "scene_gt_info.json"));
  ExpectImagesEqual(images, ReadBopScene(scene_dir).images());
}

TEST(BopSceneWriter, AppendingToAPublishedSceneKeepsItsTextUnchanged) {
  testing::TempDir dir;
  const fs::path scene_dir = dir / "test" / "000001";
  WriteFileAtomically(scene_dir / "scene_camera.json", kLinemodSceneCamera);
  WriteFileAtomically(scene_dir / "scene_gt.json", kLinemodSceneGt);
  WriteFileAtomically(scene_dir / "scene_gt_info.json", kLinemodSceneGtInfo);
  BopSceneWriter writer = BopSceneWriter::OpenForAppend(scene_dir);
  ASSERT_EQ(writer.size(), 2u);
  EXPECT_EQ(writer.NextImageId(), 2);
  BopImageEntry image = writer.images().at(0);
  writer.AddImage(2, image);
  writer.Flush();
  // The 6-8 decimal rotation is not re-rounded, the extra keys of the older release are kept,
  // and the new image gets the projected rotation with round-trip digits.
  const std::string gt_text = ReadFileToString(scene_dir / "scene_gt.json");
  EXPECT_THAT(gt_text, HasSubstr("\"0\": [{\"cam_R_m2c\":[0.0963063,0.99404401,0.0510079,"));
  EXPECT_THAT(gt_text, HasSubstr("\"obj_bb\":[244,150,44,58]"));
  EXPECT_THAT(ReadFileToString(scene_dir / "scene_camera.json"), HasSubstr("\"elev\":45"));
  const BopScene scene = ReadBopScene(scene_dir);
  ASSERT_EQ(scene.size(), 3u);
  ExpectPosesNear(scene.image(0).gt[0].X_CO, scene.image(2).gt[0].X_CO, "appended copy");
}

TEST(BopSceneWriter, OpenForAppendOfANewFolderStartsEmpty) {
  testing::TempDir dir;
  BopSceneWriter writer = BopSceneWriter::OpenForAppend(dir / "split" / "000004");
  EXPECT_EQ(writer.size(), 0u);
  EXPECT_EQ(writer.scene_id(), 4);
  EXPECT_TRUE(fs::is_directory(dir / "split" / "000004"));
}

TEST(BopSceneWriter, RejectsMisuse) {
  testing::TempDir dir;
  const fs::path scene_dir = dir / "000001";
  const auto images = RandomImages(4, 3, /*with_gt_info=*/true);
  WriteScene(scene_dir, images);
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { BopSceneWriter::Create(scene_dir); }),
              HasSubstr("already has scene_camera.json; use BopSceneWriter::OpenForAppend"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { BopSceneWriter::Create(dir / "scene1"); }),
              HasSubstr("the folder name must be the scene id in 6 digits"));

  BopSceneWriter writer = BopSceneWriter::OpenForAppend(scene_dir);
  const BopImageEntry& image = images.begin()->second;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { writer.AddImage(images.begin()->first, image); }),
      HasSubstr("was already added"));
  EXPECT_THROW(writer.AddImage(-1, image), std::invalid_argument);
  EXPECT_THROW(writer.AddImage(1000000, image), std::invalid_argument);

  BopImageEntry no_info = image;
  no_info.gt_info.reset();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { writer.AddImage(100, no_info); }),
              HasSubstr("image 100: has no gt_info, but the scene's images do"));

  BopImageEntry short_info = image;
  short_info.gt.push_back(image.gt.empty() ? BopGtEntry{} : image.gt.front());
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { writer.AddImage(101, short_info); }),
              HasSubstr("image 101: gt_info has"));

  BopImageEntry bad_camera = image;
  bad_camera.camera.K(1, 1) = -5;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { writer.AddImage(102, bad_camera); }),
              HasSubstr("image 102: cam_K has fx"));

  BopImageEntry bad_object = image;
  bad_object.gt_info.emplace(1);
  bad_object.gt = {BopGtEntry{}};
  bad_object.gt[0].obj_id = -2;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { writer.AddImage(103, bad_object); }),
              HasSubstr("obj_id (-2)"));
  EXPECT_EQ(writer.size(), images.size());  // nothing bad was added
}

TEST(BopSceneWriter, PathHelpersCreateTheFolders) {
  testing::TempDir dir;
  BopSceneWriter writer = BopSceneWriter::Create(dir / "000001");
  const fs::path rgb = writer.RgbPath(5, ".jpg");
  EXPECT_EQ(rgb, dir / "000001" / "rgb" / "000005.jpg");
  EXPECT_TRUE(fs::is_directory(rgb.parent_path()));
  EXPECT_TRUE(fs::is_directory(writer.DepthPath(5).parent_path()));
  EXPECT_TRUE(fs::is_directory(writer.MaskPath(5, 0).parent_path()));
  EXPECT_EQ(writer.MaskVisibPath(5, 2), dir / "000001" / "mask_visib" / "000005_000002.png");
  EXPECT_TRUE(fs::is_directory(dir / "000001" / "mask_visib"));
}

// ---------------------------------------------------------------------------------------------
// Files as another writer (bop_toolkit, LINEMOD's release) produces them.

fs::path WriteLinemodScene(const fs::path& split_dir) {
  const fs::path scene_dir = split_dir / "000001";
  WriteFileAtomically(scene_dir / "scene_camera.json", kLinemodSceneCamera);
  WriteFileAtomically(scene_dir / "scene_gt.json", kLinemodSceneGt);
  WriteFileAtomically(scene_dir / "scene_gt_info.json", kLinemodSceneGtInfo);
  return scene_dir;
}

TEST(ReadBopScene, LoadsALinemodSceneAsPublished) {
  testing::TempDir dir;
  const fs::path scene_dir = WriteLinemodScene(dir / "test");
  const BopScene scene = ReadBopScene(scene_dir);
  EXPECT_EQ(scene.scene_id(), 1);
  ASSERT_THAT(scene.image_ids(), ElementsAre(0, 1));

  const BopImageEntry& image = scene.image(0);
  Eigen::Matrix3d K_expected;
  K_expected << 572.4114, 0.0, 325.2611, 0.0, 573.57043, 242.04899, 0.0, 0.0, 1.0;
  EXPECT_EQ(image.camera.K, K_expected);
  EXPECT_EQ(image.camera.depth_scale_mm, 1.0);
  EXPECT_FALSE(image.camera.X_CW.has_value());
  EXPECT_EQ(scene.image(1).camera.K, K_expected);  // integers written as 0 and 1

  ASSERT_EQ(image.gt.size(), 1u);
  EXPECT_EQ(image.gt[0].obj_id, 1);
  Eigen::Matrix3d R_file;
  R_file << 0.0963063, 0.99404401, 0.0510079, 0.57332098, -0.0135081, -0.81922001, -0.81365103,
      0.10814, -0.57120699;
  const Eigen::Matrix3d& R = image.gt[0].X_CO.rotation();
  // Projected onto SO(3) ...
  EXPECT_LE((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            kOrthonormalityTolerance);
  EXPECT_NEAR(R.determinant(), 1.0, kOrthonormalityTolerance);
  // ... the file's matrix was not (it has 6-8 decimals) ...
  EXPECT_GT((R_file.transpose() * R_file - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
            kOrthonormalityTolerance);
  // ... and the projection is the nearest rotation, U V^T of the file's SVD.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R_file, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R_nearest = svd.matrixU() * svd.matrixV().transpose();
  EXPECT_LE((R - R_nearest).cwiseAbs().maxCoeff(), kOrthonormalityTolerance);
  EXPECT_LE((R - R_file).cwiseAbs().maxCoeff(), kSixDecimalEntryTolerance);
  // Translation in metres.
  EXPECT_NEAR(image.gt[0].X_CO.translation().x(), -0.1053577515, kMillimetreConversionTolerance_m);
  EXPECT_NEAR(image.gt[0].X_CO.translation().y(), -0.11752119142, kMillimetreConversionTolerance_m);
  EXPECT_NEAR(image.gt[0].X_CO.translation().z(), 1.0148770132, kMillimetreConversionTolerance_m);

  const BopImageEntry& second = scene.image(1);
  ASSERT_EQ(second.gt.size(), 2u);
  EXPECT_EQ(second.gt[1].obj_id, 5);
  EXPECT_EQ(second.gt[1].X_CO.translation(), Eigen::Vector3d(0.0105, -0.00325, 0.8));
  Eigen::Matrix3d R_quarter_turn;
  R_quarter_turn << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LE((second.gt[1].X_CO.rotation() - R_quarter_turn).cwiseAbs().maxCoeff(),
            kOrthonormalityTolerance);

  ASSERT_TRUE(scene.has_gt_info());
  ASSERT_TRUE(second.gt_info.has_value());
  ASSERT_EQ(second.gt_info->size(), 2u);
  EXPECT_EQ((*second.gt_info)[0].bbox_visib, (BopBoxPx{300, 200, 40, 60}));
  EXPECT_EQ((*second.gt_info)[0].px_count_valid, 1990);
  EXPECT_EQ((*second.gt_info)[0].visib_fract, 0.75);
  EXPECT_EQ((*second.gt_info)[1].bbox_obj, BopBoxPx{});
}

TEST(ReadBopScene, FindsImagesOfEitherExtensionAndToleratesMissingOnes) {
  testing::TempDir dir;
  const fs::path scene_dir = WriteLinemodScene(dir / "test");
  WriteFileAtomically(scene_dir / "rgb" / "000000.png", "png");
  WriteFileAtomically(scene_dir / "rgb" / "000001.jpg", "jpg");
  WriteFileAtomically(scene_dir / "depth" / "000000.png", "depth");
  WriteFileAtomically(scene_dir / "mask_visib" / "000001_000001.png", "mask");
  const BopScene scene = ReadBopScene(scene_dir);
  EXPECT_EQ(scene.FindColorImage(0), scene_dir / "rgb" / "000000.png");
  EXPECT_EQ(scene.FindColorImage(1), scene_dir / "rgb" / "000001.jpg");
  EXPECT_EQ(scene.FindColorImage(2), std::nullopt);
  EXPECT_EQ(scene.FindDepthImage(0), scene_dir / "depth" / "000000.png");
  EXPECT_EQ(scene.FindDepthImage(1), std::nullopt);
  EXPECT_EQ(scene.FindMaskVisib(1, 1), scene_dir / "mask_visib" / "000001_000001.png");
  EXPECT_EQ(scene.FindMask(1, 1), std::nullopt);
}

TEST(ReadBopScene, GtInfoAndGtAreOptional) {
  testing::TempDir dir;
  const fs::path scene_dir = WriteLinemodScene(dir / "test");
  fs::remove(scene_dir / "scene_gt_info.json");
  BopScene scene = ReadBopScene(scene_dir);
  EXPECT_TRUE(scene.has_gt());
  EXPECT_FALSE(scene.has_gt_info());
  EXPECT_FALSE(scene.image(0).gt_info.has_value());
  EXPECT_EQ(scene.image(1).gt.size(), 2u);

  // A test split with private ground truth has only scene_camera.json.
  fs::remove(scene_dir / "scene_gt.json");
  scene = ReadBopScene(scene_dir);
  EXPECT_FALSE(scene.has_gt());
  EXPECT_TRUE(scene.image(1).gt.empty());
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { scene.image(7); }),
              HasSubstr("has no image 7"));
}

TEST(ReadBopScene, AcceptsARotationAtTheDeviationLimitAndRejectsOneBeyond) {
  // A uniformly scaled rotation s R: R^T R - I = (s^2 - 1) I and det - 1 = s^3 - 1, so the
  // deviation is s^3 - 1 ~ 3 (s - 1): 0.0927 (accepted) and 0.1087 (rejected) around 0.1.
  for (const auto& [s, accepted] : {std::pair{1.03, true}, std::pair{1.035, false}}) {
    testing::TempDir dir;
    const fs::path scene_dir = dir / "000001";
    WriteFileAtomically(scene_dir / "scene_camera.json", kLinemodSceneCamera);
    const json gt = {{"0",
                      {{{"obj_id", 1},
                        {"cam_R_m2c", {0.0, -s, 0.0, s, 0.0, 0.0, 0.0, 0.0, s}},
                        {"cam_t_m2c", {0, 0, 500}}}}},
                     {"1", json::array()}};
    WriteJsonFile(scene_dir / "scene_gt.json", gt);
    if (accepted) {
      const BopScene scene = ReadBopScene(scene_dir);
      const RigidTransform X_CO = scene.image(0).gt[0].X_CO;
      Eigen::Matrix3d R_expected;
      R_expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
      EXPECT_LE((X_CO.rotation() - R_expected).cwiseAbs().maxCoeff(), kOrthonormalityTolerance);
      EXPECT_EQ(scene.rotation_repairs().count, 1);
      EXPECT_NEAR(scene.rotation_repairs().largest_deviation, s * s * s - 1.0, 1e-12);
    } else {
      EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadBopScene(scene_dir); }),
                  AllOf(HasSubstr("scene_gt.json (image 0, entry 0): field \"cam_R_m2c\": is not "
                                  "a rotation matrix"),
                        HasSubstr("more than 0.1")));
    }
  }
}

TEST(ReadBopScene, CountsRotationsProjectedBeyondRoundingAsLmoStoresThem) {
  // LM-O's scene_gt.json stores some rotations with few digits (image 708 of scene 2 deviates
  // from SO(3) by 0.0137, as bop-info reported it): this one, with 2 decimals, deviates by
  // 0.0163. Beside it, a rotation with 6 decimals (LINEMOD's usual) deviates by ~6e-7:
  // projected, not counted.
  testing::TempDir dir;
  const fs::path scene_dir = dir / "000002";
  WriteFileAtomically(scene_dir / "scene_camera.json", kLinemodSceneCamera);
  const json gt = {
      {"0",
       {{{"obj_id", 1},
         {"cam_R_m2c", {0.1, 1.0, 0.05, 0.57, -0.02, -0.83, -0.81, 0.1, -0.57}},
         {"cam_t_m2c", {-105.36, -117.53, 1014.9}}},
        {{"obj_id", 5},
         {"cam_R_m2c", {0.0, -0.707107, 0.707107, 1.0, 0.0, 0.0, 0.0, 0.707107, 0.707107}},
         {"cam_t_m2c", {10.0, 20.0, 900.0}}}}},
      {"1", json::array()}};
  WriteJsonFile(scene_dir / "scene_gt.json", gt);
  const BopScene scene = ReadBopScene(scene_dir);
  const BopRotationRepairs& repairs = scene.rotation_repairs();
  EXPECT_EQ(repairs.count, 1);
  EXPECT_NEAR(repairs.largest_deviation, 0.0163, 1e-4);
  EXPECT_THAT(repairs.largest_where, HasSubstr("scene_gt.json (image 0, entry 0): cam_R_m2c"));
  EXPECT_THAT(repairs.Describe(), AllOf(HasSubstr("1 rotation was not orthonormal"),
                                        HasSubstr("projected onto SO(3)")));
  // The projection is a rotation close to the stored matrix.
  for (const BopGtEntry& entry : scene.image(0).gt) {
    EXPECT_LE(geometry::RotationDeviation(entry.X_CO.rotation()), kOrthonormalityTolerance);
  }
}

// Writes the LINEMOD scene with `file` replaced by `contents`, reads it, returns the message.
std::string ReadErrorWith(const std::string& file, const std::string& contents) {
  testing::TempDir dir;
  const fs::path scene_dir = WriteLinemodScene(dir / "test");
  WriteFileAtomically(scene_dir / file, contents);
  return MessageOf<std::invalid_argument>([&] { ReadBopScene(scene_dir); });
}

TEST(ReadBopScene, RejectsBadInputNamingFileImageAndField) {
  // Malformed JSON: file and line.
  EXPECT_THAT(ReadErrorWith("scene_gt.json", "{\n  \"0\": [{\"obj_id\": 1,,}]\n}"),
              AllOf(HasSubstr("BOP file \""), HasSubstr("scene_gt.json\": parse error at line 2")));
  // A missing key.
  EXPECT_THAT(ReadErrorWith("scene_gt.json",
                            R"({"0": [{"obj_id": 1, "cam_R_m2c": [1,0,0,0,1,0,0,0,1]}], "1": []})"),
              HasSubstr("scene_gt.json (image 0, entry 0): missing required field \"cam_t_m2c\""));
  // Not near a rotation: a reflection (det -1) is as far from SO(3) as it gets.
  EXPECT_THAT(
      ReadErrorWith(
          "scene_gt.json",
          R"({"0": [], "1": [{"obj_id": 2, "cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0,0,1]},
                                       {"obj_id": 2, "cam_R_m2c": [1,0,0,0,1,0,0,0,-1], "cam_t_m2c": [0,0,1]}]})"),
      AllOf(HasSubstr("scene_gt.json (image 1, entry 1): field \"cam_R_m2c\": is not a rotation"),
            HasSubstr("determinant is -1, negative (a reflection)")));
  // Wrong types.
  EXPECT_THAT(
      ReadErrorWith(
          "scene_gt.json",
          R"({"0": [{"obj_id": "1", "cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0,0,1]}], "1": []})"),
      HasSubstr("(image 0, entry 0): field \"obj_id\": expected an integer, got \"1\""));
  EXPECT_THAT(
      ReadErrorWith(
          "scene_camera.json",
          R"({"0": {"cam_K": [1, 0, 2, 0, 1, 2, 0, 0]}, "1": {"cam_K": [1,0,2,0,1,2,0,0,1]}})"),
      HasSubstr("scene_camera.json (image 0): field \"cam_K\": expected an array of 9 "
                "numbers"));
  EXPECT_THAT(ReadErrorWith("scene_gt.json", R"({"0": {"obj_id": 1}, "1": []})"),
              HasSubstr("scene_gt.json (image 0): expected a list of objects"));
  EXPECT_THAT(ReadErrorWith("scene_gt.json", R"([1, 2])"),
              HasSubstr("scene_gt.json: expected a JSON object keyed by id"));
  EXPECT_THAT(ReadErrorWith("scene_gt.json", R"({"first": []})"),
              HasSubstr("scene_gt.json: key \"first\" is not an image id"));
  EXPECT_THAT(ReadErrorWith("scene_gt.json", R"({"1": [], "01": [], "0": []})"),
              HasSubstr("image id 1 appears twice"));
  EXPECT_THAT(ReadErrorWith(
                  "scene_gt_info.json",
                  R"({"0": [{"bbox_obj": [1, 2, 3.5, 4], "bbox_visib": [1,2,3,4], "px_count_all": 1,
                                       "px_count_valid": 1, "px_count_visib": 1, "visib_fract": 1}], "1": [{}, {}]})"),
              HasSubstr("(image 0, entry 0): field \"bbox_obj[2]\": expected an integer, got 3.5"));
  // Files that disagree.
  EXPECT_THAT(
      ReadErrorWith("scene_gt.json", R"({"0": []})"),
      AllOf(HasSubstr("scene_camera.json: image 1 has no entry in"), HasSubstr("scene_gt.json")));
  EXPECT_THAT(
      ReadErrorWith("scene_gt_info.json",
                    R"({"0": [], "1": [{"bbox_obj": [-1,-1,-1,-1], "bbox_visib": [-1,-1,-1,-1],
                                "px_count_all": 0, "px_count_valid": 0, "px_count_visib": 0, "visib_fract": 0}, 
                                {"bbox_obj": [-1,-1,-1,-1], "bbox_visib": [-1,-1,-1,-1],
                                "px_count_all": 0, "px_count_valid": 0, "px_count_visib": 0, "visib_fract": 0}]})"),
      HasSubstr("scene_gt_info.json (image 0): has 0 entries but"));
  // Camera fields.
  EXPECT_THAT(
      ReadErrorWith("scene_camera.json",
                    R"({"0": {"cam_K": [1,0,2,0,1,2,0,0,1], "cam_R_w2c": [1,0,0,0,1,0,0,0,1]},
                                "1": {"cam_K": [1,0,2,0,1,2,0,0,1]}})"),
      HasSubstr("(image 0): field \"cam_t_w2c\": missing, while cam_R_w2c is present"));
  EXPECT_THAT(ReadErrorWith("scene_camera.json",
                            R"({"0": {"cam_K": [1,0,2,0,1,2,0,0,1], "depth_scale": -1},
                                "1": {"cam_K": [1,0,2,0,1,2,0,0,1]}})"),
              HasSubstr("(image 0): depth_scale (-1) must be a finite, positive number"));
  EXPECT_THAT(ReadErrorWith(
                  "scene_camera.json",
                  R"({"0": {"cam_K": [1,0,2,0,1,2,0,0,2]}, "1": {"cam_K": [1,0,2,0,1,2,0,0,1]}})"),
              HasSubstr("(image 0): cam_K must be [fx s cx, 0 fy cy, 0 0 1]"));
  EXPECT_THAT(
      ReadErrorWith("scene_camera.json",
                    R"({"0": {"cam_model": {}}, "1": {"cam_K": [1,0,2,0,1,2,0,0,1]}})"),
      HasSubstr("field \"cam_model\": BOP24 camera models (non-pinhole) are not supported"));
}

TEST(ReadBopScene, RejectsAMissingCameraFileAndABadFolderName) {
  testing::TempDir dir;
  const fs::path scene_dir = WriteLinemodScene(dir / "test");
  fs::remove(scene_dir / "scene_camera.json");
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadBopScene(scene_dir); }),
              HasSubstr("has no scene_camera.json"));
  fs::create_directories(dir / "test" / "1");
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadBopScene(dir / "test" / "1"); }),
              HasSubstr("the folder name must be the scene id in 6 digits"));
  // A trailing slash still names the folder.
  const fs::path other = WriteLinemodScene(dir / "val");
  EXPECT_EQ(ReadBopScene(other.string() + "/").scene_id(), 1);
}

// ---------------------------------------------------------------------------------------------
// Cameras

TEST(BopCameraEntry, ConvertsToAndFromIntrinsics) {
  camera::Intrinsics intrinsics = testing::LinemodCamera();
  const BopCameraEntry entry = BopCameraEntry::FromIntrinsics(intrinsics, 0.1);
  EXPECT_EQ(entry.depth_scale_mm, 0.1);
  const camera::Intrinsics back = entry.ToIntrinsics(640, 480);
  EXPECT_EQ(back.fx, intrinsics.fx);
  EXPECT_EQ(back.fy, intrinsics.fy);
  EXPECT_EQ(back.cx, intrinsics.cx);
  EXPECT_EQ(back.cy, intrinsics.cy);
  EXPECT_EQ(back.width_px, 640);

  BopCameraEntry skewed = entry;
  skewed.K(0, 1) = 0.5;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { skewed.ToIntrinsics(640, 480); }),
              HasSubstr("skew 0.5"));
  EXPECT_THROW(entry.ToIntrinsics(0, 480), std::invalid_argument);
  intrinsics.distortion.k1 = 0.1;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { BopCameraEntry::FromIntrinsics(intrinsics); }),
              HasSubstr("distortion"));
}

// ---------------------------------------------------------------------------------------------
// Objects

// LINEMOD-style models_info.json: an asymmetric object, the eggbox with its published
// 6-decimal discrete symmetry, and a continuous symmetry as in T-LESS.
constexpr const char* kModelsInfo = R"({
  "1": {"diameter": 102.099, "min_x": -37.9343, "min_y": -38.7996, "min_z": -45.8845,
        "size_x": 75.8686, "size_y": 77.5992, "size_z": 91.769},
  "10": {"diameter": 164.628, "min_x": -50.0, "min_y": -90.0, "min_z": -70.0,
         "size_x": 100.0, "size_y": 180.0, "size_z": 140.0,
         "symmetries_discrete": [[-0.999964, -0.00333777, -0.0077452, 0.232611,
                                  0.00321462, -0.999869, 0.0158593, 0.694388,
                                  -0.00779712, 0.0158338, 0.999844, -0.0792063,
                                  0, 0, 0, 1]]},
  "2": {"diameter": 60, "min_x": -30, "min_y": -30, "min_z": -20, "size_x": 60, "size_y": 60,
        "size_z": 40, "symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 5]}]}
})";

TEST(BopModelsInfo, ReadsThePublishedFormat) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "models" / "models_info.json", kModelsInfo);
  const auto objects = ReadBopModelsInfo(dir / "models" / "models_info.json");
  ASSERT_EQ(objects.size(), 3u);
  const BopObjectInfo& ape = objects.at(1);
  EXPECT_EQ(ape.obj_id, 1);
  EXPECT_NEAR(ape.diameter_m, 0.102099, 1e-15);
  EXPECT_NEAR(ape.min_m.z(), -0.0458845, 1e-15);
  EXPECT_NEAR(ape.size_m.y(), 0.0775992, 1e-15);
  EXPECT_FALSE(ape.IsSymmetric());

  const BopObjectInfo& eggbox = objects.at(10);
  EXPECT_TRUE(eggbox.IsSymmetric());
  ASSERT_EQ(eggbox.symmetries_discrete.size(), 1u);
  const RigidTransform& S = eggbox.symmetries_discrete[0];
  EXPECT_LE(
      (S.rotation().transpose() * S.rotation() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(),
      kOrthonormalityTolerance);
  EXPECT_NEAR(S.rotation()(0, 0), -0.999964, kSixDecimalEntryTolerance);
  EXPECT_NEAR(S.translation().y(), 0.000694388, 1e-15);  // mm -> m

  const BopObjectInfo& can = objects.at(2);
  EXPECT_TRUE(can.IsSymmetric());
  ASSERT_EQ(can.symmetries_continuous.size(), 1u);
  EXPECT_EQ(can.symmetries_continuous[0].axis, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(can.symmetries_continuous[0].offset_m, Eigen::Vector3d(0, 0, 0.005));
}

TEST(BopModelsInfo, RoundTrips) {
  core::Rng rng(99);
  std::map<int, BopObjectInfo> objects;
  for (int obj_id : {1, 2, 15}) {
    BopObjectInfo info;
    info.obj_id = obj_id;
    info.diameter_m = rng.Uniform(0.01, 0.5);
    info.min_m = Eigen::Vector3d(rng.Uniform(-0.2, 0), rng.Uniform(-0.2, 0), rng.Uniform(-0.2, 0));
    info.size_m = -2 * info.min_m;
    objects.emplace(obj_id, info);
  }
  objects.at(2).symmetries_discrete = {RandomPose(rng), EdgeCasePoses()[1]};
  objects.at(15).symmetries_continuous = {{Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.001, 0, 0)}};
  testing::TempDir dir;
  WriteBopModelsInfo(dir / "models_info.json", objects);
  const auto back = ReadBopModelsInfo(dir / "models_info.json");
  ASSERT_EQ(back.size(), objects.size());
  // mm <-> m of values ~0.1 m: one rounding each way.
  constexpr double kLengthTolerance_m = 1e-15;
  for (const auto& [obj_id, want] : objects) {
    const BopObjectInfo& got = back.at(obj_id);
    EXPECT_EQ(got.obj_id, obj_id);
    EXPECT_NEAR(got.diameter_m, want.diameter_m, kLengthTolerance_m);
    EXPECT_LE((got.min_m - want.min_m).cwiseAbs().maxCoeff(), kLengthTolerance_m);
    EXPECT_LE((got.size_m - want.size_m).cwiseAbs().maxCoeff(), kLengthTolerance_m);
    EXPECT_EQ(got.IsSymmetric(), want.IsSymmetric());
    ASSERT_EQ(got.symmetries_discrete.size(), want.symmetries_discrete.size());
    for (size_t i = 0; i < want.symmetries_discrete.size(); ++i) {
      ExpectPosesNear(want.symmetries_discrete[i], got.symmetries_discrete[i], "symmetry");
    }
    ASSERT_EQ(got.symmetries_continuous.size(), want.symmetries_continuous.size());
    for (size_t i = 0; i < want.symmetries_continuous.size(); ++i) {
      EXPECT_EQ(got.symmetries_continuous[i].axis, want.symmetries_continuous[i].axis);
      EXPECT_LE(
          (got.symmetries_continuous[i].offset_m - want.symmetries_continuous[i].offset_m).norm(),
          kLengthTolerance_m);
    }
  }
}

TEST(BopModelsInfo, RejectsBadInput) {
  testing::TempDir dir;
  const auto read_error = [&](const std::string& text) {
    WriteFileAtomically(dir / "models_info.json", text);
    return MessageOf<std::invalid_argument>([&] { ReadBopModelsInfo(dir / "models_info.json"); });
  };
  EXPECT_THAT(read_error(R"({"3": {"diameter": 10, "min_x": 0, "min_y": 0, "min_z": 0,
                                   "size_x": 1, "size_y": 1}})"),
              HasSubstr("models_info.json (object 3): missing required field \"size_z\""));
  EXPECT_THAT(read_error(R"({"3": {"diameter": 0, "min_x": 0, "min_y": 0, "min_z": 0,
                                   "size_x": 1, "size_y": 1, "size_z": 1}})"),
              HasSubstr("(object 3): field \"diameter\": must be positive"));
  EXPECT_THAT(read_error(R"({"3": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0,
                                   "size_x": 1, "size_y": 1, "size_z": 1,
                                   "symmetries_discrete": [[2,0,0,0, 0,2,0,0, 0,0,2,0, 0,0,0,1]]}})"),
              HasSubstr("(object 3): field \"symmetries_discrete[0]\": is not a rotation"));
  EXPECT_THAT(read_error(R"({"3": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0,
                                   "size_x": 1, "size_y": 1, "size_z": 1,
                                   "symmetries_discrete": [[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]]}})"),
              HasSubstr("field \"symmetries_discrete[0]\": the last row"));
  EXPECT_THAT(read_error(R"({"3": {"diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0,
                                   "size_x": 1, "size_y": 1, "size_z": 1,
                                   "symmetries_continuous": [{"axis": [0, 0, 0], "offset": [0, 0, 0]}]}})"),
              HasSubstr("field \"symmetries_continuous[0].axis\": must be a non-zero vector"));
  EXPECT_THAT(read_error(R"({"ape": {}})"), HasSubstr("key \"ape\" is not an object id"));

  std::map<int, BopObjectInfo> mismatched;
  mismatched[4].obj_id = 5;
  mismatched[4].diameter_m = 0.1;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { WriteBopModelsInfo(dir / "out.json", mismatched); }),
      HasSubstr("entry 4 has obj_id 5"));
}

// ---------------------------------------------------------------------------------------------
// Dataset level

TEST(ListBopSceneIds, ListsSixDigitFoldersInOrder) {
  testing::TempDir dir;
  const fs::path split = dir / "test";
  for (const char* name : {"000010", "000002", "000001_old", "1", "rgb"}) {
    fs::create_directories(split / name);
  }
  WriteFileAtomically(split / "000003", "a file, not a scene");
  EXPECT_THAT(ListBopSceneIds(split), ElementsAre(2, 10));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ListBopSceneIds(dir / "train"); }),
              HasSubstr("BOP split folder"));
}

}  // namespace
}  // namespace graspose::io
