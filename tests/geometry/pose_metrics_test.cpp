#include "graspose/geometry/pose_metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/rotation.h"

namespace graspose::geometry {
namespace {

using ::testing::HasSubstr;

using core::kPi;
constexpr double kDeg = kPi / 180.0;
// A few double roundings on metre-sized values.
constexpr double kTolerance = 1e-12;
// Just beyond rounding at the thresholds, well inside any meaningful difference.
constexpr double kThresholdStep = 1e-9;

Eigen::Matrix3Xd UnitCubeCorners() { return Box3::FromDimensions(1, 1, 1).Corners(); }

Eigen::Matrix3Xd RandomPoints(core::Rng& rng, int count, double half_size) {
  Eigen::Matrix3Xd points(3, count);
  for (int i = 0; i < count; ++i) {
    points.col(i) =
        Eigen::Vector3d(rng.Uniform(-half_size, half_size), rng.Uniform(-half_size, half_size),
                        rng.Uniform(-half_size, half_size));
  }
  return points;
}

// ADD-S by exhaustive search in the camera frame, the definition itself.
double BruteForceAddS(const RigidTransform& X_CO_est, const RigidTransform& X_CO_gt,
                      const Eigen::Matrix3Xd& points_O) {
  const Eigen::Matrix3Xd est_C = X_CO_est.TransformPoints(points_O);
  const Eigen::Matrix3Xd gt_C = X_CO_gt.TransformPoints(points_O);
  double sum = 0.0;
  for (Eigen::Index i = 0; i < est_C.cols(); ++i) {
    sum += (gt_C.colwise() - est_C.col(i)).colwise().norm().minCoeff();
  }
  return sum / static_cast<double>(est_C.cols());
}

Eigen::Matrix3d ExampleK() {
  Eigen::Matrix3d K;
  K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
  return K;
}

TEST(TranslationError, HandCase) {
  const RigidTransform gt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  const RigidTransform est(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.03, 0.04, 1));
  EXPECT_NEAR(TranslationError(est, gt), 0.05, kTolerance);
  EXPECT_NEAR(TranslationError(gt, est), 0.05, kTolerance);
  // A pure rotation error leaves the translation error at 0.
  const RigidTransform turned =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(TranslationError(turned, gt), 0.0);
}

TEST(RotationErrorRad, HandCase) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  const RigidTransform gt = RigidTransform::FromRvecTvec(0.3 * axis, Eigen::Vector3d(1, 2, 3));
  const RigidTransform est(gt.rotation() * ExpSO3(10 * kDeg * axis.unitOrthogonal()),
                           Eigen::Vector3d(4, 5, 6));
  EXPECT_NEAR(RotationErrorRad(est, gt), 10 * kDeg, kTolerance);
  EXPECT_NEAR(RotationErrorRad(gt, est), 10 * kDeg, kTolerance);
}

TEST(Within5cm5deg, AtAndAroundTheThresholds) {
  const RigidTransform gt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  const auto shifted = [&](double dx) {
    return RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(dx, 0, 1));
  };
  const auto turned = [&](double angle) {
    return RigidTransform(ExpSO3(Eigen::Vector3d(0, 0, angle)), Eigen::Vector3d(0, 0, 1));
  };
  EXPECT_TRUE(Within5cm5deg(gt, gt));
  // Exactly 5 cm: |0.05| is exact (sqrt(x * x) == |x| in IEEE arithmetic), and the bound is
  // inclusive.
  EXPECT_TRUE(
      Within5cm5deg(RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0)),
                    RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(k5cm, 0, 0))));
  EXPECT_TRUE(Within5cm5deg(shifted(k5cm - kThresholdStep), gt));
  EXPECT_FALSE(Within5cm5deg(shifted(k5cm + kThresholdStep), gt));
  EXPECT_TRUE(Within5cm5deg(turned(k5deg - kThresholdStep), gt));
  EXPECT_FALSE(Within5cm5deg(turned(k5deg + kThresholdStep), gt));
  EXPECT_NEAR(k5deg, 5.0 * kDeg, 1e-17);
  // Both errors just inside pass; either one just outside fails.
  const auto both = [&](double dx, double angle) {
    return RigidTransform(ExpSO3(Eigen::Vector3d(angle, 0, 0)), Eigen::Vector3d(dx, 0, 1));
  };
  EXPECT_TRUE(Within5cm5deg(both(0.049, 4.9 * kDeg), gt));
  EXPECT_FALSE(Within5cm5deg(both(0.051, 4.9 * kDeg), gt));
  EXPECT_FALSE(Within5cm5deg(both(0.049, 5.1 * kDeg), gt));
  // 180 deg off with a perfect translation fails.
  EXPECT_FALSE(Within5cm5deg(turned(kPi), gt));
}

