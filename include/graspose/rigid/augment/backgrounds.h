// Background images for augmentation (thesis 3.3.1): the capture session films the object on the
// same table every time, so the object is blended onto other backgrounds (augment.h).
//
// A BackgroundSource gives a background of any requested size, either from a user's folder of
// images (a random crop of a random image, resized to the size, flipped at random) or, when no
// folder is given, from built-in procedural generators, so that the default works offline.
//
// Every image is drawn from the core::Rng passed in and from nothing else, so a seed reproduces
// it; the source itself holds no random state and is safe to use from several threads at once.
// Images are CV_8UC3 BGR (see io/image_io.h).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "graspose/core/random.h"

namespace graspose::rigid {

/// The built-in procedural background generators.
enum class ProceduralBackgroundKind {
  /// Fractal value noise (3 to 5 octaves, base cell 6 to 200 px) mapped between two or three
  /// random colours: stone, carpet, foliage-like textures at many scales.
  kValueNoise,
  /// A linear colour gradient in a random direction with 2 to 4 random colour stops.
  kLinearGradient,
  /// A radial colour gradient around a random centre with 2 to 4 random colour stops.
  kRadialGradient,
  /// 15 to 80 random filled rectangles (rotated), circles, ellipses, polygons and lines over a
  /// flat, gradient or noise base: the clutter of a desk or a shelf.
  kShapeClutter,
  /// Parallel stripes (random angle, period 4 to 120 px, duty cycle, hard or soft edges).
  kStripes,
  /// A checkerboard (random cell 6 to 120 px, random rotation).
  kChecker,
  /// Wood-like growth rings distorted by value noise, with fine grain along the rings.
  kWood,
};

/// Every procedural kind, in declaration order.
const std::vector<ProceduralBackgroundKind>& AllProceduralBackgroundKinds();

/// The snake_case name of a kind ("value_noise", "linear_gradient", ...).
const char* ProceduralBackgroundKindName(ProceduralBackgroundKind kind);

/// Renders one procedural background of `size` (width x height px) as CV_8UC3 BGR. Every
/// parameter (colours, scales, angles, shape counts) is drawn from `rng`, so the same kind,
/// size and generator state give the same image. Any size from 1 x 1 up works. Throws
/// std::invalid_argument if the width or height is not positive.
cv::Mat RenderProceduralBackground(ProceduralBackgroundKind kind, cv::Size size, core::Rng& rng);

/// Where background images come from (see the file comment). Copyable and cheap to copy: it
/// holds a list of file names at most.
class BackgroundSource {
 public:
  /// Built-in procedural backgrounds: each Next() picks one of the kinds uniformly at random.
  static BackgroundSource Procedural();

  /// Images of `folder` (the files io::ListImageFiles lists: .png .jpg .jpeg .bmp .tif .tiff,
  /// not recursive). Throws std::runtime_error naming the folder if it is not a readable
  /// folder or has no image files. Files are decoded only when drawn.
  static BackgroundSource FromFolder(const std::filesystem::path& folder);

  /// Some of a folder's images (`files`, e.g. the share kept for validation); `folder` names
  /// them in messages. Throws std::invalid_argument if `files` is empty.
  static BackgroundSource FromFiles(const std::filesystem::path& folder,
                                    std::vector<std::filesystem::path> files);

  /// Procedural() when `folder` is empty, FromFolder(folder) otherwise.
  static BackgroundSource FromFolderOrProcedural(const std::filesystem::path& folder);

  /// This source with a share of procedural backgrounds: from a folder, each Next() draws a
  /// procedural one with probability `share` (in [0, 1]; 0 draws nothing extra from the rng,
  /// so it is the folder alone, as before). No effect on a procedural source. Throws
  /// std::invalid_argument naming the value when it is out of range.
  BackgroundSource WithProceduralShare(double share) const;

  /// A background of `size` (width x height px), CV_8UC3 BGR. From a folder: a uniformly
  /// drawn image, flipped left-right with probability 1/2, a crop with the aspect ratio of
  /// `size` covering 50% to 100% (in width) of the largest such crop at a random position,
  /// resized to `size` (area interpolation when shrinking, bilinear when enlarging).
  /// Thread-safe. Throws std::invalid_argument for a non-positive size and std::runtime_error
  /// naming the file when a drawn image cannot be read or decoded.
  cv::Mat Next(cv::Size size, core::Rng& rng) const;

  /// The probability of a procedural background from a folder source (WithProceduralShare).
  double procedural_share() const { return procedural_share_; }
  /// True for the built-in procedural backgrounds.
  bool is_procedural() const { return image_files_.empty(); }
  /// The folder's image files, in natural order (empty when procedural).
  const std::vector<std::filesystem::path>& image_files() const { return image_files_; }
  /// One line for logs: `procedural backgrounds (7 kinds)` or `background folder "d" (120
  /// images)`.
  std::string Describe() const;

 private:
  BackgroundSource() = default;

  std::filesystem::path folder_;
  std::vector<std::filesystem::path> image_files_;
  double procedural_share_ = 0.0;
};

}  // namespace graspose::rigid
