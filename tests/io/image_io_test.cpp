#include "graspose/io/image_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/random.h"
#include "graspose/io/atomic_file.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using testing::FileNames;
using ::testing::HasSubstr;
using testing::MessageOf;
using ::testing::Not;

std::string Quoted(const fs::path& path) { return core::Quote(path.string()); }

// Uniform random bytes: the worst case for a codec, and any off-by-one shows.
cv::Mat RandomImage(core::Rng& rng, int rows, int cols, int type) {
  cv::Mat image(rows, cols, type);
  const size_t count = image.total() * image.channels();
  if (image.depth() == CV_8U) {
    for (size_t i = 0; i < count; ++i) image.data[i] = static_cast<uint8_t>(rng.UniformInt(0, 255));
  } else if (image.depth() == CV_16U) {
    auto* data = reinterpret_cast<uint16_t*>(image.data);
    for (size_t i = 0; i < count; ++i) data[i] = static_cast<uint16_t>(rng.UniformInt(0, 65535));
  }
  return image;
}

double MaxAbsDifference(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

void WriteBytes(const fs::path& path, const std::string& bytes) {
  WriteFileAtomically(path, bytes);
}

// ---------------------------------------------------------------------------------------------
// Colour images.

TEST(ImageIo, ColorPngRoundTripIsExact) {
  testing::TempDir dir;
  core::Rng rng(20240601);
  // 1x1, odd sizes (row padding in codecs) and a camera-sized image.
  const std::vector<cv::Size> sizes = {{1, 1}, {37, 23}, {1, 200}, {640, 480}};
  for (const cv::Size& size : sizes) {
    const cv::Mat image = RandomImage(rng, size.height, size.width, CV_8UC3);
    const fs::path path = dir / ("colour_" + std::to_string(size.width) + ".png");
    WriteImage(path, image);
    const cv::Mat read = ReadColorImage(path);
    ASSERT_EQ(read.type(), CV_8UC3);
    ASSERT_EQ(read.size(), image.size());
    EXPECT_EQ(MaxAbsDifference(read, image), 0) << size;
  }
}

TEST(ImageIo, ColorReadKeepsBgrOrder) {
  testing::TempDir dir;
  cv::Mat image(4, 5, CV_8UC3, cv::Scalar(255, 0, 0));  // pure blue in BGR
  WriteImage(dir / "blue.png", image);
  // OpenCV's own reader is the reference for what other tools see in the file.
  const cv::Mat reference = cv::imread((dir / "blue.png").string(), cv::IMREAD_COLOR);
  const cv::Mat read = ReadColorImage(dir / "blue.png");
  EXPECT_EQ(MaxAbsDifference(read, reference), 0);
  EXPECT_EQ(read.at<cv::Vec3b>(2, 3), cv::Vec3b(255, 0, 0));
}

TEST(ImageIo, ColorReadExpandsGreyAndDropsAlpha) {
  testing::TempDir dir;
  core::Rng rng(7);
  const cv::Mat grey = RandomImage(rng, 9, 11, CV_8UC1);
  WriteImage(dir / "grey.png", grey);
  const cv::Mat grey_read = ReadColorImage(dir / "grey.png");
  ASSERT_EQ(grey_read.type(), CV_8UC3);
  std::vector<cv::Mat> channels;
  cv::split(grey_read, channels);
  for (const cv::Mat& channel : channels) EXPECT_EQ(MaxAbsDifference(channel, grey), 0);

  const cv::Mat bgra = RandomImage(rng, 9, 11, CV_8UC4);
  WriteImage(dir / "bgra.png", bgra);
  const cv::Mat bgra_read = ReadColorImage(dir / "bgra.png");
  ASSERT_EQ(bgra_read.type(), CV_8UC3);
  cv::Mat bgr;
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  EXPECT_EQ(MaxAbsDifference(bgra_read, bgr), 0);
}

TEST(ImageIo, JpegRoundTripIsClose) {
  testing::TempDir dir;
  // A smooth image: JPEG is lossy but a gradient survives it nearly intact.
  cv::Mat image(48, 64, CV_8UC3);
  for (int row = 0; row < image.rows; ++row) {
    for (int col = 0; col < image.cols; ++col) {
      image.at<cv::Vec3b>(row, col) =
          cv::Vec3b(static_cast<uint8_t>(2 * col), static_cast<uint8_t>(3 * row), 128);
    }
  }
  WriteImage(dir / "smooth.jpg", image);
  const cv::Mat read = ReadColorImage(dir / "smooth.jpg");
  ASSERT_EQ(read.size(), image.size());
  // OpenCV's JPEG default quality is 95: a smooth gradient comes back within about one grey
  // level on average (chroma subsampling costs most of it); 3 leaves margin for libjpeg
  // versions while still failing for a flipped or shifted image (tens of levels).
  constexpr double kMeanAbsTolerance = 3.0;
  cv::Mat difference;
  cv::absdiff(read, image, difference);
  EXPECT_LT(cv::mean(difference)[0], kMeanAbsTolerance);
}

TEST(ImageIo, WriteImageReplacesFileAndLeavesNoTemporary) {
  testing::TempDir dir;
  const fs::path path = dir / "nested/folder/image.png";
  WriteImage(path, cv::Mat(3, 3, CV_8UC3, cv::Scalar(1, 2, 3)));
  WriteImage(path, cv::Mat(3, 3, CV_8UC3, cv::Scalar(4, 5, 6)));
  EXPECT_EQ(ReadColorImage(path).at<cv::Vec3b>(1, 1), cv::Vec3b(4, 5, 6));
  EXPECT_EQ(FileNames(path.parent_path()), std::vector<std::string>{"image.png"});
}

TEST(ImageIo, WriteImageRejectsEmptyWrongTypeAndUnknownFormat) {
  testing::TempDir dir;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { WriteImage(dir / "empty.png", cv::Mat()); }),
              HasSubstr("empty"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { WriteImage(dir / "float.png", cv::Mat(2, 2, CV_32FC1, 0.5)); }),
              AllOf(HasSubstr("float.png"), HasSubstr("got CV_32FC1")));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { WriteImage(dir / "deep.jpg", cv::Mat(2, 2, CV_16UC3)); }),
              HasSubstr("got CV_16UC3"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { WriteImage(dir / "no_extension", cv::Mat(2, 2, CV_8UC3)); }),
              HasSubstr("no extension"));
  EXPECT_THAT(
      MessageOf<std::runtime_error>([&] { WriteImage(dir / "image.xyz", cv::Mat(2, 2, CV_8UC3)); }),
      AllOf(HasSubstr("image.xyz"), HasSubstr(".xyz")));
  // Nothing was written for any of them.
  EXPECT_TRUE(FileNames(dir.path()).empty());
}

