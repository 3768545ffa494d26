// Private to rigid/capture: the object's label geometry in a written frame. The mask is the
// silhouette of the object's 3D box (thesis 3.3.1) or of its mesh, projected with the written
// images' pinhole camera (no distortion), and the BOP gt info that goes with it.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/ply.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid::internal {

/// The object's shape for masks: the box corners, and the mesh when masks come from it.
struct ObjectShape {
  Eigen::Matrix<double, 3, 8> corners_O;
  std::optional<io::Mesh> mesh;
};

/// The BOP models_info entry of the object: from its mesh when it has one (diameter exact up
/// to 20000 vertices, else over the vertices extreme along 2000 directions), else its box.
io::BopObjectInfo ObjectInfo(const ObjectConfig& object, const std::optional<io::Mesh>& mesh,
                             int obj_id);

/// What a candidate frame contributes to the dataset: gt info and the encoded files.
struct LabelFiles {
  io::BopGtInfo info;
  std::vector<unsigned char> rgb;
  std::vector<unsigned char> mask;
};

/// The mask (CV_8UC1, 255 inside, the image's size) and gt info of the object at X_CO in the
/// written image `k`, or nullopt when the object is out of view (nothing of it inside the
/// image, or its box reaches behind the camera). px_count_all counts the silhouette outside
/// the image too, up to two image sizes beyond each border (as bop_toolkit does).
std::optional<std::pair<cv::Mat, io::BopGtInfo>> RenderMask(const camera::Intrinsics& k,
                                                            const ObjectShape& shape,
                                                            const geometry::RigidTransform& X_CO);

}  // namespace graspose::rigid::internal