TEST(WithinThresholds, GeneralBoundsAndValidation) {
  const RigidTransform gt;
  const RigidTransform est =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.2, 0, 0));
  EXPECT_TRUE(WithinThresholds(est, gt, 0.2 + kThresholdStep, 0.1 + kThresholdStep));
  EXPECT_FALSE(WithinThresholds(est, gt, 0.2 - kThresholdStep, 1.0));
  EXPECT_FALSE(WithinThresholds(est, gt, 1.0, 0.1 - kThresholdStep));
  EXPECT_TRUE(WithinThresholds(gt, gt, 0.0, 0.0));
  EXPECT_THROW(WithinThresholds(est, gt, -0.1, 1.0), std::invalid_argument);
  EXPECT_THROW(WithinThresholds(est, gt, 1.0, std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
}

TEST(AddError, UnitCubeShiftedOneCentimetre) {
  const Eigen::Matrix3Xd cube = UnitCubeCorners();
  core::Rng rng(51);
  const RigidTransform gt(UniformRandomRotation(rng), Eigen::Vector3d(0.1, -0.2, 2.0));
  const RigidTransform est(gt.rotation(), gt.translation() + Eigen::Vector3d(0, 0.01, 0));
  EXPECT_NEAR(AddError(est, gt, cube), 0.01, kTolerance);
  // The nearest ground-truth corner is the same corner (the others are >= 0.99 m away).
  EXPECT_NEAR(AddSError(est, gt, cube), 0.01, kTolerance);
  EXPECT_EQ(AddError(gt, gt, cube), 0.0);
  // X_gt^-1 * X_gt is the identity up to rounding.
  EXPECT_NEAR(AddSError(gt, gt, cube), 0.0, kTolerance);
}

TEST(AddError, RotationAboutTheAxisHandCase) {
  // Points on a circle of radius r about z, rotated by theta about z: each moves by the chord
  // 2 r sin(theta / 2).
  constexpr double kRadius = 0.2;
  Eigen::Matrix3Xd ring(3, 7);
  for (int i = 0; i < ring.cols(); ++i) {
    const double phi = 2 * kPi * i / ring.cols() + 0.1;
    ring.col(i) = Eigen::Vector3d(kRadius * std::cos(phi), kRadius * std::sin(phi), 0.05 * i);
  }
  const RigidTransform gt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  for (const double theta : {0.01, 0.5, 2.0, kPi}) {
    const RigidTransform est(ExpSO3(Eigen::Vector3d(0, 0, theta)), Eigen::Vector3d(0, 0, 1));
    EXPECT_NEAR(AddError(est, gt, ring), 2 * kRadius * std::sin(theta / 2), kTolerance) << theta;
  }
}

TEST(AddSError, SymmetricObjectRotatedBySymmetryIsZero) {
  // A square prism (4-fold symmetric about z), rotated by 90 deg about its axis: every point
  // lands on another, so ADD-S = 0 while ADD is the chord r * sqrt(2) at every point.
  Eigen::Matrix3Xd prism(3, 8);
  const double r = 0.1;
  for (int i = 0; i < 4; ++i) {
    const double phi = kPi / 2 * i;
    prism.col(i) = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), 0.0);
    prism.col(i + 4) = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), 0.3);
  }
  core::Rng rng(52);
  const RigidTransform gt(UniformRandomRotation(rng), Eigen::Vector3d(0.05, 0.02, 0.9));
  const RigidTransform est =
      gt * RigidTransform(ExpSO3(Eigen::Vector3d(0, 0, kPi / 2)), Eigen::Vector3d::Zero());
  EXPECT_NEAR(AddError(est, gt, prism), r * std::sqrt(2.0), kTolerance);
  EXPECT_NEAR(AddSError(est, gt, prism), 0.0, kTolerance);
  // A rotation that is not a symmetry gives a positive ADD-S.
  const RigidTransform off =
      gt * RigidTransform(ExpSO3(Eigen::Vector3d(0, 0, kPi / 4)), Eigen::Vector3d::Zero());
  EXPECT_GT(AddSError(off, gt, prism), 0.01);
}