TEST(ImageIo, MissingFileSaysFileMissing) {
  testing::TempDir dir;
  const fs::path path = dir / "x.png";
  EXPECT_EQ(MessageOf<std::runtime_error>([&] { ReadColorImage(path); }),
            "cannot read image " + Quoted(path) + ": file missing");
}

TEST(ImageIo, CorruptFileSaysNotDecodable) {
  testing::TempDir dir;
  // A complete image whose bytes we cut short, as an interrupted copy leaves it.
  std::vector<unsigned char> png;
  core::Rng rng(11);
  ASSERT_TRUE(cv::imencode(".png", RandomImage(rng, 32, 32, CV_8UC3), png));
  const std::string truncated(png.begin(), png.begin() + static_cast<long>(png.size() / 2));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"garbage.png", "this is not an image, just some bytes\x01\x02\x03"},
      {"empty.png", ""},
      {"truncated.png", truncated},
      {"text_named_jpg.jpg", "hello"},
  };
  for (const auto& [name, bytes] : cases) {
    const fs::path path = dir / name;
    WriteBytes(path, bytes);
    const std::string message = MessageOf<std::runtime_error>([&] { ReadColorImage(path); });
    EXPECT_THAT(message, AllOf(HasSubstr("cannot read image " + Quoted(path) +
                                         ": not a decodable image (corrupt or unsupported format)"),
                               Not(HasSubstr("missing"))))
        << name;
  }
}

