#include "graspose/rigid/augment/backgrounds.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "support/common/temp_dir.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Size of the test backgrounds: the augmentation test's image size.
const cv::Size kSize(160, 120);
constexpr int kSeeds = 8;

// A background must not be flat: the standard deviation of its pixels (mean over channels,
// grey levels) is above this. Camera noise alone is ~1-2 levels; every kind draws colours at
// least 60 levels apart, so a real pattern is well above 4 (the lowest seen, a radial
// gradient with a far centre, is ~6; most are above 10).
constexpr double kMinPixelStddev = 4.0;
// Across seeds, the mean colours of a kind spread over at least this BGR distance (grey
// levels): colours are drawn uniformly in hue and value, so 8 draws span well over 50.
constexpr double kMinMeanColourSpread = 50.0;
// Across seeds, the texture scale varies: the largest mean gradient magnitude is at least this
// many times the smallest (cell sizes, periods and shape sizes are drawn log-uniformly over
// more than a decade; wood, whose grain is always fine, varies least: ~2x seen).
constexpr double kMinGradientRatio = 1.5;
// Any two seeds give clearly different images: their mean absolute pixel difference is above
// this (grey levels).
constexpr double kMinPairwiseDifference = 8.0;

double MeanStddev(const cv::Mat& image) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(image, mean, stddev);
  return (stddev[0] + stddev[1] + stddev[2]) / 3.0;
}

cv::Vec3d MeanColour(const cv::Mat& image) {
  const cv::Scalar mean = cv::mean(image);
  return cv::Vec3d(mean[0], mean[1], mean[2]);
}

// Mean gradient magnitude of the grey image (grey levels per pixel).
double MeanGradient(const cv::Mat& image) {
  cv::Mat grey, gx, gy, magnitude;
  cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::magnitude(gx, gy, magnitude);
  return cv::mean(magnitude)[0];
}

double MeanAbsDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  const cv::Scalar mean = cv::mean(difference);
  return (mean[0] + mean[1] + mean[2]) / 3.0;
}

bool Equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(ProceduralBackground, KindsHaveUniqueSnakeCaseNames) {
  std::set<std::string> names;
  for (ProceduralBackgroundKind kind : AllProceduralBackgroundKinds()) {
    const std::string name = ProceduralBackgroundKindName(kind);
    EXPECT_FALSE(name.empty());
    EXPECT_TRUE(std::all_of(name.begin(), name.end(), [](char c) {
      return std::islower(c) || c == '_';
    })) << name;
    names.insert(name);
  }
  EXPECT_EQ(names.size(), 7u);
}

TEST(ProceduralBackground, EveryKindIsReproducibleFromItsSeed) {
  for (ProceduralBackgroundKind kind : AllProceduralBackgroundKinds()) {
    SCOPED_TRACE(ProceduralBackgroundKindName(kind));
    core::Rng a(42), b(42), c(43);
    const cv::Mat first = RenderProceduralBackground(kind, kSize, a);
    EXPECT_TRUE(Equal(first, RenderProceduralBackground(kind, kSize, b)));
    EXPECT_FALSE(Equal(first, RenderProceduralBackground(kind, kSize, c)));
  }
}

TEST(ProceduralBackground, EveryKindIsTexturedAndVariesAcrossSeeds) {
  for (ProceduralBackgroundKind kind : AllProceduralBackgroundKinds()) {
    SCOPED_TRACE(ProceduralBackgroundKindName(kind));
    std::vector<cv::Mat> images;
    std::vector<cv::Vec3d> means;
    std::vector<double> gradients;
    for (int seed = 1; seed <= kSeeds; ++seed) {
      core::Rng rng(static_cast<uint64_t>(seed));
      images.push_back(RenderProceduralBackground(kind, kSize, rng));
      const cv::Mat& image = images.back();
      ASSERT_EQ(image.type(), CV_8UC3);
      ASSERT_EQ(image.size(), kSize);
      EXPECT_GT(MeanStddev(image), kMinPixelStddev) << "seed " << seed;
      means.push_back(MeanColour(image));
      gradients.push_back(MeanGradient(image));
    }
    double spread = 0;
    for (const cv::Vec3d& a : means) {
      for (const cv::Vec3d& b : means) spread = std::max(spread, cv::norm(a - b));
    }
    EXPECT_GT(spread, kMinMeanColourSpread);
    const auto [low, high] = std::minmax_element(gradients.begin(), gradients.end());
    EXPECT_GT(*high, kMinGradientRatio * *low) << "gradients " << *low << " .. " << *high;
    for (size_t i = 0; i < images.size(); ++i) {
      for (size_t j = i + 1; j < images.size(); ++j) {
        EXPECT_GT(MeanAbsDifference(images[i], images[j]), kMinPairwiseDifference)
            << "seeds " << i + 1 << " and " << j + 1;
      }
    }
  }
}

