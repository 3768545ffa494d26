#include "graspose/rigid/capture/capture.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <vector>

#include "graspose/core/process.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/ply.h"
#include "graspose/rigid/board/board.h"
#include "graspose/rigid/eval/label_eval.h"
#include "graspose/rigid/sim/sim_capture.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"
#include "support/rigid/rigid_synthetic.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::AddNoise;
using testing::CameraLookingAtBoard;
using ::testing::HasSubstr;
using testing::MakeBoardTexture;
using testing::MessageOf;
using testing::RenderBoard;
using testing::RenderBoardDistorted;
using testing::SyntheticBoardTexture;
using testing::SyntheticIntrinsics;

constexpr double kRadToDeg = 180.0 / M_PI;

// Label accuracy on the synthetic frames (640x480, f = 600 px, a 0.19 m board at 0.55 m seen
// 35 deg off its normal, sensor noise 2 grey levels). The worst frame measured 0.02 deg and
// 0.04 mm (printed by the test); the bounds leave 5-10x for other OpenCV builds and stay far
// below what a wrong frame convention or a lost corner would give (degrees, centimetres).
constexpr double kMaxLabelAngleDeg = 0.1;
constexpr double kMaxLabelTranslationM = 0.0005;
// A label's 2D box comes from the estimated pose; at 0.1 deg / 0.5 mm the projected box
// corners move by well under a pixel, plus up to half a pixel of rounding to whole pixels.
constexpr double kBoxTolerancePx = 1.0;
// Written images of a distorted camera: undistorted marker corners must land where the
// distortion-free camera projects them, to the corner detector's accuracy (~0.3 px with edge
// refinement on a 320x240 image) plus remap interpolation.
constexpr double kUndistortedCornerRmsPx = 0.5;
// A mesh of the object's own box is drawn triangle by triangle; its silhouette must equal the
// box hull up to the edge pixels of the triangle rasterisation.
constexpr double kMeshBoxMinIoU = 0.98;
// End to end on a simulated session: the bar is that at least 95% of the frames that
// show 4 or more markers get labelled. Errors must stay at "a few mm / tenths of a degree",
// well under the thesis' 5 cm / 5 deg success threshold: the 20 rendered frames measured a
// median of 0.45 mm / 0.09 deg and a worst frame of 1.3 mm / 0.44 deg (printed by the test), so
// the bounds are 3-4x the measurement.
constexpr double kSimMinEligibleFraction = 0.95;
constexpr double kSimMaxMedianTranslationMm = 2.0;
constexpr double kSimMaxMedianRotationDeg = 0.4;
constexpr double kSimMaxTranslationMm = 5.0;
constexpr double kSimMaxRotationDeg = 1.5;

// ---------------------------------------------------------------------------------------------
// Synthetic frames: the board texture warped into the image at known poses.

BoardConfig SmallGridBoard() {
  BoardConfig board;
  board.type = BoardType::kGrid;
  board.markers_x = 4;  // 0.19 x 0.14 m, 12 markers.
  board.markers_y = 3;
  board.marker_length_m = 0.04;
  board.marker_separation_m = 0.01;
  board.dictionary = "DICT_6X6_250";
  return board;
}

ObjectConfig SmallBox() {
  ObjectConfig object;
  object.name = "box";
  object.obj_id = 7;
  object.dimensions_m = Eigen::Vector3d(0.05, 0.04, 0.08);
  return object;
}

std::string FrameFileName(int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "img_%04d.png", index);
  return name;
}

// The synthetic session. Frame by frame:
//   0-5, 8-12, 14-16, 18, 22-23   an orbit around the board (azimuth step 6 deg)
//   6                             no board (an empty grey image)
//   7                             a corrupt file
//   13                            a wrong pose between two consistent ones (a glitch)
//   17                            the board with all but two markers painted over
//   19-21                         the camera holds still at frame 18's pose
constexpr int kFrames = 24;
constexpr int kNoBoardFrame = 6;
constexpr int kCorruptFrame = 7;
constexpr int kGlitchFrame = 13;
constexpr int kOccludedFrame = 17;
const std::set<int> kStillFrames = {19, 20, 21};
constexpr double kOrbitTiltDeg = 35.0;
constexpr double kOrbitDistanceM = 0.55;

struct Session {
  fs::path folder;
  camera::Intrinsics intrinsics;
  BoardConfig board;
  ObjectConfig object;
  // X_CB per frame; nullopt where no board is shown (or the file is corrupt).
  std::vector<std::optional<geometry::RigidTransform>> X_CB;
};

const Session& SyntheticSession() {
  static testing::TempDir* dir = new testing::TempDir();  // Lives until the process ends.
  static const Session session = [] {
    Session s;
    s.folder = dir->path() / "frames";
    s.intrinsics = SyntheticIntrinsics();
    s.board = SmallGridBoard();
    s.object = SmallBox();
    const SyntheticBoardTexture texture = MakeBoardTexture(s.board);
    const Eigen::Vector2d size = BoardSize(s.board);
    const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, 0);
    for (int i = 0; i < kFrames; ++i) {
      const fs::path path = s.folder / FrameFileName(i);
      if (i == kCorruptFrame) {
        io::WriteFileAtomically(path, std::string("\x89PNG\r\n\x1a\n truncated", 19));
        s.X_CB.push_back(std::nullopt);
        continue;
      }
      if (i == kNoBoardFrame) {
        cv::Mat empty(s.intrinsics.height_px, s.intrinsics.width_px, CV_8UC1, cv::Scalar(128));
        AddNoise(2.0, 1000 + i, &empty);
        io::WriteImage(path, empty);
        s.X_CB.push_back(std::nullopt);
        continue;
      }
      // Orbit step: frames after the still segment continue from where it stopped.
      const int step = i <= 18 ? i : (kStillFrames.count(i) ? 18 : i - 3);
      const double azimuth = 3.0 + 6.0 * step;
      geometry::RigidTransform X_CB =
          CameraLookingAtBoard(centre, kOrbitDistanceM, kOrbitTiltDeg, azimuth, 10.0);
      if (i == kGlitchFrame) {
        X_CB = CameraLookingAtBoard(centre + Eigen::Vector3d(0.01, 0.01, 0), 0.45, 15.0,
                                    azimuth + 150.0, -30.0);
      }
      cv::Mat image = RenderBoard(texture, s.intrinsics, X_CB);
      if (i == kOccludedFrame) {
        // Paint over every marker but ids 0 and 1, each quad grown by 20% (4 mm: less than half
        // the 10 mm separation, so the kept markers' borders stay intact).
        const camera::PinholeCamera camera(s.intrinsics);
        for (const auto& [id, corners] : BoardMarkerCorners(s.board)) {
          if (id <= 1) continue;
          Eigen::Vector3d mean = Eigen::Vector3d::Zero();
          for (const Eigen::Vector3d& corner : corners) mean += corner / 4.0;
          std::vector<cv::Point> quad;
          for (const Eigen::Vector3d& corner : corners) {
            const Eigen::Vector2d pixel = *camera.Project(X_CB * (mean + 1.2 * (corner - mean)));
            quad.emplace_back(static_cast<int>(std::lround(pixel.x())),
                              static_cast<int>(std::lround(pixel.y())));
          }
          cv::fillConvexPoly(image, quad, cv::Scalar(128));
        }
      }
      AddNoise(2.0, 1000 + i, &image);
      io::WriteImage(path, image);
      s.X_CB.push_back(X_CB);
    }
    return s;
  }();
  return session;
}

