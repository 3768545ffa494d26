#include "graspose/core/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "graspose/core/error.h"
#include "graspose/core/random.h"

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

MeanInterval BootstrapMeanInterval(const std::vector<double>& values, double level, int resamples,
                                   uint64_t seed) {
  GRASPOSE_CHECK_ARG(level > 0.0 && level < 1.0,
                     "BootstrapMeanInterval: level must be in (0, 1), got " << level);
  GRASPOSE_CHECK_ARG(resamples >= 100,
                     "BootstrapMeanInterval: resamples must be >= 100, got " << resamples);
  MeanInterval interval;
  if (values.empty()) return interval;
  interval.mean = Mean(values);
  Rng rng(seed);
  const int64_t n = static_cast<int64_t>(values.size());
  std::vector<double> means(static_cast<size_t>(resamples));
  for (double& mean : means) {
    double sum = 0.0;
    for (int64_t i = 0; i < n; ++i) sum += values[static_cast<size_t>(rng.UniformInt(0, n - 1))];
    mean = sum / static_cast<double>(n);
  }
  std::sort(means.begin(), means.end());
  const auto at = [&](double q) {
    const double position = q * static_cast<double>(resamples - 1);
    const size_t below = static_cast<size_t>(std::floor(position));
    const size_t above = std::min(below + 1, means.size() - 1);
    return means[below] + (position - static_cast<double>(below)) * (means[above] - means[below]);
  };
  interval.low = at(0.5 * (1.0 - level));
  interval.high = at(0.5 * (1.0 + level));
  return interval;
}

}  // namespace graspose::core