TEST(ImageIo, FolderIsNotAnImage) {
  testing::TempDir dir;
  fs::create_directories(dir / "folder.png");
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadColorImage(dir / "folder.png"); }),
              HasSubstr("folder"));
}

// ---------------------------------------------------------------------------------------------
// Depth images.

// The float metres a 16-bit value stands for cannot be exact; float's relative precision
// (6e-8) at the largest depth (65.535 m) is 4e-6 m. This slack on top of the half-unit bound
// covers that and nothing more.
constexpr double kFloatSlackM = 1e-5;

TEST(DepthIo, RoundTripWithinHalfUnitAtSeveralScales) {
  testing::TempDir dir;
  core::Rng rng(424242);
  // BOP's common scales: 1 mm (LINEMOD, Kinect), 0.1 mm (T-LESS, YCB-V), and one odd value.
  for (const double depth_scale_mm : {1.0, 0.1, 0.25}) {
    const double max_depth_m = 65535.0 * depth_scale_mm / 1000.0;
    cv::Mat depth_m(31, 47, CV_32FC1);
    for (int row = 0; row < depth_m.rows; ++row) {
      for (int col = 0; col < depth_m.cols; ++col) {
        // One pixel in ten invalid, the rest anywhere from one unit to the top of the range.
        depth_m.at<float>(row, col) =
            rng.Bernoulli(0.1)
                ? 0.0f
                : static_cast<float>(rng.Uniform(depth_scale_mm / 1000.0, max_depth_m * 0.999));
      }
    }
    const fs::path path = dir / "depth.png";
    WriteDepthImage(path, depth_m, depth_scale_mm);
    const cv::Mat read = ReadDepthImage(path, depth_scale_mm);
    ASSERT_EQ(read.type(), CV_32FC1);
    ASSERT_EQ(read.size(), depth_m.size());
    const double half_unit_m = 0.5 * depth_scale_mm / 1000.0;
    for (int row = 0; row < depth_m.rows; ++row) {
      for (int col = 0; col < depth_m.cols; ++col) {
        const float written = depth_m.at<float>(row, col);
        const float got = read.at<float>(row, col);
        if (written == 0.0f) {
          EXPECT_EQ(got, 0.0f) << "invalid pixel (" << row << ", " << col << ") changed";
        } else {
          EXPECT_NEAR(got, written, half_unit_m + kFloatSlackM)
              << "scale " << depth_scale_mm << " at (" << row << ", " << col << ")";
          EXPECT_GT(got, 0.0f);
        }
      }
    }
  }
}

