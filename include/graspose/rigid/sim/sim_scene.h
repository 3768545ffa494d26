// The MuJoCo world of one simulated capture session (sim_capture.h has the frames and the
// rendering conventions): the board on a table, the object on the board, lights and table
// drawn once per session from the seed, and the camera path. Renders any frame of the path
// with its exact ground truth, or any other view.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/sim/sim_config.h"
#include "graspose/rigid/sim/sim_objects.h"
#include "graspose/sim/studio.h"

namespace graspose::rigid {

/// The session's lights, table and sky (studio.h), drawn once per session from the config's
/// ranges.
using SimSessionAppearance = sim::StudioLook;

/// The poses of one frame.
struct SimFramePose {
  /// Frame index (= BOP image id); -1 for a view that is not on the session's path.
  int frame = -1;
  /// Time of the frame (s): frame / fps.
  double time_s = 0.0;
  /// The camera pose (OpenCV frame) in W.
  geometry::RigidTransform X_WC;
  /// Rotation of the turntable about the board's vertical axis (rad); 0 in handheld mode.
  double turntable_angle_rad = 0.0;
};

/// One rendered frame and its exact ground truth.
struct SimFrame {
  /// The poses it was rendered at.
  SimFramePose pose;
  /// CV_8UC3 BGR colour image, W x H (with sensor noise when noise_stddev > 0).
  cv::Mat rgb;
  /// CV_8UC1 (0 / 255): the object's whole silhouette, rendered without the rest of the world.
  cv::Mat mask;
  /// CV_8UC1 (0 / 255): the object's visible pixels (a subset of `mask`).
  cv::Mat mask_visib;
  /// The object in the camera (m): BOP's cam_R_m2c / cam_t_m2c.
  geometry::RigidTransform X_CO;
  /// The board in the camera: X_CB = X_CO * X_BO^-1.
  geometry::RigidTransform X_CB;
  /// The world in the camera: X_CW = X_WC^-1.
  geometry::RigidTransform X_CW;
  /// BOP meta information: bbox_obj from the silhouette rendered over a margin of half the
  /// image on each side (so a truncated part counts, as in BOP's toolkit); px_count_all,
  /// px_count_valid (silhouette pixels with a depth, all of them in simulation) and
  /// px_count_visib inside the image. Boxes are cv::boundingRect() of the mask: (x, y) of the
  /// top-left pixel and the width and height in pixels covered (BOP's toolkit writes one
  /// less), the convention the rest of graspose reads them with.
  io::BopGtInfo gt_info;
  /// Ids of the fully visible markers, ascending: all four corners in front of the camera and
  /// inside the image, and the segmentation shows the board at a point half a marker cell
  /// inside each corner (so that nothing occludes it).
  std::vector<int> visible_marker_ids;
};

namespace internal {
struct SimCaptureSceneState;
}  // namespace internal

/// The MuJoCo world of one session and its camera path. Builds the MJCF (board texture, object
/// geoms or mesh, table, lights drawn from the seed) on construction; renders any frame of the
/// path, or any other view. Movable, not copyable; not thread-safe.
class SimCaptureScene {
 public:
  /// Throws std::invalid_argument for an invalid board, object or config (ValidateOrThrow()
  /// messages), a board texture over 8192 px on a side, or a distance range that would put
  /// the camera within 5 cm of the object's bounding sphere (the message names
  /// distance_range_m and the smallest distance allowed); as LoadBoardDictionaryInfo() for the
  /// board's dictionary; std::runtime_error if OSMesa or MuJoCo fail.
  SimCaptureScene(const BoardConfig& board, const SimObject& object,
                  const SimCaptureConfig& config);
  SimCaptureScene(SimCaptureScene&& other) noexcept;
  SimCaptureScene& operator=(SimCaptureScene&& other) noexcept;
  SimCaptureScene(const SimCaptureScene&) = delete;
  SimCaptureScene& operator=(const SimCaptureScene&) = delete;
  ~SimCaptureScene();

  /// The camera's intrinsics: IntrinsicsFromFovY(fov_y_deg, width_px, height_px).
  const camera::Intrinsics& intrinsics() const;
  /// The session's lights and table.
  const SimSessionAppearance& appearance() const;
  /// The board, object and config the scene was built with.
  const BoardConfig& board() const;
  const SimObject& object() const;
  const SimCaptureConfig& config() const;
  /// The generated MJCF text (the texture and mesh are served from memory).
  const std::string& mjcf() const;

  /// X_WB with the turntable turned by `turntable_angle_rad` (rad).
  geometry::RigidTransform X_WB(double turntable_angle_rad = 0.0) const;
  /// X_WO = X_WB(turntable_angle_rad) * BoardToObject(board).
  geometry::RigidTransform X_WO(double turntable_angle_rad = 0.0) const;
  /// The centre of the object's box in W (m), the point the camera orbits.
  Eigen::Vector3d ObjectCentreInWorld(double turntable_angle_rad = 0.0) const;

  /// The poses of frame `frame` of the session's path (a pure function of the frame index and
  /// the config). Throws std::invalid_argument unless 0 <= frame < config().frames.
  SimFramePose FramePose(int frame) const;
  /// Renders `pose` (a path pose, or any view: frame -1). The sensor noise of frame f is drawn
  /// from the seed and f alone. Throws std::invalid_argument for a non-finite turntable angle.
  SimFrame Render(const SimFramePose& pose);
  /// The fully visible markers (see SimFrame::visible_marker_ids) for a camera at X_WC, with
  /// the board turned by `turntable_angle_rad`, given the geom-id segmentation of that view
  /// (CV_32SC1, W x H, as sim::RenderResult::geom_id).
  std::vector<int> VisibleMarkers(const geometry::RigidTransform& X_WC, double turntable_angle_rad,
                                  const cv::Mat& geom_id) const;

  /// MuJoCo warnings raised by the world so far.
  int64_t warning_count() const;

 private:
  std::unique_ptr<internal::SimCaptureSceneState> state_;
};

}  // namespace graspose::rigid
