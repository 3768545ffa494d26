// Summary statistics of error lists, as every evaluation report prints them (labels, poses,
// cloth edges, next-best-view episodes).
#pragma once

#include <cstdint>
#include <vector>

namespace graspose::core {

/// Summary statistics of a list of errors. Percentiles interpolate linearly between order
/// statistics (NumPy's default); all values are 0 when count is 0.
struct ErrorStats {
  /// Number of values.
  int count = 0;
  double mean = 0, median = 0, p95 = 0, max = 0;
};

/// Computes ErrorStats of `values` (any order; NaN is rejected with std::invalid_argument).
ErrorStats ComputeErrorStats(std::vector<double> values);

/// The mean of `values` (0 when empty).
double Mean(const std::vector<double>& values);
/// The population standard deviation of `values` (NumPy's np.std; 0 when empty).
double StandardDeviation(const std::vector<double>& values);

/// A mean and its confidence interval.
struct MeanInterval {
  double mean = 0.0;
  double low = 0.0;
  double high = 0.0;
  /// Half the interval's width (the "+-" of a report).
  double half_width() const { return 0.5 * (high - low); }
};

/// The mean of `values` with a percentile-bootstrap interval at `level` (in (0, 1)):
/// `resamples` (>= 100) resamples with replacement drawn from a generator seeded `seed`, so the
/// interval repeats exactly. All zero when `values` is empty. Throws std::invalid_argument for
/// a bad level or resample count.
MeanInterval BootstrapMeanInterval(const std::vector<double>& values, double level = 0.95,
                                   int resamples = 2000, uint64_t seed = 1);

}  // namespace graspose::core