std::unique_ptr<io::FrameSource> OpenSession(const Session& session) {
  io::FrameSourceOptions options;
  options.on_corrupt_image = io::CorruptImagePolicy::kSkipAndCount;
  return io::OpenFrameSource(session.folder.string(), options);
}

core::ProgressOptions Quiet() {
  core::ProgressOptions options;
  options.quiet = true;
  return options;
}

CaptureConfig TestConfig() {
  CaptureConfig config;
  config.threads = 2;
  return config;
}

CaptureSummary Capture(const Session& session, const CaptureConfig& config, const fs::path& out,
                       const BoardConfig* board = nullptr, const ObjectConfig* object = nullptr) {
  auto source = OpenSession(session);
  return RunCapture(*source, session.intrinsics, board ? *board : session.board,
                    object ? *object : session.object, config, out, Quiet());
}

const CaptureFrameRecord& RecordOf(const CaptureSummary& summary, int64_t index) {
  for (const CaptureFrameRecord& record : summary.frames) {
    if (record.index == index) return record;
  }
  static const CaptureFrameRecord kNone;
  ADD_FAILURE() << "no record for frame " << index;
  return kNone;
}

fs::path SceneDir(const fs::path& out) { return out / "train" / "000000"; }

// All files under `folder` with their contents, by relative path.
std::map<std::string, std::string> FolderContents(const fs::path& folder) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    files[fs::relative(entry.path(), folder).string()] = io::ReadFileToString(entry.path());
  }
  return files;
}

json SummaryWithoutRun(const fs::path& out) {
  json summary = io::ReadJsonFile(out / kCaptureSummaryFile);
  summary.erase("run");
  summary.erase("interrupted");
  return summary;
}

// A frame source that raises the interrupt flag (as Ctrl-C would) after `interrupt_after`
// frames.
class InterruptingSource : public io::FrameSource {
 public:
  InterruptingSource(std::unique_ptr<io::FrameSource> inner, int interrupt_after)
      : inner_(std::move(inner)), interrupt_after_(interrupt_after) {}
  std::optional<io::Frame> Next() override {
    std::optional<io::Frame> frame = inner_->Next();
    for (; forwarded_ < inner_->skipped_names().size(); ++forwarded_) {
      RecordSkipped(inner_->skipped_names()[forwarded_]);
    }
    if (frame.has_value() && ++delivered_ == interrupt_after_) core::RequestInterrupt();
    return frame;
  }
  std::optional<int64_t> FrameCount() const override { return inner_->FrameCount(); }
  bool Seek(int64_t index) override { return inner_->Seek(index); }
  std::string Describe() const override { return inner_->Describe(); }

 private:
  std::unique_ptr<io::FrameSource> inner_;
  int interrupt_after_;
  int delivered_ = 0;
  size_t forwarded_ = 0;
};

// One capture of the session with the default settings, shared by the tests that only read it.
struct DefaultRun {
  testing::TempDir out;
  CaptureSummary summary;
};

const DefaultRun& DefaultCapture() {
  static DefaultRun* run = [] {
    auto* result = new DefaultRun();  // Lives until the process ends.
    result->summary = Capture(SyntheticSession(), TestConfig(), result->out.path());
    return result;
  }();
  return *run;
}

// ---------------------------------------------------------------------------------------------

