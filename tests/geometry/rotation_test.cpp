#include "graspose/geometry/rotation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "support/common/geometry_matchers.h"

namespace graspose::geometry {
namespace {

using graspose::testing::IsNearRotation;
using ::testing::HasSubstr;

using core::kPi;
constexpr double kDeg = kPi / 180.0;
// A handful of double roundings on unit-sized quantities.
constexpr double kTightTolerance = 1e-14;
// Round trips and products of a few rotations.
constexpr double kRoundTripTolerance = 1e-12;
// The Gauss-Newton average stops at a 1e-12 rad step; the remaining error is of that order.
constexpr double kAverageTolerance = 1e-10;
constexpr int kRandomSamples = 1000;

Eigen::Vector3d RandomUnitVector(core::Rng& rng) {
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  } while (v.norm() < 1e-6);
  return v.normalized();
}

Eigen::Matrix3d RotZ(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// sum_i w_i angle(R, R_i)^2 / sum_i w_i: the cost the Karcher mean minimises.
double MeanSquaredAngle(const Eigen::Matrix3d& R, const std::vector<Eigen::Matrix3d>& rotations,
                        const std::vector<double>& weights = {}) {
  double cost = 0.0;
  double total = 0.0;
  for (size_t i = 0; i < rotations.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const double angle = GeodesicAngle(R, rotations[i]);
    cost += w * angle * angle;
    total += w;
  }
  return cost / total;
}

// Rotations scattered around `mean` by exactly `angle` about uniformly random axes.
std::vector<Eigen::Matrix3d> NoisySamples(const Eigen::Matrix3d& mean, double angle, int count,
                                          core::Rng& rng) {
  std::vector<Eigen::Matrix3d> samples;
  for (int i = 0; i < count; ++i) {
    samples.push_back(mean * ExpSO3(angle * RandomUnitVector(rng)));
  }
  return samples;
}

TEST(RotationDeviation, HandCases) {
  EXPECT_EQ(RotationDeviation(Eigen::Matrix3d::Identity()), 0.0);
  // diag(1, 1, 1.01): R^T R - I = diag(0, 0, 0.0201), det - 1 = 0.01.
  EXPECT_NEAR(RotationDeviation(Eigen::Vector3d(1, 1, 1.01).asDiagonal()), 0.0201, 1e-15);
  // A reflection is orthogonal, so only |det - 1| = 2 counts.
  EXPECT_NEAR(RotationDeviation(Eigen::Vector3d(1, 1, -1).asDiagonal()), 2.0, 1e-15);
  Eigen::Matrix3d nan_matrix = Eigen::Matrix3d::Identity();
  nan_matrix(2, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(RotationDeviation(nan_matrix), std::numeric_limits<double>::infinity());
  EXPECT_FALSE(IsRotation(nan_matrix));
}

TEST(IsRotation, AcceptsRotationsAndRejectsOthers) {
  core::Rng rng(21);
  for (int i = 0; i < kRandomSamples; ++i) {
    EXPECT_TRUE(IsRotation(UniformRandomRotation(rng), kTightTolerance));
  }
  EXPECT_FALSE(IsRotation(Eigen::Vector3d(1, 1, -1).asDiagonal()));
  EXPECT_FALSE(IsRotation(1.001 * Eigen::Matrix3d::Identity()));
  EXPECT_TRUE(IsRotation(1.001 * Eigen::Matrix3d::Identity(), 0.01));
}

TEST(ProjectToSO3, ReturnsNearestProperRotation) {
  core::Rng rng(22);
  // Frobenius distances of distinct candidates differ by far more than rounding: a candidate is
  // at least 1e-4 rad away, which changes the squared distance by ~1e-8 relative.
  constexpr double kDistanceSlack = 1e-12;
  for (int i = 0; i < kRandomSamples; ++i) {
    Eigen::Matrix3d M;
    for (int k = 0; k < 9; ++k) {
      M(k / 3, k % 3) = rng.Normal();
    }
    const Eigen::Matrix3d R = ProjectToSO3(M);
    EXPECT_LT(RotationDeviation(R), kRoundTripTolerance);
    EXPECT_NEAR(R.determinant(), 1.0, kRoundTripTolerance);
    const double distance = (M - R).norm();
    // No nearby rotation is closer: random neighbours and the six axis directions.
    for (int k = 0; k < 20; ++k) {
      const Eigen::Matrix3d neighbour = R * ExpSO3(rng.Uniform(1e-4, 0.3) * RandomUnitVector(rng));
      EXPECT_LE(distance, (M - neighbour).norm() + kDistanceSlack);
    }
    for (int axis = 0; axis < 3; ++axis) {
      for (const double sign : {-1.0, 1.0}) {
        const Eigen::Matrix3d neighbour = R * ExpSO3(sign * 1e-4 * Eigen::Vector3d::Unit(axis));
        EXPECT_LE(distance, (M - neighbour).norm() + kDistanceSlack);
      }
    }
    // Nor is any random rotation.
    EXPECT_LE(distance, (M - UniformRandomRotation(rng)).norm() + kDistanceSlack);
  }
}

TEST(ProjectToSO3, KeepsRotationsAndRemovesScale) {
  core::Rng rng(23);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    EXPECT_THAT(ProjectToSO3(R), IsNearRotation(R, kTightTolerance));
    EXPECT_THAT(ProjectToSO3(3.5 * R), IsNearRotation(R, kTightTolerance));
    // An anisotropic stretch R * diag(3, 2, 1) has R as its orthogonal polar factor.
    EXPECT_THAT(ProjectToSO3(R * Eigen::Vector3d(3, 2, 1).asDiagonal().toDenseMatrix()),
                IsNearRotation(R, kTightTolerance));
  }
}

TEST(ProjectToSO3, FixesReflections) {
  core::Rng rng(24);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    // det < 0 with distinct singular values: flipping the smallest direction gives R back.
    const Eigen::Matrix3d M = R * Eigen::Vector3d(3, 2, -1).asDiagonal().toDenseMatrix();
    ASSERT_LT(M.determinant(), 0.0);
    EXPECT_THAT(ProjectToSO3(M), IsNearRotation(R, kRoundTripTolerance));
    // A pure reflection Q (det -1): every nearest rotation is at Frobenius distance 2, because
    // trace(Q^T R) <= 1 for an improper Q.
    const Eigen::Matrix3d Q = R * Eigen::Vector3d(1, 1, -1).asDiagonal().toDenseMatrix();
    const Eigen::Matrix3d fixed = ProjectToSO3(Q);
    EXPECT_LT(RotationDeviation(fixed), kRoundTripTolerance);
    EXPECT_NEAR((Q - fixed).norm(), 2.0, kRoundTripTolerance);
  }
}

TEST(ProjectToSO3, AcceptsRankTwoAndRejectsRankOne) {
  // Rank 2 still has a unique nearest rotation: diag(1, 1, 0) -> I.
  EXPECT_THAT(ProjectToSO3(Eigen::Vector3d(1, 1, 0).asDiagonal()),
              IsNearRotation(Eigen::Matrix3d::Identity(), kTightTolerance));
  const Eigen::Matrix3d rank_one = Eigen::Vector3d(1, 2, 3) * Eigen::RowVector3d(0, 1, -1);
  try {
    ProjectToSO3(rank_one);
    FAIL() << "a rank-1 matrix was projected";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("rank < 2"));
    EXPECT_THAT(error.what(), HasSubstr("singular values ["));
  }
  EXPECT_THROW(ProjectToSO3(Eigen::Matrix3d::Zero()), std::invalid_argument);
  Eigen::Matrix3d inf_matrix = Eigen::Matrix3d::Identity();
  inf_matrix(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ProjectToSO3(inf_matrix), std::invalid_argument);
}