TEST(ProceduralBackground, WorksAtTinyOddAndLargeSizes) {
  for (const cv::Size size :
       {cv::Size(1, 1), cv::Size(1, 7), cv::Size(7, 1), cv::Size(2, 3), cv::Size(641, 479)}) {
    for (ProceduralBackgroundKind kind : AllProceduralBackgroundKinds()) {
      SCOPED_TRACE(std::string(ProceduralBackgroundKindName(kind)) + " " +
                   std::to_string(size.width) + "x" + std::to_string(size.height));
      core::Rng rng(7);
      const cv::Mat image = RenderProceduralBackground(kind, size, rng);
      EXPECT_EQ(image.size(), size);
      EXPECT_EQ(image.type(), CV_8UC3);
    }
  }
}

TEST(ProceduralBackground, RejectsNonPositiveSizes) {
  core::Rng rng(1);
  for (const cv::Size size : {cv::Size(0, 10), cv::Size(10, 0), cv::Size(-3, 4)}) {
    EXPECT_THROW(RenderProceduralBackground(ProceduralBackgroundKind::kWood, size, rng),
                 std::invalid_argument);
    EXPECT_THROW(BackgroundSource::Procedural().Next(size, rng), std::invalid_argument);
  }
}

TEST(BackgroundSource, ProceduralIsReproducibleAndVaried) {
  const BackgroundSource source = BackgroundSource::Procedural();
  EXPECT_TRUE(source.is_procedural());
  EXPECT_THAT(source.Describe(), HasSubstr("procedural"));
  std::vector<cv::Mat> images;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    core::Rng rng(seed), again(seed);
    images.push_back(source.Next(kSize, rng));
    EXPECT_TRUE(Equal(images.back(), source.Next(kSize, again)));
    EXPECT_EQ(images.back().size(), kSize);
  }
  for (size_t i = 1; i < images.size(); ++i) EXPECT_FALSE(Equal(images[0], images[i]));
}

