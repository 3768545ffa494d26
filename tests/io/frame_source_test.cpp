#include "graspose/io/frame_source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "graspose/core/error.h"
#include "graspose/core/random.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::ElementsAre;
using testing::FileNames;
using ::testing::HasSubstr;
using testing::MessageOf;
using ::testing::StartsWith;

std::string Quoted(const fs::path& path) { return core::Quote(path.string()); }

// Frame k of the synthetic clip: a smooth colour ramp whose base colour steps with k and a
// bright square that moves with k. Smooth content keeps Motion JPEG's error small, while
// neighbouring frames differ by far more than that error (see kVideoMeanAbsTolerance).
cv::Mat SyntheticFrame(int k, cv::Size size = {96, 64}) {
  cv::Mat frame(size, CV_8UC3);
  for (int row = 0; row < size.height; ++row) {
    for (int col = 0; col < size.width; ++col) {
      frame.at<cv::Vec3b>(row, col) =
          cv::Vec3b(static_cast<uint8_t>(20 + 12 * k), static_cast<uint8_t>(200 - 8 * k),
                    static_cast<uint8_t>(col * 255 / size.width));
    }
  }
  cv::rectangle(frame, cv::Rect(4 + 5 * k, 8, 16, 16), cv::Scalar(250, 250, 250), cv::FILLED);
  return frame;
}

double MeanAbsDifference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  const cv::Scalar mean = cv::mean(difference);
  return (mean[0] + mean[1] + mean[2]) / 3.0;
}

// Lossy codecs on these smooth frames, measured here (OpenCV 4.6 / FFmpeg 5.1): a decoded frame
// differs from its original by at most 1.9 grey levels on average with MJPG (.avi/.mkv) and
// 3.1 with mp4v (.mp4), mostly at the square's edges; it differs from the neighbouring originals
// by 9.4 or more. A bound of 5 leaves room for other encoder versions and still catches a
// wrong, repeated or shifted frame.
constexpr double kVideoMeanAbsTolerance = 5.0;
constexpr int kClipFrames = 12;
constexpr double kClipFps = 10.0;
// POS_MSEC comes from the container's integer time base; a millisecond covers its rounding.
constexpr double kTimestampToleranceS = 1e-3;

// Writes the clip with OpenCV directly, so the reader's tests do not depend on our writer.
void WriteClipWithOpenCv(const fs::path& path, int fourcc) {
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, fourcc, kClipFps, cv::Size(96, 64));
  ASSERT_TRUE(writer.isOpened()) << "this OpenCV build cannot write " << path;
  for (int k = 0; k < kClipFrames; ++k) writer.write(SyntheticFrame(k));
  writer.release();
}

// Checks that `frame` is synthetic frame `k` and not a neighbour.
void ExpectIsFrame(const Frame& frame, int k) {
  ASSERT_EQ(frame.image.type(), CV_8UC3);
  ASSERT_EQ(frame.image.size(), cv::Size(96, 64));
  EXPECT_LT(MeanAbsDifference(frame.image, SyntheticFrame(k)), kVideoMeanAbsTolerance)
      << "frame " << k;
  for (const int neighbour : {k - 1, k + 1}) {
    if (neighbour < 0 || neighbour >= kClipFrames) continue;
    EXPECT_GT(MeanAbsDifference(frame.image, SyntheticFrame(neighbour)), kVideoMeanAbsTolerance)
        << "frame " << k << " looks like frame " << neighbour;
  }
}

// ---------------------------------------------------------------------------------------------
// Natural order.

TEST(NaturalLess, OrdersDigitRunsAsNumbers) {
  EXPECT_TRUE(NaturalLess("img2", "img10"));
  EXPECT_FALSE(NaturalLess("img10", "img2"));
  EXPECT_TRUE(NaturalLess("img9.png", "img10.png"));
  EXPECT_TRUE(NaturalLess("a1b2", "a1b10"));
  EXPECT_TRUE(NaturalLess("frame_000999", "frame_001000"));
  EXPECT_TRUE(NaturalLess("x", "x1"));
  EXPECT_TRUE(NaturalLess("", "a"));
  EXPECT_TRUE(NaturalLess("a", "b"));
  EXPECT_TRUE(NaturalLess("B", "a")) << "letters compare by byte value";
  // Digit runs longer than 64 bits still compare as numbers.
  EXPECT_TRUE(NaturalLess("n99999999999999999999999", "n100000000000000000000000"));
  // Equal numbers written differently tie, and the byte order breaks the tie once.
  EXPECT_NE(NaturalLess("img01", "img1"), NaturalLess("img1", "img01"));
  EXPECT_FALSE(NaturalLess("img7", "img7"));
}