TEST(RunCapture, LabelsEveryUsableFrameAccuratelyAndWritesABopScene) {
  const Session& session = SyntheticSession();
  const testing::TempDir& out = DefaultCapture().out;
  const CaptureSummary& summary = DefaultCapture().summary;

  EXPECT_EQ(summary.frames_read, kFrames);
  EXPECT_EQ(summary.labelled, 20);
  EXPECT_EQ(summary.duplicates, 0);
  EXPECT_EQ(summary.rejected, 4);
  EXPECT_TRUE(summary.complete);
  EXPECT_FALSE(summary.interrupted);
  EXPECT_FALSE(summary.no_markers_hint.has_value());
  EXPECT_EQ(summary.frames_with_markers, kFrames - 2);
  ASSERT_EQ(summary.frames.size(), static_cast<size_t>(kFrames));

  const io::BopScene scene = io::ReadBopScene(SceneDir(out.path()));
  ASSERT_TRUE(scene.has_gt_info());
  const geometry::RigidTransform X_BO = BoardToObject(session.board);
  const camera::PinholeCamera camera(session.intrinsics);
  double worst_angle_deg = 0, worst_translation_m = 0;
  for (const CaptureFrameRecord& record : summary.frames) {
    const int id = static_cast<int>(record.index);
    ASSERT_EQ(record.index, summary.frames[record.index].index) << "records in frame order";
    EXPECT_EQ(record.name, FrameFileName(id));
    if (record.status != CaptureFrameStatus::kLabelled) {
      EXPECT_FALSE(scene.HasImage(id)) << id;
      continue;
    }
    SCOPED_TRACE("frame " + std::to_string(id));
    ASSERT_TRUE(scene.HasImage(id));
    const io::BopImageEntry& image = scene.image(id);
    EXPECT_TRUE(image.camera.K.isApprox(session.intrinsics.K()));
    ASSERT_EQ(image.gt.size(), 1u);
    EXPECT_EQ(image.gt[0].obj_id, session.object.obj_id);
    const geometry::RigidTransform X_CO_true = *session.X_CB[id] * X_BO;
    const geometry::RigidTransform& X_CO = image.gt[0].X_CO;
    const double angle_deg =
        geometry::GeodesicAngle(X_CO.rotation(), X_CO_true.rotation()) * kRadToDeg;
    const double translation_m = (X_CO.translation() - X_CO_true.translation()).norm();
    worst_angle_deg = std::max(worst_angle_deg, angle_deg);
    worst_translation_m = std::max(worst_translation_m, translation_m);
    EXPECT_LE(angle_deg, kMaxLabelAngleDeg);
    EXPECT_LE(translation_m, kMaxLabelTranslationM);
    EXPECT_EQ(record.markers_detected, session.board.MarkerCount());
    ASSERT_TRUE(record.reprojection_rms_px.has_value());
    EXPECT_LE(*record.reprojection_rms_px, TestConfig().max_reprojection_rms_px);
    EXPECT_EQ(record.estimator, BoardPoseMethod::kJointPnP);

    // The 2D box bounds the truly projected 3D box; the object is wholly in view.
    const Eigen::Matrix<double, 3, 8> corners_C =
        X_CO_true.TransformPoints(session.object.Box().Corners());
    const Eigen::Matrix2Xd corners_px = camera.ProjectPoints(corners_C);
    const io::BopGtInfo& info = (*image.gt_info)[0];
    EXPECT_NEAR(info.bbox_obj.x, corners_px.row(0).minCoeff(), kBoxTolerancePx);
    EXPECT_NEAR(info.bbox_obj.y, corners_px.row(1).minCoeff(), kBoxTolerancePx);
    EXPECT_NEAR(info.bbox_obj.x + info.bbox_obj.width - 1, corners_px.row(0).maxCoeff(),
                kBoxTolerancePx);
    EXPECT_NEAR(info.bbox_obj.y + info.bbox_obj.height - 1, corners_px.row(1).maxCoeff(),
                kBoxTolerancePx);
    EXPECT_EQ(info.visib_fract, 1.0);
    EXPECT_EQ(info.px_count_all, info.px_count_visib);
    EXPECT_GT(info.px_count_visib, 1000);

    // Masks: the box hull, both files alike; the rgb image is the input frame, losslessly.
    const cv::Mat mask = io::ReadMask(*scene.FindMask(id, 0));
    const cv::Mat mask_visib = io::ReadMask(*scene.FindMaskVisib(id, 0));
    EXPECT_EQ(cv::countNonZero(mask), info.px_count_visib);
    EXPECT_EQ(cv::countNonZero(mask != mask_visib), 0);
    const cv::Rect bounds = cv::boundingRect(mask);
    EXPECT_EQ(io::BopBoxPx({bounds.x, bounds.y, bounds.width, bounds.height}), info.bbox_visib);
    const cv::Mat rgb = io::ReadColorImage(*scene.FindColorImage(id));
    const cv::Mat input = io::ReadColorImage(session.folder / FrameFileName(id));
    EXPECT_EQ(cv::norm(rgb, input, cv::NORM_INF), 0.0);
  }
  std::printf("[ labels   ] worst of %lld labelled frames: %.3f deg, %.2f mm\n",
              static_cast<long long>(summary.labelled), worst_angle_deg, 1e3 * worst_translation_m);

  // Files beside the scene.
  const camera::Intrinsics written = io::ReadBopCameraJson(out / kCaptureCameraJson).intrinsics;
  EXPECT_EQ(written.fx, session.intrinsics.fx);
  EXPECT_EQ(written.width_px, session.intrinsics.width_px);
  const camera::Intrinsics original = io::ReadCameraFile(out / kCaptureCameraYaml);
  EXPECT_EQ(original.cx, session.intrinsics.cx);
  const std::map<int, io::BopObjectInfo> models =
      io::ReadBopModelsInfo(out / "models" / "models_info.json");
  ASSERT_EQ(models.count(session.object.obj_id), 1u);
  EXPECT_NEAR(models.at(session.object.obj_id).diameter_m, session.object.BoxDiameter(), 1e-9);
  EXPECT_TRUE(models.at(session.object.obj_id).size_m.isApprox(session.object.dimensions_m));
  const json config = io::ReadJsonFile(out / kCaptureConfigFile);
  EXPECT_EQ(CaptureConfigFromJson(config.at("capture"), "capture_config.json").threads, 2);
  EXPECT_EQ(config.at("board").at("markers_x"), 4);
  const std::string csv = io::ReadFileToString(out / kCaptureFramesFile);
  EXPECT_THAT(csv, HasSubstr("index,name,status,reason,markers,markers_used,reprojection_rms_px,"
                             "estimator\n0,img_0000.png,labelled,,12,12,"));
  EXPECT_THAT(csv, HasSubstr("\n7,img_0007.png,rejected,corrupt_frame,0,0,,\n"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), kFrames + 1);
}

TEST(RunCapture, RejectedFramesCarryTheirReasonsAndTheSummaryCountsThem) {
  const Session& session = SyntheticSession();
  const testing::TempDir& out = DefaultCapture().out;
  const CaptureSummary& summary = DefaultCapture().summary;
  const std::map<int, CaptureRejection> expected = {
      {kNoBoardFrame, CaptureRejection::kNoMarkers},
      {kCorruptFrame, CaptureRejection::kCorruptFrame},
      {kGlitchFrame, CaptureRejection::kPoseJump},
      {kOccludedFrame, CaptureRejection::kTooFewMarkers}};
  for (const CaptureFrameRecord& record : summary.frames) {
    const auto it = expected.find(static_cast<int>(record.index));
    if (it == expected.end()) {
      EXPECT_EQ(record.status, CaptureFrameStatus::kLabelled) << record.index;
      EXPECT_FALSE(record.reason.has_value()) << record.index;
      continue;
    }
    EXPECT_EQ(record.status, CaptureFrameStatus::kRejected) << record.index;
    ASSERT_TRUE(record.reason.has_value()) << record.index;
    EXPECT_EQ(*record.reason, it->second)
        << record.index << ": got " << CaptureRejectionName(*record.reason);
  }
  EXPECT_EQ(RecordOf(summary, kOccludedFrame).markers_detected, 2);
  EXPECT_EQ(RecordOf(summary, kCorruptFrame).name, FrameFileName(kCorruptFrame));
  // The glitch had a good detection: only the pose-jump gate rejected it.
  EXPECT_EQ(RecordOf(summary, kGlitchFrame).markers_detected, session.board.MarkerCount());
  EXPECT_TRUE(RecordOf(summary, kGlitchFrame).reprojection_rms_px.has_value());

  std::map<CaptureRejection, int64_t> counts;
  for (CaptureRejection reason : AllCaptureRejections()) {
    if (reason != CaptureRejection::kDuplicateView) counts[reason] = 0;
  }
  for (const auto& [index, reason] : expected) counts[reason] = 1;
  EXPECT_EQ(summary.rejected_by_reason, counts);
  EXPECT_EQ(summary.labelled + summary.duplicates + summary.rejected, summary.frames_read);

  const json written = io::ReadJsonFile(out / kCaptureSummaryFile);
  EXPECT_EQ(written.at("frames_read"), kFrames);
  EXPECT_EQ(written.at("labelled"), 20);
  EXPECT_EQ(written.at("rejected_by_reason").at("pose_jump"), 1);
  EXPECT_EQ(written.at("rejected_by_reason").at("corrupt_frame"), 1);
  EXPECT_EQ(written.at("rejected_by_reason").at("high_reprojection"), 0);
  EXPECT_FALSE(written.at("rejected_by_reason").contains("duplicate_view"));
  EXPECT_EQ(written.at("estimator"), "joint_pnp");
  EXPECT_EQ(written.at("labelled_by_estimator").at("joint_pnp"), 20);
  EXPECT_EQ(written.at("labelled_by_estimator").at("marker_average"), 0);
}