TEST(GeodesicAngle, MatchesAxisAngleAndIsSymmetric) {
  core::Rng rng(25);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Matrix3d R_a = UniformRandomRotation(rng);
    const double angle = rng.Uniform(0.0, kPi);
    const Eigen::Matrix3d R_b = R_a * ExpSO3(angle * RandomUnitVector(rng));
    EXPECT_NEAR(GeodesicAngle(R_a, R_b), angle, kRoundTripTolerance);
    EXPECT_EQ(GeodesicAngle(R_a, R_b), GeodesicAngle(R_b, R_a));
    EXPECT_NEAR(GeodesicAngle(R_a, R_b), LogSO3(R_a.transpose() * R_b).norm(), kRoundTripTolerance);
  }
}

TEST(GeodesicAngle, IsBiInvariantAndObeysTriangleInequality) {
  core::Rng rng(26);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Matrix3d R_a = UniformRandomRotation(rng);
    const Eigen::Matrix3d R_b = UniformRandomRotation(rng);
    const Eigen::Matrix3d R_c = UniformRandomRotation(rng);
    const double d_ab = GeodesicAngle(R_a, R_b);
    EXPECT_NEAR(GeodesicAngle(R_c * R_a, R_c * R_b), d_ab, kRoundTripTolerance);
    EXPECT_NEAR(GeodesicAngle(R_a * R_c, R_b * R_c), d_ab, kRoundTripTolerance);
    EXPECT_LE(GeodesicAngle(R_a, R_c), d_ab + GeodesicAngle(R_b, R_c) + kRoundTripTolerance);
    EXPECT_GE(d_ab, 0.0);
    EXPECT_LE(d_ab, kPi);
  }
}

