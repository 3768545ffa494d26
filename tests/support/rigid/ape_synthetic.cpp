#include "ape_synthetic.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <map>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/io/ply.h"

namespace graspose::testing {
namespace {

// The box faces as corner indices (Box3::Corners: bit 0 x, bit 1 y, bit 2 z).
constexpr std::array<std::array<int, 4>, 6> kBoxFaces = {
    {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}}};

}  // namespace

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
      for (const int c : kBoxFaces[f]) depth += (X_CO * corners.col(c)).z();
      order.emplace_back(-depth, f);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [depth, f] : order) {
      std::vector<cv::Point> polygon;
      for (const int c : kBoxFaces[f]) {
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

namespace {

// Face colours (BGR) of object `obj_id` of the LINEMOD-layout dataset: each object its own hues.
cv::Scalar LinemodFaceColour(int obj_id, int face) {
  const int hue = (obj_id * 47 + face * 29) % 180;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 200, 60 + 30 * face));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

geometry::Box3 CentredBox(const Eigen::Vector3d& size) {
  geometry::Box3 box;
  box.min_O = -0.5 * size;
  box.max_O = 0.5 * size;
  return box;
}

// The box as a mesh in mm with a colour per face (4 vertices per face, 2 triangles).
io::Mesh ColouredBoxMesh(int obj_id, const geometry::Box3& box) {
  const Eigen::Matrix<double, 3, 8> corners = box.Corners();
  io::Mesh mesh;
  mesh.vertices.resize(3, 24);
  mesh.colors.resize(3, 24);
  mesh.triangles.resize(3, 12);
  for (int f = 0; f < 6; ++f) {
    const cv::Scalar bgr = LinemodFaceColour(obj_id, f);
    for (int k = 0; k < 4; ++k) {
      mesh.vertices.col(4 * f + k) = corners.col(kBoxFaces[f][k]);
      mesh.colors.col(4 * f + k) << static_cast<unsigned char>(bgr[2]),
          static_cast<unsigned char>(bgr[1]), static_cast<unsigned char>(bgr[0]);
    }
    mesh.triangles.col(2 * f) << 4 * f, 4 * f + 1, 4 * f + 2;
    mesh.triangles.col(2 * f + 1) << 4 * f, 4 * f + 2, 4 * f + 3;
  }
  return mesh;
}

void WriteLinemodScene(const std::filesystem::path& scene_dir, int images, core::Rng& rng) {
  const camera::Intrinsics K = SyntheticLinemod::Camera();
  const camera::PinholeCamera camera(K);
  io::BopSceneWriter writer = io::BopSceneWriter::Create(scene_dir);
  for (int id = 0; id < images; ++id) {
    cv::Mat image(K.height_px, K.width_px, CV_8UC3);
    cv::randu(image, cv::Scalar::all(70), cv::Scalar::all(170));
    // Object index + 1 per pixel of the front-most face, for the visible boxes.
    cv::Mat ids(K.height_px, K.width_px, CV_8UC1, cv::Scalar(0));
    struct Face {
      double depth;
      int object;
      int face;
      std::vector<cv::Point> polygon;
    };
    std::vector<Face> faces;
    io::BopImageEntry entry;
    entry.camera = io::BopCameraEntry::FromIntrinsics(K);
    std::vector<cv::Rect> full_boxes;
    for (int o = 0; o < SyntheticLinemod::kObjects; ++o) {
      const int obj_id = o + 1;
      const Eigen::Vector3d t(0.1 * (o - 1) + rng.Uniform(-0.01, 0.01), rng.Uniform(-0.03, 0.03),
                              rng.Uniform(0.5, 0.6));
      const geometry::RigidTransform X_CO(geometry::UniformRandomRotation(rng), t);
      entry.gt.push_back({obj_id, X_CO});
      const Eigen::Matrix<double, 3, 8> corners =
          CentredBox(SyntheticLinemod::Size(obj_id)).Corners();
      cv::Mat silhouette(K.height_px, K.width_px, CV_8UC1, cv::Scalar(0));
      for (int f = 0; f < 6; ++f) {
        Face face{0.0, o, f, {}};
        for (const int c : kBoxFaces[f]) {
          const Eigen::Vector3d p_C = X_CO * corners.col(c);
          face.depth += p_C.z();
          const Eigen::Vector2d p = *camera.Project(p_C);
          face.polygon.emplace_back(static_cast<int>(std::lround(p.x())),
                                    static_cast<int>(std::lround(p.y())));
        }
        cv::fillConvexPoly(silhouette, face.polygon, cv::Scalar(255));
        faces.push_back(std::move(face));
      }
      full_boxes.push_back(cv::boundingRect(silhouette));
    }
    // Painter's algorithm over every object's faces: far faces first.
    std::sort(faces.begin(), faces.end(),
              [](const Face& a, const Face& b) { return a.depth > b.depth; });
    for (const Face& face : faces) {
      cv::fillConvexPoly(image, face.polygon, LinemodFaceColour(face.object + 1, face.face));
      cv::fillConvexPoly(ids, face.polygon, cv::Scalar(face.object + 1));
    }
    entry.gt_info = std::vector<io::BopGtInfo>();
    for (int o = 0; o < SyntheticLinemod::kObjects; ++o) {
      const cv::Rect visible = cv::boundingRect(ids == o + 1);
      io::BopGtInfo info;
      info.bbox_obj = {full_boxes[o].x, full_boxes[o].y, full_boxes[o].width, full_boxes[o].height};
      info.bbox_visib = {visible.x, visible.y, visible.width, visible.height};
      info.px_count_visib = cv::countNonZero(ids == o + 1);
      info.px_count_all = info.px_count_valid = info.px_count_visib;
      info.visib_fract = 1.0;
      entry.gt_info->push_back(info);
    }
    io::WriteImage(io::BopRgbPath(scene_dir, id), image);
    writer.AddImage(id, entry);
  }
  writer.Flush();
}

}  // namespace

Eigen::Vector3d SyntheticLinemod::Size(int obj_id) {
  static const std::array<Eigen::Vector3d, kObjects> kSizes = {Eigen::Vector3d(0.08, 0.05, 0.04),
                                                               Eigen::Vector3d(0.05, 0.05, 0.08),
                                                               Eigen::Vector3d(0.06, 0.04, 0.04)};
  return kSizes.at(static_cast<size_t>(obj_id - 1));
}

camera::Intrinsics SyntheticLinemod::Camera() {
  camera::Intrinsics K;
  K.width_px = 128;
  K.height_px = 96;
  K.fx = K.fy = 120.0;
  K.cx = 63.5;
  K.cy = 47.5;
  return K;
}

void WriteSyntheticLinemodDataset(const std::filesystem::path& root, int train_images,
                                  int test_images, uint64_t seed) {
  core::Rng rng(seed);
  std::map<int, io::BopObjectInfo> models;
  for (int obj_id = 1; obj_id <= SyntheticLinemod::kObjects; ++obj_id) {
    const geometry::Box3 box = CentredBox(SyntheticLinemod::Size(obj_id));
    io::BopObjectInfo info;
    info.obj_id = obj_id;
    info.diameter_m = box.Diameter();
    info.min_m = box.min_O;
    info.size_m = box.Size();
    models.emplace(obj_id, info);
    io::WritePlyMesh(root / "models" / io::BopModelFileName(obj_id), ColouredBoxMesh(obj_id, box),
                     /*scale_to_m=*/1e-3);
  }
  io::WriteBopModelsInfo(root / "models" / "models_info.json", models);
  WriteLinemodScene(root / "train" / "000001", train_images, rng);
  WriteLinemodScene(root / "test" / "000002", test_images, rng);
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
