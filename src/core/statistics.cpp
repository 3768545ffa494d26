#include "graspose/core/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "graspose/core/error.h"

namespace graspose::core {

ErrorStats ComputeErrorStats(std::vector<double> values) {
  ErrorStats stats;
  stats.count = static_cast<int>(values.size());
  if (values.empty()) return stats;
  for (double value : values) {
    GRASPOSE_CHECK_ARG(!std::isnan(value), "ComputeErrorStats: a value is NaN");
  }
  std::sort(values.begin(), values.end());
  auto percentile = [&values](double q) {
    const double position = q * static_cast<double>(values.size() - 1);
    const size_t lower = static_cast<size_t>(std::floor(position));
    const size_t upper = std::min(lower + 1, values.size() - 1);
    const double fraction = position - static_cast<double>(lower);
    return values[lower] + fraction * (values[upper] - values[lower]);
  };
  double sum = 0;
  for (double value : values) sum += value;
  stats.mean = sum / static_cast<double>(values.size());
  stats.median = percentile(0.5);
  stats.p95 = percentile(0.95);
  stats.max = values.back();
  return stats;
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (const double value : values) sum += value;
  return sum / static_cast<double>(values.size());
}

double StandardDeviation(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  const double mean = Mean(values);
  double sum = 0.0;
  for (const double value : values) sum += (value - mean) * (value - mean);
  return std::sqrt(sum / static_cast<double>(values.size()));
}

}  // namespace graspose::core