TEST(DepthIo, FileHoldsUnitsOfTheScale) {
  testing::TempDir dir;
  cv::Mat depth_m(1, 4, CV_32FC1);
  depth_m.at<float>(0, 0) = 1.234f;
  depth_m.at<float>(0, 1) = 0.0f;
  depth_m.at<float>(0, 2) = 0.0012f;  // 1.2 mm: rounds to 1 unit at 1 mm, 12 at 0.1 mm
  depth_m.at<float>(0, 3) = 6.5535f;  // the top of the 0.1 mm range
  WriteDepthImage(dir / "mm.png", depth_m, 1.0);
  WriteDepthImage(dir / "tenth_mm.png", depth_m, 0.1);
  // Read raw with OpenCV: this is what BOP tools and other programs see.
  const cv::Mat mm = cv::imread((dir / "mm.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat tenth = cv::imread((dir / "tenth_mm.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mm.type(), CV_16UC1);
  ASSERT_EQ(tenth.type(), CV_16UC1);
  EXPECT_EQ(mm.at<uint16_t>(0, 0), 1234);
  EXPECT_EQ(mm.at<uint16_t>(0, 1), 0);
  EXPECT_EQ(mm.at<uint16_t>(0, 2), 1);
  EXPECT_EQ(mm.at<uint16_t>(0, 3), 6554);
  EXPECT_EQ(tenth.at<uint16_t>(0, 0), 12340);
  EXPECT_EQ(tenth.at<uint16_t>(0, 1), 0);
  EXPECT_EQ(tenth.at<uint16_t>(0, 2), 12);
  EXPECT_EQ(tenth.at<uint16_t>(0, 3), 65535);
}

TEST(DepthIo, ReadsAnyUnitValueExactly) {
  testing::TempDir dir;
  // Every 16-bit value maps to value * scale mm; write them raw and check the conversion.
  cv::Mat units(256, 256, CV_16UC1);
  for (int i = 0; i < 65536; ++i) units.at<uint16_t>(i / 256, i % 256) = static_cast<uint16_t>(i);
  WriteImage(dir / "all_units.png", units);
  const cv::Mat depth_m = ReadDepthImage(dir / "all_units.png", 0.1);
  for (int i = 0; i < 65536; ++i) {
    const double expected_m = i * 0.1 / 1000.0;
    ASSERT_NEAR(depth_m.at<float>(i / 256, i % 256), expected_m, kFloatSlackM) << i;
  }
  EXPECT_EQ(depth_m.at<float>(0, 0), 0.0f);
}

TEST(DepthIo, OutOfRangeThrowsWithCountAndFirstPixel) {
  testing::TempDir dir;
  cv::Mat depth_m(6, 7, CV_32FC1, cv::Scalar(1.0));
  depth_m.at<float>(2, 3) = std::numeric_limits<float>::quiet_NaN();
  depth_m.at<float>(4, 1) = -0.5f;
  depth_m.at<float>(5, 5) = 70.0f;  // beyond 65.535 m at 1 mm
  const fs::path path = dir / "depth.png";
  const std::string message =
      MessageOf<std::invalid_argument>([&] { WriteDepthImage(path, depth_m, 1.0); });
  EXPECT_THAT(message, AllOf(HasSubstr("3 pixel(s)"), HasSubstr("row 2, column 3"),
                             HasSubstr("nan"), HasSubstr("depth.png")));
  EXPECT_FALSE(fs::exists(path)) << "nothing may be written when the depth is rejected";
}

TEST(DepthIo, EachKindOfBadValueIsRejected) {
  testing::TempDir dir;
  struct Case {
    const char* what;
    float value_m;
    double depth_scale_mm;
  };
  const std::vector<Case> cases = {
      {"NaN", std::numeric_limits<float>::quiet_NaN(), 1.0},
      {"negative", -0.001f, 1.0},
      {"negative zero-ish", -1e-9f, 1.0},
      {"+infinity", std::numeric_limits<float>::infinity(), 1.0},
      {"-infinity", -std::numeric_limits<float>::infinity(), 1.0},
      {"beyond 65535 units at 1 mm", 65.6f, 1.0},
      {"beyond 65535 units at 0.1 mm", 6.56f, 0.1},
      {"positive but rounds to 0 units", 0.0001f, 1.0},
  };
  for (const Case& bad : cases) {
    cv::Mat depth_m(3, 3, CV_32FC1, cv::Scalar(0.5));
    depth_m.at<float>(1, 2) = bad.value_m;
    EXPECT_THAT(MessageOf<std::invalid_argument>(
                    [&] { WriteDepthImage(dir / "d.png", depth_m, bad.depth_scale_mm); }),
                AllOf(HasSubstr("1 pixel(s)"), HasSubstr("row 1, column 2")))
        << bad.what;
  }
  // Negative zero is zero: an invalid pixel, not a negative depth.
  cv::Mat negative_zero(2, 2, CV_32FC1, cv::Scalar(-0.0));
  WriteDepthImage(dir / "negative_zero.png", negative_zero);
  EXPECT_EQ(cv::countNonZero(ReadDepthImage(dir / "negative_zero.png")), 0);
  // The largest value that fits is accepted at both scales.
  cv::Mat largest(1, 1, CV_32FC1, cv::Scalar(65.535));
  WriteDepthImage(dir / "largest.png", largest, 1.0);
  EXPECT_NEAR(ReadDepthImage(dir / "largest.png", 1.0).at<float>(0, 0), 65.535, kFloatSlackM);
}

TEST(DepthIo, WrongTypeOrScaleOrExtensionThrows) {
  testing::TempDir dir;
  EXPECT_EQ(MessageOf<std::invalid_argument>(
                [&] { WriteDepthImage(dir / "d.png", cv::Mat(2, 2, CV_8UC3)); }),
            "WriteDepthImage: expected CV_32FC1 metres, got CV_8UC3");
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { WriteDepthImage(dir / "d.png", cv::Mat(2, 2, CV_64FC1, 1.0)); }),
              HasSubstr("got CV_64FC1"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { WriteDepthImage(dir / "d.png", cv::Mat(2, 2, CV_16UC1)); }),
              HasSubstr("got CV_16UC1"));
  const cv::Mat depth_m(2, 2, CV_32FC1, cv::Scalar(1.0));
  for (const double scale : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                             std::numeric_limits<double>::infinity()}) {
    EXPECT_THAT(
        MessageOf<std::invalid_argument>([&] { WriteDepthImage(dir / "d.png", depth_m, scale); }),
        HasSubstr("depth_scale_mm"))
        << scale;
    EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadDepthImage(dir / "d.png", scale); }),
                HasSubstr("depth_scale_mm"))
        << scale;
  }
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { WriteDepthImage(dir / "d.jpg", depth_m); }),
              HasSubstr(".png, .tif or .tiff"));
  EXPECT_TRUE(FileNames(dir.path()).empty());
}

