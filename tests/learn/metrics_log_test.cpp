#include "graspose/learn/metrics_log.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "support/common/learn_test_util.h"
#include "support/common/temp_dir.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using graspose::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

MetricsEntry Entry(int64_t step, double loss) {
  MetricsEntry entry;
  entry.step = step;
  entry.epoch = step / 100;
  entry.learning_rate = 1e-3 / (1.0 + step);
  entry.time_s = 0.5 * static_cast<double>(step);
  entry.values["loss"] = loss;
  entry.values["val_rotation_deg"] = 90.0 / (1.0 + step);
  return entry;
}

std::vector<int64_t> Steps(const std::vector<MetricsEntry>& entries) {
  std::vector<int64_t> steps;
  for (const MetricsEntry& entry : entries) steps.push_back(entry.step);
  return steps;
}

void AppendRaw(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::app);
  out << text;
}

TEST(MetricsLog, AppendedEntriesReadBackExactly) {
  TempDir temp;
  const auto path = temp / "metrics.jsonl";
  MetricsLog log = MetricsLog::Create(path);
  for (int64_t step = 0; step < 5; ++step) log.Append(Entry(step * 10, 1.0 / (step + 1)));
  MetricsEntry diverged = Entry(50, NAN);
  diverged.learning_rate = NAN;
  log.Append(diverged);
  const std::vector<MetricsEntry> read = ReadMetricsLog(path);
  ASSERT_EQ(read.size(), 6u);
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(read[i].step, log.entries()[i].step);
    EXPECT_EQ(read[i].epoch, log.entries()[i].epoch);
    EXPECT_EQ(read[i].learning_rate, log.entries()[i].learning_rate);  // Shortest round trip.
    EXPECT_EQ(read[i].time_s, log.entries()[i].time_s);
    EXPECT_EQ(read[i].values, log.entries()[i].values);
  }
  EXPECT_TRUE(std::isnan(read[5].values.at("loss")));
  EXPECT_TRUE(std::isnan(read[5].learning_rate));
}

TEST(MetricsLog, OneReadableLinePerEntry) {
  TempDir temp;
  const auto path = temp / "metrics.jsonl";
  MetricsLog log = MetricsLog::Create(path);
  MetricsEntry entry;
  entry.step = 200;
  entry.epoch = 1;
  entry.learning_rate = 0.5;
  entry.time_s = 41.5;
  entry.values = {{"loss", 0.25}, {"bad", INFINITY}};
  log.Append(entry);
  EXPECT_EQ(io::ReadFileToString(path),
            "{\"step\":200,\"epoch\":1,\"lr\":0.5,\"time_s\":41.5,\"bad\":null,\"loss\":0.25}\n");
}

TEST(MetricsLog, ResumeDropsEntriesAfterTheResumedStep) {
  TempDir temp;
  const auto path = temp / "metrics.jsonl";
  {
    MetricsLog log = MetricsLog::Create(path);
    for (int64_t step = 0; step < 100; step += 10) log.Append(Entry(step, 1.0));
  }
  // The checkpoint was taken at step 45; entries 50..90 belong to the lost part of the run.
  MetricsLog resumed = MetricsLog::Resume(path, 45);
  EXPECT_EQ(Steps(resumed.entries()), (std::vector<int64_t>{0, 10, 20, 30, 40}));
  resumed.Append(Entry(50, 0.5));
  EXPECT_EQ(Steps(ReadMetricsLog(path)), (std::vector<int64_t>{0, 10, 20, 30, 40, 50}));
  EXPECT_EQ(ReadMetricsLog(path).back().values.at("loss"), 0.5);
  // Resuming at or beyond the last step keeps everything.
  EXPECT_EQ(MetricsLog::Resume(path, 1000).entries().size(), 6u);
  // A missing file starts a new log.
  EXPECT_TRUE(MetricsLog::Resume(temp / "new.jsonl", 10).entries().empty());
  EXPECT_TRUE(std::filesystem::exists(temp / "new.jsonl"));
  EXPECT_THROW(MetricsLog::Resume(path, -1), std::invalid_argument);
}