TEST(GeodesicAngle, StableAtTinyAnglesAndNearPi) {
  core::Rng rng(27);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    // acos((trace - 1) / 2) would give 0 at 1e-8 rad: cos(1e-8) rounds to 1.
    // The skew part of R^T R' carries ~1e-16 absolute rounding, hence the tolerance.
    EXPECT_NEAR(GeodesicAngle(R, R * ExpSO3(1e-8 * axis)), 1e-8, 1e-15);
    EXPECT_NEAR(GeodesicAngle(R, R * ExpSO3((kPi - 1e-8) * axis)), kPi - 1e-8, 1e-14);
    EXPECT_NEAR(GeodesicAngle(R, R * ExpSO3(kPi * axis)), kPi, 1e-14);
    EXPECT_EQ(GeodesicAngle(R, R),
              GeodesicAngle(Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity()));
    EXPECT_LT(GeodesicAngle(R, R), 1e-15);
  }
  // Axis-aligned cases are exact.
  EXPECT_EQ(GeodesicAngle(Eigen::Matrix3d::Identity(), ExpSO3(Eigen::Vector3d(1e-8, 0, 0))), 1e-8);
  EXPECT_THROW(GeodesicAngle(Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN()),
                             Eigen::Matrix3d::Identity()),
               std::invalid_argument);
}

TEST(Hat, IsTheCrossProductMatrix) {
  core::Rng rng(28);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d v(rng.Normal(), rng.Normal(), rng.Normal());
    const Eigen::Vector3d w(rng.Normal(), rng.Normal(), rng.Normal());
    EXPECT_LT((Hat(v) * w - v.cross(w)).norm(), kTightTolerance);
    EXPECT_EQ(Hat(v).transpose(), -Hat(v));
  }
}

TEST(ExpSO3, MatchesAngleAxisAndIsARotation) {
  core::Rng rng(29);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    const double angle = rng.Uniform(0.0, 2.0 * kPi);
    const Eigen::Matrix3d R = ExpSO3(angle * axis);
    EXPECT_LT((R - Eigen::AngleAxisd(angle, axis).toRotationMatrix()).cwiseAbs().maxCoeff(),
              kTightTolerance);
    EXPECT_LT(RotationDeviation(R), kTightTolerance);
  }
  EXPECT_EQ(ExpSO3(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity());
  // Huge angles wrap and still give rotations.
  EXPECT_LT(RotationDeviation(ExpSO3(Eigen::Vector3d(1e6, -2e6, 3e5))), kRoundTripTolerance);
  EXPECT_THROW(ExpSO3(Eigen::Vector3d(0, std::numeric_limits<double>::infinity(), 0)),
               std::invalid_argument);
}