TEST(AddSError, KdTreeEqualsBruteForce) {
  core::Rng rng(53);
  for (int trial = 0; trial < 30; ++trial) {
    const int count = trial < 3 ? trial + 1 : static_cast<int>(rng.UniformInt(4, 2000));
    const Eigen::Matrix3Xd points = RandomPoints(rng, count, 0.1);
    const AddSEvaluator evaluator(points);
    ASSERT_EQ(evaluator.num_points(), count);
    for (int pose = 0; pose < 10; ++pose) {
      const RigidTransform gt(
          UniformRandomRotation(rng),
          Eigen::Vector3d(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), rng.Uniform(0.5, 2.0)));
      const RigidTransform est(
          gt.rotation() *
              ExpSO3(rng.Uniform(0, 1.0) *
                     Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized()),
          gt.translation() + Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) * 0.02);
      const double expected = BruteForceAddS(est, gt, points);
      EXPECT_NEAR(evaluator.Error(est, gt), expected, kTolerance) << "trial " << trial;
      EXPECT_NEAR(AddSError(est, gt, points), expected, kTolerance);
      // ADD-S never exceeds ADD (the corresponding point is one candidate).
      EXPECT_LE(expected, AddError(est, gt, points) + kTolerance);
    }
  }
}

TEST(AddSError, DuplicatesAndLargeTranslations) {
  core::Rng rng(54);
  Eigen::Matrix3Xd points = RandomPoints(rng, 300, 0.05);
  points.rightCols(100) = points.leftCols(100);  // duplicated vertices, as in meshes
  // 1e4 m away: brute force in the camera frame rounds at ~1e4 * 1e-16 m per coordinate.
  constexpr double kFarTolerance = 1e-9;
  const RigidTransform gt(UniformRandomRotation(rng), Eigen::Vector3d(1e4, -1e4, 1e4));
  const RigidTransform est(gt.rotation() * ExpSO3(Eigen::Vector3d(0.1, 0.2, -0.1)),
                           gt.translation() + Eigen::Vector3d(0.003, 0, 0));
  EXPECT_NEAR(AddSError(est, gt, points), BruteForceAddS(est, gt, points), kFarTolerance);
}

TEST(AddSEvaluator, MovesAndValidates) {
  core::Rng rng(55);
  const Eigen::Matrix3Xd points = RandomPoints(rng, 100, 0.1);
  AddSEvaluator original(points);
  const RigidTransform gt;
  const RigidTransform est(ExpSO3(Eigen::Vector3d(0.3, 0, 0)), Eigen::Vector3d(0.01, 0, 0));
  const double expected = original.Error(est, gt);
  AddSEvaluator moved(std::move(original));
  EXPECT_EQ(moved.Error(est, gt), expected);
  AddSEvaluator assigned(RandomPoints(rng, 5, 0.1));
  assigned = std::move(moved);
  EXPECT_EQ(assigned.Error(est, gt), expected);
  EXPECT_EQ(assigned.num_points(), 100);
  EXPECT_THROW(AddSEvaluator(Eigen::Matrix3Xd(3, 0)), std::invalid_argument);
  Eigen::Matrix3Xd bad = points;
  bad(1, 7) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(AddSEvaluator{bad}, std::invalid_argument);
}