TEST(MetricsLog, TornLastLineIsDroppedAndRepairedOnResume) {
  TempDir temp;
  const auto path = temp / "metrics.jsonl";
  {
    MetricsLog log = MetricsLog::Create(path);
    log.Append(Entry(0, 1.0));
    log.Append(Entry(10, 0.9));
  }
  AppendRaw(path, "{\"step\":20,\"epoch\":0,\"lr\":0.0");  // Killed mid-write.
  EXPECT_EQ(Steps(ReadMetricsLog(path)), (std::vector<int64_t>{0, 10}));
  MetricsLog resumed = MetricsLog::Resume(path, 10);
  resumed.Append(Entry(20, 0.8));
  EXPECT_EQ(Steps(ReadMetricsLog(path)), (std::vector<int64_t>{0, 10, 20}));
}

TEST(MetricsLog, CorruptLinesInsideTheFileAreErrorsNamingTheLine) {
  TempDir temp;
  const auto path = temp / "metrics.jsonl";
  io::WriteFileAtomically(path, std::string("{\"step\":0}\nnot json\n{\"step\":1}\n"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { ReadMetricsLog(path); }),
              AllOf(HasSubstr("metrics.jsonl"), HasSubstr("line 2")));
  io::WriteFileAtomically(path, std::string("{\"step\":0,\"loss\":\"low\"}\n"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { ReadMetricsLog(path); }),
              AllOf(HasSubstr("line 1"), HasSubstr("loss"), HasSubstr("number or null")));
  io::WriteFileAtomically(path, std::string("{\"epoch\":0}\n"));
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { ReadMetricsLog(path); }),
              HasSubstr("step"));
  EXPECT_THROW(ReadMetricsLog(temp / "missing.jsonl"), std::runtime_error);
}

TEST(MetricsLog, RejectsReservedNamesAndStepsGoingBack) {
  TempDir temp;
  MetricsLog log = MetricsLog::Create(temp / "metrics.jsonl");
  MetricsEntry reserved = Entry(0, 1.0);
  reserved.values["lr"] = 1.0;
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { log.Append(reserved); }),
              HasSubstr("\"lr\" is reserved"));
  log.Append(Entry(10, 1.0));
  log.Append(Entry(10, 0.9));  // Equal steps are fine (several evaluations at one step).
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { log.Append(Entry(5, 1.0)); }),
              HasSubstr("step 5 is before the last logged step 10"));
  EXPECT_EQ(ReadMetricsLog(temp / "metrics.jsonl").size(), 2u);
}

// Pixels of exactly `colour` (BGR).
int CountColour(const cv::Mat& image, const cv::Vec3b& colour) {
  int count = 0;
  for (int r = 0; r < image.rows; ++r) {
    for (int c = 0; c < image.cols; ++c) count += image.at<cv::Vec3b>(r, c) == colour ? 1 : 0;
  }
  return count;
}

// The first two palette colours of metrics_log.cpp (tab10 blue and orange, BGR).
const cv::Vec3b kFirstCurve(180, 119, 31);
const cv::Vec3b kSecondCurve(14, 127, 255);

TEST(TrainingCurve, DrawsEveryKeyWithItsColour) {
  std::vector<MetricsEntry> entries;
  for (int64_t step = 0; step <= 1000; step += 20) {
    // Two curves apart from each other: 2 -> 1.1 and 0.5 -> 0.25.
    MetricsEntry entry = Entry(step, 1.0 + std::exp(-0.003 * static_cast<double>(step)));
    entry.values["val_rotation_deg"] = 0.25 + 0.25 * std::exp(-0.002 * static_cast<double>(step));
    entries.push_back(entry);
  }
  TempDir temp;
  const auto path = temp / "curve.png";
  TrainingCurveOptions options;
  options.width_px = 640;
  options.height_px = 400;
  options.title = "training";
  WriteTrainingCurvePng(entries, path, {"loss", "val_rotation_deg"}, options);
  const cv::Mat image = io::ReadColorImage(path);
  EXPECT_EQ(image.cols, 640);
  EXPECT_EQ(image.rows, 400);
  // Lines 2 px wide over most of the plot width leave hundreds of exactly-coloured pixels.
  EXPECT_GT(CountColour(image, kFirstCurve), 300);
  EXPECT_GT(CountColour(image, kSecondCurve), 300);
  // Only one key: the second colour appears nowhere.
  WriteTrainingCurvePng(entries, path, {"loss"}, options);
  EXPECT_EQ(CountColour(io::ReadColorImage(path), kSecondCurve), 0);
}