TEST(ExpSO3, SeriesBranchIsContinuous) {
  // Both sides of the series switch at 1e-4 rad agree with the first-order formula's next terms.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 2).normalized();
  for (const double angle : {0.99e-4, 1e-4, 1.01e-4}) {
    const Eigen::Matrix3d reference = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_LT((ExpSO3(angle * axis) - reference).cwiseAbs().maxCoeff(), 1e-16) << angle;
  }
}

TEST(LogSO3, InvertsExpForRandomSamples) {
  core::Rng rng(30);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Vector3d omega = rng.Uniform(0.0, kPi) * RandomUnitVector(rng);
    EXPECT_LT((LogSO3(ExpSO3(omega)) - omega).norm(), kRoundTripTolerance);
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    EXPECT_THAT(ExpSO3(LogSO3(R)), IsNearRotation(R, kRoundTripTolerance));
    EXPECT_LE(LogSO3(R).norm(), kPi);
  }
}

TEST(LogSO3, AccurateNearZeroAndNearPi) {
  core::Rng rng(31);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    for (const double angle : {1e-15, 1e-12, 1e-8, 1e-4}) {
      const Eigen::Vector3d back = LogSO3(ExpSO3(angle * axis));
      // Relative precision survives near 0.
      EXPECT_LT((back - angle * axis).norm(), angle * kTightTolerance) << angle;
    }
    for (const double gap : {1e-4, 1e-8, 1e-12}) {
      const double angle = kPi - gap;
      const Eigen::Vector3d back = LogSO3(ExpSO3(angle * axis));
      // Near pi the angle comes from atan2 (absolute precision) and the axis from the symmetric
      // part (also absolute), so the error is a few ulps of pi.
      EXPECT_LT((back - angle * axis).norm(), 4 * kTightTolerance) << "gap " << gap;
    }
    // At pi both signs are the same rotation.
    const Eigen::Vector3d at_pi = LogSO3(ExpSO3(kPi * axis));
    EXPECT_NEAR(at_pi.norm(), kPi, kTightTolerance);
    EXPECT_LT(std::min((at_pi - kPi * axis).norm(), (at_pi + kPi * axis).norm()),
              4 * kTightTolerance);
  }
}

