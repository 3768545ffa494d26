// Seeded random numbers that give the same sequence on every platform and compiler.
//
// std::uniform_real_distribution and friends are implementation-defined, so a seed would not
// reproduce a dataset across standard libraries. Rng draws from std::mt19937_64 (whose output
// the standard fixes) and maps the bits itself. Never use a global generator: pass an Rng.
#pragma once

#include <cstdint>
#include <random>
#include <string>

namespace graspose::core {

/// A seeded, platform-independent random number generator.
class Rng {
 public:
  /// Seeds the generator; the same seed gives the same numbers everywhere.
  explicit Rng(uint64_t seed) : engine_(seed), seed_(seed) {}

  /// A uniform double in [0, 1) with 53 random bits.
  double Uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// A uniform double in [low, high).
  double Uniform(double low, double high) { return low + (high - low) * Uniform01(); }
  /// A uniform integer in [low, high] (inclusive). Throws std::invalid_argument if low > high.
  int64_t UniformInt(int64_t low, int64_t high);
  /// A normal sample with the given mean and standard deviation (Marsaglia polar method).
  double Normal(double mean = 0.0, double stddev = 1.0);
  /// True with probability p.
  bool Bernoulli(double p) { return Uniform01() < p; }
  /// A new generator for sub-task `stream` whose sequence is independent of this one's use:
  /// Fork(k) depends only on the seed and k, so parallel workers reproduce exactly.
  Rng Fork(uint64_t stream) const;

  /// The generator's whole state as text (the engine's words, the spare normal sample and the
  /// seed), so that a checkpoint restores the exact sequence.
  std::string State() const;
  /// Restores a State(). Throws std::invalid_argument if `state` is not one.
  void SetState(const std::string& state);

  /// The seed this generator was built with.
  uint64_t seed() const { return seed_; }
  /// The underlying engine, for std::shuffle and other standard algorithms.
  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
  uint64_t seed_;
  bool has_spare_normal_ = false;
  double spare_normal_ = 0.0;
};

/// SplitMix64 mixing of a 64-bit value, used to derive independent seeds.
uint64_t MixSeed(uint64_t value);

}  // namespace graspose::core
