// Training data of the APE pose network (ape_data.h): the labelled images of a BOP split, the
// train/validation split, and the sampler's targets. The crop geometry it uses has its own tests
// (crop_geometry_test.cpp).
#include "graspose/rigid/ape/ape_data.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "support/common/error_messages.h"
#include "support/common/geometry_matchers.h"
#include "support/common/temp_dir.h"
#include "support/rigid/ape_geometry_fixtures.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using graspose::testing::ExpectedProjectedBox;
using graspose::testing::IsNearRotation;
using graspose::testing::kPixelMapTolerance_px;
using graspose::testing::kRotationTolerance_rad;
using graspose::testing::MessageOf;
using graspose::testing::ObjectBox;
using graspose::testing::ObjectPose;
using graspose::testing::TempDir;
using graspose::testing::TestIntrinsics;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A grey table with the object's projected box filled with a seeded texture.
cv::Mat SyntheticImage(const camera::Intrinsics& K, const geometry::Box2& box, uint64_t seed) {
  cv::Mat image(K.height_px, K.width_px, CV_8UC3, cv::Scalar(90, 120, 100));
  core::Rng rng(seed);
  for (int r = static_cast<int>(box.y_min); r < static_cast<int>(std::ceil(box.y_max)); ++r) {
    for (int c = static_cast<int>(box.x_min); c < static_cast<int>(std::ceil(box.x_max)); ++c) {
      cv::Vec3b& pixel = image.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) pixel[k] = static_cast<uint8_t>(rng.UniformInt(30, 250));
    }
  }
  return image;
}

// ---------------------------------------------------------------------------------------------
// Labelled images

constexpr int kObjId = 3;
constexpr int kOtherObjId = 8;

io::BopGtInfo InfoWithVisibleBox(const io::BopBoxPx& box) {
  io::BopGtInfo info;
  info.bbox_obj = info.bbox_visib = box;
  const bool visible = box.width > 0 && box.height > 0;
  info.px_count_all = info.px_count_valid = info.px_count_visib =
      visible ? box.width * box.height : 0;
  info.visib_fract = visible ? 1.0 : 0.0;
  return info;
}

io::BopImageEntry Entry(const std::vector<io::BopGtEntry>& gt) {
  io::BopImageEntry entry;
  entry.camera = io::BopCameraEntry::FromIntrinsics(TestIntrinsics());
  entry.gt = gt;
  return entry;
}

struct TestSplit {
  geometry::RigidTransform X_CO_a =
      ObjectPose(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.02, -0.01, 0.5));
  geometry::RigidTransform X_CO_b =
      ObjectPose(Eigen::Vector3d(-0.4, 0.1, 1.3), Eigen::Vector3d(-0.05, 0.03, 0.6));
  // Partly outside the image (to the left): its projected box is clipped.
  geometry::RigidTransform X_CO_c =
      ObjectPose(Eigen::Vector3d(0.0, 0.5, 0.0), Eigen::Vector3d(-0.27, 0.0, 0.5));
  geometry::RigidTransform X_CO_other =
      ObjectPose(Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.1, 0.1, 0.7));
};

// Scene 1 (with scene_gt_info.json):
//   image 0: the other object (gt 0) and ours (gt 1), mask_visib and mask of gt 1 -> kept
//   image 1: ours twice -> skipped
//   image 2: ours once but no colour image -> skipped
//   image 3: the other object only -> skipped
//   image 4: ours, mask/ only -> kept
//   image 6: ours, not visible (bbox_visib -1) -> skipped
// Scene 2 (no scene_gt_info.json: projected boxes): images 0 (inside) and 5 (clipped) -> kept.
void WriteTestSplit(const fs::path& split, const TestSplit& poses) {
  const cv::Mat image = SyntheticImage(TestIntrinsics(), {100, 80, 160, 140}, 1);
  const cv::Mat mask(240, 320, CV_8UC1, cv::Scalar(255));
  {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(split, 1));
    const io::BopGtEntry ours{kObjId, poses.X_CO_a};
    const io::BopGtEntry other{kOtherObjId, poses.X_CO_other};
    const io::BopGtInfo info = InfoWithVisibleBox({40, 30, 50, 60});
    const io::BopGtInfo info_other = InfoWithVisibleBox({200, 150, 20, 20});
    auto add = [&](int image_id, const std::vector<io::BopGtEntry>& gt,
                   const std::vector<io::BopGtInfo>& infos, bool rgb) {
      io::BopImageEntry entry = Entry(gt);
      entry.gt_info = infos;
      if (rgb) io::WriteImage(writer.RgbPath(image_id), image);
      writer.AddImage(image_id, entry);
    };
    add(0, {other, ours}, {info_other, info}, true);
    io::WriteMask(writer.MaskVisibPath(0, 1), mask);
    io::WriteMask(writer.MaskPath(0, 1), mask);
    io::WriteMask(writer.MaskVisibPath(0, 0), mask);  // The other object's: never used.
    add(1, {ours, ours}, {info, info}, true);
    add(2, {ours}, {info}, false);
    add(3, {other}, {info_other}, true);
    add(4, {ours}, {InfoWithVisibleBox({10, 20, 30, 40})}, true);
    io::WriteMask(writer.MaskPath(4, 0), mask);
    add(6, {ours}, {InfoWithVisibleBox({-1, -1, -1, -1})}, true);
    writer.Flush();
  }
  {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(split, 2));
    io::WriteImage(writer.RgbPath(0), image);
    writer.AddImage(0, Entry({{kObjId, poses.X_CO_b}}));
    io::WriteImage(writer.RgbPath(5, ".jpg"), image);
    writer.AddImage(5, Entry({{kObjId, poses.X_CO_c}}));
    writer.Flush();
  }
}

void ExpectBox(const geometry::Box2& actual, const geometry::Box2& expected, double tolerance) {
  EXPECT_NEAR(actual.x_min, expected.x_min, tolerance);
  EXPECT_NEAR(actual.y_min, expected.y_min, tolerance);
  EXPECT_NEAR(actual.x_max, expected.x_max, tolerance);
  EXPECT_NEAR(actual.y_max, expected.y_max, tolerance);
}

