#include "graspose/core/progress.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sstream>

namespace graspose::core {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

int CountLines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

TEST(ProgressBar, PlainModePrintsALineEveryInterval) {
  std::ostringstream out;
  double now = 0.0;
  ProgressOptions options;
  options.stream = &out;
  options.terminal = 0;
  options.line_interval_s = 5.0;
  options.now_s = [&now] { return now; };
  {
    ProgressBar bar("capture", 100, options);
    for (int i = 0; i < 100; ++i) {
      now += 0.5;  // 50 s in all: a line at 5, 10, ..., 50 s plus the final one.
      bar.Advance();
    }
  }
  const std::string text = out.str();
  EXPECT_EQ(CountLines(text), 11);
  EXPECT_THAT(text, HasSubstr("capture 10/100 (10%)"));
  EXPECT_THAT(text, HasSubstr("2.00/s"));
  EXPECT_THAT(text, HasSubstr("ETA 45s"));
  EXPECT_THAT(text, HasSubstr("capture 100/100 (100%)"));
  EXPECT_THAT(text, Not(HasSubstr("\r")));
}

TEST(ProgressBar, TerminalModeRedrawsOneLineWithStatus) {
  std::ostringstream out;
  double now = 0.0;
  ProgressOptions options;
  options.stream = &out;
  options.terminal = 1;
  options.now_s = [&now] { return now; };
  ProgressBar bar("train", 10, options);
  bar.SetStatus("loss 0.031");
  now = 1.0;
  bar.Advance(5);
  bar.Finish();
  const std::string text = out.str();
  EXPECT_THAT(text, HasSubstr("\r["));
  EXPECT_THAT(text, HasSubstr("loss 0.031"));
  EXPECT_EQ(CountLines(text), 1);
}

TEST(ProgressBar, QuietPrintsNothing) {
  std::ostringstream out;
  ProgressOptions options;
  options.stream = &out;
  options.quiet = true;
  {
    ProgressBar bar("x", 3, options);
    bar.Advance(3);
  }
  EXPECT_TRUE(out.str().empty());
}

TEST(ProgressBar, UnknownTotalShowsCountAndRate) {
  std::ostringstream out;
  double now = 0.0;
  ProgressOptions options;
  options.stream = &out;
  options.terminal = 0;
  options.now_s = [&now] { return now; };
  ProgressBar bar("frames", 0, options);
  now = 2.0;
  bar.Advance(8);
  bar.Finish();
  EXPECT_THAT(out.str(), HasSubstr("frames 8, 4.00/s"));
  EXPECT_THAT(out.str(), Not(HasSubstr("ETA")));
}

TEST(ProgressBar, ResumedCountDoesNotInflateRate) {
  std::ostringstream out;
  double now = 0.0;
  ProgressOptions options;
  options.stream = &out;
  options.terminal = 0;
  options.now_s = [&now] { return now; };
  ProgressBar bar("capture", 100, options);
  bar.Set(50);  // resumed at item 50
  now = 10.0;
  bar.Advance(10);
  EXPECT_DOUBLE_EQ(bar.rate_per_s(), 1.0);
}

}  // namespace
}  // namespace graspose::core