TEST(NaturalLess, IsAStrictWeakOrderOnRandomNames) {
  core::Rng rng(31337);
  const std::string alphabet = "ab_0019.";
  std::vector<std::string> names;
  for (int i = 0; i < 40; ++i) {
    std::string name;
    const int64_t length = rng.UniformInt(0, 6);
    for (int64_t c = 0; c < length; ++c) {
      name += alphabet[static_cast<size_t>(rng.UniformInt(0, alphabet.size() - 1))];
    }
    names.push_back(name);
  }
  // std::sort needs irreflexivity, asymmetry and transitivity; a broken comparator breaks
  // folder order in ways that depend on the file system's listing order.
  for (const std::string& a : names) {
    EXPECT_FALSE(NaturalLess(a, a)) << a;
    for (const std::string& b : names) {
      if (NaturalLess(a, b)) {
        EXPECT_FALSE(NaturalLess(b, a)) << a << " vs " << b;
      }
      if (a != b) {
        EXPECT_TRUE(NaturalLess(a, b) || NaturalLess(b, a)) << a << " vs " << b;
      }
      for (const std::string& c : names) {
        if (NaturalLess(a, b) && NaturalLess(b, c)) {
          EXPECT_TRUE(NaturalLess(a, c)) << a << " < " << b << " < " << c;
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Image folders.

// Writes frame k of the synthetic clip as `name` in `folder`.
void WriteFolderImage(const fs::path& folder, const std::string& name, int k) {
  WriteImage(folder / name, SyntheticFrame(k));
}

TEST(ImageFolderSource, DeliversImagesInNaturalOrder) {
  testing::TempDir dir;
  // Written out of order; the file system lists them in any order.
  WriteFolderImage(dir.path(), "img10.png", 3);
  WriteFolderImage(dir.path(), "img2.png", 1);
  WriteFolderImage(dir.path(), "img9.png", 2);
  WriteFolderImage(dir.path(), "img1.png", 0);
  FrameSourceOptions options;
  options.image_folder_fps = 4.0;
  const auto source = OpenFrameSource(dir.path().string(), options);
  ASSERT_EQ(source->FrameCount(), 4);
  EXPECT_THAT(source->Describe(), AllOf(HasSubstr("image folder"), HasSubstr("4 images")));
  const std::vector<std::string> expected_names = {"img1.png", "img2.png", "img9.png", "img10.png"};
  for (int k = 0; k < 4; ++k) {
    const std::optional<Frame> frame = source->Next();
    ASSERT_TRUE(frame.has_value()) << k;
    EXPECT_EQ(frame->index, k);
    EXPECT_EQ(frame->name, expected_names[static_cast<size_t>(k)]);
    EXPECT_DOUBLE_EQ(frame->timestamp_s, k / 4.0);
    // PNG is lossless: the exact image comes back.
    EXPECT_EQ(cv::norm(frame->image, SyntheticFrame(k), cv::NORM_INF), 0) << k;
  }
  EXPECT_FALSE(source->Next().has_value());
  EXPECT_FALSE(source->Next().has_value()) << "the end stays the end";
  EXPECT_EQ(source->skipped_frames(), 0);
}

TEST(ImageFolderSource, TakesOnlyImageFiles) {
  testing::TempDir dir;
  WriteFolderImage(dir.path(), "a.png", 0);
  WriteFolderImage(dir.path(), "b.JPG", 1);
  WriteFolderImage(dir.path(), "c.jpeg", 2);
  WriteFolderImage(dir.path(), "d.bmp", 3);
  WriteFolderImage(dir.path(), "e.TIFF", 4);
  WriteFolderImage(dir.path(), "f.tif", 5);
  WriteFileAtomically(dir / "notes.txt", "not an image");
  WriteFileAtomically(dir / "camera.yaml", "fx: 1");
  // A hidden file (macOS leaves "._name" files) is not a frame, even with an image extension.
  WriteFileAtomically(dir / "._a.png", "resource fork");
  WriteFolderImage(dir / "subfolder", "g.png", 6);
  fs::create_directories(dir / "looks_like_image.png");
  EXPECT_THAT(ListImageFiles(dir.path()),
              ElementsAre(dir / "a.png", dir / "b.JPG", dir / "c.jpeg", dir / "d.bmp",
                          dir / "e.TIFF", dir / "f.tif"));
  const auto source = OpenFrameSource(dir.path().string());
  EXPECT_EQ(source->FrameCount(), 6);
  int delivered = 0;
  while (source->Next()) ++delivered;
  EXPECT_EQ(delivered, 6);
}

TEST(ImageFolderSource, SeekMakesNextReturnThatIndex) {
  testing::TempDir dir;
  for (int k = 0; k < 5; ++k) WriteFolderImage(dir.path(), "f" + std::to_string(k) + ".png", k);
  const auto source = OpenFrameSource(dir.path().string());
  ASSERT_TRUE(source->Seek(3));
  std::optional<Frame> frame = source->Next();
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->index, 3);
  EXPECT_EQ(frame->name, "f3.png");
  EXPECT_EQ(cv::norm(frame->image, SyntheticFrame(3), cv::NORM_INF), 0);
  ASSERT_TRUE(source->Seek(0));
  frame = source->Next();
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->index, 0);
  // Seeking to the count means "at the end", as a finished job resumes.
  ASSERT_TRUE(source->Seek(5));
  EXPECT_FALSE(source->Next().has_value());
  // Seeking back after the end works again.
  ASSERT_TRUE(source->Seek(4));
  EXPECT_EQ(source->Next()->index, 4);
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { source->Seek(-1); }), HasSubstr("Seek(-1)"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { source->Seek(6); }),
              AllOf(HasSubstr("Seek(6)"), HasSubstr("[0, 5]")));
}

// A folder where the middle image of three is garbage.
void WriteFolderWithCorruptImage(const fs::path& folder) {
  WriteFolderImage(folder, "img1.png", 0);
  WriteFileAtomically(folder / "img2.png", "\x89PNG but then nothing useful");
  WriteFolderImage(folder, "img3.png", 2);
}

TEST(ImageFolderSource, CorruptImageThrowsNamingTheFileByDefault) {
  testing::TempDir dir;
  WriteFolderWithCorruptImage(dir.path());
  const auto source = OpenFrameSource(dir.path().string());
  ASSERT_TRUE(source->Next().has_value());
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { source->Next(); }),
              AllOf(HasSubstr("frame 1"), HasSubstr(Quoted(dir / "img2.png")),
                    HasSubstr("not a decodable image"), HasSubstr("kSkipAndCount")));
  // The caller may carry on past it: the next frame is the one after the corrupt file.
  const std::optional<Frame> after = source->Next();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->name, "img3.png");
}