TEST(ListApeImages, KeepsImagesWithOneVisibleInstanceAndAColourImage) {
  const TempDir dir;
  const fs::path split = dir / "train";
  const TestSplit poses;
  WriteTestSplit(split, poses);
  const std::vector<ApeImageRecord> records =
      ListApeImages({split}, kObjId, ObjectBox(), MaskSource::kAuto);
  ASSERT_EQ(records.size(), 4u);
  const std::vector<std::pair<int, int>> expected_ids = {{1, 0}, {1, 4}, {2, 0}, {2, 5}};
  for (size_t i = 0; i < records.size(); ++i) {
    EXPECT_EQ(records[i].scene_id, expected_ids[i].first) << i;
    EXPECT_EQ(records[i].image_id, expected_ids[i].second) << i;
    EXPECT_EQ(records[i].intrinsics.width_px, 320);
    EXPECT_EQ(records[i].intrinsics.height_px, 240);
    EXPECT_DOUBLE_EQ(records[i].intrinsics.fx, 300.0);
    EXPECT_DOUBLE_EQ(records[i].intrinsics.cy, 118.25);
  }
  const fs::path scene1 = io::BopSceneDir(split, 1);
  const fs::path scene2 = io::BopSceneDir(split, 2);
  EXPECT_EQ(records[0].rgb_path, io::BopRgbPath(scene1, 0));
  EXPECT_EQ(records[3].rgb_path, io::BopRgbPath(scene2, 5, ".jpg"));
  // Masks of our instance (gt 1 in image 0): mask_visib first, else mask/.
  EXPECT_EQ(records[0].mask_path, io::BopMaskVisibPath(scene1, 0, 1));
  EXPECT_EQ(records[1].mask_path, io::BopMaskPath(scene1, 4, 0));
  EXPECT_FALSE(records[2].mask_path.has_value());
  // Poses (through BOP's millimetre text).
  EXPECT_THAT(records[0].X_CO, graspose::testing::IsNearTransform(poses.X_CO_a, 1e-12, 1e-12));
  EXPECT_THAT(records[3].X_CO, graspose::testing::IsNearTransform(poses.X_CO_c, 1e-12, 1e-12));
  // Boxes of scene_gt_info.json: (x, y, x + w, y + h) of our instance, not the other one's.
  ExpectBox(records[0].box, {40, 30, 90, 90}, 0.0);
  ExpectBox(records[1].box, {10, 20, 40, 60}, 0.0);
  // Without scene_gt_info.json: the projected 3D box, clipped to the image. The poses went
  // through BOP's text, so allow for its rounding (~1e-12 m at 0.5 m: ~1e-9 px).
  const camera::Intrinsics K = TestIntrinsics();
  ExpectBox(records[2].box, ExpectedProjectedBox(K, poses.X_CO_b), 1e-6);
  ExpectBox(records[3].box, ExpectedProjectedBox(K, poses.X_CO_c), 1e-6);
  EXPECT_EQ(records[3].box.x_min, 0.0);  // Clipped.
  EXPECT_GT(records[3].box.x_max, 1.0);
}

TEST(ListApeImages, MaskSourceChoosesTheMaskFiles) {
  const TempDir dir;
  const fs::path split = dir / "train";
  WriteTestSplit(split, TestSplit{});
  const auto box = ListApeImages({split}, kObjId, ObjectBox(), MaskSource::kBox);
  ASSERT_EQ(box.size(), 4u);
  for (const ApeImageRecord& record : box) EXPECT_FALSE(record.mask_path.has_value());
  const auto mask = ListApeImages({split}, kObjId, ObjectBox(), MaskSource::kMask);
  ASSERT_EQ(mask.size(), 4u);
  EXPECT_EQ(mask[0].mask_path, io::BopMaskPath(io::BopSceneDir(split, 1), 0, 1));
  const auto visib = ListApeImages({split}, kObjId, ObjectBox(), MaskSource::kMaskVisib);
  ASSERT_EQ(visib.size(), 4u);
  EXPECT_EQ(visib[0].mask_path, io::BopMaskVisibPath(io::BopSceneDir(split, 1), 0, 1));
  EXPECT_FALSE(visib[1].mask_path.has_value());
}

TEST(ListApeImages, ReadsSplitsInOrderAndRejectsBadSplits) {
  const TempDir dir;
  WriteTestSplit(dir / "a", TestSplit{});
  WriteTestSplit(dir / "b", TestSplit{});
  const auto records =
      ListApeImages({dir / "b", dir / "a"}, kObjId, ObjectBox(), MaskSource::kAuto);
  ASSERT_EQ(records.size(), 8u);
  EXPECT_EQ(records[0].rgb_path, io::BopRgbPath(io::BopSceneDir(dir / "b", 1), 0));
  EXPECT_EQ(records[4].rgb_path, io::BopRgbPath(io::BopSceneDir(dir / "a", 1), 0));
  EXPECT_TRUE(ListApeImages({dir / "a"}, 77, ObjectBox(), MaskSource::kAuto).empty());
  EXPECT_THAT(MessageOf<std::invalid_argument>([&dir] {
                ListApeImages({dir / "missing"}, kObjId, ObjectBox(), MaskSource::kAuto);
              }),
              AllOf(HasSubstr("missing"), HasSubstr("not a folder")));
  fs::create_directories(dir / "empty");
  EXPECT_THAT(MessageOf<std::invalid_argument>([&dir] {
                ListApeImages({dir / "empty"}, kObjId, ObjectBox(), MaskSource::kAuto);
              }),
              AllOf(HasSubstr("empty"), HasSubstr("no BOP scenes")));
}

ApeImageRecord Record(int scene_id, int image_id, const std::string& folder = "split") {
  ApeImageRecord record;
  record.scene_id = scene_id;
  record.image_id = image_id;
  record.rgb_path =
      fs::path(folder) / io::BopIdString(scene_id) / "rgb" / (io::BopIdString(image_id) + ".png");
  record.intrinsics = TestIntrinsics();
  record.X_CO = ObjectPose(Eigen::Vector3d(0.1 * image_id, 0.2, 0.3),
                           Eigen::Vector3d(0.01 * scene_id, 0.0, 0.5));
  record.box = {10.0 + image_id, 20.0, 60.0, 70.0 + scene_id};
  return record;
}

std::vector<std::pair<int, int>> Ids(const std::vector<ApeImageRecord>& records) {
  std::vector<std::pair<int, int>> ids;
  for (const ApeImageRecord& record : records) ids.emplace_back(record.scene_id, record.image_id);
  return ids;
}