TEST(DepthIo, TiffRoundTripWorks) {
  testing::TempDir dir;
  cv::Mat depth_m(5, 5, CV_32FC1, cv::Scalar(0.8));
  depth_m.at<float>(0, 0) = 0;
  WriteDepthImage(dir / "depth.tif", depth_m, 1.0);
  const cv::Mat read = ReadDepthImage(dir / "depth.tif", 1.0);
  EXPECT_EQ(read.at<float>(0, 0), 0.0f);
  EXPECT_NEAR(read.at<float>(3, 3), 0.8, 0.0005 + kFloatSlackM);
}

TEST(DepthIo, ReadRejectsImagesThatAreNotSingleChannel16Bit) {
  testing::TempDir dir;
  WriteImage(dir / "eight_bit.png", cv::Mat(4, 4, CV_8UC1, cv::Scalar(9)));
  WriteImage(dir / "colour16.png", cv::Mat(4, 4, CV_16UC3, cv::Scalar(9, 9, 9)));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadDepthImage(dir / "eight_bit.png"); }),
              AllOf(HasSubstr("eight_bit.png"), HasSubstr("got CV_8UC1")));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadDepthImage(dir / "colour16.png"); }),
              HasSubstr("got CV_16UC3"));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadDepthImage(dir / "none.png"); }),
              HasSubstr("file missing"));
}

// ---------------------------------------------------------------------------------------------
// Masks.