TEST(AddError, RejectsBadModelPoints) {
  const RigidTransform X;
  try {
    AddError(X, X, Eigen::Matrix3Xd(3, 0));
    FAIL() << "empty model points were accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("model_points_O is empty"));
  }
  Eigen::Matrix3Xd nan_points = UnitCubeCorners();
  nan_points(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(AddError(X, X, nan_points), std::invalid_argument);
  EXPECT_THROW(AddSError(X, X, nan_points), std::invalid_argument);
  EXPECT_THROW(ProjectionError2D(X, X, nan_points, ExampleK()), std::invalid_argument);
}

TEST(PointSetDiameter, HandCasesAndBoxBound) {
  EXPECT_NEAR(PointSetDiameter(UnitCubeCorners()), std::sqrt(3.0), kTolerance);
  EXPECT_EQ(PointSetDiameter(Eigen::Vector3d(1, 2, 3)), 0.0);
  core::Rng rng(56);
  const Eigen::Matrix3Xd points = RandomPoints(rng, 500, 0.1);
  Box3 box;
  box.min_O = points.rowwise().minCoeff();
  box.max_O = points.rowwise().maxCoeff();
  const double diameter = PointSetDiameter(points);
  EXPECT_LE(diameter, box.Diameter());
  EXPECT_GE(diameter, box.Size().maxCoeff());
  EXPECT_THROW(PointSetDiameter(Eigen::Matrix3Xd(3, 0)), std::invalid_argument);
}

TEST(WithinAddThreshold, TenPercentOfDiameter) {
  constexpr double kDiameter = 0.2;
  EXPECT_TRUE(WithinAddThreshold(kAddFraction * kDiameter, kDiameter));
  EXPECT_TRUE(WithinAddThreshold(0.02 - kThresholdStep, kDiameter));
  EXPECT_FALSE(WithinAddThreshold(0.02 + kThresholdStep, kDiameter));
  EXPECT_TRUE(WithinAddThreshold(0.05, kDiameter, 0.3));
  EXPECT_THROW(WithinAddThreshold(0.01, 0.0), std::invalid_argument);
  EXPECT_THROW(WithinAddThreshold(0.01, 0.2, -0.1), std::invalid_argument);
}

TEST(ProjectionError2D, HandCases) {
  const Eigen::Matrix3d K = ExampleK();
  const Eigen::Matrix3Xd origin = Eigen::Vector3d::Zero();
  const RigidTransform gt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  // 1 cm sideways at 1 m is fx * 0.01 = 5 px; at 2 m the same 5 px needs 2 cm.
  const RigidTransform est(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.01, 0, 1));
  EXPECT_NEAR(ProjectionError2D(est, gt, origin, K), 5.0, kTolerance);
  EXPECT_NEAR(ProjectionError2D(
                  RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0.02, 2)),
                  RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 2)), origin, K),
              5.0, kTolerance);
  // A depth error on the optical axis is invisible in 2D.
  const RigidTransform deeper(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.5));
  EXPECT_EQ(ProjectionError2D(deeper, gt, origin, K), 0.0);
  // Two points: (0.1, 0, 0) projects at u = 320 + 500 * 0.1 / 1 = 370 under gt and at
  // 320 + 500 * 0.1 / 1.25 = 360 under a 25 cm deeper estimate; the origin stays on the axis.
  Eigen::Matrix3Xd two(3, 2);
  two.col(0) = Eigen::Vector3d::Zero();
  two.col(1) = Eigen::Vector3d(0.1, 0, 0);
  const RigidTransform deeper25(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1.25));
  EXPECT_NEAR(ProjectionError2D(deeper25, gt, two, K), (0.0 + 10.0) / 2, kTolerance);
  EXPECT_EQ(ProjectionError2D(gt, gt, two, K), 0.0);
  EXPECT_LT(ProjectionError2D(est, gt, origin, K), kProjection2DPx + kThresholdStep);
}

TEST(ProjectionError2D, RejectsPointsBehindTheCameraAndBadK) {
  const Eigen::Matrix3d K = ExampleK();
  Eigen::Matrix3Xd points(3, 2);
  points.col(0) = Eigen::Vector3d::Zero();
  points.col(1) = Eigen::Vector3d(0, 0, -2);
  const RigidTransform gt(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  const RigidTransform est(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 3));
  try {
    ProjectionError2D(est, gt, points, K);
    FAIL() << "a point behind the camera was projected";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("model point 1 is behind the camera under X_CO_gt"));
    EXPECT_THAT(error.what(), HasSubstr("z = -1 m"));
  }
  try {
    ProjectionError2D(gt, est, points, K);
    FAIL() << "a point behind the camera was projected";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("under X_CO_est"));
  }
  const Eigen::Matrix3Xd origin = Eigen::Vector3d::Zero();
  Eigen::Matrix3d bad_K = K;
  bad_K(0, 0) = 0.0;
  EXPECT_THROW(ProjectionError2D(gt, gt, origin, bad_K), std::invalid_argument);
  bad_K = K;
  bad_K(2, 2) = 2.0;
  EXPECT_THROW(ProjectionError2D(gt, gt, origin, bad_K), std::invalid_argument);
  EXPECT_THROW(ProjectionError2D(gt, gt, Eigen::Matrix3Xd(3, 0), K), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::geometry