TEST(RunCapture, TheOtherEstimatorStandsInWhenTheConfiguredOneFails) {
  const Session& session = SyntheticSession();
  // A RANSAC inlier threshold of 0.001 px leaves joint PnP without inliers; the marker average
  // only uses this threshold to choose between IPPE solutions, and still finds the pose.
  CaptureConfig config = TestConfig();
  config.board_pose.reprojection_threshold_px = 1e-3;
  config.max_frames = 6;
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, config, out.path());
  EXPECT_EQ(summary.labelled, 6);
  EXPECT_EQ(summary.labelled_by_estimator.at(BoardPoseMethod::kMarkerAverage), 6);
  EXPECT_EQ(RecordOf(summary, 0).estimator, BoardPoseMethod::kMarkerAverage);
  EXPECT_THAT(io::ReadFileToString(out / kCaptureFramesFile),
              HasSubstr("\n0,img_0000.png,labelled,,12,12,"));
  EXPECT_THAT(io::ReadFileToString(out / kCaptureFramesFile), HasSubstr(",marker_average\n"));
  config.estimator_fallback = false;
  testing::TempDir out_strict;
  const CaptureSummary strict = Capture(session, config, out_strict.path());
  EXPECT_EQ(strict.labelled, 0);
  EXPECT_EQ(strict.rejected_by_reason.at(CaptureRejection::kEstimationFailed), 6);
}

TEST(RunCapture, PoseJumpGateCatchesTheInjectedWrongPoseOnly) {
  const Session& session = SyntheticSession();
  // With the gate wide open the glitch is labelled, with its (correctly estimated) wrong pose:
  // so the default run rejected it for the jump, not for anything else.
  // Frames 0-16 hold the glitch and its neighbours.
  CaptureConfig open = TestConfig();
  open.max_frames = 17;
  open.max_pose_jump_deg = 180.0;
  open.max_pose_jump_m = 100.0;
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, open, out.path());
  EXPECT_EQ(RecordOf(summary, kGlitchFrame).status, CaptureFrameStatus::kLabelled);
  EXPECT_EQ(summary.labelled, 15);
  EXPECT_EQ(summary.rejected_by_reason.at(CaptureRejection::kPoseJump), 0);
  // A gate so tight that the orbit's own 6 deg steps exceed it: then no frame agrees with its
  // neighbours, and a frame is only called a glitch when its neighbours agree, so nothing is.
  CaptureConfig tight = TestConfig();
  tight.max_frames = 17;
  tight.max_pose_jump_deg = 1.0;
  testing::TempDir out_tight;
  const CaptureSummary tight_summary = Capture(session, tight, out_tight.path());
  EXPECT_EQ(tight_summary.rejected_by_reason.at(CaptureRejection::kPoseJump), 0);
  EXPECT_EQ(tight_summary.labelled, 15);
}

TEST(RunCapture, NearDuplicateViewsAreSkipped) {
  const Session& session = SyntheticSession();
  CaptureConfig config = TestConfig();
  // The orbit turns the viewing direction by ~3.4 deg per frame; the still frames change it
  // only by the estimation noise (hundredths of a degree).
  config.min_view_change_deg = 1.0;
  config.min_distance_change_ratio = 0.01;
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, config, out.path());
  EXPECT_EQ(summary.duplicates, 3);
  EXPECT_EQ(summary.labelled, 17);
  for (int still : kStillFrames) {
    EXPECT_EQ(RecordOf(summary, still).status, CaptureFrameStatus::kDuplicate) << still;
    EXPECT_EQ(RecordOf(summary, still).reason, CaptureRejection::kDuplicateView);
  }
  EXPECT_EQ(RecordOf(summary, 18).status, CaptureFrameStatus::kLabelled);
  EXPECT_EQ(RecordOf(summary, 22).status, CaptureFrameStatus::kLabelled);
  const io::BopScene scene = io::ReadBopScene(SceneDir(out.path()));
  EXPECT_EQ(scene.size(), 17u);
  EXPECT_FALSE(scene.HasImage(20));
  EXPECT_EQ(io::ReadJsonFile(out / kCaptureSummaryFile).at("duplicates_skipped"), 3);
}

TEST(RunCapture, CoverageCountsTheLabelledViewsAndIsDrawn) {
  const Session& session = SyntheticSession();
  // The default grid: 12 azimuth x 6 elevation bins.
  const testing::TempDir& out = DefaultCapture().out;
  const CaptureSummary& summary = DefaultCapture().summary;
  ASSERT_EQ(summary.coverage.azimuth_bins, 12);
  ASSERT_EQ(summary.coverage.elevation_bins, 6);
  // The cells of the true views (orbit azimuths 3 + 6k deg keep 3 deg from the 30 deg bin
  // edges, the 55 deg elevation 5 deg from the 15 deg edges, so estimates fall alike).
  std::vector<int64_t> expected(72, 0);
  const geometry::RigidTransform X_BO = BoardToObject(session.board);
  for (const CaptureFrameRecord& record : summary.frames) {
    if (record.status != CaptureFrameStatus::kLabelled) continue;
    const auto [e, a] = CoverageCell(ViewAnglesOf(*session.X_CB[record.index] * X_BO), 6, 12);
    ++expected[static_cast<size_t>(e * 12 + a)];
  }
  EXPECT_EQ(summary.coverage.counts, expected);
  EXPECT_EQ(summary.coverage.Total(), summary.labelled);
  // 55 deg elevation is bin 3; the orbit covers azimuths 3..123 deg in O's sense (mirrored).
  EXPECT_GT(summary.coverage.Count(3, 11), 0);
  EXPECT_EQ(summary.coverage.Count(0, 0), 0);
  const cv::Mat image = io::ReadColorImage(out / kCaptureCoverageImage);
  EXPECT_GT(image.cols, 12 * 40);
  EXPECT_GT(image.rows, 6 * 40);
  const json written = io::ReadJsonFile(out / kCaptureSummaryFile).at("coverage");
  EXPECT_EQ(written.at("cells_filled"), summary.coverage.CellsFilled());
  EXPECT_EQ(written.at("cells_total"), 72);
  EXPECT_EQ(written.at("counts").size(), 6u);
}