TEST(MaskIo, RoundTripBinarises) {
  testing::TempDir dir;
  core::Rng rng(99);
  cv::Mat mask(40, 30, CV_8UC1);
  for (int row = 0; row < mask.rows; ++row) {
    for (int col = 0; col < mask.cols; ++col) {
      // Mostly 0 and 255, some odd non-zero values a caller might pass (1, 7, 128).
      const int pick = static_cast<int>(rng.UniformInt(0, 4));
      const uint8_t values[] = {0, 255, 1, 7, 128};
      mask.at<uint8_t>(row, col) = values[pick];
    }
  }
  WriteMask(dir / "mask.png", mask);
  const cv::Mat raw = cv::imread((dir / "mask.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat read = ReadMask(dir / "mask.png");
  ASSERT_EQ(read.type(), CV_8UC1);
  cv::Mat expected;
  cv::compare(mask, 0, expected, cv::CMP_NE);
  EXPECT_EQ(MaxAbsDifference(read, expected), 0);
  EXPECT_EQ(MaxAbsDifference(raw, expected), 0) << "the file itself holds 0 and 255 only";
}

TEST(MaskIo, ReadsGreyColourAnd16BitMasks) {
  testing::TempDir dir;
  // Another tool's mask with faint values (1) that a grey conversion would round to 0.
  cv::Mat colour(3, 3, CV_8UC3, cv::Scalar(0, 0, 0));
  colour.at<cv::Vec3b>(0, 1) = cv::Vec3b(1, 0, 0);
  colour.at<cv::Vec3b>(2, 2) = cv::Vec3b(0, 0, 1);
  WriteImage(dir / "colour.png", colour);
  cv::Mat expected = cv::Mat::zeros(3, 3, CV_8UC1);
  expected.at<uint8_t>(0, 1) = 255;
  expected.at<uint8_t>(2, 2) = 255;
  EXPECT_EQ(MaxAbsDifference(ReadMask(dir / "colour.png"), expected), 0);

  // Opaque alpha everywhere must not make the whole mask set.
  cv::Mat bgra(3, 3, CV_8UC4, cv::Scalar(0, 0, 0, 255));
  bgra.at<cv::Vec4b>(0, 1) = cv::Vec4b(0, 3, 0, 255);
  bgra.at<cv::Vec4b>(2, 2) = cv::Vec4b(9, 0, 0, 255);
  WriteImage(dir / "bgra.png", bgra);
  EXPECT_EQ(MaxAbsDifference(ReadMask(dir / "bgra.png"), expected), 0);

  cv::Mat sixteen = cv::Mat::zeros(3, 3, CV_16UC1);
  sixteen.at<uint16_t>(0, 1) = 256;  // its low byte is 0: an 8-bit cast would lose it
  sixteen.at<uint16_t>(2, 2) = 1;
  WriteImage(dir / "sixteen.png", sixteen);
  EXPECT_EQ(MaxAbsDifference(ReadMask(dir / "sixteen.png"), expected), 0);
}

TEST(MaskIo, WriteRejectsWrongTypeEmptyAndLossyFormat) {
  testing::TempDir dir;
  EXPECT_EQ(MessageOf<std::invalid_argument>(
                [&] { WriteMask(dir / "m.png", cv::Mat(2, 2, CV_32FC1, 1.0)); }),
            "WriteMask: expected CV_8UC1, got CV_32FC1");
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { WriteMask(dir / "m.png", cv::Mat(2, 2, CV_8UC3)); }),
      HasSubstr("got CV_8UC3"));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { WriteMask(dir / "m.jpg", cv::Mat(2, 2, CV_8UC1)); }),
      HasSubstr("lossless"));
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { WriteMask(dir / "m.png", cv::Mat(0, 0, CV_8UC1)); }),
      HasSubstr("empty"));
  EXPECT_TRUE(FileNames(dir.path()).empty());
}

TEST(MaskIo, MissingAndCorruptMasksAreTold) {
  testing::TempDir dir;
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadMask(dir / "m.png"); }),
              HasSubstr("file missing"));
  WriteBytes(dir / "m.png", "not a png");
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadMask(dir / "m.png"); }),
              HasSubstr("not a decodable image"));
}

}  // namespace
}  // namespace graspose::io