TEST(LogSO3, CanonicalSignAtExactlyPi) {
  // pi about -z, built exactly: the largest component comes back positive.
  const Eigen::Matrix3d R = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  EXPECT_EQ(LogSO3(R), Eigen::Vector3d(0, 0, kPi));
  const Eigen::Matrix3d R_x = Eigen::Vector3d(1, -1, -1).asDiagonal();
  EXPECT_EQ(LogSO3(R_x), Eigen::Vector3d(kPi, 0, 0));
  EXPECT_EQ(LogSO3(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
}

TEST(ChordalMeanRotation, HandCaseAboutOneAxis) {
  // Angles 0, 0, 120 deg about z: the mean matrix is a z rotation by atan2(sin 120,
  // 2 + cos 120) = atan2(0.866, 1.5) = 30 deg.
  const std::vector<Eigen::Matrix3d> rotations = {RotZ(0), RotZ(0), RotZ(120 * kDeg)};
  EXPECT_THAT(ChordalMeanRotation(rotations), IsNearRotation(RotZ(30 * kDeg), kTightTolerance));
  EXPECT_THAT(ChordalMeanRotation({RotZ(0.7)}), IsNearRotation(RotZ(0.7), kTightTolerance));
  EXPECT_THROW(ChordalMeanRotation({RotZ(0), RotZ(kPi)}), std::invalid_argument);
}

TEST(AverageRotations, RecoversKnownMeansAboutOneAxis) {
  // Rotations about one axis commute, so the Karcher mean is the rotation by the mean angle.
  const std::vector<Eigen::Matrix3d> rotations = {RotZ(0), RotZ(0), RotZ(120 * kDeg)};
  EXPECT_THAT(AverageRotations(rotations), IsNearRotation(RotZ(40 * kDeg), kAverageTolerance));
  // Weighted: (1 * 0 + 3 * 80) / 4 = 60 deg.
  EXPECT_THAT(AverageRotations({RotZ(0), RotZ(80 * kDeg)}, {1.0, 3.0}),
              IsNearRotation(RotZ(60 * kDeg), kAverageTolerance));
  // A zero weight removes a sample.
  EXPECT_THAT(AverageRotations({RotZ(0.2), RotZ(2.0), RotZ(0.4)}, {1.0, 0.0, 1.0}),
              IsNearRotation(RotZ(0.3), kAverageTolerance));
  EXPECT_THAT(AverageRotations({RotZ(-0.5)}), IsNearRotation(RotZ(-0.5), kTightTolerance));
}

TEST(AverageRotations, BeatsChordalMeanInSkewedCase) {
  const std::vector<Eigen::Matrix3d> rotations = {RotZ(0), RotZ(0), RotZ(120 * kDeg)};
  const Eigen::Matrix3d karcher = AverageRotations(rotations);
  const Eigen::Matrix3d chordal = ChordalMeanRotation(rotations);
  // Costs by hand: Karcher (40^2 * 2 + 80^2) / 3 = 3200 deg^2; chordal (30^2 * 2 + 90^2) / 3 =
  // 3300 deg^2.
  EXPECT_NEAR(MeanSquaredAngle(karcher, rotations), 3200 * kDeg * kDeg, 1e-9);
  EXPECT_NEAR(MeanSquaredAngle(chordal, rotations), 3300 * kDeg * kDeg, 1e-9);
  // And on skewed random clusters it never loses.
  core::Rng rng(32);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Matrix3d centre = UniformRandomRotation(rng);
    std::vector<Eigen::Matrix3d> samples = NoisySamples(centre, 10 * kDeg, 8, rng);
    const std::vector<Eigen::Matrix3d> outliers = NoisySamples(centre, 70 * kDeg, 2, rng);
    samples.insert(samples.end(), outliers.begin(), outliers.end());
    EXPECT_LE(MeanSquaredAngle(AverageRotations(samples), samples),
              MeanSquaredAngle(ChordalMeanRotation(samples), samples) + 1e-15);
  }
}

TEST(AverageRotations, RecoversMeanOfNoisySamples) {
  // 200 samples, each exactly 5 deg from the true mean about a uniformly random axis. The mean
  // of N tangent vectors of norm s has an RMS error of s / sqrt(N) = 0.354 deg. A single trial
  // exceeds 0.5 deg about 5% of the time (chi distribution with 3 dof), so the 0.5 deg bound is
  // applied to the RMS over 50 trials, together with a band around the theory: with 150 squared
  // axis errors the RMS has a relative standard error of 1 / sqrt(300) = 6%, so +-20% is about
  // 3.5 standard errors.
  constexpr double kNoiseRad = 5 * kDeg;
  constexpr int kSamples = 200;
  constexpr int kTrials = 50;
  constexpr double kMaxRmsErrorRad = 0.5 * kDeg;
  const double expected_rms = kNoiseRad / std::sqrt(static_cast<double>(kSamples));
  core::Rng rng(33);
  double sum_squared = 0.0;
  double sum_squared_chordal = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const Eigen::Matrix3d mean = UniformRandomRotation(rng);
    const std::vector<Eigen::Matrix3d> samples = NoisySamples(mean, kNoiseRad, kSamples, rng);
    const Eigen::Matrix3d average = AverageRotations(samples);
    const Eigen::Matrix3d chordal = ChordalMeanRotation(samples);
    sum_squared += std::pow(GeodesicAngle(average, mean), 2);
    sum_squared_chordal += std::pow(GeodesicAngle(chordal, mean), 2);
    EXPECT_LE(MeanSquaredAngle(average, samples), MeanSquaredAngle(chordal, samples) + 1e-15);
    EXPECT_LT(RotationDeviation(average), kRoundTripTolerance);
  }
  const double rms = std::sqrt(sum_squared / kTrials);
  EXPECT_LT(rms, kMaxRmsErrorRad);
  EXPECT_GT(rms, 0.8 * expected_rms);
  EXPECT_LT(rms, 1.2 * expected_rms);
  // At this small noise the chordal mean is nearly as accurate: it must land in the band too.
  EXPECT_LT(std::sqrt(sum_squared_chordal / kTrials), 1.2 * expected_rms);
}