TEST(ViewAnglesOf, CameraAboveTheObjectAtKnownAzimuthAndElevation) {
  // Camera at p_OC = (cos 40, sin 40, tan 50) * d: azimuth 40 deg, elevation 50 deg, whatever
  // the camera's orientation.
  constexpr double kTolerance = 1e-9;  // Trigonometry and one rigid inverse in doubles.
  const Eigen::Vector3d p_OC =
      0.7 *
      Eigen::Vector3d(std::cos(40 / kRadToDeg), std::sin(40 / kRadToDeg), std::tan(50 / kRadToDeg));
  const geometry::RigidTransform X_OC(geometry::ExpSO3(Eigen::Vector3d(0.3, -0.2, 0.1)), p_OC);
  const ViewAngles view = ViewAnglesOf(X_OC.inverse());
  EXPECT_NEAR(view.azimuth_rad * kRadToDeg, 40.0, kTolerance);
  EXPECT_NEAR(view.elevation_rad * kRadToDeg, 50.0, kTolerance);
  EXPECT_NEAR(view.distance_m, p_OC.norm(), kTolerance);
  // 30 deg azimuth bins, 15 deg elevation bins.
  EXPECT_EQ(CoverageCell(view, 6, 12), std::make_pair(3, 1));
  // Azimuths just below 360 deg fall in the last bin; below the board in elevation bin 0; 90 deg
  // in the last.
  ViewAngles edge;
  edge.azimuth_rad = 2 * M_PI - 1e-9;
  edge.elevation_rad = -0.1;
  EXPECT_EQ(CoverageCell(edge, 6, 12), std::make_pair(0, 11));
  edge.elevation_rad = M_PI / 2;
  EXPECT_EQ(CoverageCell(edge, 6, 12).first, 5);
  // X_CO = (I, (0, 0.5, 0.5)) puts the camera at p_OC = (0, -0.5, -0.5): azimuth 270 deg (the
  // negative atan2 wrapped), 45 deg below the board.
  const geometry::RigidTransform X_CO(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0.5, 0.5));
  EXPECT_NEAR(ViewAnglesOf(X_CO).azimuth_rad * kRadToDeg, 270.0, kTolerance);
  EXPECT_NEAR(ViewAnglesOf(X_CO).elevation_rad * kRadToDeg, -45.0, kTolerance);
  EXPECT_THROW(CoverageCell(view, 0, 12), std::invalid_argument);
}

TEST(RunCapture, ResumingAfterInterruptionsGivesTheSameOutputAsOneRun) {
  const Session& session = SyntheticSession();
  CaptureConfig config = TestConfig();
  config.flush_every = 2;
  testing::TempDir one_run;
  CaptureConfig one_thread = config;
  one_thread.threads = 1;  // Thread counts do not change results (and may differ on resume).
  Capture(session, one_thread, one_run.path());

  // Interrupt after 5 frames, then after 9 more (frame 13's glitch waits for its neighbour
  // when the second run stops), then finish.
  testing::TempDir resumed;
  int runs = 0;
  for (int interrupt_after : {5, 9, 0}) {
    InterruptingSource source(OpenSession(session), interrupt_after);
    const CaptureSummary summary = RunCapture(source, session.intrinsics, session.board,
                                              session.object, config, resumed.path(), Quiet());
    core::ClearInterrupt();
    ++runs;
    EXPECT_EQ(summary.interrupted, interrupt_after > 0) << "run " << runs;
    EXPECT_EQ(summary.complete, interrupt_after == 0) << "run " << runs;
    if (interrupt_after > 0) {
      EXPECT_LT(summary.frames_read, kFrames);
      EXPECT_GT(summary.run_frames, 0);
      EXPECT_TRUE(fs::exists(resumed / kCaptureProgressFile));
    }
  }
  const std::map<std::string, std::string> expected = FolderContents(SceneDir(one_run.path()));
  const std::map<std::string, std::string> actual = FolderContents(SceneDir(resumed.path()));
  ASSERT_EQ(actual.size(), expected.size());
  for (const auto& [name, contents] : expected) {
    ASSERT_EQ(actual.count(name), 1u) << name;
    EXPECT_TRUE(actual.at(name) == contents) << name << " differs";
  }
  EXPECT_EQ(io::ReadFileToString(resumed / kCaptureFramesFile),
            io::ReadFileToString(one_run / kCaptureFramesFile));
  EXPECT_EQ(SummaryWithoutRun(resumed.path()), SummaryWithoutRun(one_run.path()));
  EXPECT_EQ(io::ReadFileToString(resumed / kCaptureCoverageImage),
            io::ReadFileToString(one_run / kCaptureCoverageImage));

  // A finished capture rerun adds nothing and changes nothing.
  const CaptureSummary again = Capture(session, config, resumed.path());
  EXPECT_TRUE(again.complete);
  EXPECT_EQ(again.run_frames, 0);
  EXPECT_EQ(FolderContents(SceneDir(resumed.path())).size(), expected.size());
  EXPECT_EQ(io::ReadFileToString(SceneDir(resumed.path()) / io::kBopSceneGtFile),
            expected.at(io::kBopSceneGtFile));
}

TEST(RunCapture, ResumingWithOtherSettingsIsAClearError) {
  const Session& session = SyntheticSession();
  testing::TempDir out;
  {
    InterruptingSource source(OpenSession(session), 4);
    const CaptureSummary summary = RunCapture(source, session.intrinsics, session.board,
                                              session.object, TestConfig(), out.path(), Quiet());
    core::ClearInterrupt();
    ASSERT_TRUE(summary.interrupted);
  }
  CaptureConfig other = TestConfig();
  other.min_markers = 5;
  const std::string message =
      MessageOf<std::invalid_argument>([&] { Capture(session, other, out.path()); });
  EXPECT_THAT(message, HasSubstr("other settings"));
  EXPECT_THAT(message, HasSubstr("capture.min_markers: 4 then, now 5"));
  BoardConfig board = session.board;
  board.marker_length_m = 0.041;
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { Capture(session, TestConfig(), out.path(), &board); }),
      HasSubstr("board.marker_length_m"));
  // max_frames, flush_every and threads may change: the capture goes on.
  CaptureConfig volatile_fields = TestConfig();
  volatile_fields.threads = 1;
  volatile_fields.flush_every = 7;
  EXPECT_TRUE(Capture(session, volatile_fields, out.path()).complete);
}

TEST(RunCapture, AFolderWithABopSceneCaptureDidNotWriteIsRefused) {
  const Session& session = SyntheticSession();
  testing::TempDir out;
  io::BopSceneWriter writer = io::BopSceneWriter::Create(SceneDir(out.path()));
  writer.Flush();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { Capture(session, TestConfig(), out.path()); }),
              HasSubstr("choose an empty --out"));
}

