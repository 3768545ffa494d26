// The training settings the view networks share (the pose estimator and the state's
// autoencoder): epochs over a cube view set, batches, the learning-rate schedule, the held-out
// share and the seed.
#pragma once

#include <cstdint>
#include <string>

#include "graspose/learn/trainer.h"

namespace graspose::nbv {

struct ViewTrainingConfig {
  /// Passes over the training views, in [1, 1000].
  int epochs = 25;
  /// Views per step, in [1, 4096]. Default 64.
  int batch_size = 64;
  learn::LearningRateScheduleConfig schedule;
  /// Held-out views (the last ones of the set), in (0, 0.5]. Default 0.1.
  double val_fraction = 0.1;
  /// Seed of the initialisation and the batches, in [0, 2^63).
  uint64_t seed = 1;

  /// Throws std::invalid_argument naming `what`, the field and its value when one is out of
  /// range ("estimator training.epochs must be in [1, 1000], got 0").
  void ValidateOrThrow(const std::string& what) const;
};

template <typename Archive>
void Serialize(Archive& archive, ViewTrainingConfig& config);

}  // namespace graspose::nbv
