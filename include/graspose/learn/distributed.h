// Data-parallel training over several processes and machines: a group of ranks that meet
// through a TCP store on rank 0 and exchange tensors with libtorch's c10d ProcessGroupGloo.
//
// How training uses it (learn/training_loop.h, rigid/ape_train.h):
//  - every rank runs the same command with the same config and data (a copy on each machine or
//    a shared folder); the global batch of a step is world_size x batch_size samples in the
//    data loader's order, and rank r makes only its part (samples [r B, (r + 1) B) of it);
//  - at the start rank 0's weights go to every rank, and the ranks check that their configs,
//    data fingerprints and resumed steps agree;
//  - after each backward pass the gradients are averaged over the ranks (one all-reduce of
//    all gradients flattened), so every rank applies the same update; batch-norm running
//    statistics are averaged after the update; the step's logged values and the interrupt flag
//    are averaged too, so the ranks log, stop and checkpoint alike;
//  - rank 0 validates and shares its metrics; only rank 0 saves the model for use; every rank
//    keeps its own checkpoint (rerun all ranks with the same command to resume).
// Batch norm normalises each rank's own batch, as PyTorch's DistributedDataParallel does without
// SyncBatchNorm: N ranks at batch B equal one process at batch N B split into N micro-batches
// of B (ApeTrainConfig::micro_batches), not one batch of N B.
//
// Failures: joining waits at most timeout_s for every rank; every collective fails after
// timeout_s, or as soon as a peer's connection drops, with a std::runtime_error naming this
// rank, the operation and the remedy (no hang without a timeout).
//
// The master address is HOST:PORT of rank 0's machine as the other ranks reach it; rank 0
// listens on PORT on every interface. Each rank's own Gloo address is the local address of
// the route to HOST (found by connecting a UDP socket, which sends nothing).
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace torch::nn {
class Module;
}  // namespace torch::nn

namespace graspose::learn {

/// Where a rank stands in a data-parallel group.
struct DistributedConfig {
  /// Processes in the group, in [1, 1024]; 1 is no group at all.
  int world_size = 1;
  /// This process's rank, in [0, world_size); rank 0 hosts the store and writes the model.
  int rank = 0;
  /// HOST:PORT of rank 0's store (PORT in [1, 65535]); HOST a name or an IPv4 address.
  std::string master = "127.0.0.1:29500";
  /// Seconds to wait for the other ranks to join and for each collective, in (0, 86400].
  /// Validation on rank 0 runs while the others wait: keep it above a validation's time.
  double timeout_s = 300.0;

  /// True when world_size > 1.
  bool enabled() const { return world_size > 1; }
  /// Throws std::invalid_argument naming the field and value if one is out of range or
  /// `master` is not HOST:PORT.
  void ValidateOrThrow() const;
};

/// A joined group of ranks. Collectives must be called by every rank in the same order.
class DistributedGroup {
 public:
  /// Joins the group: rank 0 opens the store on master's port, the others connect to it; then
  /// the Gloo process group connects every pair. Throws std::invalid_argument for an invalid
  /// config and std::runtime_error (naming the master address and the timeout) when a rank
  /// does not join in time or the port cannot be opened.
  explicit DistributedGroup(const DistributedConfig& config);
  ~DistributedGroup();
  DistributedGroup(const DistributedGroup&) = delete;
  DistributedGroup& operator=(const DistributedGroup&) = delete;

  /// This rank and the group's size.
  int rank() const;
  int world_size() const;
  /// The config the group was joined with.
  const DistributedConfig& config() const;

  /// Throws std::runtime_error unless every rank gave the same `value` for `what` (a config
  /// fingerprint, the resumed step): "rank 1's <what> (B) differs from rank 0's (A)".
  void CheckSame(const std::string& what, const std::string& value);
  /// Copies rank 0's parameters and buffers to every rank.
  void BroadcastModule(torch::nn::Module& module);
  /// Replaces every parameter's gradient by its mean over the ranks (an undefined gradient
  /// counts as zeros and becomes defined).
  void AverageGradients(torch::nn::Module& module);
  /// Replaces every floating-point buffer (batch-norm running statistics) by its mean over the
  /// ranks.
  void AverageBuffers(torch::nn::Module& module);
  /// Replaces each value by its mean over the ranks (every rank passes as many values).
  void AverageValues(std::vector<double>* values);
  /// Rank 0's `text` on every rank: rank 0 passes it, the others get it (the argument is
  /// ignored there). For results only rank 0 computes (validation metrics).
  std::string ShareFromRankZero(const std::string& text);
  /// Returns when every rank has called it (rank 0's store must outlive the others' last use).
  void Barrier();

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace graspose::learn