TEST(SplitTrainVal, HoldsOutTheLastImagesOfEachScene) {
  std::vector<ApeImageRecord> records;
  for (int i = 0; i < 10; ++i) records.push_back(Record(1, i));
  for (int i = 0; i < 3; ++i) records.push_back(Record(2, i));
  records.push_back(Record(4, 0));
  // Scene 1 again, but of another split: a scene of its own.
  for (int i = 0; i < 2; ++i) records.push_back(Record(1, i, "other"));
  std::vector<ApeImageRecord> train, val;
  SplitTrainVal(records, 0.2, &train, &val);
  using P = std::pair<int, int>;
  // 10 images: the last 2; 3 images: floor(0.6) = 0, at least 1; 1 image: none; 2: 1.
  EXPECT_EQ(Ids(val), (std::vector<P>{{1, 8}, {1, 9}, {2, 2}, {1, 1}}));
  EXPECT_EQ(Ids(train), (std::vector<P>{{1, 0},
                                        {1, 1},
                                        {1, 2},
                                        {1, 3},
                                        {1, 4},
                                        {1, 5},
                                        {1, 6},
                                        {1, 7},
                                        {2, 0},
                                        {2, 1},
                                        {4, 0},
                                        {1, 0}}));
  ASSERT_EQ(val.size(), 4u);
  EXPECT_EQ(val[3].rgb_path.parent_path().parent_path().parent_path(), fs::path("other"));
  SplitTrainVal(records, 0.0, &train, &val);
  EXPECT_EQ(train.size(), records.size());
  EXPECT_TRUE(val.empty());
  SplitTrainVal(records, 0.5, &train, &val);
  EXPECT_EQ(val.size(), 5u + 1u + 0u + 1u);
}

TEST(FingerprintRecords, ChangesWithPathsPosesAndBoxes) {
  std::vector<ApeImageRecord> records = {Record(1, 0), Record(1, 1), Record(2, 0)};
  const std::string base = FingerprintRecords(records);
  EXPECT_EQ(FingerprintRecords(records), base);
  EXPECT_EQ(base.substr(0, 2), "3-");
  EXPECT_NE(FingerprintRecords({records[0], records[1]}), base);
  std::vector<std::string> seen = {base};
  const auto changed = [&records](const std::function<void(ApeImageRecord*)>& change) {
    std::vector<ApeImageRecord> copy = records;
    change(&copy[1]);
    return FingerprintRecords(copy);
  };
  // A 1 mm shift, and rotations by 1 mrad about each camera axis (about x, row 0 of R_CO is
  // unchanged; about z, so is row 2).
  seen.push_back(changed([](ApeImageRecord* r) {
    r->X_CO.set_translation(r->X_CO.translation() + Eigen::Vector3d(0, 0, 0.001));
  }));
  for (int axis = 0; axis < 3; ++axis) {
    seen.push_back(changed([axis](ApeImageRecord* r) {
      const Eigen::Matrix3d R = geometry::ExpSO3(1e-3 * Eigen::Vector3d::Unit(axis));
      r->X_CO = geometry::RigidTransform(R * r->X_CO.rotation(), r->X_CO.translation());
    }));
  }
  seen.push_back(changed([](ApeImageRecord* r) { r->box.x_min += 1; }));
  seen.push_back(changed([](ApeImageRecord* r) { r->box.y_min += 1; }));
  seen.push_back(changed([](ApeImageRecord* r) { r->box.x_max += 1; }));
  seen.push_back(changed([](ApeImageRecord* r) { r->box.y_max += 1; }));
  seen.push_back(changed([](ApeImageRecord* r) { r->rgb_path = "elsewhere.png"; }));
  seen.push_back(changed([](ApeImageRecord* r) { r->mask_path = "mask.png"; }));
  std::vector<std::string> sorted = seen;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::unique(sorted.begin(), sorted.end()), sorted.end())
      << "two different record lists have the same fingerprint";
}

// ---------------------------------------------------------------------------------------------
// Samples

// One labelled image on disk: the textured projected box on the table.
struct SamplerFixture {
  TempDir dir;
  ApeImageRecord record;
  double diameter_m = ObjectBox().Diameter();

  explicit SamplerFixture(const geometry::RigidTransform& X_CO) {
    record.scene_id = 1;
    record.image_id = 0;
    record.intrinsics = TestIntrinsics();
    record.X_CO = X_CO;
    record.box = ExpectedProjectedBox(record.intrinsics, X_CO);
    record.rgb_path = dir / "image.png";
    io::WriteImage(record.rgb_path, SyntheticImage(record.intrinsics, record.box, 5));
  }
};

ApeNetworkConfig SamplerNetwork() {
  ApeNetworkConfig config = ApeNetworkPreset("cpu");  // Crops of 64 px, a 128 x 96 detector.
  config.rotation_frame = RotationFrame::kViewingRay;
  return config;
}

bool SameWindow(const CropWindow& a, const CropWindow& b) {
  return a.centre_px == b.centre_px && a.side_px == b.side_px;
}