TEST(TrainingCurve, LogScaleSkipsNonPositiveAndNonFiniteValues) {
  std::vector<MetricsEntry> entries;
  for (int64_t step = 0; step <= 100; ++step) {
    double loss = std::pow(10.0, -0.05 * static_cast<double>(step));  // 1 down to 1e-5.
    if (step == 30) loss = 0.0;
    if (step == 60) loss = NAN;
    entries.push_back(Entry(step, loss));
  }
  TempDir temp;
  const auto path = temp / "log.png";
  TrainingCurveOptions options;
  options.log_scale = true;
  WriteTrainingCurvePng(entries, path, {"loss", "lr"}, options);
  const cv::Mat image = io::ReadColorImage(path);
  EXPECT_EQ(image.cols, options.width_px);
  EXPECT_GT(CountColour(image, kFirstCurve), 300);
  EXPECT_GT(CountColour(image, kSecondCurve), 300);  // The learning rate.
}

TEST(TrainingCurve, KeysMeasuredAtDifferentStepsAreJoinedWhenAsked) {
  // Two keys on alternating entries (a study's runs at different budgets): by default each
  // point stands alone, joined they make two lines.
  std::vector<MetricsEntry> entries;
  for (int64_t step = 0; step <= 1000; step += 100) {
    MetricsEntry entry;
    entry.step = step;
    entry.values[step % 200 == 0 ? "loss" : "val_rotation_deg"] =
        (step % 200 == 0 ? 1.0 : 2.0) + 0.001 * static_cast<double>(step);
    entries.push_back(entry);
  }
  TempDir temp;
  const auto path = temp / "study.png";
  TrainingCurveOptions options;
  WriteTrainingCurvePng(entries, path, {"loss", "val_rotation_deg"}, options);
  const int dots = CountColour(io::ReadColorImage(path), kFirstCurve);
  options.join_across_absent = true;
  WriteTrainingCurvePng(entries, path, {"loss", "val_rotation_deg"}, options);
  const cv::Mat joined = io::ReadColorImage(path);
  EXPECT_GT(CountColour(joined, kFirstCurve), 300);
  EXPECT_GT(CountColour(joined, kSecondCurve), 300);
  EXPECT_LT(dots, 150);
}

TEST(TrainingCurve, RejectsUnknownKeysAndNothingToDraw) {
  TempDir temp;
  const std::vector<MetricsEntry> entries = {Entry(0, 1.0), Entry(1, 0.5)};
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>(
                  [&] { WriteTrainingCurvePng(entries, temp / "a.png", {"accuracy"}); }),
              HasSubstr("\"accuracy\" occurs in none of the 2 entries"));
  EXPECT_THROW(WriteTrainingCurvePng(entries, temp / "a.png", {}), std::invalid_argument);
  TrainingCurveOptions log_scale;
  log_scale.log_scale = true;
  const std::vector<MetricsEntry> negative = {Entry(0, -1.0), Entry(1, -2.0)};
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>(
                  [&] { WriteTrainingCurvePng(negative, temp / "a.png", {"loss"}, log_scale); }),
              HasSubstr("positive"));
  TrainingCurveOptions tiny;
  tiny.width_px = 10;
  EXPECT_THROW(WriteTrainingCurvePng(entries, temp / "a.png", {"loss"}, tiny),
               std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(temp / "a.png"));
  // A single point still draws (a degenerate range is widened).
  WriteTrainingCurvePng({Entry(5, 2.0)}, temp / "one.png", {"loss"});
  EXPECT_TRUE(std::filesystem::exists(temp / "one.png"));
}

}  // namespace
}  // namespace graspose::learn
