#include "ape_synthetic.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"

namespace graspose::testing {

rigid::ObjectConfig SyntheticApeObject() {
  rigid::ObjectConfig object;
  object.name = "block";
  object.obj_id = 1;
  object.dimensions_m = Eigen::Vector3d(0.10, 0.06, 0.04);
  rigid::GraspSpec grasp;
  grasp.name = "top";
  grasp.p_OG = Eigen::Vector3d(0.0, 0.0, 0.04);
  grasp.approach_O = -Eigen::Vector3d::UnitZ();
  object.grasps.push_back(grasp);
  return object;
}

camera::Intrinsics SyntheticApeCamera() {
  camera::Intrinsics K;
  K.width_px = 96;
  K.height_px = 72;
  K.fx = K.fy = 110.0;
  K.cx = 47.5;
  K.cy = 35.5;
  return K;
}

void WriteSyntheticApeSplit(const std::filesystem::path& split_dir, int images, uint64_t seed) {
  const rigid::ObjectConfig object = SyntheticApeObject();
  const camera::Intrinsics K = SyntheticApeCamera();
  const camera::PinholeCamera camera(K);
  const Eigen::Matrix<double, 3, 8> corners = object.Box().Corners();
  // Faces as corner indices (Box3::Corners: bit 0 x, bit 1 y, bit 2 z).
  const std::array<std::array<int, 4>, 6> faces = {
      {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}}};
  const std::array<cv::Scalar, 6> colours = {cv::Scalar(40, 40, 220),  cv::Scalar(40, 220, 40),
                                             cv::Scalar(220, 40, 40),  cv::Scalar(40, 220, 220),
                                             cv::Scalar(220, 40, 220), cv::Scalar(220, 220, 40)};
  const std::filesystem::path scene_dir = split_dir / "000000";
  io::BopSceneWriter writer = io::BopSceneWriter::Create(scene_dir);
  core::Rng rng(seed);
  for (int id = 0; id < images; ++id) {
    const Eigen::Matrix3d R = geometry::UniformRandomRotation(rng);
    const Eigen::Vector3d t(rng.Uniform(-0.05, 0.05), rng.Uniform(-0.04, 0.04),
                            rng.Uniform(0.45, 0.7));
    const geometry::RigidTransform X_CO(R, t - R * object.Box().Centre());
    cv::Mat image(K.height_px, K.width_px, CV_8UC3);
    cv::randu(image, cv::Scalar::all(90), cv::Scalar::all(150));
    cv::Mat mask(K.height_px, K.width_px, CV_8UC1, cv::Scalar(0));
    // Painter's algorithm: far faces first.
    std::vector<std::pair<double, int>> order;
    for (int f = 0; f < 6; ++f) {
      double depth = 0.0;
      for (const int c : faces[f]) depth += (X_CO * corners.col(c)).z();
      order.emplace_back(-depth, f);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [depth, f] : order) {
      std::vector<cv::Point> polygon;
      for (const int c : faces[f]) {
        const Eigen::Vector2d p = *camera.Project(X_CO * corners.col(c));
        polygon.emplace_back(static_cast<int>(std::lround(p.x())),
                             static_cast<int>(std::lround(p.y())));
      }
      cv::fillConvexPoly(image, polygon, colours[f]);
      cv::fillConvexPoly(mask, polygon, cv::Scalar(255));
    }
    const cv::Rect box = cv::boundingRect(mask);
    io::BopImageEntry entry;
    entry.camera = io::BopCameraEntry::FromIntrinsics(K);
    entry.gt.push_back({object.obj_id, X_CO});
    io::BopGtInfo info;
    info.bbox_obj = {box.x, box.y, box.width, box.height};
    info.bbox_visib = info.bbox_obj;
    info.px_count_all = info.px_count_valid = info.px_count_visib = cv::countNonZero(mask);
    info.visib_fract = 1.0;
    entry.gt_info = std::vector<io::BopGtInfo>{info};
    io::WriteImage(io::BopRgbPath(scene_dir, id), image);
    io::WriteMask(io::BopMaskPath(scene_dir, id, 0), mask);
    io::WriteMask(io::BopMaskVisibPath(scene_dir, id, 0), mask);
    writer.AddImage(id, entry);
  }
  writer.Flush();
  io::BopObjectInfo info;
  info.obj_id = object.obj_id;
  info.diameter_m = object.BoxDiameter();
  info.min_m = object.Box().min_O;
  info.size_m = object.Box().Size();
  io::WriteBopModelsInfo(split_dir.parent_path() / "models" / "models_info.json",
                         {{object.obj_id, info}});
}

rigid::ApeTrainConfig TinyApeTrainConfig(int64_t steps) {
  nlohmann::json document = {{"steps", steps},
                             {"batch_size", 4},
                             {"loader_workers", 1},
                             {"threads", 1},
                             {"eval_every", std::max<int64_t>(1, steps / 2)},
                             {"checkpoint_every", std::max<int64_t>(1, steps / 2)},
                             {"network",
                              {{"detector_width_px", 64},
                               {"detector_height_px", 48},
                               {"detector", {{"stacks", 1}, {"depth", 2}, {"channels", 8}}},
                               {"crop_size_px", 32},
                               {"position", {{"stacks", 1}, {"depth", 2}, {"channels", 8}}},
                               {"depth", {{"base_width", 4}}},
                               {"rotation", {{"base_width", 4}}}}},
                             {"data", {{"val_fraction", 0.25}}}};
  return rigid::ApeTrainConfigFromJson(document, "TinyApeTrainConfig");
}

}  // namespace graspose::testing
