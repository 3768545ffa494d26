// Number and duration formatting (format.h): one copy of each, printed the same everywhere.
#include "graspose/core/format.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <string>

namespace graspose::core {
namespace {

TEST(Fixed, PrintsExactlyTheAskedDecimals) {
  EXPECT_EQ(Fixed(2.345, 1), "2.3");
  EXPECT_EQ(Fixed(2.0, 3), "2.000");
  EXPECT_EQ(Fixed(-0.04, 1), "-0.0");
  EXPECT_EQ(Fixed(12.5, 0), "12");  // round half to even, as printf
  EXPECT_EQ(Fixed(std::nan(""), 2), "nan");
  EXPECT_EQ(Fixed(-std::numeric_limits<double>::infinity(), 2), "-inf");
}

TEST(Fixed, PrintsHugeValuesWhole) {
  const std::string text = Fixed(1e80, 2);
  EXPECT_EQ(text.size(), 81u + 3u);  // 81 digits, the point and two decimals
  EXPECT_EQ(text.substr(0, 2), "10");
  EXPECT_EQ(text.substr(text.size() - 3), ".00");
}

TEST(Percent, IsAFractionTimesAHundredWithOneDecimal) {
  EXPECT_EQ(Percent(0.4567), "45.7");
  EXPECT_EQ(Percent(1.0), "100.0");
  EXPECT_EQ(Percent(0.0), "0.0");
}

TEST(FormatDuration, HumanReadable) {
  EXPECT_EQ(FormatDuration(42), "42s");
  EXPECT_EQ(FormatDuration(59.4), "59s");
  EXPECT_EQ(FormatDuration(185), "3m05s");
  EXPECT_EQ(FormatDuration(3720), "1h02m");
  EXPECT_EQ(FormatDuration(-1), "?");
  EXPECT_EQ(FormatDuration(std::nan("")), "?");
}

TEST(Seconds, ConvertsSteadyClockDurations) {
  EXPECT_DOUBLE_EQ(Seconds(std::chrono::milliseconds(1500)), 1.5);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_GE(SecondsSince(start), 0.0);
}

}  // namespace
}  // namespace graspose::core
