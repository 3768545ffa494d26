// The replay buffer of an off-policy learner: a ring of transitions (observation, action,
// reward, next observation, terminated), sampled uniformly with replacement.
//
// Storage is flat float arrays, capacity x dimension each, so a buffer of a million
// transitions of a 64-float state costs 2 x 256 MB. Sampling draws indices from a core::Rng, so
// a batch is a function of the generator's state alone, and the whole buffer serialises to
// bytes for a checkpoint (format "GPRB1": a header of sizes, then the arrays).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "graspose/core/random.h"

namespace graspose::rl {

/// A batch of transitions, row-major: observation[i * observation_dim + j].
struct TransitionBatch {
  int64_t size = 0;
  std::vector<float> observation;
  std::vector<float> action;
  std::vector<float> reward;
  std::vector<float> next_observation;
  /// 1 where the next state is terminal (no bootstrapping), else 0.
  std::vector<float> terminated;
};

class ReplayBuffer {
 public:
  /// A buffer of `capacity` transitions (>= 1), of the given dimensions (>= 1). Throws
  /// std::invalid_argument naming the value.
  ReplayBuffer(int64_t capacity, int observation_dim, int action_dim);

  /// Adds one transition, overwriting the oldest when full. Throws std::invalid_argument for a
  /// wrong size.
  void Add(const std::vector<float>& observation, const std::vector<float>& action, double reward,
           const std::vector<float>& next_observation, bool terminated);
  /// `batch` (>= 1) indices in [0, size()), uniform with replacement. Throws
  /// std::invalid_argument if the buffer is empty.
  std::vector<int64_t> SampleIndices(int64_t batch, core::Rng& rng) const;
  /// The transitions at `indices`.
  TransitionBatch Gather(const std::vector<int64_t>& indices) const;
  /// SampleIndices then Gather.
  TransitionBatch Sample(int64_t batch, core::Rng& rng) const {
    return Gather(SampleIndices(batch, rng));
  }

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int observation_dim() const { return observation_dim_; }
  int action_dim() const { return action_dim_; }

  /// The buffer as bytes (header and the filled rows).
  std::string ToBytes() const;
  /// Reads ToBytes(); `source` names the file in errors. Throws std::runtime_error naming it
  /// when the bytes are not a buffer or are truncated.
  static ReplayBuffer FromBytes(const std::string& bytes, const std::string& source);

 private:
  int64_t capacity_;
  int observation_dim_;
  int action_dim_;
  int64_t size_ = 0;
  int64_t next_ = 0;
  std::vector<float> observation_;
  std::vector<float> action_;
  std::vector<float> reward_;
  std::vector<float> next_observation_;
  std::vector<float> terminated_;
};

}  // namespace graspose::rl
