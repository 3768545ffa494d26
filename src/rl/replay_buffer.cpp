#include "graspose/rl/replay_buffer.h"

#include <cstring>

#include "graspose/core/error.h"

namespace graspose::rl {
namespace {

constexpr char kMagic[8] = {'G', 'P', 'R', 'B', '1', 0, 0, 0};

void CheckSize(const std::vector<float>& values, int expected, const char* what) {
  GRASPOSE_CHECK_ARG(static_cast<int>(values.size()) == expected,
                     "ReplayBuffer::Add: " << what << " has " << values.size()
                                           << " values, expected " << expected);
}

void CopyRow(const std::vector<float>& from, int64_t row, int dim, std::vector<float>* to) {
  std::memcpy(to->data() + row * dim, from.data(), sizeof(float) * dim);
}

template <typename T>
void Append(std::string* bytes, const T& value) {
  bytes->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

void AppendRows(std::string* bytes, const std::vector<float>& values, int64_t rows, int dim) {
  bytes->append(reinterpret_cast<const char*>(values.data()),
                sizeof(float) * static_cast<size_t>(rows * dim));
}

}  // namespace

ReplayBuffer::ReplayBuffer(int64_t capacity, int observation_dim, int action_dim)
    : capacity_(capacity), observation_dim_(observation_dim), action_dim_(action_dim) {
  GRASPOSE_CHECK_ARG(capacity >= 1, "replay buffer capacity must be >= 1, got " << capacity);
  GRASPOSE_CHECK_ARG(observation_dim >= 1 && action_dim >= 1,
                     "replay buffer dimensions must be >= 1, got observation "
                         << observation_dim << " and action " << action_dim);
  observation_.resize(static_cast<size_t>(capacity * observation_dim));
  next_observation_.resize(observation_.size());
  action_.resize(static_cast<size_t>(capacity * action_dim));
  reward_.resize(static_cast<size_t>(capacity));
  terminated_.resize(static_cast<size_t>(capacity));
}

void ReplayBuffer::Add(const std::vector<float>& observation, const std::vector<float>& action,
                       double reward, const std::vector<float>& next_observation, bool terminated) {
  CheckSize(observation, observation_dim_, "the observation");
  CheckSize(next_observation, observation_dim_, "the next observation");
  CheckSize(action, action_dim_, "the action");
  CopyRow(observation, next_, observation_dim_, &observation_);
  CopyRow(next_observation, next_, observation_dim_, &next_observation_);
  CopyRow(action, next_, action_dim_, &action_);
  reward_[next_] = static_cast<float>(reward);
  terminated_[next_] = terminated ? 1.0f : 0.0f;
  next_ = (next_ + 1) % capacity_;
  if (size_ < capacity_) ++size_;
}

std::vector<int64_t> ReplayBuffer::SampleIndices(int64_t batch, core::Rng& rng) const {
  GRASPOSE_CHECK_ARG(size_ > 0, "ReplayBuffer::SampleIndices: the buffer is empty");
  GRASPOSE_CHECK_ARG(batch >= 1, "ReplayBuffer::SampleIndices: batch must be >= 1, got " << batch);
  std::vector<int64_t> indices(static_cast<size_t>(batch));
  for (int64_t& index : indices) index = rng.UniformInt(0, size_ - 1);
  return indices;
}

TransitionBatch ReplayBuffer::Gather(const std::vector<int64_t>& indices) const {
  TransitionBatch batch;
  batch.size = static_cast<int64_t>(indices.size());
  batch.observation.resize(indices.size() * observation_dim_);
  batch.next_observation.resize(batch.observation.size());
  batch.action.resize(indices.size() * action_dim_);
  batch.reward.resize(indices.size());
  batch.terminated.resize(indices.size());
  for (size_t i = 0; i < indices.size(); ++i) {
    const int64_t row = indices[i];
    GRASPOSE_CHECK_ARG(row >= 0 && row < size_,
                       "ReplayBuffer::Gather: index " << row << " is outside [0, " << size_ << ")");
    std::memcpy(batch.observation.data() + i * observation_dim_,
                observation_.data() + row * observation_dim_, sizeof(float) * observation_dim_);
    std::memcpy(batch.next_observation.data() + i * observation_dim_,
                next_observation_.data() + row * observation_dim_,
                sizeof(float) * observation_dim_);
    std::memcpy(batch.action.data() + i * action_dim_, action_.data() + row * action_dim_,
                sizeof(float) * action_dim_);
    batch.reward[i] = reward_[row];
    batch.terminated[i] = terminated_[row];
  }
  return batch;
}

std::string ReplayBuffer::ToBytes() const {
  std::string bytes(kMagic, sizeof(kMagic));
  Append(&bytes, capacity_);
  Append(&bytes, static_cast<int64_t>(observation_dim_));
  Append(&bytes, static_cast<int64_t>(action_dim_));
  Append(&bytes, size_);
  Append(&bytes, next_);
  AppendRows(&bytes, observation_, size_, observation_dim_);
  AppendRows(&bytes, next_observation_, size_, observation_dim_);
  AppendRows(&bytes, action_, size_, action_dim_);
  AppendRows(&bytes, reward_, size_, 1);
  AppendRows(&bytes, terminated_, size_, 1);
  return bytes;
}

ReplayBuffer ReplayBuffer::FromBytes(const std::string& bytes, const std::string& source) {
  size_t offset = 0;
  const auto read = [&](void* to, size_t count) {
    GRASPOSE_CHECK_RUNTIME(
        offset + count <= bytes.size(),
        source << ": the replay buffer is truncated (" << bytes.size() << " bytes)");
    std::memcpy(to, bytes.data() + offset, count);
    offset += count;
  };
  char magic[sizeof(kMagic)];
  read(magic, sizeof(magic));
  GRASPOSE_CHECK_RUNTIME(std::memcmp(magic, kMagic, sizeof(kMagic)) == 0,
                         source << " is not a graspose replay buffer (GPRB1)");
  int64_t capacity = 0, observation_dim = 0, action_dim = 0, size = 0, next = 0;
  read(&capacity, sizeof(capacity));
  read(&observation_dim, sizeof(observation_dim));
  read(&action_dim, sizeof(action_dim));
  read(&size, sizeof(size));
  read(&next, sizeof(next));
  GRASPOSE_CHECK_RUNTIME(capacity >= 1 && observation_dim >= 1 && action_dim >= 1 && size >= 0 &&
                             size <= capacity && next >= 0 && next < capacity &&
                             observation_dim < (1 << 24) && action_dim < (1 << 24),
                         source << ": the replay buffer's header is not valid");
  ReplayBuffer buffer(capacity, static_cast<int>(observation_dim), static_cast<int>(action_dim));
  buffer.size_ = size;
  buffer.next_ = next;
  read(buffer.observation_.data(), sizeof(float) * size * observation_dim);
  read(buffer.next_observation_.data(), sizeof(float) * size * observation_dim);
  read(buffer.action_.data(), sizeof(float) * size * action_dim);
  read(buffer.reward_.data(), sizeof(float) * size);
  read(buffer.terminated_.data(), sizeof(float) * size);
  GRASPOSE_CHECK_RUNTIME(offset == bytes.size(), source << ": " << bytes.size() - offset
                                                        << " bytes follow the replay buffer");
  return buffer;
}

}  // namespace graspose::rl