void ExpectSameSample(const ApeSample& a, const ApeSample& b) {
  EXPECT_EQ(cv::norm(a.detector_image, b.detector_image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.crop, b.crop, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(a.rotation_crop, b.rotation_crop, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.window.centre_px, b.window.centre_px);
  EXPECT_EQ(a.window.side_px, b.window.side_px);
  EXPECT_EQ(a.rotation_window.centre_px, b.rotation_window.centre_px);
  EXPECT_EQ(a.rotation_window.side_px, b.rotation_window.side_px);
  EXPECT_EQ(a.detector_centre_px, b.detector_centre_px);
  EXPECT_EQ(a.detector_size_px, b.detector_size_px);
  EXPECT_EQ(a.origin_in_crop_px, b.origin_in_crop_px);
  EXPECT_EQ(a.normalised_depth, b.normalised_depth);
  EXPECT_EQ(a.rotation_target, b.rotation_target);
}

// The targets of `sample` agree with its window and the record (whatever the window is).
void ExpectConsistentTargets(const ApeSample& sample, const ApeImageRecord& record,
                             const ApeNetworkConfig& network, double diameter_m) {
  const camera::PinholeCamera camera(record.intrinsics);
  const int size = network.crop_size_px;
  const Eigen::Vector2d origin = *camera.Project(record.X_CO.translation());
  EXPECT_LT((sample.origin_in_crop_px - sample.window.ImageToCrop(origin, size)).norm(),
            kPixelMapTolerance_px);
  EXPECT_NEAR(
      sample.normalised_depth,
      NormalisedDepth(record.X_CO.translation().z(), sample.window, record.intrinsics, diameter_m),
      1e-12);
  EXPECT_THAT(sample.rotation_target,
              IsNearRotation(RotationTarget(network.rotation_frame, record.X_CO.rotation(), camera,
                                            sample.rotation_window.centre_px),
                             kRotationTolerance_rad));
  EXPECT_EQ(sample.crop.size(), cv::Size(size, size));
  EXPECT_EQ(sample.crop.type(), CV_8UC3);
  EXPECT_EQ(sample.rotation_crop.size(), cv::Size(size, size));
  EXPECT_EQ(sample.rotation_crop.type(), CV_8UC3);
  EXPECT_EQ(sample.detector_image.size(),
            cv::Size(network.detector_width_px, network.detector_height_px));
  EXPECT_EQ(sample.detector_image.type(), CV_8UC3);
  EXPECT_TRUE(SameWindow(sample.window, RoundToPixels(sample.window)));
  // The box target: the record's box in crop pixels, edges to edges (the window's left edge,
  // centre + 0.5 - side / 2 in Box2 coordinates, is the crop's 0).
  const double scale = size / sample.window.side_px;
  const double left = sample.window.centre_px.x() + 0.5 - 0.5 * sample.window.side_px;
  const double top = sample.window.centre_px.y() + 0.5 - 0.5 * sample.window.side_px;
  EXPECT_NEAR(sample.box_in_crop.x_min, (record.box.x_min - left) * scale, 1e-9);
  EXPECT_NEAR(sample.box_in_crop.y_min, (record.box.y_min - top) * scale, 1e-9);
  EXPECT_NEAR(sample.box_in_crop.x_max, (record.box.x_max - left) * scale, 1e-9);
  EXPECT_NEAR(sample.box_in_crop.y_max, (record.box.y_max - top) * scale, 1e-9);
}

TEST(ApeSampler, ValidationTargetsMatchTheGeometry) {
  const SamplerFixture fixture(
      ObjectPose(Eigen::Vector3d(0.3, -0.6, 0.9), Eigen::Vector3d(0.05, -0.03, 0.45)));
  const ApeNetworkConfig network = SamplerNetwork();
  const ApeSampler sampler({fixture.record}, network, ApeDataConfig{},
                           BackgroundSource::Procedural(), fixture.diameter_m, false);
  ASSERT_EQ(sampler.size(), 1);
  core::Rng rng(7);
  const ApeSample sample = sampler.Make(0, rng);
  ExpectConsistentTargets(sample, fixture.record, network, fixture.diameter_m);
  // No jitter: the window is the box's, rounded to pixels.
  const CropWindow expected =
      RoundToPixels(CropAroundBox(fixture.record.box, network.crop_context));
  EXPECT_EQ(sample.window.centre_px, expected.centre_px);
  EXPECT_EQ(sample.window.side_px, expected.side_px);
  // Independently of the window's own maps: the origin in crop pixels.
  const camera::Intrinsics& K = fixture.record.intrinsics;
  const Eigen::Vector3d t = fixture.record.X_CO.translation();
  const Eigen::Vector2d origin(K.fx * t.x() / t.z() + K.cx, K.fy * t.y() / t.z() + K.cy);
  const Eigen::Vector2d corner =
      expected.centre_px - Eigen::Vector2d::Constant(expected.side_px / 2);
  EXPECT_LT((sample.origin_in_crop_px -
             ((origin - corner) * 64.0 / expected.side_px - Eigen::Vector2d::Constant(0.5)))
                .norm(),
            kPixelMapTolerance_px);
  // The detector sees the whole image: the box centre, scaled by 128 / 320.
  const Eigen::Vector2d box_centre(0.5 * (fixture.record.box.x_min + fixture.record.box.x_max),
                                   0.5 * (fixture.record.box.y_min + fixture.record.box.y_max));
  EXPECT_LT((sample.detector_centre_px -
             ((box_centre + Eigen::Vector2d::Constant(0.5)) * 0.4 - Eigen::Vector2d::Constant(0.5)))
                .norm(),
            kPixelMapTolerance_px);
  EXPECT_NEAR(sample.detector_size_px.x(), 0.4 * fixture.record.box.Width(), 1e-9);
  EXPECT_NEAR(sample.detector_size_px.y(), 0.4 * fixture.record.box.Height(), 1e-9);

  // The same rng seed gives the same sample.
  core::Rng again(7);
  ExpectSameSample(sampler.Make(0, again), sample);
}

TEST(ApeSampler, TheBoxCentreAnchorMovesThePositionAndDepthTargets) {
  const SamplerFixture fixture(
      ObjectPose(Eigen::Vector3d(0.3, -0.6, 0.9), Eigen::Vector3d(0.05, -0.03, 0.45)));
  ApeNetworkConfig network = SamplerNetwork();
  network.anchor = PoseAnchor::kBoxCentre;
  // A box standing on its origin, as the built-in objects' do (the test box is centred).
  geometry::Box3 box = ObjectBox();
  const Eigen::Vector3d lift(0.0, 0.0, -box.min_O.z());
  box.min_O += lift;
  box.max_O += lift;
  const Eigen::Vector3d anchor_O = PoseAnchorInObject(network.anchor, box);
  EXPECT_EQ(anchor_O, box.Centre());
  EXPECT_EQ(PoseAnchorInObject(PoseAnchor::kOrigin, box), Eigen::Vector3d::Zero());
  ASSERT_GT(anchor_O.norm(), 0.01);
  const ApeSampler origin({fixture.record}, network, ApeDataConfig{},
                          BackgroundSource::Procedural(), fixture.diameter_m, false);
  const ApeSampler centre({fixture.record}, network, ApeDataConfig{},
                          BackgroundSource::Procedural(), fixture.diameter_m, false, anchor_O);
  core::Rng rng_a(7), rng_b(7);
  const ApeSample a = origin.Make(0, rng_a);
  const ApeSample b = centre.Make(0, rng_b);
  const Eigen::Vector3d anchor_C = fixture.record.X_CO * anchor_O;
  EXPECT_EQ(centre.AnchorInCamera(0), anchor_C);
  const camera::PinholeCamera camera(fixture.record.intrinsics);
  EXPECT_LT((b.origin_in_crop_px - b.window.ImageToCrop(*camera.Project(anchor_C), 64)).norm(),
            kPixelMapTolerance_px);
  EXPECT_GT((b.origin_in_crop_px - a.origin_in_crop_px).norm(), 1.0);
  EXPECT_NEAR(
      b.normalised_depth,
      NormalisedDepth(anchor_C.z(), b.window, fixture.record.intrinsics, fixture.diameter_m),
      1e-12);
  // The crops and the rotation target do not depend on the anchor.
  EXPECT_TRUE(SameWindow(a.window, b.window));
  EXPECT_EQ(cv::norm(a.crop, b.crop, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.rotation_target, b.rotation_target);
  EXPECT_THROW(centre.AnchorInCamera(1), std::invalid_argument);
}

TEST(ApeSampler, RotationCropIsBlackOutsideTheBox) {
  const SamplerFixture fixture(
      ObjectPose(Eigen::Vector3d(0.3, -0.6, 0.9), Eigen::Vector3d(-0.04, 0.02, 0.5)));
  ApeNetworkConfig network = SamplerNetwork();
  network.crop_context = 1.6;  // A wide margin around the box.
  ASSERT_TRUE(network.mask_outside_box);
  const ApeSampler sampler({fixture.record}, network, ApeDataConfig{},
                           BackgroundSource::Procedural(), fixture.diameter_m, false);
  core::Rng rng(3);
  const ApeSample sample = sampler.Make(0, rng);
  const int size = network.crop_size_px;
  const geometry::Box2& box = fixture.record.box;
  // The box in crop pixels (edges); pixels more than one crop pixel away from its edges are
  // clearly outside or inside.
  const Eigen::Vector2d a = sample.window.ImageToCrop(Eigen::Vector2d(box.x_min, box.y_min), size);
  const Eigen::Vector2d b = sample.window.ImageToCrop(Eigen::Vector2d(box.x_max, box.y_max), size);
  int outside = 0, outside_lit_in_crop = 0, inside = 0;
  for (int r = 0; r < size; ++r) {
    for (int c = 0; c < size; ++c) {
      const bool out =
          c + 0.5 < a.x() - 1 || c - 0.5 > b.x() + 1 || r + 0.5 < a.y() - 1 || r - 0.5 > b.y() + 1;
      const bool in =
          c - 0.5 > a.x() + 1 && c + 0.5 < b.x() - 1 && r - 0.5 > a.y() + 1 && r + 0.5 < b.y() - 1;
      const cv::Vec3b masked = sample.rotation_crop.at<cv::Vec3b>(r, c);
      const cv::Vec3b full = sample.crop.at<cv::Vec3b>(r, c);
      if (out) {
        ++outside;
        EXPECT_EQ(masked, cv::Vec3b(0, 0, 0)) << "row " << r << " column " << c;
        if (full != cv::Vec3b(0, 0, 0)) ++outside_lit_in_crop;
      } else if (in) {
        ++inside;
        EXPECT_EQ(masked, full) << "row " << r << " column " << c;
      }
    }
  }
  EXPECT_GT(outside, size);                     // The test saw a margin...
  EXPECT_GT(outside_lit_in_crop, outside / 2);  // ...that the unmasked crop has content in,
  EXPECT_GT(inside, size * size / 4);           // and the box's inside.

  network.mask_outside_box = false;
  const ApeSampler unmasked({fixture.record}, network, ApeDataConfig{},
                            BackgroundSource::Procedural(), fixture.diameter_m, false);
  core::Rng rng2(3);
  const ApeSample plain = unmasked.Make(0, rng2);
  EXPECT_EQ(cv::norm(plain.rotation_crop, plain.crop, cv::NORM_INF), 0.0);
}

// RotationCrop::kDepth: the rotation crop is centred on the box and spans
// rotation_crop_context object diameters at the object's depth, black outside its inscribed
// disc; the position and depth networks keep the box's crop.
TEST(ApeSampler, DepthRotationCropSpansTheDiameterAtTheDepthAndIsBlackOutsideItsDisc) {
  const SamplerFixture fixture(
      ObjectPose(Eigen::Vector3d(0.3, -0.6, 0.9), Eigen::Vector3d(-0.04, 0.02, 0.5)));
  ApeNetworkConfig network = SamplerNetwork();
  network.rotation_crop = RotationCrop::kDepth;
  network.rotation_crop_context = 1.5;
  const ApeImageRecord& record = fixture.record;
  const double tz = record.X_CO.translation().z();
  const CropWindow expected = RoundToPixels(
      CropAtDepth(record.box.Centre(), tz, record.intrinsics, fixture.diameter_m, 1.5));
  const ApeSampler validation({record}, network, ApeDataConfig{}, BackgroundSource::Procedural(),
                              fixture.diameter_m, false);
  core::Rng rng(3);
  const ApeSample sample = validation.Make(0, rng);
  ExpectConsistentTargets(sample, record, network, fixture.diameter_m);
  EXPECT_TRUE(SameWindow(sample.rotation_window, expected));
  EXPECT_TRUE(
      SameWindow(sample.window, RoundToPixels(CropAroundBox(record.box, network.crop_context))));
  const int size = network.crop_size_px;
  const double radius = 0.5 * size;
  int outside = 0, inside_lit = 0;
  for (int r = 0; r < size; ++r) {
    for (int c = 0; c < size; ++c) {
      const double d = std::hypot(c - 0.5 * (size - 1), r - 0.5 * (size - 1));
      const cv::Vec3b pixel = sample.rotation_crop.at<cv::Vec3b>(r, c);
      if (d > radius) {
        ++outside;
        EXPECT_EQ(pixel, cv::Vec3b(0, 0, 0)) << "row " << r << " column " << c;
      } else if (pixel != cv::Vec3b(0, 0, 0)) {
        ++inside_lit;
      }
    }
  }
  EXPECT_GT(outside, size * size / 6);  // 1 - pi / 4 of the crop.
  EXPECT_GT(inside_lit, size * size / 3);

  // Training jitters the rotation crop within rotation_crop_shift and rotation_crop_scale of
  // that window, independently of the box crop.
  ApeDataConfig data;
  data.crop_rotation_deg = 0.0;
  const ApeSampler training({record}, network, data, BackgroundSource::Procedural(),
                            fixture.diameter_m, true);
  const CropWindow unjittered =
      CropAtDepth(record.box.Centre(), tz, record.intrinsics, fixture.diameter_m, 1.5);
  int moved = 0;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    core::Rng draw(seed);
    const ApeSample jittered = training.Make(0, draw);
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    ExpectConsistentTargets(jittered, record, network, fixture.diameter_m);
    const CropWindow& window = jittered.rotation_window;
    const double max_shift = data.rotation_crop_shift * unjittered.side_px + 0.5 + 1e-9;
    EXPECT_LE(std::abs(window.centre_px.x() - unjittered.centre_px.x()), max_shift);
    EXPECT_LE(std::abs(window.centre_px.y() - unjittered.centre_px.y()), max_shift);
    EXPECT_LE(window.side_px, unjittered.side_px * std::exp(data.rotation_crop_scale) + 0.5);
    EXPECT_GE(window.side_px, unjittered.side_px * std::exp(-data.rotation_crop_scale) - 0.5);
    if (!SameWindow(window, expected)) ++moved;
  }
  EXPECT_GE(moved, 6);
}

TEST(ApeSampler, TrainingJittersWithinTheConfiguredRanges) {
  const SamplerFixture fixture(
      ObjectPose(Eigen::Vector3d(-0.5, 0.2, 0.1), Eigen::Vector3d(0.09, 0.06, 0.55)));
  const ApeNetworkConfig network = SamplerNetwork();
  ApeDataConfig data;
  data.cache_images = true;
  data.crop_rotation_deg = 0.0;  // The roll moves the targets; see TrainingRoll... below.
  // A wider jitter for the position and depth crop gives the rotation network its own crop.
  data.crop_shift = 0.15;
  data.crop_scale = 0.3;
  const ApeSampler sampler({fixture.record}, network, data, BackgroundSource::Procedural(),
                           fixture.diameter_m, true);
  const CropWindow unjittered = CropAroundBox(fixture.record.box, network.crop_context);
  std::vector<ApeSample> samples;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    core::Rng rng(seed);
    samples.push_back(sampler.Make(0, rng));
    const ApeSample& sample = samples.back();
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    ExpectConsistentTargets(sample, fixture.record, network, fixture.diameter_m);
    // The box centre stays inside the detector input, and the box is not empty.
    EXPECT_GE(sample.detector_centre_px.x(), 0.0);
    EXPECT_LE(sample.detector_centre_px.x(), network.detector_width_px);
    EXPECT_GE(sample.detector_centre_px.y(), 0.0);
    EXPECT_LE(sample.detector_centre_px.y(), network.detector_height_px);
    EXPECT_GT(sample.detector_size_px.x(), 0.0);
    EXPECT_GT(sample.detector_size_px.y(), 0.0);
    // Crop jitter: shift <= crop_shift x side per axis, scale within exp(+-crop_scale), plus
    // the rounding to whole pixels.
    const double max_shift = data.crop_shift * unjittered.side_px + 0.5 + 1e-9;
    EXPECT_LE(std::abs(sample.window.centre_px.x() - unjittered.centre_px.x()), max_shift);
    EXPECT_LE(std::abs(sample.window.centre_px.y() - unjittered.centre_px.y()), max_shift);
    EXPECT_LE(sample.window.side_px, unjittered.side_px * std::exp(data.crop_scale) + 0.5);
    EXPECT_GE(sample.window.side_px, unjittered.side_px * std::exp(-data.crop_scale) - 0.5);
    // The rotation crop's own, smaller jitter.
    const double max_rotation_shift = data.rotation_crop_shift * unjittered.side_px + 0.5 + 1e-9;
    const CropWindow& rotation = sample.rotation_window;
    EXPECT_LE(std::abs(rotation.centre_px.x() - unjittered.centre_px.x()), max_rotation_shift);
    EXPECT_LE(std::abs(rotation.centre_px.y() - unjittered.centre_px.y()), max_rotation_shift);
    EXPECT_LE(rotation.side_px, unjittered.side_px * std::exp(data.rotation_crop_scale) + 0.5);
    EXPECT_GE(rotation.side_px, unjittered.side_px * std::exp(-data.rotation_crop_scale) - 0.5);
  }
  ASSERT_LT(data.rotation_crop_shift, data.crop_shift);
  ASSERT_LT(data.rotation_crop_scale, data.crop_scale);
  int own_rotation_windows = 0;
  for (const ApeSample& sample : samples) {
    if (!SameWindow(sample.rotation_window, sample.window)) ++own_rotation_windows;
  }
  EXPECT_GE(own_rotation_windows, 8);
  // With the default (equal) jitters both networks share one crop.
  const ApeSampler shared({fixture.record}, network, ApeDataConfig{},
                          BackgroundSource::Procedural(), fixture.diameter_m, true);
  for (uint64_t seed = 0; seed < 4; ++seed) {
    core::Rng rng(seed);
    const ApeSample sample = shared.Make(0, rng);
    EXPECT_TRUE(SameWindow(sample.rotation_window, sample.window));
  }
  // Different seeds draw different samples; the same seed the same one.
  int distinct_windows = 0;
  for (size_t i = 1; i < samples.size(); ++i) {
    EXPECT_GT(cv::norm(samples[i].detector_image, samples[0].detector_image, cv::NORM_L1), 0.0);
    EXPECT_GT(cv::norm(samples[i].crop, samples[0].crop, cv::NORM_L1), 0.0);
    if (!SameWindow(samples[i].window, samples[0].window)) ++distinct_windows;
  }
  EXPECT_GE(distinct_windows, 8);
  core::Rng rng(5);
  ExpectSameSample(sampler.Make(0, rng), samples[5]);
}

// The 3 x 3 white marker (brightness 255 on 40) of `crop`, resampled by `scale`, has its centroid
// within `tolerance_px` of `at` and all of its brightness within 6 px.
void ExpectMarkerAt(const cv::Mat& crop, const Eigen::Vector2d& at, double scale,
                    double tolerance_px) {
  const cv::Point near(static_cast<int>(std::lround(at.x())) - 6,
                       static_cast<int>(std::lround(at.y())) - 6);
  ASSERT_TRUE(cv::Rect(0, 0, crop.cols, crop.rows).contains(near) &&
              cv::Rect(0, 0, crop.cols, crop.rows).contains(near + cv::Point(12, 12)));
  cv::Mat grey;
  cv::extractChannel(crop(cv::Rect(near, cv::Size(13, 13))), grey, 0);
  grey.convertTo(grey, CV_64F, 1.0, -40.0);
  cv::threshold(grey, grey, 0.0, 0.0, cv::THRESH_TOZERO);
  const cv::Moments m = cv::moments(grey);
  EXPECT_NEAR(m.m00 / (9 * 215 * scale * scale), 1.0, 0.1);
  ASSERT_GT(m.m00, 0.0);
  EXPECT_NEAR(near.x + m.m10 / m.m00, at.x(), tolerance_px);
  EXPECT_NEAR(near.y + m.m01 / m.m00, at.y(), tolerance_px);
}

// With crop_rotation_deg, a training crop is the view of a camera rolled about the viewing
// ray: V' with R_V'V = [M 0; 0 1], where M (2 x 2) maps crop offsets from the centre. The image,
// the origin target and the rotation target must all turn by that same M.
TEST(ApeSampler, TrainingRollTurnsTheCropAndBothTargetsTogether) {
  const TempDir dir;
  const camera::Intrinsics K = TestIntrinsics();
  // The origin projects onto the pixel (200, 90), marked white on a dark image; the box puts it
  // ~14 px from the crop centre so that the roll moves it visibly, and ~20 px from the crop's
  // edges, so that the warp's reflected border (BORDER_REFLECT101) never mirrors the marker
  // next to itself.
  const int u = 200, v = 90;
  const double z = 0.5;
  ApeImageRecord record;
  record.intrinsics = K;
  record.X_CO = ObjectPose(Eigen::Vector3d(0.4, -0.3, 0.2),
                           Eigen::Vector3d((u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z));
  record.box = {u - 15.0, v - 15.0, u + 35.0, v + 35.0};
  record.rgb_path = dir / "marked.png";
  cv::Mat image(K.height_px, K.width_px, CV_8UC3, cv::Scalar::all(40));
  image(cv::Rect(u - 1, v - 1, 3, 3)).setTo(cv::Scalar::all(255));
  io::WriteImage(record.rgb_path, image);

  ApeDataConfig data;
  data.crop_rotation_deg = 20.0;
  // No blending and no photometric change: the crop is the image, cut, resized and turned.
  data.keep_background_probability = 1.0;
  data.blend.brightness_jitter = 0.0;
  data.blend.contrast_jitter = 0.0;
  data.blend.hue_jitter_deg = 0.0;
  data.blend.saturation_jitter = 0.0;
  data.blend.blur_probability = 0.0;
  data.blend.noise_max_stddev = 0.0;
  const ApeNetworkConfig network = SamplerNetwork();  // kViewingRay.
  const ApeSampler sampler({record}, network, data, BackgroundSource::Procedural(),
                           ObjectBox().Diameter(), true);
  const camera::PinholeCamera camera(K);
  const int size = network.crop_size_px;
  const Eigen::Vector2d centre = Eigen::Vector2d::Constant(0.5 * (size - 1));
  // Two resamplings of a 3 x 3 square (and 8-bit rounding) keep its centroid within a few
  // tenths of a pixel; rolling the wrong way would move it by 2 x 14 px x sin(angle), 2.4 px at
  // 5 deg.
  constexpr double kMarkerTolerance_px = 0.5;
  int rolled = 0;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    core::Rng rng(seed);
    const ApeSample sample = sampler.Make(0, rng);
    const Eigen::Vector2d unrolled_origin =
        sample.rotation_window.ImageToCrop(Eigen::Vector2d(u, v), size);
    const Eigen::Matrix3d unrolled_target =
        RotationTarget(RotationFrame::kViewingRay, record.X_CO.rotation(), camera,
                       sample.rotation_window.centre_px);
    // The target turned about the ray's z axis only, by at most crop_rotation_deg.
    const Eigen::Matrix3d R_VpV = sample.rotation_target * unrolled_target.transpose();
    ASSERT_LT(geometry::RotationDeviation(R_VpV), 1e-9);
    EXPECT_NEAR(R_VpV(2, 2), 1.0, 1e-12);
    const double angle_deg =
        geometry::GeodesicAngle(R_VpV, Eigen::Matrix3d::Identity()) * 180 / M_PI;
    EXPECT_LE(angle_deg, data.crop_rotation_deg + 1e-9);
    if (angle_deg > 5.0) ++rolled;
    // The rotation crop turned by the same M: the marker lies where M puts the origin.
    const Eigen::Matrix2d M = R_VpV.topLeftCorner<2, 2>();
    ExpectMarkerAt(sample.rotation_crop, centre + M * (unrolled_origin - centre),
                   size / sample.rotation_window.side_px, kMarkerTolerance_px);
    // The position network's crop rolls by its own angle, its origin target with it.
    ExpectMarkerAt(sample.crop, sample.origin_in_crop_px, size / sample.window.side_px,
                   kMarkerTolerance_px);
  }
  EXPECT_GE(rolled, 6);  // Most draws rolled by more than 5 deg: the checks above had teeth.

  // In the camera frame the crop is never rolled.
  ApeNetworkConfig camera_frame = network;
  camera_frame.rotation_frame = RotationFrame::kCamera;
  const ApeSampler unrolled({record}, camera_frame, data, BackgroundSource::Procedural(),
                            ObjectBox().Diameter(), true);
  for (uint64_t seed = 0; seed < 4; ++seed) {
    core::Rng rng(seed);
    ExpectConsistentTargets(unrolled.Make(0, rng), record, camera_frame, ObjectBox().Diameter());
  }
}

// A disc of `radius` px around the pixel (u, v), 0.5 m away (its origin projects onto the
// centre), painted in `colour` over `image` (the table, changed in place); the image and the
// disc's mask are written to `dir`, and the record names them.
ApeImageRecord DiscRecord(const fs::path& dir, cv::Mat& image, const cv::Scalar& colour, int u,
                          int v, int radius) {
  const camera::Intrinsics K = TestIntrinsics();
  const double z = 0.5;
  ApeImageRecord record;
  record.intrinsics = K;
  record.X_CO = ObjectPose(Eigen::Vector3d(0.4, -0.3, 0.2),
                           Eigen::Vector3d((u - K.cx) * z / K.fx, (v - K.cy) * z / K.fy, z));
  record.box = {static_cast<double>(u - radius), static_cast<double>(v - radius),
                static_cast<double>(u + radius + 1), static_cast<double>(v + radius + 1)};
  record.rgb_path = dir / "disc.png";
  record.mask_path = dir / "disc_mask.png";
  cv::Mat mask = cv::Mat::zeros(K.height_px, K.width_px, CV_8UC1);
  cv::circle(mask, cv::Point(u, v), radius, cv::Scalar(255), cv::FILLED);
  image.setTo(colour, mask);
  io::WriteImage(record.rgb_path, image);
  io::WriteImage(*record.mask_path, mask);
  return record;
}

// A rolled crop's box target is the box of the rolled object region, which for a round object
// stays its diameter, not the bound of the rolled box's corners (up to 1.41 x wider).
TEST(ApeSampler, RolledCropBoxIsTheBoxOfTheRolledMask) {
  const TempDir dir;
  const camera::Intrinsics K = TestIntrinsics();
  const int u = 150, v = 110, radius = 30;
  cv::Mat image(K.height_px, K.width_px, CV_8UC3, cv::Scalar::all(40));
  const ApeImageRecord record = DiscRecord(dir.path(), image, cv::Scalar::all(200), u, v, radius);

  ApeDataConfig data;
  data.crop_rotation_deg = 45.0;
  data.keep_background_probability = 1.0;
  // Small shifts, no scaling: the disc stays inside the crop (1.3 x its diameter) as it turns.
  data.crop_shift = 0.05;
  data.crop_scale = 0.0;
  const ApeNetworkConfig network = SamplerNetwork();  // kViewingRay.
  const ApeSampler sampler({record}, network, data, BackgroundSource::Procedural(),
                           ObjectBox().Diameter(), true);
  const int size = network.crop_size_px;
  for (uint64_t seed = 0; seed < 12; ++seed) {
    SCOPED_TRACE(::testing::Message() << "seed " << seed);
    core::Rng rng(seed);
    const ApeSample sample = sampler.Make(0, rng);
    // The origin projects onto the disc's centre, so the rolled origin target is where the
    // disc's centre went; the disc's box keeps its diameter (within a few px after two
    // nearest-neighbour resamplings), where the box of the rolled box's corners would be
    // (cos a + |sin a|) x as wide: 1.22 x at 15 deg, 1.41 x at 45 deg.
    const double scale = size / sample.window.side_px;
    const geometry::Box2& box = sample.box_in_crop;
    EXPECT_NEAR(0.5 * (box.x_min + box.x_max), sample.origin_in_crop_px.x() + 0.5, 1.0);
    EXPECT_NEAR(0.5 * (box.y_min + box.y_max), sample.origin_in_crop_px.y() + 0.5, 1.0);
    EXPECT_NEAR(box.Width(), (2 * radius + 1) * scale, 2.5);
    EXPECT_NEAR(box.Height(), (2 * radius + 1) * scale, 2.5);
  }
}

// Pearson correlation of the horizontal differences of `a` and `b` (grey) over `where`.
double GradientCorrelation(const cv::Mat& a, const cv::Mat& b, const cv::Mat& where) {
  cv::Mat ga, gb;
  cv::cvtColor(a, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b, gb, cv::COLOR_BGR2GRAY);
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  int n = 0;
  for (int r = 0; r < where.rows; ++r) {
    for (int c = 0; c + 1 < where.cols; ++c) {
      if (where.at<uint8_t>(r, c) == 0 || where.at<uint8_t>(r, c + 1) == 0) continue;
      const double x = ga.at<uint8_t>(r, c + 1) - ga.at<uint8_t>(r, c);
      const double y = gb.at<uint8_t>(r, c + 1) - gb.at<uint8_t>(r, c);
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y, ++n;
    }
  }
  const double cov = sab - sa * sb / n;
  return cov / std::sqrt((saa - sa * sa / n) * (sbb - sb * sb / n));
}

TEST(ApeSampler, BlendBoxPastesTheRectangleAroundTheBoxInsteadOfTheMask) {
  // A disc (the object's mask) on a striped table: the box's corners, outside the disc, show
  // the stripes in the capture and keep them only when the pasted region is the box.
  const TempDir dir;
  const camera::Intrinsics K = TestIntrinsics();
  const int u = 150, v = 110, radius = 30;
  cv::Mat image(K.height_px, K.width_px, CV_8UC3, cv::Scalar::all(40));
  for (int c = 0; c < K.width_px; c += 8) {
    image.colRange(c, std::min(c + 4, K.width_px)).setTo(cv::Scalar::all(220));
  }
  const ApeImageRecord record =
      DiscRecord(dir.path(), image, cv::Scalar(30, 90, 200), u, v, radius);

  const ApeNetworkConfig network = SamplerNetwork();
  const int size = network.crop_size_px;
  ApeDataConfig data;
  data.blend.mask_dilation_px = 0;
  data.blend.blend_mode = BlendModeChoice::kNormal;
  data.blend_box_margin = 0.0;
  auto corner_correlation = [&](double box_probability) {
    data.blend_box_probability = box_probability;
    // Validation samples always blend and are not jittered.
    const ApeSampler sampler({record}, network, data, BackgroundSource::Procedural(),
                             ObjectBox().Diameter(), false);
    core::Rng rng(11);
    const ApeSample sample = sampler.Make(0, rng);
    // The box's corners in the crop: inside the box, 2 crop px away from its edges and from
    // the disc.
    const double scale = size / sample.window.side_px;
    const geometry::Box2 box = sample.window.BoxToCrop(record.box, size);
    const Eigen::Vector2d centre = sample.window.ImageToCrop(Eigen::Vector2d(u, v), size);
    cv::Mat corners = cv::Mat::zeros(size, size, CV_8UC1);
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) {
        const bool inside = c > box.x_min + 2 && c + 1 < box.x_max - 2 && r > box.y_min + 2 &&
                            r + 1 < box.y_max - 2;
        const bool off_disc = (Eigen::Vector2d(c, r) - centre).norm() > radius * scale + 2;
        if (inside && off_disc) corners.at<uint8_t>(r, c) = 255;
      }
    }
    EXPECT_GT(cv::countNonZero(corners), 40);
    return GradientCorrelation(sample.crop, CropImage(image, sample.window, size, false), corners);
  };
  EXPECT_GT(corner_correlation(1.0), 0.9);  // The stripes came along with the box.
  EXPECT_LT(corner_correlation(0.0), 0.5);  // Only the disc was pasted.
}

