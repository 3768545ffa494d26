// Summary statistics of error lists, as every evaluation report prints them (labels, poses,
// cloth edges, next-best-view episodes).
#pragma once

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

}  // namespace graspose::core
