// Estimating with a trained APE model (ape_estimator.h): the model folder's checks, the depth
// network's box and crop, and independence from the camera matrix, on a tiny synthetic dataset.
#include "graspose/rigid/ape/ape_estimator.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/LU>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/image_tensor.h"
#include "graspose/rigid/ape/ape_data.h"
#include "graspose/rigid/ape/ape_network.h"
#include "graspose/rigid/ape/ape_train.h"
#include "graspose/rigid/ape/crop_geometry.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"
#include "support/rigid/ape_synthetic.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using testing::MessageOf;
using testing::SyntheticApeCamera;
using testing::SyntheticApeObject;
using testing::TempDir;
using testing::TinyApeTrainConfig;
using ApeTrainTest = testing::SyntheticApeSplitTest;

TEST_F(ApeTrainTest, EstimatorRejectsOtherVersionsMissingFilesAndWrongImageSizes) {
  TempDir out;
  TrainApe({Split()}, SyntheticApeObject(), TinyApeTrainConfig(2), out / "m",
           testing::QuietProgress());
  const fs::path model = out / "m" / kApeModelDir;
  ApeEstimator estimator(out / "m", "cpu");
  const cv::Mat image(72, 96, CV_8UC3, cv::Scalar::all(100));
  camera::Intrinsics other = SyntheticApeCamera();
  other.width_px = 128;
  const std::string size_message = MessageOf<std::invalid_argument>([&] {
    estimator.EstimateFromBox(image, camera::PinholeCamera(other),
                              Detection{geometry::Box2{10, 10, 40, 40}, 1.0});
  });
  EXPECT_NE(size_message.find("96 x 72"), std::string::npos) << size_message;
  EXPECT_NE(size_message.find("128 x 72"), std::string::npos) << size_message;

  fs::copy(out / "m", out / "old", fs::copy_options::recursive);
  nlohmann::json manifest = io::ReadJsonFile(out / "old" / kApeModelDir / "manifest.json");
  manifest["format_version"] = 99;
  io::WriteJsonFile(out / "old" / kApeModelDir / "manifest.json", manifest);
  const std::string version_message =
      MessageOf<std::runtime_error>([&] { ApeEstimator(out / "old", "cpu"); });
  EXPECT_NE(version_message.find("format 99"), std::string::npos) << version_message;

  fs::remove(model / "model.pt");
  const std::string missing_message =
      MessageOf<std::runtime_error>([&] { ApeEstimator(out / "m", "cpu"); });
  EXPECT_NE(missing_message.find("model.pt"), std::string::npos) << missing_message;
}

// A model trained with one camera gives the same pose with another camera matrix when the
// image is what that camera would see: twice the focal length (the image scaled by 2) and a
// shifted principal point (the image shifted). Tx, Ty come from eq. 4.1 with the camera at
// hand, and the depth network's target is normalised by the focal length and crop size.
// A copy of the model folder `from` whose depth network outputs `outputs` (normalised depth,
// then the encoded box) whatever it sees: its last layer's weights zeroed, its bias set.
void WriteConstantDepthModel(const fs::path& from, const fs::path& to,
                             const std::vector<float>& outputs) {
  const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(from);
  const ApeNetworkConfig network =
      ApeNetworkConfigFromJson(manifest.config.at("network"), "manifest", ApeNetworkPreset("cpu"));
  ApeNetwork model(network);
  learn::LoadCheckpoint(from, *model, nullptr);
  torch::NoGradGuard no_grad;
  for (auto& item : model->named_parameters()) {
    if (item.key() == "depth.fc.weight") item.value().zero_();
    if (item.key() == "depth.fc.bias") item.value().copy_(torch::tensor(outputs));
  }
  learn::SaveCheckpoint(to, *model, nullptr, manifest);
}