TEST(AverageRotations, GradientVanishesAtTheResult) {
  core::Rng rng(34);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Matrix3d centre = UniformRandomRotation(rng);
    std::vector<Eigen::Matrix3d> samples;
    std::vector<double> weights;
    for (int i = 0; i < 12; ++i) {
      samples.push_back(centre * ExpSO3(rng.Uniform(0.0, 60 * kDeg) * RandomUnitVector(rng)));
      weights.push_back(rng.Uniform(0.1, 2.0));
    }
    const Eigen::Matrix3d average = AverageRotations(samples, weights);
    // First-order optimality of the weighted Karcher mean: sum_i w_i log(R^T R_i) = 0.
    Eigen::Vector3d gradient = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < samples.size(); ++i) {
      gradient += weights[i] * LogSO3(average.transpose() * samples[i]);
    }
    EXPECT_LT(gradient.norm(), kAverageTolerance) << "trial " << trial;
  }
}

TEST(AverageRotations, IsInvariantUnderFramesAndOrder) {
  core::Rng rng(35);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix3d centre = UniformRandomRotation(rng);
    std::vector<Eigen::Matrix3d> samples = NoisySamples(centre, 30 * kDeg, 6, rng);
    const Eigen::Matrix3d average = AverageRotations(samples);
    const Eigen::Matrix3d Q = UniformRandomRotation(rng);
    std::vector<Eigen::Matrix3d> left;
    std::vector<Eigen::Matrix3d> right;
    for (const Eigen::Matrix3d& R : samples) {
      left.push_back(Q * R);
      right.push_back(R * Q);
    }
    EXPECT_THAT(AverageRotations(left), IsNearRotation(Q * average, kAverageTolerance));
    EXPECT_THAT(AverageRotations(right), IsNearRotation(average * Q, kAverageTolerance));
    std::reverse(samples.begin(), samples.end());
    EXPECT_THAT(AverageRotations(samples), IsNearRotation(average, kAverageTolerance));
  }
}

TEST(AverageRotations, HandlesDegenerateChordalMean) {
  // I and pi about z, equal weights: the chordal mean is undefined; every rotation pi/2 about
  // +-z is a Karcher mean (cost (pi/2)^2 to both).
  const std::vector<Eigen::Matrix3d> rotations = {Eigen::Matrix3d::Identity(), RotZ(kPi)};
  const Eigen::Matrix3d average = AverageRotations(rotations);
  EXPECT_NEAR(GeodesicAngle(average, rotations[0]), kPi / 2, kAverageTolerance);
  EXPECT_NEAR(GeodesicAngle(average, rotations[1]), kPi / 2, kAverageTolerance);
}