TEST(ApeSampler, RejectsAnImageWhoseSizeDiffersFromItsScene) {
  const TempDir dir;
  const fs::path split = dir / "train";
  const geometry::RigidTransform X_CO =
      ObjectPose(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.0, 0.0, 0.5));
  {
    io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(split, 1));
    io::WriteImage(writer.RgbPath(0), cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(100)));
    writer.AddImage(0, Entry({{kObjId, X_CO}}));
    io::WriteImage(writer.RgbPath(1), cv::Mat(120, 160, CV_8UC3, cv::Scalar::all(100)));
    writer.AddImage(1, Entry({{kObjId, X_CO}}));
    writer.Flush();
  }
  const auto records = ListApeImages({split}, kObjId, ObjectBox(), MaskSource::kAuto);
  ASSERT_EQ(records.size(), 2u);
  const ApeSampler sampler(records, SamplerNetwork(), ApeDataConfig{},
                           BackgroundSource::Procedural(), ObjectBox().Diameter(), false);
  core::Rng rng(1);
  EXPECT_NO_THROW(sampler.Make(0, rng));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { sampler.Make(1, rng); }),
              AllOf(HasSubstr(records[1].rgb_path.string()), HasSubstr("160 x 120"),
                    HasSubstr("320 x 240")));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { sampler.Make(2, rng); }),
              HasSubstr("index 2"));
}

TEST(ApeSampler, RejectsBadArguments) {
  const ApeNetworkConfig network = SamplerNetwork();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                ApeSampler({}, network, ApeDataConfig{}, BackgroundSource::Procedural(), 0.1, true);
              }),
              HasSubstr("no labelled images"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                ApeSampler({Record(1, 0)}, network, ApeDataConfig{}, BackgroundSource::Procedural(),
                           -1.0, true);
              }),
              HasSubstr("diameter_m (-1)"));
  ApeDataConfig bad;
  bad.crop_scale = 0.7;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                ApeSampler({Record(1, 0)}, network, bad, BackgroundSource::Procedural(), 0.1, true);
              }),
              HasSubstr("crop_scale (0.7)"));
}

}  // namespace
}  // namespace graspose::rigid