TEST(ImageFolderSource, CorruptImageSkippedAndCountedWhenAsked) {
  testing::TempDir dir;
  WriteFolderWithCorruptImage(dir.path());
  FrameSourceOptions options;
  options.on_corrupt_image = CorruptImagePolicy::kSkipAndCount;
  const auto source = OpenFrameSource(dir.path().string(), options);
  EXPECT_EQ(source->FrameCount(), 3) << "the count includes the corrupt file";
  std::vector<int64_t> indices;
  std::vector<std::string> names;
  while (std::optional<Frame> frame = source->Next()) {
    indices.push_back(frame->index);
    names.push_back(frame->name);
  }
  EXPECT_THAT(indices, ElementsAre(0, 2)) << "indices keep their file positions";
  EXPECT_THAT(names, ElementsAre("img1.png", "img3.png"));
  EXPECT_EQ(source->skipped_frames(), 1);
  EXPECT_THAT(source->skipped_names(), ElementsAre("img2.png"));
  // Reading the folder again (a resumed job) does not count the same file twice.
  ASSERT_TRUE(source->Seek(0));
  while (source->Next()) {
  }
  EXPECT_EQ(source->skipped_frames(), 1);
}

TEST(ImageFolderSource, FileThatVanishesIsTreatedAsCorrupt) {
  testing::TempDir dir;
  WriteFolderImage(dir.path(), "a.png", 0);
  WriteFolderImage(dir.path(), "b.png", 1);
  FrameSourceOptions options;
  options.on_corrupt_image = CorruptImagePolicy::kSkipAndCount;
  const auto source = OpenFrameSource(dir.path().string(), options);
  fs::remove(dir / "a.png");
  const std::optional<Frame> frame = source->Next();
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->name, "b.png");
  EXPECT_THAT(source->skipped_names(), ElementsAre("a.png"));
}

