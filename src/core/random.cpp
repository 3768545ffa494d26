#include "graspose/core/random.h"

#include <cmath>
#include <cstring>
#include <sstream>

#include "graspose/core/error.h"

namespace graspose::core {

uint64_t MixSeed(uint64_t value) {
  value += 0x9E3779B97F4A7C15ULL;
  value = (value ^ (value >> 30)) * 0xBF58476D1CE4E5B9ULL;
  value = (value ^ (value >> 27)) * 0x94D049BB133111EBULL;
  return value ^ (value >> 31);
}

std::string Rng::State() const {
  uint64_t spare_bits = 0;
  std::memcpy(&spare_bits, &spare_normal_, sizeof(spare_bits));
  std::ostringstream out;
  out << "rng1 " << seed_ << " " << (has_spare_normal_ ? 1 : 0) << " " << spare_bits << " "
      << engine_;
  return out.str();
}

void Rng::SetState(const std::string& state) {
  std::istringstream in(state);
  std::string tag;
  uint64_t seed = 0;
  int has_spare = 0;
  uint64_t spare_bits = 0;
  std::mt19937_64 engine;
  in >> tag >> seed >> has_spare >> spare_bits >> engine;
  GRASPOSE_CHECK_ARG(!in.fail() && tag == "rng1" && (has_spare == 0 || has_spare == 1),
                     "Rng::SetState: the text is not a generator state written by State()");
  engine_ = engine;
  seed_ = seed;
  has_spare_normal_ = has_spare == 1;
  std::memcpy(&spare_normal_, &spare_bits, sizeof(spare_bits));
}

int64_t Rng::UniformInt(int64_t low, int64_t high) {
  GRASPOSE_CHECK_ARG(low <= high,
                     "UniformInt: low (" << low << ") must be <= high (" << high << ")");
  const uint64_t span = static_cast<uint64_t>(high) - static_cast<uint64_t>(low);
  if (span == UINT64_MAX) return static_cast<int64_t>(engine_());
  const uint64_t range = span + 1;
  // Rejection sampling removes the modulo bias.
  const uint64_t limit = UINT64_MAX - (UINT64_MAX % range);
  uint64_t draw;
  do {
    draw = engine_();
  } while (draw >= limit);
  return static_cast<int64_t>(static_cast<uint64_t>(low) + draw % range);
}

double Rng::Normal(double mean, double stddev) {
  if (has_spare_normal_) {
    has_spare_normal_ = false;
    return mean + stddev * spare_normal_;
  }
  double u, v, s;
  do {
    u = 2.0 * Uniform01() - 1.0;
    v = 2.0 * Uniform01() - 1.0;
    s = u * u + v * v;
  } while (s >= 1.0 || s == 0.0);
  const double factor = std::sqrt(-2.0 * std::log(s) / s);
  spare_normal_ = v * factor;
  has_spare_normal_ = true;
  return mean + stddev * u * factor;
}

Rng Rng::Fork(uint64_t stream) const { return Rng(MixSeed(seed_ ^ MixSeed(stream + 1))); }

}  // namespace graspose::core
