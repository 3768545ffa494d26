#include "graspose/rigid/ape/ape_data.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <utility>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/progress.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/rigid/augment/augment.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;

geometry::Box2 BoxFromBop(const io::BopBoxPx& box) {
  geometry::Box2 result;
  if (box.width <= 0 || box.height <= 0) return result;
  // Box2's convention (geometry/box.h): the image spans [0, W] x [0, H].
  result.x_min = box.x;
  result.y_min = box.y;
  result.x_max = box.x + box.width;
  result.y_max = box.y + box.height;
  return result;
}

// Blends the non-zero region of `mask` (dilated by `dilation_px`) of `image` onto a background
// drawn from `backgrounds`.
cv::Mat BlendOnto(const cv::Mat& image, const cv::Mat& mask, const BackgroundSource& backgrounds,
                  const AugmentConfig& blend, double dilation_px, core::Rng& rng) {
  cv::Mat region = mask;
  const int radius = static_cast<int>(std::lround(dilation_px));
  if (radius > 0) {
    const cv::Mat disc =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
    cv::dilate(mask, region, disc);
  }
  const cv::Mat background = backgrounds.Next(image.size(), rng);
  if (cv::countNonZero(region) == 0) return background;
  BlendMode mode = BlendMode::kNormal;
  if (blend.blend_mode == BlendModeChoice::kMixed ||
      (blend.blend_mode == BlendModeChoice::kRandom && rng.Bernoulli(0.5))) {
    mode = BlendMode::kMixed;
  }
  return BlendObject(image, region, background, mode);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Labelled images

std::vector<ApeImageRecord> ListApeImages(const std::vector<fs::path>& split_dirs, int obj_id,
                                          const geometry::Box3& box_O, MaskSource mask_source) {
  std::vector<ApeImageRecord> records;
  for (const fs::path& split : split_dirs) {
    GRASPOSE_CHECK_ARG(fs::is_directory(split),
                       "training data " << core::Quote(split.string()) << " is not a folder");
    const std::vector<int> scene_ids = io::ListBopSceneIds(split);
    GRASPOSE_CHECK_ARG(!scene_ids.empty(), "training data "
                                               << core::Quote(split.string())
                                               << " has no BOP scenes (folders NNNNNN with "
                                                  "scene_camera.json)");
    for (const int scene_id : scene_ids) {
      const io::BopScene scene = io::ReadBopScene(split / io::BopIdString(scene_id));
      std::optional<cv::Size> image_size;
      for (const auto& [image_id, entry] : scene.images()) {
        int instance = -1;
        int count = 0;
        for (size_t i = 0; i < entry.gt.size(); ++i) {
          if (entry.gt[i].obj_id == obj_id) {
            instance = static_cast<int>(i);
            ++count;
          }
        }
        if (count != 1) continue;
        const std::optional<fs::path> rgb = scene.FindColorImage(image_id);
        if (!rgb.has_value()) continue;
        if (!image_size.has_value()) {
          const cv::Mat first = io::ReadColorImage(*rgb);
          image_size = first.size();
        }
        ApeImageRecord record;
        record.scene_id = scene_id;
        record.image_id = image_id;
        record.rgb_path = *rgb;
        record.intrinsics = entry.camera.ToIntrinsics(image_size->width, image_size->height);
        record.X_CO = entry.gt[static_cast<size_t>(instance)].X_CO;
        if (entry.gt_info.has_value()) {
          record.box = BoxFromBop((*entry.gt_info)[static_cast<size_t>(instance)].bbox_visib);
        } else {
          record.box = ProjectedBox(camera::PinholeCamera(record.intrinsics), box_O, record.X_CO);
        }
        if (record.box.IsEmpty()) continue;
        if (mask_source == MaskSource::kAuto || mask_source == MaskSource::kMaskVisib) {
          record.mask_path = scene.FindMaskVisib(image_id, instance);
        }
        if (!record.mask_path.has_value() &&
            (mask_source == MaskSource::kAuto || mask_source == MaskSource::kMask)) {
          record.mask_path = scene.FindMask(image_id, instance);
        }
        records.push_back(std::move(record));
      }
    }
  }
  return records;
}

void SplitTrainVal(const std::vector<ApeImageRecord>& records, double val_fraction,
                   std::vector<ApeImageRecord>* train, std::vector<ApeImageRecord>* val) {
  train->clear();
  val->clear();
  size_t begin = 0;
  while (begin < records.size()) {
    size_t end = begin;
    while (end < records.size() && records[end].scene_id == records[begin].scene_id &&
           records[end].rgb_path.parent_path() == records[begin].rgb_path.parent_path()) {
      ++end;
    }
    const size_t count = end - begin;
    const size_t held =
        static_cast<size_t>(HeldOutTailCount(static_cast<int64_t>(count), val_fraction));
    for (size_t i = begin; i < end; ++i) {
      (i + held >= end ? val : train)->push_back(records[i]);
    }
    begin = end;
  }
}

std::string FingerprintRecords(const std::vector<ApeImageRecord>& records) {
  // FNV-1a over a canonical text of every record.
  core::Fnv1a hash;
  for (const ApeImageRecord& record : records) {
    std::ostringstream text;
    text.precision(9);
    // The whole pose and box: one rotation row or two box sides miss some changes (a rotation
    // about the camera's x axis leaves row 0 as it is).
    text << record.rgb_path.generic_string() << ' '
         << (record.mask_path.has_value() ? record.mask_path->generic_string() : "-") << ' '
         << record.X_CO.translation().transpose();
    for (int i = 0; i < 9; ++i) text << ' ' << record.X_CO.rotation()(i / 3, i % 3);
    text << ' ' << record.box.x_min << ' ' << record.box.y_min << ' ' << record.box.x_max << ' '
         << record.box.y_max << ';';
    hash.Mix(text.str());
  }
  return std::to_string(records.size()) + "-" + hash.Hex();
}

// ---------------------------------------------------------------------------------------------
// Samples

struct ApeSampler::State {
  std::vector<ApeImageRecord> records;
  ApeNetworkConfig network;
  ApeDataConfig data;
  BackgroundSource backgrounds = BackgroundSource::Procedural();
  double diameter_m = 0.0;
  Eigen::Vector3d anchor_O = Eigen::Vector3d::Zero();
  bool training = true;

  mutable std::mutex cache_mutex;
  mutable std::map<int64_t, std::pair<cv::Mat, cv::Mat>> cache;  // index -> (image, mask)

  std::pair<cv::Mat, cv::Mat> Load(int64_t index) const {
    if (data.cache_images) {
      std::lock_guard<std::mutex> lock(cache_mutex);
      const auto found = cache.find(index);
      if (found != cache.end()) return found->second;
    }
    const ApeImageRecord& record = records[static_cast<size_t>(index)];
    cv::Mat image = io::ReadColorImage(record.rgb_path);
    GRASPOSE_CHECK_ARG(
        image.cols == record.intrinsics.width_px && image.rows == record.intrinsics.height_px,
        core::Quote(record.rgb_path.string())
            << " is " << image.cols << " x " << image.rows
            << " px, but the other images of its scene are " << record.intrinsics.width_px << " x "
            << record.intrinsics.height_px);
    cv::Mat mask;
    if (record.mask_path.has_value()) {
      mask = io::ReadMask(*record.mask_path);
      GRASPOSE_CHECK_ARG(mask.size() == image.size(),
                         "mask " << core::Quote(record.mask_path->string()) << " is " << mask.cols
                                 << " x " << mask.rows << " px, its image " << image.cols << " x "
                                 << image.rows);
    } else {
      mask = BoxMask(image.size(), record.box);
    }
    std::pair<cv::Mat, cv::Mat> loaded(image, mask);
    if (data.cache_images) {
      std::lock_guard<std::mutex> lock(cache_mutex);
      cache.emplace(index, loaded);
    }
    return loaded;
  }
};

ApeSampler::ApeSampler(std::vector<ApeImageRecord> records, const ApeNetworkConfig& network,
                       const ApeDataConfig& data, BackgroundSource backgrounds, double diameter_m,
                       bool training, const Eigen::Vector3d& anchor_O)
    : state_(std::make_unique<State>()) {
  network.ValidateOrThrow();
  data.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(!records.empty(), "ApeSampler: no labelled images");
  GRASPOSE_CHECK_ARG(std::isfinite(diameter_m) && diameter_m > 0.0,
                     "ApeSampler: diameter_m (" << diameter_m << ") must be positive");
  state_->records = std::move(records);
  state_->network = network;
  state_->data = data;
  state_->backgrounds = std::move(backgrounds);
  state_->diameter_m = diameter_m;
  GRASPOSE_CHECK_ARG(anchor_O.allFinite(), "ApeSampler: anchor_O must be finite");
  state_->anchor_O = anchor_O;
  state_->training = training;
}

ApeSampler::~ApeSampler() = default;

void ApeSampler::Preload(const core::ProgressOptions& progress) {
  if (!state_->data.cache_images) return;
  core::ProgressBar bar(state_->training ? "loading training images" : "loading validation images",
                        size(), progress);
  for (int64_t i = 0; i < size(); ++i) {
    state_->Load(i);
    bar.Advance();
  }
  bar.Finish();
}

int64_t ApeSampler::size() const { return static_cast<int64_t>(state_->records.size()); }

const std::vector<ApeImageRecord>& ApeSampler::records() const { return state_->records; }

Eigen::Vector3d ApeSampler::AnchorInCamera(int64_t index) const {
  GRASPOSE_CHECK_ARG(index >= 0 && index < size(), "ApeSampler::AnchorInCamera: index "
                                                       << index << " outside [0, " << size()
                                                       << ")");
  return state_->records[static_cast<size_t>(index)].X_CO * state_->anchor_O;
}

Eigen::Vector3d PoseAnchorInObject(PoseAnchor anchor, const geometry::Box3& box_O) {
  return anchor == PoseAnchor::kBoxCentre ? box_O.Centre() : Eigen::Vector3d::Zero();
}

namespace {

// One training or validation crop with its targets.
struct CutCrop {
  CropWindow window;
  cv::Mat crop;
  Eigen::Vector2d origin_in_crop_px = Eigen::Vector2d::Zero();
  geometry::Box2 box_in_crop;
  // The box the estimator would mask the rotation crop with (see Cut()).
  geometry::Box2 estimated_box_in_crop;
  Eigen::Matrix3d rotation_target = Eigen::Matrix3d::Identity();
};

// What Cut() needs of the sampler.
struct CutSettings {
  const ApeNetworkConfig& net;
  const ApeDataConfig& data;
  const BackgroundSource& backgrounds;
  bool training;
  const Eigen::Vector3d& anchor_O;
};

// The crop `base`, in training shifted by up to `shift` x its side and scaled by up to
// exp(+-scale), blended (the non-zero region of `blend_region`, unless it is empty), jittered
// and rolled (crop_rotation_deg). `mask` is the object's, for the rolled box.
CutCrop Cut(const CutSettings& s, const ApeImageRecord& record, const camera::PinholeCamera& camera,
            const cv::Mat& image, const cv::Mat& mask, const cv::Mat& blend_region,
            const CropWindow& base, double shift, double scale, core::Rng& rng) {
  const ApeNetworkConfig& net = s.net;
  const ApeDataConfig& data = s.data;
  CutCrop out;
  CropWindow window = base;
  const CropWindow centred = RoundToPixels(window);
  if (s.training) {
    window.centre_px +=
        Eigen::Vector2d(rng.Uniform(-1.0, 1.0), rng.Uniform(-1.0, 1.0)) * (shift * window.side_px);
    window.side_px *= std::exp(rng.Uniform(-scale, scale));
  }
  window = RoundToPixels(window);
  out.window = window;
  const int size = net.crop_size_px;
  cv::Mat crop = CropImage(image, window, size, false);
  const cv::Mat crop_mask = CropImage(mask, window, size, true);
  if (!blend_region.empty()) {
    // The region is mostly the mask itself, already cut.
    const cv::Mat crop_region =
        blend_region.data == mask.data ? crop_mask : CropImage(blend_region, window, size, true);
    crop = BlendOnto(crop, crop_region, s.backgrounds, data.blend,
                     data.blend.mask_dilation_px * size / window.side_px, rng);
  }
  if (s.training) crop = ApplyPhotometricJitter(crop, SamplePhotometricJitter(data.blend, rng));
  const std::optional<Eigen::Vector2d> origin_px = camera.Project(record.X_CO * s.anchor_O);
  Eigen::Vector2d origin_in_crop = window.ImageToCrop(*origin_px, size);
  Eigen::Matrix3d rotation_target =
      RotationTarget(net.rotation_frame, record.X_CO.rotation(), camera, window.centre_px);
  geometry::Box2 box_in_crop = window.BoxToCrop(record.box, size);
  if (s.training && data.crop_rotation_deg > 0.0 &&
      net.rotation_frame == RotationFrame::kViewingRay) {
    // Roll about the viewing ray: crop point p (about the centre) moves to M p with
    // M = [c s; -s c] (cv::getRotationMatrix2D), i.e. points of the ray frame turn by Rz(-a).
    const double angle_deg = rng.Uniform(-data.crop_rotation_deg, data.crop_rotation_deg);
    const double angle = angle_deg * 3.14159265358979323846 / 180.0;
    const cv::Point2f centre(0.5f * (size - 1), 0.5f * (size - 1));
    const cv::Mat M = cv::getRotationMatrix2D(centre, angle_deg, 1.0);
    cv::warpAffine(crop, crop, M, crop.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
    const double c = std::cos(angle), sn = std::sin(angle);
    auto turn = [&](const Eigen::Vector2d& p) {
      const Eigen::Vector2d d = p - Eigen::Vector2d(centre.x, centre.y);
      return Eigen::Vector2d(centre.x + c * d.x() + sn * d.y(), centre.y - sn * d.x() + c * d.y());
    };
    origin_in_crop = turn(origin_in_crop);
    Eigen::Matrix2Xd corners(2, 4);
    corners << box_in_crop.x_min, box_in_crop.x_max, box_in_crop.x_max, box_in_crop.x_min,
        box_in_crop.y_min, box_in_crop.y_min, box_in_crop.y_max, box_in_crop.y_max;
    for (int i = 0; i < 4; ++i) corners.col(i) = turn(corners.col(i));
    // The box of the rolled view is that of the rolled object region (for a capture's box-hull
    // mask, of the rolled 3D box), not the bound of the rolled box's corners, which is larger.
    cv::Mat rolled_mask;
    cv::warpAffine(crop_mask, rolled_mask, M, crop_mask.size(), cv::INTER_NEAREST,
                   cv::BORDER_CONSTANT, cv::Scalar(0));
    const cv::Rect region = cv::boundingRect(rolled_mask);
    box_in_crop = region.area() > 0
                      ? geometry::Box2{static_cast<double>(region.x), static_cast<double>(region.y),
                                       static_cast<double>(region.x + region.width),
                                       static_cast<double>(region.y + region.height)}
                      : geometry::Box2::Bound(corners);
    Eigen::Matrix3d Rz = Eigen::Matrix3d::Identity();
    Rz(0, 0) = c;
    Rz(0, 1) = sn;
    Rz(1, 0) = -sn;
    Rz(1, 1) = c;
    rotation_target = Rz * rotation_target;
  }
  out.crop = crop;
  out.origin_in_crop_px = origin_in_crop;
  out.box_in_crop = box_in_crop;
  // The box a detector would have given for this crop: the estimator cuts its crop around its
  // box, so that box sits at the crop's centre with the object's size, and the object is off
  // centre by the box's error. The jitter stands for that error: the box moves and scales with
  // the window.
  const double k = window.side_px / centred.side_px;
  const double half_w = 0.5 * k * box_in_crop.Width(), half_h = 0.5 * k * box_in_crop.Height();
  out.estimated_box_in_crop = geometry::Box2{0.5 * size - half_w, 0.5 * size - half_h,
                                             0.5 * size + half_w, 0.5 * size + half_h};
  out.rotation_target = rotation_target;
  return out;
}

}  // namespace

ApeSample ApeSampler::Make(int64_t index, core::Rng& rng) const {
  GRASPOSE_CHECK_ARG(index >= 0 && index < size(),
                     "ApeSampler::Make: index " << index << " is outside [0, " << size() << ")");
  const State& s = *state_;
  const ApeImageRecord& record = s.records[static_cast<size_t>(index)];
  const auto [image, mask] = s.Load(index);
  const camera::PinholeCamera camera(record.intrinsics);
  const ApeNetworkConfig& net = s.network;
  const ApeDataConfig& data = s.data;
  // Validation always blends (unseen backgrounds); training keeps the capture background with
  // keep_background_probability.
  const bool blend = !s.training || !rng.Bernoulli(data.keep_background_probability);
  // What is pasted onto the background: the object's mask or a rectangle around its box
  // (blend_box_probability), empty when the capture background is kept.
  cv::Mat blend_region;
  if (blend) {
    blend_region = mask;
    if (data.blend_box_probability > 0.0 && rng.Bernoulli(data.blend_box_probability)) {
      const double reach =
          data.blend_box_margin * std::max(record.box.Width(), record.box.Height());
      const double left = rng.Uniform(0.0, reach), top = rng.Uniform(0.0, reach);
      const double right = rng.Uniform(0.0, reach), bottom = rng.Uniform(0.0, reach);
      blend_region = BoxMask(image.size(),
                             geometry::Box2{record.box.x_min - left, record.box.y_min - top,
                                            record.box.x_max + right, record.box.y_max + bottom});
    }
  }
  const Eigen::Vector3d anchor_C = record.X_CO * s.anchor_O;
  const std::optional<Eigen::Vector2d> origin_px = camera.Project(anchor_C);
  GRASPOSE_CHECK_ARG(origin_px.has_value(), core::Quote(record.rgb_path.string())
                                                << ": the object's anchor is behind the camera");
  ApeSample sample;

  // Detector input: the whole image, zoomed about a random point while training.
  {
    const cv::Size out(net.detector_width_px, net.detector_height_px);
    cv::Rect region(0, 0, image.cols, image.rows);
    if (s.training && data.detector_zoom > 1.0) {
      const double log_zoom = std::log(data.detector_zoom);
      const double zoom = std::exp(rng.Uniform(-log_zoom, log_zoom));
      const int width = std::max(8, static_cast<int>(std::lround(image.cols / zoom)));
      const int height = std::max(8, static_cast<int>(std::lround(image.rows / zoom)));
      // Keep the box centre within the middle 80% of the region.
      const double cx = 0.5 * (record.box.x_min + record.box.x_max);
      const double cy = 0.5 * (record.box.y_min + record.box.y_max);
      const double fx = rng.Uniform(0.1, 0.9);
      const double fy = rng.Uniform(0.1, 0.9);
      region = cv::Rect(static_cast<int>(std::lround(cx - fx * width)),
                        static_cast<int>(std::lround(cy - fy * height)), width, height);
    }
    cv::Mat detector_image = ResizeRegion(image, region, out, false);
    if (blend) {
      const cv::Mat detector_mask = ResizeRegion(blend_region, region, out, true);
      const double scale = static_cast<double>(out.width) / region.width;
      detector_image = BlendOnto(detector_image, detector_mask, s.backgrounds, data.blend,
                                 data.blend.mask_dilation_px * scale, rng);
    }
    const Eigen::Vector2d top_left =
        ImageToRegion(Eigen::Vector2d(record.box.x_min, record.box.y_min), region, out);
    const Eigen::Vector2d bottom_right =
        ImageToRegion(Eigen::Vector2d(record.box.x_max, record.box.y_max), region, out);
    geometry::Box2 box{top_left.x(), top_left.y(), bottom_right.x(), bottom_right.y()};
    box = box.Clip(out.width, out.height);
    sample.detector_centre_px = box.Centre();
    sample.detector_size_px = Eigen::Vector2d(box.Width(), box.Height());
    sample.detector_image =
        s.training
            ? ApplyPhotometricJitter(detector_image, SamplePhotometricJitter(data.blend, rng))
            : detector_image;
  }

  // The position and depth networks' crop, jittered as the detector's boxes err (they also
  // learn to read the box, which refines the detector's), and the rotation network's, which
  // is the same crop unless it is cut at the object's depth or its jitter differs. Validation
  // cuts its crops around the true box.
  const CutSettings settings{net, data, s.backgrounds, s.training, s.anchor_O};
  const CropWindow box_window = CropAroundBox(record.box, net.crop_context);
  const CutCrop pose = Cut(settings, record, camera, image, mask, blend_region, box_window,
                           data.crop_shift, data.crop_scale, rng);
  // A crop of its own needs a second blend: 23-40% more time per training step on 2 cores.
  const bool depth_crop = net.rotation_crop == RotationCrop::kDepth;
  const bool own_rotation_crop =
      depth_crop || (s.training && (data.rotation_crop_shift != data.crop_shift ||
                                    data.rotation_crop_scale != data.crop_scale));
  const CropWindow rotation_base =
      depth_crop ? CropAtDepth(record.box.Centre(), anchor_C.z(), record.intrinsics, s.diameter_m,
                               net.rotation_crop_context)
                 : box_window;
  const CutCrop rotation =
      own_rotation_crop ? Cut(settings, record, camera, image, mask, blend_region, rotation_base,
                              data.rotation_crop_shift, data.rotation_crop_scale, rng)
                        : pose;
  sample.window = pose.window;
  sample.crop = pose.crop;
  sample.origin_in_crop_px = pose.origin_in_crop_px;
  sample.box_in_crop = pose.box_in_crop;
  sample.normalised_depth =
      NormalisedDepth(anchor_C.z(), pose.window, record.intrinsics, s.diameter_m);
  sample.rotation_window = rotation.window;
  // Masked as the estimator masks it: outside the crop's inscribed disc, or outside the box
  // the crop was cut around.
  if (!net.mask_outside_box) {
    sample.rotation_crop = rotation.crop;
  } else if (depth_crop) {
    sample.rotation_crop = MaskOutsideDisc(rotation.crop, 0.5 * net.crop_size_px);
  } else {
    sample.rotation_crop = MaskOutsideCropBox(rotation.crop, rotation.estimated_box_in_crop);
  }
  sample.rotation_target = rotation.rotation_target;
  return sample;
}

}  // namespace graspose::rigid