// The depth network's box outputs refine the detector's box: the estimator cuts the crop again
// around the refined box (box_refinements times) and reports the last refined box.
TEST_F(ApeTrainTest, TheDepthNetworksBoxRecutsTheCropAndIsReported) {
  TempDir out;
  const ApeTrainConfig config = TinyApeTrainConfig(2);
  ASSERT_EQ(config.network.depth.num_outputs, 5);
  ASSERT_EQ(config.network.box_refinements, 1);
  TrainApe({Split()}, SyntheticApeObject(), config, out / "m", testing::QuietProgress());
  // The box: 0.1 crop sides right of and 0.05 above the crop's centre, 0.5 x 0.4 crop sides.
  const Eigen::Vector4d code(0.1, -0.05, 0.5, 0.4);
  const float normalised = 1.2f;
  WriteConstantDepthModel(out / "m" / kApeModelDir, out / "constant",
                          {normalised, static_cast<float>(code[0]), static_cast<float>(code[1]),
                           static_cast<float>(code[2]), static_cast<float>(code[3])});
  ApeEstimator estimator(out / "constant", "cpu");
  const io::BopScene scene = io::ReadBopScene(Split() / "000000");
  const cv::Mat image = io::ReadColorImage(*scene.FindColorImage(3));
  const camera::Intrinsics K = SyntheticApeCamera();
  const geometry::Box2 detected{40.0, 30.0, 90.0, 70.0};
  const ApeEstimate estimate =
      estimator.EstimateFromBox(image, camera::PinholeCamera(K), {detected, 0.8});

  // The same steps by hand: crop around the detection, read the box, crop around it, read it.
  const int size = config.network.crop_size_px;
  const auto refine = [&](const geometry::Box2& box, CropWindow* window) {
    *window = RoundToPixels(CropAroundBox(box, config.network.crop_context));
    // Crop pixels k cover [k, k + 1) as box edges: the crop's side maps onto the window's.
    const geometry::Box2 in_crop = DecodeCropBox(code, size);
    const double scale = window->side_px / size;
    const double left = window->centre_px.x() + 0.5 - 0.5 * window->side_px;
    const double top = window->centre_px.y() + 0.5 - 0.5 * window->side_px;
    return geometry::Box2{left + in_crop.x_min * scale, top + in_crop.y_min * scale,
                          left + in_crop.x_max * scale, top + in_crop.y_max * scale};
  };
  CropWindow first, second;
  const geometry::Box2 once = refine(detected, &first);
  const geometry::Box2 twice = refine(once, &second);
  EXPECT_NEAR(estimate.pose.box.x_min, twice.x_min, 1e-3);
  EXPECT_NEAR(estimate.pose.box.y_min, twice.y_min, 1e-3);
  EXPECT_NEAR(estimate.pose.box.x_max, twice.x_max, 1e-3);
  EXPECT_NEAR(estimate.pose.box.y_max, twice.y_max, 1e-3);
  // The refined box is not the detection, and the depth is read off the second crop.
  EXPECT_GT(std::abs(twice.Width() - detected.Width()), 5.0);
  const double D = SyntheticApeObject().BoxDiameter();
  EXPECT_NEAR(estimate.network_tz_m, DepthFromNormalised(normalised, second, K, D), 1e-6);
  EXPECT_GT(std::abs(estimate.network_tz_m - DepthFromNormalised(normalised, first, K, D)), 1e-3);
  EXPECT_EQ(estimate.pose.score, 0.8);
  // A true box is taken as it is.
  const ApeEstimate exact =
      estimator.EstimateFromBox(image, camera::PinholeCamera(K), {detected, 0.8}, false);
  EXPECT_EQ(exact.pose.box.x_min, detected.x_min);
  EXPECT_EQ(exact.pose.box.y_max, detected.y_max);
  EXPECT_NEAR(exact.network_tz_m, DepthFromNormalised(normalised, first, K, D), 1e-6);
}