TEST(ImageFolderSource, FolderWithoutImagesThrows) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "readme.txt", "no pictures here");
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource(dir.path().string()); }),
              StartsWith("image folder " + Quoted(dir.path()) +
                         " has no images (looked for .png/.jpg/.jpeg/.bmp/.tif/.tiff)"));
  testing::TempDir empty;
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource(empty.path().string()); }),
              HasSubstr("has no images"));
}

// ---------------------------------------------------------------------------------------------
// Video files.

TEST(VideoFileSource, MjpegAviHasWrittenFramesInOrder) {
  testing::TempDir dir;
  const fs::path path = dir / "clip.avi";
  WriteClipWithOpenCv(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
  const auto source = OpenFrameSource(path.string());
  EXPECT_EQ(source->FrameCount(), kClipFrames);
  EXPECT_THAT(source->Describe(), AllOf(HasSubstr("video"), HasSubstr("clip.avi"),
                                        HasSubstr("96x64"), HasSubstr("12 frames")));
  for (int k = 0; k < kClipFrames; ++k) {
    const std::optional<Frame> frame = source->Next();
    ASSERT_TRUE(frame) << "video ended early at frame " << k;
    EXPECT_EQ(frame->index, k);
    EXPECT_NEAR(frame->timestamp_s, k / kClipFps, kTimestampToleranceS);
    ExpectIsFrame(*frame, k);
  }
  ASSERT_TRUE(source->Seek(3));
  const std::optional<Frame> frame_3 = source->Next();
  ASSERT_TRUE(frame_3);
  EXPECT_EQ(frame_3->name, "frame_000003");
  ASSERT_TRUE(source->Seek(kClipFrames));
  EXPECT_FALSE(source->Next().has_value());
  EXPECT_FALSE(source->Next().has_value());
}

TEST(VideoFileSource, SeekReturnsTheRequestedFrame) {
  testing::TempDir dir;
  const fs::path path = dir / "clip.avi";
  WriteClipWithOpenCv(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
  const auto source = OpenFrameSource(path.string());
  // Forward, backward, to the start, and back again from the end.
  for (const int k : {7, 2, 0, 11, 5}) {
    ASSERT_TRUE(source->Seek(k));
    const std::optional<Frame> frame = source->Next();
    ASSERT_TRUE(frame) << k;
    EXPECT_EQ(frame->index, k);
    EXPECT_NEAR(frame->timestamp_s, k / kClipFps, kTimestampToleranceS);
    ExpectIsFrame(*frame, k);
    // And the frame after it follows.
    if (k + 1 < kClipFrames) ExpectIsFrame(*source->Next(), k + 1);
  }
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { source->Seek(kClipFrames + 1); }),
              HasSubstr("[0, 12]"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { source->Seek(-3); }), HasSubstr("Seek(-3)"));
}

TEST(VideoFileSource, Mp4WrittenByVideoFileWriterReadsBack) {
  testing::TempDir dir;
  const fs::path path = dir / "clip.mp4";
  {
    VideoFileWriter writer(path, cv::Size(96, 64), kClipFps);
    for (int k = 0; k < kClipFrames; ++k) writer.Write(SyntheticFrame(k));
    writer.Close();
  }
  const auto source = OpenFrameSource(path.string());
  EXPECT_EQ(source->FrameCount(), kClipFrames);
  for (int k = 0; k < kClipFrames; ++k) {
    const std::optional<Frame> frame = source->Next();
    ASSERT_TRUE(frame) << k;
    ExpectIsFrame(*frame, k);
  }
  EXPECT_FALSE(source->Next().has_value());
  ASSERT_TRUE(source->Seek(6));
  ExpectIsFrame(*source->Next(), 6);
}

TEST(VideoFileSource, MissingOrUndecodableVideoDoesNotOpen) {
  testing::TempDir dir;
  EXPECT_EQ(MessageOf<std::runtime_error>([&] { OpenFrameSource((dir / "absent.mp4").string()); }),
            "video " + Quoted(dir / "absent.mp4") + " does not open (missing file)");
  WriteFileAtomically(dir / "garbage.mp4", std::string(4096, '\x5a'));
  EXPECT_THAT(
      MessageOf<std::runtime_error>([&] { OpenFrameSource((dir / "garbage.mp4").string()); }),
      StartsWith("video " + Quoted(dir / "garbage.mp4") +
                 " does not open (no codec for it, or not a video file)"));
  WriteFileAtomically(dir / "empty.avi", "");
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource((dir / "empty.avi").string()); }),
              HasSubstr("does not open"));
}

