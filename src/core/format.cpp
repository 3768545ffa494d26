#include "graspose/core/format.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

namespace graspose::core {

std::string Fixed(double value, int digits) {
  char text[64];
  const int length = std::snprintf(text, sizeof(text), "%.*f", digits, value);
  if (length < static_cast<int>(sizeof(text))) return text;
  // Very large values: print into a buffer of the needed size.
  std::vector<char> wide(static_cast<size_t>(length) + 1);
  std::snprintf(wide.data(), wide.size(), "%.*f", digits, value);
  return wide.data();
}

std::string Percent(double fraction) { return Fixed(100.0 * fraction, 1); }

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const int64_t total = static_cast<int64_t>(std::llround(seconds));
  char text[32];
  if (total < 60) {
    std::snprintf(text, sizeof(text), "%llds", static_cast<long long>(total));
  } else if (total < 3600) {
    std::snprintf(text, sizeof(text), "%lldm%02llds", static_cast<long long>(total / 60),
                  static_cast<long long>(total % 60));
  } else {
    std::snprintf(text, sizeof(text), "%lldh%02lldm", static_cast<long long>(total / 3600),
                  static_cast<long long>((total % 3600) / 60));
  }
  return text;
}

std::string Fnv1a::Hex() const {
  char text[20];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(hash_));
  return text;
}

}  // namespace graspose::core