// RotationCrop::kDepth: the rotation network sees the crop around the box's centre spanning
// rotation_crop_context diameters at the estimated depth, black outside its disc, and its
// output is decoded in the viewing-ray frame of that crop's centre. Model folders from before
// the field load with the box crop.
TEST_F(ApeTrainTest, ADepthRotationCropIsCutAtTheEstimatedDepth) {
  TempDir out;
  ApeTrainConfig config = TinyApeTrainConfig(2);
  config.network.rotation_crop = RotationCrop::kDepth;
  config.network.rotation_crop_context = 1.4;
  TrainApe({Split()}, SyntheticApeObject(), config, out / "m", testing::QuietProgress());
  const float normalised = 1.1f;
  WriteConstantDepthModel(out / "m" / kApeModelDir, out / "constant",
                          {normalised, 0.0f, 0.0f, 0.6f, 0.6f});
  ApeEstimator estimator(out / "constant", "cpu");
  ASSERT_EQ(estimator.network_config().rotation_crop, RotationCrop::kDepth);
  const io::BopScene scene = io::ReadBopScene(Split() / "000000");
  const cv::Mat image = io::ReadColorImage(*scene.FindColorImage(3));
  const camera::Intrinsics K = SyntheticApeCamera();
  const camera::PinholeCamera camera(K);
  const geometry::Box2 detected{40.0, 30.0, 90.0, 70.0};
  const ApeEstimate estimate = estimator.EstimateFromBox(image, camera, {detected, 0.8}, false);

  // The same steps by hand.
  const int size = config.network.crop_size_px;
  const double D = SyntheticApeObject().BoxDiameter();
  const CropWindow window = RoundToPixels(CropAroundBox(detected, config.network.crop_context));
  const double tz = DepthFromNormalised(normalised, window, K, D);
  EXPECT_NEAR(estimate.network_tz_m, tz, 1e-9);
  const CropWindow rotation_window = RoundToPixels(CropAtDepth(detected.Centre(), tz, K, D, 1.4));
  EXPECT_NE(rotation_window.side_px, window.side_px);
  const cv::Mat crop = MaskOutsideDisc(CropImage(image, rotation_window, size), 0.5 * size);
  ApeNetwork network(estimator.network_config());
  learn::LoadCheckpoint(out / "constant", *network, nullptr);
  network->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor R =
      network->ForwardRotation(learn::ImagesToTensor({crop}, torch::Device(torch::kCPU)))
          .to(torch::kFloat64);
  Eigen::Matrix3d target;
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) target(row, col) = R[0][row][col].item<double>();
  }
  const Eigen::Matrix3d expected =
      RotationFromTarget(config.network.rotation_frame, target, camera, rotation_window.centre_px);
  EXPECT_LT(geometry::GeodesicAngle(estimate.pose.X_CO.rotation(), expected), 1e-5);

  // The manifest of a model from before rotation_crop existed.
  nlohmann::json manifest = io::ReadJsonFile(out / "constant" / "manifest.json");
  ASSERT_TRUE(manifest["config"]["network"].contains("rotation_crop"));
  manifest["config"]["network"].erase("rotation_crop");
  io::WriteJsonFile(out / "constant" / "manifest.json", manifest);
  EXPECT_EQ(ApeEstimator(out / "constant", "cpu").network_config().rotation_crop,
            RotationCrop::kBox);
}

TEST_F(ApeTrainTest, TheBoxCentreAnchorPlacesTheOriginFromTheRotation) {
  TempDir out;
  ApeTrainConfig config = TinyApeTrainConfig(2);
  config.network.anchor = PoseAnchor::kBoxCentre;
  TrainApe({Split()}, SyntheticApeObject(), config, out / "m", testing::QuietProgress());
  ApeEstimator estimator(out / "m", "cpu");
  ASSERT_EQ(estimator.network_config().anchor, PoseAnchor::kBoxCentre);
  const io::BopScene scene = io::ReadBopScene(Split() / "000000");
  const cv::Mat image = io::ReadColorImage(*scene.FindColorImage(3));
  const camera::PinholeCamera camera(SyntheticApeCamera());
  const ApeEstimate estimate =
      estimator.EstimateFromBox(image, camera, {{40.0, 30.0, 90.0, 70.0}, 0.8}, false);
  // The networks located the box centre: it projects to their image position at their depth,
  // and the origin lies R_CO c_O away from it.
  const Eigen::Vector3d c_O = SyntheticApeObject().Box().Centre();
  ASSERT_GT(c_O.norm(), 0.01);
  const Eigen::Vector3d centre_C = estimate.pose.X_CO * c_O;
  EXPECT_NEAR(centre_C.z(), estimate.tz_m, 1e-9);
  EXPECT_LT((*camera.Project(centre_C) - estimate.centre_px).norm(), 1e-6);
  EXPECT_GT((*camera.Project(estimate.pose.X_CO.translation()) - estimate.centre_px).norm(), 0.5);
  // The depth: half the depth network's and half the box's (the presets' box_depth_weight),
  // the box's being the depth at which the object's box, so turned, fills the refined box.
  ASSERT_EQ(estimator.network_config().box_depth_weight, 0.5);
  ASSERT_GT(estimate.box_tz_m, 0.0);
  EXPECT_NEAR(estimate.tz_m, std::sqrt(estimate.network_tz_m * estimate.box_tz_m), 1e-9);
  const std::optional<double> from_box = DepthFromBox(
      camera, estimate.pose.X_CO.rotation(), SyntheticApeObject().Box(), c_O, estimate.centre_px,
      estimate.pose.box, estimate.network_tz_m / 4.0, estimate.network_tz_m * 4.0);
  ASSERT_TRUE(from_box.has_value());
  EXPECT_NEAR(*from_box, estimate.box_tz_m, 1e-6);

  // A model folder from before the fields located the origin with the depth network alone.
  nlohmann::json manifest = io::ReadJsonFile(out / "m" / kApeModelDir / "manifest.json");
  manifest["config"]["network"].erase("anchor");
  manifest["config"]["network"].erase("box_depth_weight");
  io::WriteJsonFile(out / "m" / kApeModelDir / "manifest.json", manifest);
  ApeEstimator old(out / "m", "cpu");
  EXPECT_EQ(old.network_config().anchor, PoseAnchor::kOrigin);
  EXPECT_EQ(old.network_config().box_depth_weight, 0.0);
  const ApeEstimate network_only =
      old.EstimateFromBox(image, camera, {{40.0, 30.0, 90.0, 70.0}, 0.8}, false);
  EXPECT_EQ(network_only.tz_m, network_only.network_tz_m);
  EXPECT_EQ(network_only.box_tz_m, 0.0);
}