TEST(RunCapture, IntrinsicsForAnotherResolutionFailBeforeAnythingIsWritten) {
  const Session& session = SyntheticSession();
  testing::TempDir dir;
  const fs::path out = dir / "out";
  auto source = OpenSession(session);
  const std::string message = MessageOf<std::invalid_argument>([&] {
    RunCapture(*source, SyntheticIntrinsics(1280, 720, 1200.0), session.board, session.object,
               TestConfig(), out, Quiet());
  });
  EXPECT_THAT(message, HasSubstr("intrinsics are for 1280x720"));
  EXPECT_THAT(message, HasSubstr("640x480"));
  EXPECT_FALSE(fs::exists(out));
}

TEST(RunCapture, WrongDictionaryFindsNoMarkersAndSaysWhatToCheck) {
  const Session& session = SyntheticSession();
  BoardConfig board = session.board;
  board.dictionary = "DICT_4X4_50";
  CaptureConfig config = TestConfig();
  config.max_frames = 10;  // Frames 0-9, one of them corrupt.
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, config, out.path(), &board);
  EXPECT_EQ(summary.labelled, 0);
  EXPECT_EQ(summary.frames_with_markers, 0);
  EXPECT_EQ(summary.rejected_by_reason.at(CaptureRejection::kNoMarkers), 9);
  EXPECT_EQ(summary.rejected_by_reason.at(CaptureRejection::kCorruptFrame), 1);
  ASSERT_TRUE(summary.no_markers_hint.has_value());
  EXPECT_EQ(*summary.no_markers_hint,
            "no markers of DICT_4X4_50 found in 9 frames: check the board file's dictionary");
  EXPECT_EQ(io::ReadJsonFile(out / kCaptureSummaryFile).at("no_markers_hint"),
            *summary.no_markers_hint);
  // Markers of the right dictionary but other ids: the hint names the ids instead.
  BoardConfig shifted = session.board;
  shifted.first_marker_id = 100;
  testing::TempDir out_shifted;
  const CaptureSummary shifted_summary = Capture(session, config, out_shifted.path(), &shifted);
  ASSERT_TRUE(shifted_summary.no_markers_hint.has_value());
  EXPECT_THAT(*shifted_summary.no_markers_hint, HasSubstr("first_marker_id"));
  EXPECT_THAT(*shifted_summary.no_markers_hint, HasSubstr("ids 100 to 111 of DICT_6X6_250"));
}

TEST(RunCapture, HighReprojectionAndObjectOutOfViewGates) {
  const Session& session = SyntheticSession();
  // Every pose reprojects above 0.001 px on noisy images.
  // Frames 0-9: 8 show the board.
  CaptureConfig strict = TestConfig();
  strict.max_frames = 10;
  strict.max_reprojection_rms_px = 1e-3;
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, strict, out.path());
  EXPECT_EQ(summary.labelled, 0);
  EXPECT_EQ(summary.rejected_by_reason.at(CaptureRejection::kHighReprojection), 8);
  // An object 3 m beside the board is never in view.
  BoardConfig board = session.board;
  board.object_offset_m = Eigen::Vector3d(3.0, 0.0, 0.0);
  CaptureConfig config = TestConfig();
  config.max_frames = 10;
  testing::TempDir out_far;
  const CaptureSummary far = Capture(session, config, out_far.path(), &board);
  EXPECT_EQ(far.labelled, 0);
  EXPECT_EQ(far.rejected_by_reason.at(CaptureRejection::kObjectOutOfView), 8);
}

TEST(RunCapture, StrideAndMaxFramesChooseTheFramesAndMaxFramesCanBeRaisedLater) {
  const Session& session = SyntheticSession();
  CaptureConfig config = TestConfig();
  config.frame_stride = 2;
  config.max_frames = 5;
  testing::TempDir out;
  const CaptureSummary summary = Capture(session, config, out.path());
  std::vector<int64_t> indices;
  for (const CaptureFrameRecord& record : summary.frames) indices.push_back(record.index);
  EXPECT_EQ(indices, (std::vector<int64_t>{0, 2, 4, 6, 8}));
  EXPECT_TRUE(summary.complete);
  EXPECT_EQ(RecordOf(summary, 6).reason, CaptureRejection::kNoMarkers);
  // Raised max_frames: the capture continues after frame 8.
  config.max_frames = 7;
  const CaptureSummary more = Capture(session, config, out.path());
  indices.clear();
  for (const CaptureFrameRecord& record : more.frames) indices.push_back(record.index);
  EXPECT_EQ(indices, (std::vector<int64_t>{0, 2, 4, 6, 8, 10, 12}));
  EXPECT_EQ(more.run_start_index, 9);
}

TEST(RunCapture, MeshMasksMatchTheBoxForABoxMeshAndJpgImagesAreWritten) {
  const Session& session = SyntheticSession();
  testing::TempDir dir;
  // The object's box as a mesh (8 vertices, 12 triangles), written in millimetres.
  io::Mesh mesh;
  const geometry::Box3 box = session.object.Box();
  mesh.vertices = box.Corners();
  mesh.triangles.resize(3, 12);
  // Columns are triangles, two per face (corner index bits: x, y, z; Box3::Corners()).
  mesh.triangles << 0, 0, 4, 4, 0, 0, 2, 2, 0, 0, 1, 1,  //
      1, 3, 5, 7, 1, 5, 3, 7, 2, 6, 3, 7,                //
      3, 2, 7, 6, 5, 4, 7, 6, 6, 4, 7, 5;
  io::WritePlyMesh(dir / "box.ply", mesh, 0.001);
  ObjectConfig object = session.object;
  object.mesh = dir / "box.ply";
  object.mesh_scale_to_m = 0.001;

  CaptureConfig config = TestConfig();
  config.max_frames = 4;
  const CaptureSummary box_summary = Capture(session, config, dir / "box");
  config.mask_mode = CaptureMaskMode::kMesh;
  config.image_format = CaptureImageFormat::kJpg;
  const CaptureSummary mesh_summary = Capture(session, config, dir / "mesh", nullptr, &object);
  ASSERT_EQ(mesh_summary.labelled, 4);
  ASSERT_EQ(box_summary.labelled, 4);
  const io::BopScene box_scene = io::ReadBopScene(SceneDir(dir / "box"));
  const io::BopScene mesh_scene = io::ReadBopScene(SceneDir(dir / "mesh"));
  for (int id = 0; id < 4; ++id) {
    const cv::Mat a = io::ReadMask(*box_scene.FindMask(id, 0));
    const cv::Mat b = io::ReadMask(*mesh_scene.FindMask(id, 0));
    const double intersection = cv::countNonZero(a & b);
    const double union_area = cv::countNonZero(a | b);
    EXPECT_GE(intersection / union_area, kMeshBoxMinIoU) << id;
    EXPECT_EQ(mesh_scene.FindColorImage(id)->extension(), ".jpg");
  }
  // models_info from the mesh: the box diagonal again (vertices are the corners).
  const io::BopObjectInfo info =
      io::ReadBopModelsInfo(dir / "mesh" / "models" / "models_info.json").at(object.obj_id);
  EXPECT_NEAR(info.diameter_m, session.object.BoxDiameter(), 1e-6);
  // Mesh masks need a mesh.
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { Capture(session, config, dir / "none"); }),
              HasSubstr("mask_mode \"mesh\" needs an object mesh"));
}