TEST(BackgroundSource, IsThreadSafe) {
  const BackgroundSource source = BackgroundSource::Procedural();
  std::vector<cv::Mat> sequential, parallel(8);
  for (uint64_t seed = 0; seed < 8; ++seed) {
    core::Rng rng(seed);
    sequential.push_back(source.Next(kSize, rng));
  }
  std::vector<std::thread> threads;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    threads.emplace_back([&, seed] {
      core::Rng rng(seed);
      parallel[seed] = source.Next(kSize, rng);
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (size_t i = 0; i < 8; ++i) EXPECT_TRUE(Equal(sequential[i], parallel[i])) << i;
}

// A 256 x 256 image whose blue channel is the column and green channel the row.
cv::Mat CoordinateImage() {
  cv::Mat image(256, 256, CV_8UC3);
  for (int r = 0; r < 256; ++r) {
    for (int c = 0; c < 256; ++c) image.at<cv::Vec3b>(r, c) = cv::Vec3b(c, r, 0);
  }
  return image;
}

TEST(BackgroundSource, FolderGivesFlippedCropsOfItsImagesAtTheRequestedSize) {
  testing::TempDir dir;
  io::WriteImage(dir / "coordinates.png", CoordinateImage());
  const BackgroundSource source = BackgroundSource::FromFolder(dir.path());
  EXPECT_FALSE(source.is_procedural());
  ASSERT_EQ(source.image_files().size(), 1u);
  EXPECT_THAT(source.Describe(), HasSubstr("(1 images)"));

  // Target aspect 2:1: the largest crop is 256 x 128 and a crop covers at least half of it, so
  // the column (blue) spans >= 127 levels and the row (green) >= 63, less the resampling at the
  // ends (area interpolation averages up to 4 source pixels: a few levels).
  constexpr int kMinColumnSpan = 120;
  constexpr int kMinRowSpan = 56;
  const cv::Size size(64, 32);
  int flipped = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    core::Rng rng(seed);
    const cv::Mat background = source.Next(size, rng);
    ASSERT_EQ(background.size(), size);
    const int left = background.at<cv::Vec3b>(16, 0)[0];
    const int right = background.at<cv::Vec3b>(16, 63)[0];
    const int top = background.at<cv::Vec3b>(0, 32)[1];
    const int bottom = background.at<cv::Vec3b>(31, 32)[1];
    EXPECT_GE(std::abs(right - left), kMinColumnSpan) << "seed " << seed;
    EXPECT_GE(bottom - top, kMinRowSpan) << "seed " << seed;  // never flipped upside down
    EXPECT_EQ(background.at<cv::Vec3b>(5, 5)[2], 0);          // red stays 0: no colour change
    flipped += right < left;
  }
  // Left-right flips happen about half of the time.
  EXPECT_GT(flipped, 3);
  EXPECT_LT(flipped, 17);
}

TEST(BackgroundSource, FolderImagesSmallerThanTheTargetAreEnlargedAndAllFilesAreUsed) {
  testing::TempDir dir;
  io::WriteImage(dir / "red.png", cv::Mat(20, 30, CV_8UC3, cv::Scalar(0, 0, 255)));
  io::WriteImage(dir / "blue.jpg", cv::Mat(800, 600, CV_8UC3, cv::Scalar(255, 0, 0)));
  io::WriteFileAtomically(dir / "notes.txt", "not an image");
  const BackgroundSource source = BackgroundSource::FromFolder(dir.path());
  EXPECT_EQ(source.image_files().size(), 2u);
  std::set<std::string> colours;
  for (uint64_t seed = 0; seed < 16; ++seed) {
    core::Rng rng(seed);
    const cv::Mat background = source.Next(kSize, rng);
    ASSERT_EQ(background.size(), kSize);
    const cv::Scalar mean = cv::mean(background);
    // Uniform images resample to uniform images (JPEG keeps a flat colour within a level).
    colours.insert(mean[2] > 250 ? "red" : mean[0] > 250 ? "blue" : "other");
  }
  EXPECT_EQ(colours, (std::set<std::string>{"blue", "red"}));
}

TEST(BackgroundSource, AProceduralShareMixesTheFolderWithTheBuiltInKinds) {
  testing::TempDir dir;
  const cv::Scalar red(0, 0, 255);
  io::WriteImage(dir / "red.png", cv::Mat(120, 160, CV_8UC3, red));
  const BackgroundSource folder = BackgroundSource::FromFolder(dir.path());
  // Share 0 is the folder alone, draw for draw.
  const BackgroundSource none = folder.WithProceduralShare(0.0);
  for (uint64_t seed = 0; seed < 4; ++seed) {
    core::Rng a(seed), b(seed);
    EXPECT_TRUE(Equal(none.Next(kSize, a), folder.Next(kSize, b))) << "seed " << seed;
  }
  // Share 0.5: about half of the draws are the flat red image, the others textured.
  const BackgroundSource mixed = folder.WithProceduralShare(0.5);
  EXPECT_DOUBLE_EQ(mixed.procedural_share(), 0.5);
  EXPECT_THAT(mixed.Describe(), HasSubstr("and 50.0% procedural backgrounds"));
  int from_folder = 0;
  constexpr int kDraws = 40;
  for (uint64_t seed = 0; seed < kDraws; ++seed) {
    core::Rng rng(seed);
    const cv::Mat background = mixed.Next(kSize, rng);
    const bool flat_red = MeanStddev(background) < 1.0 && cv::mean(background)[2] > 250.0;
    if (!flat_red) EXPECT_GT(MeanStddev(background), kMinPixelStddev) << "seed " << seed;
    from_folder += flat_red;
  }
  // Binomial(40, 0.5): 10..30 holds with probability > 0.998.
  EXPECT_GE(from_folder, 10);
  EXPECT_LE(from_folder, 30);
  // Share 1: never the folder.
  const BackgroundSource all = folder.WithProceduralShare(1.0);
  for (uint64_t seed = 0; seed < 8; ++seed) {
    core::Rng rng(seed);
    EXPECT_GT(MeanStddev(all.Next(kSize, rng)), kMinPixelStddev) << "seed " << seed;
  }
  EXPECT_THROW(folder.WithProceduralShare(1.5), std::invalid_argument);
  EXPECT_THROW(folder.WithProceduralShare(-0.1), std::invalid_argument);
}

TEST(BackgroundSource, FolderWithoutImagesIsAnErrorNamingIt) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "readme.txt", "no images here");
  fs::create_directories(dir / "sub");
  io::WriteImage(dir / "sub" / "nested.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(9)));
  try {
    BackgroundSource::FromFolder(dir.path());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr(dir.path().string()));
    EXPECT_THAT(error.what(), HasSubstr("has no images"));
  }
  EXPECT_THROW(BackgroundSource::FromFolder(dir / "missing"), std::runtime_error);
  EXPECT_THROW(BackgroundSource::FromFolderOrProcedural(dir / "missing"), std::runtime_error);
  EXPECT_TRUE(BackgroundSource::FromFolderOrProcedural("").is_procedural());
}

TEST(BackgroundSource, CorruptImageIsReportedByName) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "broken.png", "this is not a PNG file");
  const BackgroundSource source = BackgroundSource::FromFolder(dir.path());
  core::Rng rng(3);
  try {
    source.Next(kSize, rng);
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("broken.png"));
    EXPECT_THAT(error.what(), HasSubstr("background folder"));
  }
}

}  // namespace
}  // namespace graspose::rigid