// ---------------------------------------------------------------------------------------------
// Other inputs.

TEST(OpenFrameSource, NonexistentInputIsNeitherKind) {
  testing::TempDir dir;
  const std::string input = (dir / "foo").string();
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource(input); }),
              AllOf(StartsWith("input " + core::Quote(input) +
                               " is neither a video file, an image folder nor camera:N"),
                    HasSubstr("no such file or folder")));
}

TEST(OpenFrameSource, FilesThatAreNotVideosAreNeitherKind) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "notes.txt", "hello");
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource((dir / "notes.txt").string()); }),
              HasSubstr("is neither a video file, an image folder nor camera:N"));
  WriteImage(dir / "one.png", SyntheticFrame(0));
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { OpenFrameSource((dir / "one.png").string()); }),
              AllOf(HasSubstr("is neither"), HasSubstr("single image")));
}

TEST(OpenFrameSource, MissingCameraFailsClearly) {
  // No machine that runs the tests has a hundredth camera.
  EXPECT_THAT(MessageOf<std::runtime_error>([] { OpenFrameSource("camera:99"); }),
              StartsWith("camera:99 does not open"));
}

TEST(OpenFrameSource, MalformedCameraInputIsAnArgumentError) {
  for (const std::string input :
       {"camera:", "camera:-1", "camera:abc", "camera:1x", "camera: 1", "camera:99999999999"}) {
    EXPECT_THAT(MessageOf<std::invalid_argument>([&] { OpenFrameSource(input); }),
                AllOf(HasSubstr(core::Quote(input)), HasSubstr("camera:N")))
        << input;
  }
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { OpenFrameSource(""); }),
              HasSubstr("input is empty"));
}

TEST(FrameSourceOptions, ValidateOrThrowNamesTheField) {
  testing::TempDir dir;
  WriteFolderImage(dir.path(), "a.png", 0);
  FrameSourceOptions options;
  EXPECT_NO_THROW(options.ValidateOrThrow());
  options.image_folder_fps = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("image_folder_fps (0)"));
  // OpenFrameSource validates before opening anything.
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { OpenFrameSource(dir.path().string(), options); }),
      HasSubstr("image_folder_fps"));
  options = {};
  options.camera_width_px = -640;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("camera_width_px (-640)"));
  options = {};
  options.camera_height_px = -1;
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("camera_height_px (-1)"));
  options = {};
  options.camera_fps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { options.ValidateOrThrow(); }),
              HasSubstr("camera_fps"));
}

// A caller-defined source (as a simulator would be) gets the interface's defaults.
class CountingSource : public FrameSource {
 public:
  std::optional<Frame> Next() override {
    if (next_ == 2) return std::nullopt;
    Frame frame;
    frame.index = next_++;
    frame.image = SyntheticFrame(static_cast<int>(frame.index));
    return frame;
  }

 private:
  int64_t next_ = 0;
};

TEST(FrameSource, DefaultsSayUnknownCountAndNoSeek) {
  CountingSource source;
  EXPECT_FALSE(source.FrameCount().has_value());
  EXPECT_FALSE(source.Seek(0));
  EXPECT_FALSE(source.Describe().empty());
  EXPECT_EQ(source.skipped_frames(), 0);
  EXPECT_EQ(source.Next()->index, 0);
}

// ---------------------------------------------------------------------------------------------
// VideoFileWriter.

TEST(VideoFileWriter, FileAppearsOnlyAfterClose) {
  for (const std::string name : {"out.avi", "out.mp4", "out.mkv"}) {
    testing::TempDir dir;
    const fs::path path = dir / "videos" / name;
    VideoFileWriter writer(path, cv::Size(96, 64), kClipFps);
    for (int k = 0; k < kClipFrames; ++k) {
      writer.Write(SyntheticFrame(k));
      EXPECT_FALSE(fs::exists(path)) << name << " visible before Close(), after frame " << k;
    }
    EXPECT_TRUE(fs::exists(writer.temporary_path())) << name;
    EXPECT_EQ(writer.temporary_path().parent_path(), path.parent_path())
        << "the temporary file must be in the same folder for rename() to be atomic";
    EXPECT_EQ(writer.frames_written(), kClipFrames);
    writer.Close();
    EXPECT_TRUE(fs::exists(path)) << name;
    EXPECT_THAT(FileNames(path.parent_path()), ElementsAre(name)) << "temporary file left";
    const auto source = OpenFrameSource(path.string());
    int frames = 0;
    while (std::optional<Frame> frame = source->Next()) ExpectIsFrame(*frame, frames++);
    EXPECT_EQ(frames, kClipFrames) << name;
  }
}