TEST(RunCapture, DistortedFramesAreLabelledWithDistortionAndWrittenUndistorted) {
  // 320x240 keeps the per-pixel distorted rendering quick.
  camera::Intrinsics intrinsics = SyntheticIntrinsics(320, 240, 300.0);
  intrinsics.distortion.k1 = -0.25;
  intrinsics.distortion.k2 = 0.08;
  intrinsics.distortion.p1 = 0.001;
  const camera::PinholeCamera camera(intrinsics);
  const BoardConfig board = SmallGridBoard();
  const SyntheticBoardTexture texture = MakeBoardTexture(board);
  const Eigen::Vector2d size = BoardSize(board);
  const Eigen::Vector3d centre(size.x() / 2, size.y() / 2, 0);
  testing::TempDir dir;
  std::vector<geometry::RigidTransform> poses;
  for (int i = 0; i < 3; ++i) {
    poses.push_back(CameraLookingAtBoard(centre, 0.4, 30.0, 40.0 + 5.0 * i, 5.0));
    cv::Mat image = RenderBoardDistorted(texture, camera, poses.back());
    AddNoise(1.0, 50 + i, &image);
    io::WriteImage(dir / "frames" / FrameFileName(i), image);
  }
  auto source = io::OpenFrameSource((dir / "frames").string());
  const CaptureSummary summary =
      RunCapture(*source, intrinsics, board, SmallBox(), TestConfig(), dir / "out", Quiet());
  ASSERT_EQ(summary.labelled, 3);

  camera::Intrinsics undistorted = intrinsics;
  undistorted.distortion = camera::Distortion();
  const camera::PinholeCamera pinhole(undistorted);
  EXPECT_TRUE(
      io::ReadBopCameraJson(dir / "out" / kCaptureCameraJson).intrinsics.distortion.IsZero());
  EXPECT_EQ(io::ReadCameraFile(dir / "out" / kCaptureCameraYaml).distortion.k1, -0.25);
  const io::BopScene scene = io::ReadBopScene(SceneDir(dir / "out"));
  const geometry::RigidTransform X_BO = BoardToObject(board);
  const std::map<int, std::array<Eigen::Vector3d, 4>> corners_B = BoardMarkerCorners(board);
  for (int i = 0; i < 3; ++i) {
    SCOPED_TRACE("frame " + std::to_string(i));
    const geometry::RigidTransform& X_CO = scene.image(i).gt[0].X_CO;
    EXPECT_LE(geometry::GeodesicAngle(X_CO.rotation(), (poses[i] * X_BO).rotation()) * kRadToDeg,
              2 * kMaxLabelAngleDeg);  // Half the resolution: twice the angle error.
    EXPECT_LE((X_CO.translation() - (poses[i] * X_BO).translation()).norm(),
              2 * kMaxLabelTranslationM);
    // In the written image the markers are where the distortion-free camera puts them.
    const cv::Mat written = io::ReadColorImage(*scene.FindColorImage(i));
    const std::vector<MarkerDetection> markers = DetectMarkers(written, board);
    ASSERT_GE(markers.size(), 10u);
    double squared = 0;
    int count = 0;
    for (const MarkerDetection& marker : markers) {
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d truth = *pinhole.Project(poses[i] * corners_B.at(marker.id)[k]);
        squared += (marker.corners_px[k] - truth).squaredNorm();
        ++count;
      }
    }
    EXPECT_LE(std::sqrt(squared / count), kUndistortedCornerRmsPx);
  }
  // Without undistortion the dataset could not describe its images.
  CaptureConfig raw = TestConfig();
  raw.undistort = false;
  auto again = io::OpenFrameSource((dir / "frames").string());
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                RunCapture(*again, intrinsics, board, SmallBox(), raw, dir / "raw", Quiet());
              }),
              HasSubstr("undistort is false but the camera has lens distortion"));
}

TEST(CaptureConfig, JsonRoundTripAndErrors) {
  CaptureConfig config;
  config.board_pose.method = BoardPoseMethod::kMarkerAverage;
  config.board_pose.detection.corner_refinement = CornerRefinement::kSubpixel;
  config.min_markers = 6;
  config.max_reprojection_rms_px = 1.0 / 3.0;
  config.max_pose_jump_m = 0.02;
  config.max_pose_jump_deg = 4.5;
  config.min_view_change_deg = 2.0;
  config.min_distance_change_ratio = 0.05;
  config.image_format = CaptureImageFormat::kJpg;
  config.jpeg_quality = 80;
  config.png_compression = 6;
  config.estimator_fallback = false;
  config.undistort = false;
  config.frame_stride = 3;
  config.max_frames = 1000;
  config.flush_every = 10;
  config.obj_id = 12;
  config.scene_id = 4;
  config.mask_mode = CaptureMaskMode::kMesh;
  config.coverage_azimuth_bins = 24;
  config.coverage_elevation_bins = 9;
  config.threads = 3;
  const json text = json::parse(ToJson(config).dump());
  const CaptureConfig back = CaptureConfigFromJson(text, "capture.json");
  EXPECT_EQ(ToJson(back), ToJson(config));
  EXPECT_EQ(back.max_reprojection_rms_px, 1.0 / 3.0);
  EXPECT_EQ(back.board_pose.method, BoardPoseMethod::kMarkerAverage);
  EXPECT_EQ(back.mask_mode, CaptureMaskMode::kMesh);
  // Through a file, and the defaults from an empty object.
  testing::TempDir dir;
  io::WriteJsonFile(dir / "capture.json", ToJson(config));
  EXPECT_EQ(ToJson(ReadCaptureConfigFile(dir / "capture.json")), ToJson(config));
  EXPECT_EQ(ToJson(CaptureConfigFromJson(json::object(), "empty")), ToJson(CaptureConfig()));
  EXPECT_EQ(CaptureConfig().board_pose.method, BoardPoseOptions().method);

  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CaptureConfigFromJson(json{{"min_marker", 3}}, "capture.json");
              }),
              HasSubstr("capture.json: unknown field \"min_marker\""));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CaptureConfigFromJson(
                    json{{"board_pose", {{"detection", {{"edge_iteration", 2}}}}}}, "capture.json");
              }),
              HasSubstr("edge_iteration"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CaptureConfigFromJson(json{{"min_markers", 0}}, "capture.json");
              }),
              HasSubstr("capture.json: min_markers (0) must be in [1, 1000]"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CaptureConfigFromJson(json{{"image_format", "gif"}}, "capture.json");
              }),
              HasSubstr("image_format"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                CaptureConfigFromJson(json{{"frame_stride", "2"}}, "capture.json");
              }),
              HasSubstr("frame_stride"));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([] {
        CaptureConfigFromJson(json{{"board_pose", {{"method", "average"}}}}, "capture.json");
      }),
      HasSubstr("average"));
  CaptureConfig bad;
  bad.max_pose_jump_deg = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { bad.ValidateOrThrow(); }),
              HasSubstr("max_pose_jump_deg (0)"));
  bad = CaptureConfig();
  bad.min_view_change_deg = std::nan("");
  EXPECT_THROW(bad.ValidateOrThrow(), std::invalid_argument);
  bad = CaptureConfig();
  bad.board_pose.min_markers = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { bad.ValidateOrThrow(); }),
              HasSubstr("board_pose: min_markers (0)"));
}