TEST_F(ApeTrainTest, PosesDoNotDependOnTheCameraMatrix) {
  TempDir out;
  TrainApe({Split()}, SyntheticApeObject(), TinyApeTrainConfig(20), out / "m",
           testing::QuietProgress());
  ApeEstimator estimator(out / "m", "cpu");
  const io::BopScene scene = io::ReadBopScene(Split() / "000000");
  const cv::Mat image = io::ReadColorImage(*scene.FindColorImage(3));
  const io::BopBoxPx& b = (*scene.image(3).gt_info)[0].bbox_visib;
  const geometry::Box2 box{static_cast<double>(b.x), static_cast<double>(b.y),
                           static_cast<double>(b.x + b.width), static_cast<double>(b.y + b.height)};
  const camera::Intrinsics K = SyntheticApeCamera();
  const ApeEstimate base = estimator.EstimateFromBox(image, camera::PinholeCamera(K), {box, 1.0});

  // Shifted principal point: the same pixels 8 px right and 4 px down.
  cv::Mat shifted(K.height_px + 4, K.width_px + 8, CV_8UC3, cv::Scalar::all(0));
  image.copyTo(shifted(cv::Rect(8, 4, K.width_px, K.height_px)));
  camera::Intrinsics K_shift = K;
  K_shift.width_px += 8;
  K_shift.height_px += 4;
  K_shift.cx += 8;
  K_shift.cy += 4;
  const ApeEstimate moved = estimator.EstimateFromBox(
      shifted, camera::PinholeCamera(K_shift),
      {geometry::Box2{box.x_min + 8, box.y_min + 4, box.x_max + 8, box.y_max + 4}, 1.0});
  EXPECT_LT((moved.pose.X_CO.translation() - base.pose.X_CO.translation()).norm(), 1e-6);
  EXPECT_LT(geometry::GeodesicAngle(moved.pose.X_CO.rotation(), base.pose.X_CO.rotation()), 1e-6);

  // Twice the focal length: what the network sees (the crop) and what it predicts (origin in
  // the crop, normalised depth, rotation in the viewing-ray frame) are the same for the view of
  // a camera with fx, fy, cx, cy doubled, and they decode to the true pose with either camera.
  const geometry::RigidTransform X_CO = scene.image(3).gt[0].X_CO;
  camera::Intrinsics K2 = K;
  K2.width_px *= 2;
  K2.height_px *= 2;
  K2.fx *= 2;
  K2.fy *= 2;
  K2.cx *= 2;
  K2.cy *= 2;
  const camera::PinholeCamera camera1(K), camera2(K2);
  const CropWindow window1 = CropAroundBox(box, 1.3);
  const CropWindow window2 = CropAroundBox(
      geometry::Box2{2 * box.x_min, 2 * box.y_min, 2 * box.x_max, 2 * box.y_max}, 1.3);
  const double D = SyntheticApeObject().BoxDiameter();
  const Eigen::Vector2d origin1 = window1.ImageToCrop(*camera1.Project(X_CO.translation()), 32);
  const Eigen::Vector2d origin2 = window2.ImageToCrop(*camera2.Project(X_CO.translation()), 32);
  EXPECT_LT((origin1 - origin2).norm(), 1e-9);
  const double depth1 = NormalisedDepth(X_CO.translation().z(), window1, K, D);
  const double depth2 = NormalisedDepth(X_CO.translation().z(), window2, K2, D);
  EXPECT_NEAR(depth1, depth2, 1e-12);
  const Eigen::Matrix3d target1 =
      RotationTarget(RotationFrame::kViewingRay, X_CO.rotation(), camera1, window1.centre_px);
  const Eigen::Matrix3d target2 =
      RotationTarget(RotationFrame::kViewingRay, X_CO.rotation(), camera2, window2.centre_px);
  EXPECT_LT(geometry::GeodesicAngle(target1, target2), 1e-9);
  // Decoding with the camera at hand (eq. 4.1 for Tx, Ty).
  const Eigen::Vector3d t2 = camera2.PositionFromCentreAndDepth(
      window2.CropToImage(origin2, 32), DepthFromNormalised(depth1, window2, K2, D));
  EXPECT_LT((t2 - X_CO.translation()).norm(), 1e-9);
}

}  // namespace
}  // namespace graspose::rigid