TEST(VideoFileWriter, DestroyedWithoutCloseLeavesNothing) {
  testing::TempDir dir;
  const fs::path path = dir / "interrupted.avi";
  {
    VideoFileWriter writer(path, cv::Size(96, 64), kClipFps);
    for (int k = 0; k < 3; ++k) writer.Write(SyntheticFrame(k));
    // Destroyed here, as when an exception or Ctrl-C ends the job.
  }
  EXPECT_TRUE(FileNames(dir.path()).empty());
}

TEST(VideoFileWriter, ReplacesAnExistingVideoOnlyOnClose) {
  testing::TempDir dir;
  const fs::path path = dir / "clip.avi";
  WriteClipWithOpenCv(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
  {
    VideoFileWriter writer(path, cv::Size(96, 64), kClipFps);
    for (int k = 0; k < 2; ++k) writer.Write(SyntheticFrame(k));
  }
  EXPECT_EQ(OpenFrameSource(path.string())->FrameCount(), kClipFrames) << "old video damaged";
  VideoFileWriter writer(path, cv::Size(96, 64), kClipFps);
  for (int k = 0; k < 2; ++k) writer.Write(SyntheticFrame(k));
  writer.Close();
  EXPECT_EQ(OpenFrameSource(path.string())->FrameCount(), 2);
}

TEST(VideoFileWriter, GreyFramesReadBackAsEqualChannels) {
  testing::TempDir dir;
  const fs::path path = dir / "grey.avi";
  cv::Mat grey;
  cv::cvtColor(SyntheticFrame(4), grey, cv::COLOR_BGR2GRAY);
  VideoFileWriter writer(path, grey.size(), kClipFps, /*is_color=*/false);
  writer.Write(grey);
  writer.Write(grey);
  writer.Close();
  const auto source = OpenFrameSource(path.string());
  const std::optional<Frame> frame = source->Next();
  ASSERT_TRUE(frame);
  ASSERT_EQ(frame->image.type(), CV_8UC3);
  cv::Mat grey_read;
  cv::cvtColor(frame->image, grey_read, cv::COLOR_BGR2GRAY);
  cv::Mat difference;
  cv::absdiff(grey_read, grey, difference);
  EXPECT_LT(cv::mean(difference)[0], kVideoMeanAbsTolerance);
}

TEST(VideoFileWriter, RejectsBadArgumentsAndFrames) {
  testing::TempDir dir;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { VideoFileWriter writer(dir / "v.xyz", cv::Size(96, 64), 10); }),
              AllOf(HasSubstr("\".xyz\""), HasSubstr(".mp4")));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { VideoFileWriter writer(dir / "v.avi", cv::Size(0, 64), 10); }),
              HasSubstr("0x64"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { VideoFileWriter writer(dir / "v.avi", cv::Size(96, 64), 0); }),
              HasSubstr("fps (0)"));
  {
    VideoFileWriter writer(dir / "v.avi", cv::Size(96, 64), 10);
    EXPECT_THAT(MessageOf<std::invalid_argument>([&] { writer.Write(cv::Mat(64, 96, CV_8UC1)); }),
                HasSubstr("expected CV_8UC3 frames, got CV_8UC1"));
    EXPECT_THAT(MessageOf<std::invalid_argument>(
                    [&] { writer.Write(SyntheticFrame(0, cv::Size(32, 32))); }),
                HasSubstr("expected frames of 96x64 px, got 32x32"));
    EXPECT_EQ(writer.frames_written(), 0);
    writer.Write(SyntheticFrame(0));
    writer.Close();
    EXPECT_THROW(writer.Write(SyntheticFrame(1)), core::InternalError);
    EXPECT_THROW(writer.Close(), core::InternalError);
  }
  EXPECT_THAT(FileNames(dir.path()), ElementsAre("v.avi"));
}

}  // namespace
}  // namespace graspose::io