TEST(CaptureNames, RoundTripAndRejectUnknownNames) {
  for (CaptureRejection reason : AllCaptureRejections()) {
    EXPECT_EQ(ParseCaptureRejection(CaptureRejectionName(reason)), reason);
  }
  EXPECT_EQ(AllCaptureRejections().size(), 8u);
  EXPECT_EQ(CaptureRejectionName(CaptureRejection::kObjectOutOfView), "object_out_of_view");
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseCaptureRejection("jump"); }),
              HasSubstr("\"pose_jump\""));
  EXPECT_EQ(ParseCaptureMaskMode(CaptureMaskModeName(CaptureMaskMode::kMesh)),
            CaptureMaskMode::kMesh);
  EXPECT_EQ(ParseCaptureImageFormat("jpg"), CaptureImageFormat::kJpg);
  EXPECT_THROW(ParseCaptureImageFormat("jpeg"), std::invalid_argument);
  EXPECT_THROW(ParseCaptureMaskMode("hull"), std::invalid_argument);
  EXPECT_EQ(CaptureFrameStatusName(CaptureFrameStatus::kDuplicate), "duplicate");
}

TEST(DrawCoverageImage, ColoursFilledCellsAndRejectsMismatchedCounts) {
  CaptureCoverage coverage;
  coverage.azimuth_bins = 4;
  coverage.elevation_bins = 2;
  coverage.counts = {0, 1, 0, 0, 0, 0, 0, 250};
  const cv::Mat image = DrawCoverageImage(coverage);
  ASSERT_EQ(image.type(), CV_8UC3);
  // Cell layout: 56 px cells from (64, 56); elevation bin 0 is the bottom row.
  const auto centre = [](int e, int a) {
    return cv::Point(64 + a * 56 + 6, 56 + (1 - e) * 56 + 6);
  };
  const cv::Vec3b white(255, 255, 255);
  EXPECT_EQ(image.at<cv::Vec3b>(centre(0, 0)), white);
  EXPECT_NE(image.at<cv::Vec3b>(centre(0, 1)), white);
  EXPECT_NE(image.at<cv::Vec3b>(centre(1, 3)), white);
  // More views, darker cell.
  const cv::Vec3b one = image.at<cv::Vec3b>(centre(0, 1));
  const cv::Vec3b many = image.at<cv::Vec3b>(centre(1, 3));
  EXPECT_LT(many[0] + many[1] + many[2], one[0] + one[1] + one[2]);
  EXPECT_EQ(coverage.CellsFilled(), 2);
  EXPECT_EQ(coverage.Total(), 251);
  EXPECT_EQ(coverage.Count(1, 3), 250);
  EXPECT_THROW(coverage.Count(2, 0), std::invalid_argument);
  coverage.counts.pop_back();
  EXPECT_THROW(DrawCoverageImage(coverage), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// End to end: a simulated session, labelled by capture, evaluated against its ground truth.

TEST(RunCapture, SimulatedSessionIsLabelledWithinBounds) {
  testing::TempDir dir;
  SimCaptureConfig sim;
  sim.frames = 20;
  sim.width_px = 640;
  sim.height_px = 480;
  sim.seed = 11;
  core::ProgressOptions quiet = Quiet();
  const SimCaptureSummary session =
      RunSimCapture(SmallGridBoard(), BuiltinObject("drill"), sim, dir / "sim", quiet);
  ASSERT_EQ(session.frames, 20);

  io::FrameSourceOptions options;
  options.on_corrupt_image = io::CorruptImagePolicy::kSkipAndCount;
  auto source = io::OpenFrameSource(session.frames_dir.string(), options);
  const camera::Intrinsics intrinsics = io::ReadCameraFile(dir / "sim" / "camera.yml");
  const BoardConfig board = ReadBoardFile(dir / "sim" / "board.json");
  const ObjectConfig object = ReadObjectFile(dir / "sim" / "object.json");
  const CaptureSummary summary =
      RunCapture(*source, intrinsics, board, object, TestConfig(), dir / "labels", Quiet());
  EXPECT_EQ(summary.frames_read, 20);
  std::printf(
      "[ sim      ] labelled by joint_pnp %lld, by marker_average %lld\n",
      static_cast<long long>(summary.labelled_by_estimator.at(BoardPoseMethod::kJointPnP)),
      static_cast<long long>(summary.labelled_by_estimator.at(BoardPoseMethod::kMarkerAverage)));

  const LabelEvalResult result =
      EvaluateLabels(dir / "labels" / "train", dir / "sim" / "ground_truth");
  std::printf(
      "[ sim      ] %d/%d labelled (eligible %d/%d); translation median %.2f p95 %.2f max %.2f "
      "mm; rotation median %.3f p95 %.3f max %.3f deg\n",
      result.labelled_frames, result.gt_frames, result.eligible_labelled.value_or(-1),
      result.eligible_frames.value_or(-1), result.translation_mm.median, result.translation_mm.p95,
      result.translation_mm.max, result.rotation_deg.median, result.rotation_deg.p95,
      result.rotation_deg.max);
  EXPECT_EQ(result.gt_frames, 20);
  EXPECT_EQ(result.labelled_without_gt, 0);
  ASSERT_TRUE(result.eligible_frames.has_value());
  ASSERT_GT(*result.eligible_frames, 10);  // The session must mostly show the board.
  EXPECT_GE(static_cast<double>(*result.eligible_labelled) / *result.eligible_frames,
            kSimMinEligibleFraction);
  EXPECT_LE(result.translation_mm.median, kSimMaxMedianTranslationMm);
  EXPECT_LE(result.rotation_deg.median, kSimMaxMedianRotationDeg);
  EXPECT_LE(result.translation_mm.max, kSimMaxTranslationMm);
  EXPECT_LE(result.rotation_deg.max, kSimMaxRotationDeg);
}

}  // namespace
}  // namespace graspose::rigid
