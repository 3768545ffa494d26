// Number and duration formatting for logs, reports and tables, and the clock arithmetic that
// goes with it. One copy of each, so that every report prints a value the same way.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace graspose::core {

/// `value` with exactly `digits` decimals (printf's "%.*f", C locale): Fixed(2.345, 1) is
/// "2.3", Fixed(1e30, 0) is the whole number; NaN and infinities print as "nan", "inf", "-inf".
std::string Fixed(double value, int digits);

/// A fraction as a percentage with one decimal and no sign: Percent(0.4567) is "45.7".
std::string Percent(double fraction);

/// A duration for humans: "42s", "3m05s", "1h02m" (whole seconds; "?" when negative or not
/// finite).
std::string FormatDuration(double seconds);

/// FNV-1a, 64 bits, over texts fed in turn: a fingerprint to tell data or configs apart (not
/// a cryptographic hash).
class Fnv1a {
 public:
  /// Mixes `text` in.
  void Mix(std::string_view text) {
    for (const unsigned char c : text) {
      hash_ ^= c;
      hash_ *= 1099511628211ull;
    }
  }
  /// The hash so far.
  uint64_t value() const { return hash_; }
  /// The hash as 16 hexadecimal digits.
  std::string Hex() const;

 private:
  uint64_t hash_ = 1469598103934665603ull;
};

/// A steady-clock duration in seconds.
inline double Seconds(std::chrono::steady_clock::duration duration) {
  return std::chrono::duration<double>(duration).count();
}

/// Seconds from `start` until now on the steady clock.
inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return Seconds(std::chrono::steady_clock::now() - start);
}

}  // namespace graspose::core