TEST(AverageRotations, RejectsBadInput) {
  const std::vector<Eigen::Matrix3d> two = {RotZ(0.1), RotZ(0.2)};
  EXPECT_THROW(AverageRotations({}), std::invalid_argument);
  EXPECT_THROW(ChordalMeanRotation({}), std::invalid_argument);
  try {
    AverageRotations(two, {1.0});
    FAIL() << "mismatched weights were accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("weights has 1 entries but there are 2 rotations"));
  }
  try {
    AverageRotations(two, {1.0, -0.5});
    FAIL() << "a negative weight was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("weights[1] (-0.5)"));
  }
  EXPECT_THROW(AverageRotations(two, {0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(AverageRotations(two, {1.0, std::numeric_limits<double>::quiet_NaN()}),
               std::invalid_argument);
  try {
    // 2 R: R^T R - I = 3 I and det - 1 = 7.
    AverageRotations({RotZ(0.1), 2.0 * RotZ(0.2)});
    FAIL() << "a non-rotation was averaged";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("rotations[1] is not a rotation (deviation 7 "));
  }
}

TEST(AverageTransforms, AveragesRotationAndTranslation) {
  const RigidTransform X_a(RotZ(0.0), Eigen::Vector3d(0, 0, 0));
  const RigidTransform X_b(RotZ(0.8), Eigen::Vector3d(4, -8, 2));
  const RigidTransform average = AverageTransforms({X_a, X_b}, {3.0, 1.0});
  EXPECT_THAT(average.rotation(), IsNearRotation(RotZ(0.2), kAverageTolerance));
  EXPECT_LT((average.translation() - Eigen::Vector3d(1, -2, 0.5)).norm(), kTightTolerance);
  // Markers of one board (eq. 3.1) whose errors come in opposite pairs (w, t) and (-w, -t):
  // by symmetry the average is exactly the board pose.
  core::Rng rng(36);
  const RigidTransform X_CB(UniformRandomRotation(rng), Eigen::Vector3d(0.1, -0.2, 0.8));
  std::vector<RigidTransform> X_CM;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d w = 2 * kDeg * RandomUnitVector(rng);
    const Eigen::Vector3d t = 1e-3 * RandomUnitVector(rng);
    X_CM.push_back(X_CB * RigidTransform(ExpSO3(w), t));
    X_CM.push_back(X_CB * RigidTransform(ExpSO3(-w), -t));
  }
  const RigidTransform X_CB_average = AverageTransforms(X_CM);
  EXPECT_THAT(X_CB_average.rotation(), IsNearRotation(X_CB.rotation(), kAverageTolerance));
  EXPECT_LT((X_CB_average.translation() - X_CB.translation()).norm(), kTightTolerance);
  // A transform built with a looser tolerance is still averaged (and the result is a rotation).
  Eigen::Matrix3d loose = RotZ(0.3);
  loose(0, 2) += 1e-5;
  const RigidTransform X_loose(loose, Eigen::Vector3d(1, 2, 3), 1e-4);
  const RigidTransform loose_average = AverageTransforms({X_loose, X_loose});
  EXPECT_THAT(loose_average.rotation(), IsNearRotation(RotZ(0.3), 1e-4));
  EXPECT_LT(RotationDeviation(loose_average.rotation()), kRoundTripTolerance);
  EXPECT_THROW(AverageTransforms({}), std::invalid_argument);
  EXPECT_THROW(AverageTransforms({X_a, X_b}, {1.0}), std::invalid_argument);
}

TEST(UniformRandomRotation, IsDeterministicAndHaarDistributed) {
  core::Rng rng_a(37);
  core::Rng rng_b(37);
  EXPECT_EQ(UniformRandomRotation(rng_a), UniformRandomRotation(rng_b));
  // Under the Haar measure E[R] = 0 and the angle has density (1 - cos t) / pi, mean
  // pi/2 + 2/pi. With 20000 samples the standard errors are 0.004 (entries) and 0.005 (angle):
  // the bounds are about 5 standard errors.
  constexpr int kSamples = 20000;
  core::Rng rng(38);
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  double angle_sum = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    sum += R;
    angle_sum += LogSO3(R).norm();
  }
  EXPECT_LT((sum / kSamples).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_NEAR(angle_sum / kSamples, kPi / 2 + 2 / kPi, 0.025);
}

}  // namespace
}  // namespace graspose::geometry
