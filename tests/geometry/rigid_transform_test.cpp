#include "graspose/geometry/rigid_transform.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "support/common/geometry_matchers.h"

namespace graspose::geometry {
namespace {

using graspose::testing::IsNearQuaternionWxyz;
using graspose::testing::IsNearRotation;
using graspose::testing::IsNearTransform;
using ::testing::HasSubstr;

using core::kPi;
// A handful of double roundings on unit-sized quantities.
constexpr double kTightTolerance = 1e-14;
// Round trips through a conversion and back (a few dozen flops on unit-sized values).
constexpr double kRoundTripTolerance = 1e-12;
// Translation tolerance for 1e4 m translations: 1e4 m times a few ulps of relative error.
constexpr double kLargeTranslationTolerance = 1e-10;
constexpr int kRandomSamples = 1000;
constexpr double kLargeTranslation = 1e4;

Eigen::Vector3d RandomUnitVector(core::Rng& rng) {
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  } while (v.norm() < 1e-6);
  return v.normalized();
}

RigidTransform RandomTransform(core::Rng& rng, double translation_scale) {
  const Eigen::Vector3d p(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  return RigidTransform(UniformRandomRotation(rng), translation_scale * p);
}

// Axes that stress the conversions: axis-aligned, diagonal, negative and random.
std::vector<Eigen::Vector3d> CuratedAxes() {
  core::Rng rng(7);
  std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d::UnitX(),
                                       Eigen::Vector3d::UnitY(),
                                       Eigen::Vector3d::UnitZ(),
                                       -Eigen::Vector3d::UnitX(),
                                       -Eigen::Vector3d::UnitZ(),
                                       Eigen::Vector3d(1, 1, 1).normalized(),
                                       Eigen::Vector3d(1, -1, 0).normalized(),
                                       Eigen::Vector3d(-1, 2, -3).normalized()};
  for (int i = 0; i < 8; ++i) {
    axes.push_back(RandomUnitVector(rng));
  }
  return axes;
}

// True if the rvecs are equal within `tolerance`, or (only at angle pi, where both signs are
// the same rotation) opposite.
bool SameRvec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tolerance) {
  if ((a - b).norm() <= tolerance) {
    return true;
  }
  return std::abs(a.norm() - kPi) <= tolerance && (a + b).norm() <= tolerance;
}

TEST(RigidTransform, DefaultIsIdentity) {
  const RigidTransform X;
  EXPECT_EQ(X.rotation(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(X.translation(), Eigen::Vector3d::Zero());
  EXPECT_EQ(RigidTransform::Identity().ToMatrix4(), Eigen::Matrix4d::Identity());
}

TEST(RigidTransform, StoresRotationAndTranslation) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d p(1.0, -2.0, 3.0);
  const RigidTransform X(R, p);
  EXPECT_EQ(X.rotation(), R);
  EXPECT_EQ(X.translation(), p);
}

TEST(RigidTransform, MonogramCompositionHandCase) {
  // X_WA: A is 1 m along x of W. X_AB: B is rotated 90 deg about z and 1 m along y of A.
  const RigidTransform X_WA(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 0, 0));
  const RigidTransform X_AB(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                            Eigen::Vector3d(0, 1, 0));
  const RigidTransform X_WB = X_WA * X_AB;
  // p_BQ = x of B, which is y of A: p_AQ = (0, 1, 0) + (0, 1, 0); p_WQ = p_AQ + (1, 0, 0).
  const Eigen::Vector3d p_WQ = X_WB * Eigen::Vector3d(1, 0, 0);
  EXPECT_LT((p_WQ - Eigen::Vector3d(1, 2, 0)).norm(), kTightTolerance);
  EXPECT_LT((X_WB.inverse() * p_WQ - Eigen::Vector3d(1, 0, 0)).norm(), kTightTolerance);
}

TEST(RigidTransform, RejectsNonRotationWithDeviationInMessage) {
  // diag(1, 1, 1.01): R^T R - I has 0.0201 on the diagonal, det - 1 = 0.01.
  const Eigen::Matrix3d scaled = Eigen::Vector3d(1.0, 1.0, 1.01).asDiagonal();
  try {
    RigidTransform(scaled, Eigen::Vector3d::Zero());
    FAIL() << "a scaled matrix was accepted as a rotation";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("not a rotation"));
    EXPECT_THAT(error.what(), HasSubstr("deviation 0.0201"));
  }
  // A reflection: det = -1, so the deviation is |det - 1| = 2.
  const Eigen::Matrix3d reflection = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  try {
    RigidTransform(reflection, Eigen::Vector3d::Zero());
    FAIL() << "a reflection was accepted as a rotation";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("deviation 2 "));
  }
}

TEST(RigidTransform, ToleranceDecidesAcceptance) {
  // A rotation perturbed by 1e-5 in one entry: deviation ~1e-5.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 1) = 1e-5;
  EXPECT_THROW(RigidTransform(R, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_NO_THROW(RigidTransform(R, Eigen::Vector3d::Zero(), 1e-4));
  // Just inside the default tolerance.
  R(0, 1) = 0.9 * kRotationTolerance;
  EXPECT_NO_THROW(RigidTransform(R, Eigen::Vector3d::Zero()));
  EXPECT_THROW(RigidTransform(R, Eigen::Vector3d::Zero(), -1.0), std::invalid_argument);
}

TEST(RigidTransform, RejectsNonFiniteInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(1, 2) = nan;
  EXPECT_THROW(RigidTransform(R, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_THROW(RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, inf, 0)),
               std::invalid_argument);
  RigidTransform X;
  EXPECT_THROW(X.set_translation(Eigen::Vector3d(nan, 0, 0)), std::invalid_argument);
  X.set_translation(Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(X.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(RigidTransform::FromRvecTvec(Eigen::Vector3d(nan, 0, 0), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(RigidTransform::FromRvecTvec(Eigen::Vector3d::Zero(), Eigen::Vector3d(inf, 0, 0)),
               std::invalid_argument);
}

TEST(RigidTransform, Matrix4RoundTrip) {
  core::Rng rng(11);
  for (int i = 0; i < kRandomSamples; ++i) {
    const double scale = i % 2 == 0 ? 1.0 : kLargeTranslation;
    const RigidTransform X = RandomTransform(rng, scale);
    const Eigen::Matrix4d M = X.ToMatrix4();
    EXPECT_EQ(M.row(3), Eigen::RowVector4d(0, 0, 0, 1));
    const RigidTransform Y = RigidTransform::FromMatrix4(M);
    EXPECT_EQ(Y.rotation(), X.rotation());
    EXPECT_EQ(Y.translation(), X.translation());
  }
}

TEST(RigidTransform, FromMatrix4RejectsBadMatrices) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M(3, 0) = 0.5;
  try {
    RigidTransform::FromMatrix4(M);
    FAIL() << "a bad last row was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("last row"));
  }
  M = Eigen::Matrix4d::Identity();
  M(3, 3) = 2.0;
  EXPECT_THROW(RigidTransform::FromMatrix4(M), std::invalid_argument);
  M = Eigen::Matrix4d::Identity();
  M(0, 0) = 2.0;
  EXPECT_THROW(RigidTransform::FromMatrix4(M), std::invalid_argument);
  M = Eigen::Matrix4d::Identity();
  M(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RigidTransform::FromMatrix4(M), std::invalid_argument);
}

TEST(RigidTransform, RvecMatchesAngleAxisReference) {
  core::Rng rng(12);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    const double angle = rng.Uniform(0.0, kPi);
    const RigidTransform X = RigidTransform::FromRvecTvec(angle * axis, Eigen::Vector3d::Zero());
    const Eigen::Matrix3d reference = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_LT((X.rotation() - reference).cwiseAbs().maxCoeff(), kTightTolerance);
  }
}

TEST(RigidTransform, RvecRoundTripRandom) {
  core::Rng rng(13);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Vector3d rvec = rng.Uniform(0.0, kPi) * RandomUnitVector(rng);
    const Eigen::Vector3d tvec(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const RigidTransform X = RigidTransform::FromRvecTvec(rvec, kLargeTranslation * tvec);
    EXPECT_LT((X.ToRvec() - rvec).norm(), kRoundTripTolerance) << "rvec " << rvec.transpose();
    EXPECT_EQ(X.translation(), kLargeTranslation * tvec);
    EXPECT_LT(RotationDeviation(X.rotation()), kRoundTripTolerance);
  }
}

TEST(RigidTransform, RvecCuratedAnglesNearZeroAndPi) {
  const std::vector<double> angles = {0.0,     1e-15,      1e-12,      1e-8,        1e-4,
                                      kPi / 2, kPi - 1e-4, kPi - 1e-8, kPi - 1e-12, kPi};
  for (const Eigen::Vector3d& axis : CuratedAxes()) {
    for (const double angle : angles) {
      const Eigen::Vector3d rvec = angle * axis;
      const RigidTransform X = RigidTransform::FromRvecTvec(rvec, Eigen::Vector3d::Zero());
      EXPECT_LT(RotationDeviation(X.rotation()), kTightTolerance);
      const Eigen::Vector3d back = X.ToRvec();
      // Relative accuracy near 0 (the rvec is the small quantity), absolute elsewhere.
      const double tolerance = std::max(angle, 1.0) * kTightTolerance;
      EXPECT_TRUE(SameRvec(back, rvec, tolerance))
          << "angle " << angle << " axis " << axis.transpose() << " gave " << back.transpose()
          << " (error " << (back - rvec).norm() << ")";
      // The angle is at most pi; the norm of angle * unit axis may round one ulp above it.
      EXPECT_LE(back.norm(), kPi * (1 + 4e-16));
      EXPECT_THAT(RigidTransform::FromRvecTvec(back, Eigen::Vector3d::Zero()).rotation(),
                  IsNearRotation(X.rotation(), kTightTolerance));
    }
  }
}

TEST(RigidTransform, RvecTinyAngleKeepsRelativePrecision) {
  // 1e-8 rad about x: an acos-based conversion would return 0 here.
  const Eigen::Vector3d rvec(1e-8, 0.0, 0.0);
  const Eigen::Vector3d back = RigidTransform::FromRvecTvec(rvec, Eigen::Vector3d::Zero()).ToRvec();
  EXPECT_NEAR(back(0), 1e-8, 1e-8 * kTightTolerance);
  EXPECT_EQ(back(1), 0.0);
  EXPECT_EQ(back(2), 0.0);
}

TEST(RigidTransform, RvecBeyondPiWraps) {
  // 3/2 pi about +z is pi/2 about -z.
  const RigidTransform X =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(0, 0, 1.5 * kPi), Eigen::Vector3d::Zero());
  EXPECT_LT((X.ToRvec() - Eigen::Vector3d(0, 0, -kPi / 2)).norm(), kTightTolerance);
  // A full turn is the identity.
  const RigidTransform full =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(2 * kPi, 0, 0), Eigen::Vector3d::Zero());
  EXPECT_THAT(full.rotation(), IsNearRotation(Eigen::Matrix3d::Identity(), kTightTolerance));
}

TEST(RigidTransform, QuaternionHandCase) {
  // 90 deg about z: q = (cos 45, 0, 0, sin 45).
  const double h = std::sqrt(0.5);
  const RigidTransform X =
      RigidTransform::FromQuaternionWxyz(Eigen::Vector4d(h, 0, 0, h), Eigen::Vector3d(1, 2, 3));
  Eigen::Matrix3d expected;
  expected << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((X.rotation() - expected).cwiseAbs().maxCoeff(), kTightTolerance);
  EXPECT_EQ(X.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_THAT(X.ToQuaternionWxyz(), IsNearQuaternionWxyz(Eigen::Vector4d(h, 0, 0, h), 1e-15));
}

TEST(RigidTransform, QuaternionRoundTripAndSign) {
  core::Rng rng(14);
  for (int i = 0; i < kRandomSamples; ++i) {
    Eigen::Vector4d q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
    q.normalize();
    const RigidTransform X = RigidTransform::FromQuaternionWxyz(q, Eigen::Vector3d::Zero());
    const RigidTransform X_negated =
        RigidTransform::FromQuaternionWxyz(-q, Eigen::Vector3d::Zero());
    EXPECT_THAT(X_negated.rotation(), IsNearRotation(X.rotation(), kTightTolerance));
    const Eigen::Vector4d back = X.ToQuaternionWxyz();
    EXPECT_GE(back(0), 0.0);
    EXPECT_NEAR(back.norm(), 1.0, kTightTolerance);
    EXPECT_THAT(back, IsNearQuaternionWxyz(q, kRoundTripTolerance));
    // The w >= 0 convention fixes the sign: a w < 0 input comes back negated.
    const Eigen::Vector4d canonical = q(0) < 0 ? Eigen::Vector4d(-q) : q;
    EXPECT_LT((back - canonical).cwiseAbs().maxCoeff(), kRoundTripTolerance);
  }
}

TEST(RigidTransform, QuaternionIsNormalisedAndValidated) {
  const Eigen::Vector4d q = Eigen::Vector4d(0.2, -0.4, 0.1, 0.8).normalized();
  const RigidTransform X = RigidTransform::FromQuaternionWxyz(q, Eigen::Vector3d::Zero());
  const RigidTransform X_scaled =
      RigidTransform::FromQuaternionWxyz(3.7 * q, Eigen::Vector3d::Zero());
  EXPECT_THAT(X_scaled.rotation(), IsNearRotation(X.rotation(), kTightTolerance));
  EXPECT_LT(RotationDeviation(X_scaled.rotation()), kTightTolerance);
  try {
    RigidTransform::FromQuaternionWxyz(Eigen::Vector4d::Zero(), Eigen::Vector3d::Zero());
    FAIL() << "a zero quaternion was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("norm 0"));
  }
  EXPECT_THROW(RigidTransform::FromQuaternionWxyz(
                   Eigen::Vector4d(std::numeric_limits<double>::quiet_NaN(), 0, 0, 1),
                   Eigen::Vector3d::Zero()),
               std::invalid_argument);
}

TEST(RigidTransform, QuaternionAtPi) {
  // pi about x: q = (0, 1, 0, 0) or its negation; both must be accepted and reproduced.
  for (const Eigen::Vector4d& q : {Eigen::Vector4d(0, 1, 0, 0), Eigen::Vector4d(0, -1, 0, 0)}) {
    const RigidTransform X = RigidTransform::FromQuaternionWxyz(q, Eigen::Vector3d::Zero());
    EXPECT_LT((X.rotation() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix())
                  .cwiseAbs()
                  .maxCoeff(),
              kTightTolerance);
    EXPECT_THAT(X.ToQuaternionWxyz(), IsNearQuaternionWxyz(q, kTightTolerance));
    EXPECT_TRUE(SameRvec(X.ToRvec(), Eigen::Vector3d(kPi, 0, 0), kTightTolerance));
  }
}

TEST(RigidTransform, QuaternionAgreesWithRvec) {
  core::Rng rng(15);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Vector3d axis = RandomUnitVector(rng);
    const double angle = rng.Uniform(0.0, kPi);
    const RigidTransform X = RigidTransform::FromRvecTvec(angle * axis, Eigen::Vector3d::Zero());
    const Eigen::Vector4d expected(std::cos(angle / 2), std::sin(angle / 2) * axis(0),
                                   std::sin(angle / 2) * axis(1), std::sin(angle / 2) * axis(2));
    EXPECT_THAT(X.ToQuaternionWxyz(), IsNearQuaternionWxyz(expected, kRoundTripTolerance));
  }
}

TEST(RigidTransform, InverseAndCompositionIdentities) {
  core::Rng rng(16);
  for (int i = 0; i < kRandomSamples; ++i) {
    const double scale = i % 2 == 0 ? 1.0 : kLargeTranslation;
    const double tolerance_m = scale == 1.0 ? kRoundTripTolerance : kLargeTranslationTolerance;
    const RigidTransform X_AB = RandomTransform(rng, scale);
    const RigidTransform X_BC = RandomTransform(rng, scale);
    const RigidTransform X_CD = RandomTransform(rng, scale);
    EXPECT_THAT(X_AB * X_AB.inverse(),
                IsNearTransform(RigidTransform::Identity(), kRoundTripTolerance, tolerance_m));
    EXPECT_THAT(X_AB.inverse() * X_AB,
                IsNearTransform(RigidTransform::Identity(), kRoundTripTolerance, tolerance_m));
    EXPECT_THAT((X_AB * X_BC).inverse(),
                IsNearTransform(X_BC.inverse() * X_AB.inverse(), kRoundTripTolerance, tolerance_m));
    EXPECT_THAT((X_AB * X_BC) * X_CD,
                IsNearTransform(X_AB * (X_BC * X_CD), kRoundTripTolerance, tolerance_m));
    // The 4x4 product agrees with the transform product and with the point action.
    const Eigen::Matrix4d M_AC = X_AB.ToMatrix4() * X_BC.ToMatrix4();
    EXPECT_LT((M_AC - (X_AB * X_BC).ToMatrix4()).cwiseAbs().maxCoeff(), tolerance_m);
    const Eigen::Vector3d p_CQ(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    const Eigen::Vector3d p_AQ = (X_AB * X_BC) * p_CQ;
    EXPECT_LT((p_AQ - X_AB * (X_BC * p_CQ)).norm(), tolerance_m);
    EXPECT_LT((p_AQ - (M_AC * p_CQ.homogeneous()).head<3>()).norm(), tolerance_m);
    // Products and inverses stay rotations without re-projection.
    EXPECT_LT(RotationDeviation((X_AB * X_BC * X_CD).inverse().rotation()), kRoundTripTolerance);
  }
}

TEST(RigidTransform, TransformPointsMatchesPointAction) {
  core::Rng rng(17);
  const RigidTransform X = RandomTransform(rng, 2.0);
  Eigen::Matrix3Xd points(3, 50);
  for (int i = 0; i < points.cols(); ++i) {
    points.col(i) = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  }
  const Eigen::Matrix3Xd moved = X.TransformPoints(points);
  ASSERT_EQ(moved.cols(), points.cols());
  for (int i = 0; i < points.cols(); ++i) {
    EXPECT_LT((moved.col(i) - X * Eigen::Vector3d(points.col(i))).norm(), kTightTolerance);
  }
  EXPECT_EQ(X.TransformPoints(Eigen::Matrix3Xd(3, 0)).cols(), 0);
}

TEST(RigidTransform, FromProjectedRotationRepairsApproximateRotations) {
  core::Rng rng(18);
  for (int i = 0; i < kRandomSamples; ++i) {
    const Eigen::Matrix3d R = UniformRandomRotation(rng);
    Eigen::Matrix3d noisy = R;
    // 6-decimal text rounding and small network errors.
    for (int k = 0; k < 9; ++k) {
      noisy(k / 3, k % 3) += rng.Uniform(-1e-3, 1e-3);
    }
    const RigidTransform X = RigidTransform::FromProjectedRotation(noisy, Eigen::Vector3d(1, 2, 3));
    EXPECT_LT(RotationDeviation(X.rotation()), kRoundTripTolerance);
    // The projection moves at most by the perturbation (Frobenius 3e-3 at most here).
    EXPECT_LT(GeodesicAngle(X.rotation(), R), 1e-2);
    EXPECT_EQ(X.translation(), Eigen::Vector3d(1, 2, 3));
  }
  // A reflection becomes a rotation.
  const Eigen::Matrix3d reflection = Eigen::Vector3d(3.0, 2.0, -1.0).asDiagonal();
  const RigidTransform fixed =
      RigidTransform::FromProjectedRotation(reflection, Eigen::Vector3d::Zero());
  EXPECT_THAT(fixed.rotation(), IsNearRotation(Eigen::Matrix3d::Identity(), kTightTolerance));
}

TEST(RigidTransform, FromProjectedRotationRejectsDegenerateMatrices) {
  Eigen::Matrix3d rank2 = Eigen::Matrix3d::Identity();
  rank2(2, 2) = 1e-12;
  try {
    RigidTransform::FromProjectedRotation(rank2, Eigen::Vector3d::Zero());
    FAIL() << "a rank-deficient matrix was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("rank-deficient"));
  }
  Eigen::Matrix3d nan_matrix = Eigen::Matrix3d::Identity();
  nan_matrix(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(RigidTransform::FromProjectedRotation(nan_matrix, Eigen::Vector3d::Zero()),
               std::invalid_argument);
}

TEST(RigidTransform, IsNearlyEqualToUsesBothTolerances) {
  const RigidTransform X(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  const RigidTransform rotated =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(0, 0.01, 0), Eigen::Vector3d(0, 0, 1));
  const RigidTransform shifted(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0.002, 1));
  EXPECT_TRUE(X.IsNearlyEqualTo(X, 0.0, 0.0));
  EXPECT_TRUE(X.IsNearlyEqualTo(rotated, 0.0101, 0.0));
  EXPECT_FALSE(X.IsNearlyEqualTo(rotated, 0.0099, 1.0));
  EXPECT_TRUE(X.IsNearlyEqualTo(shifted, 0.0, 0.0021));
  EXPECT_FALSE(X.IsNearlyEqualTo(shifted, 1.0, 0.0019));
}

TEST(RigidTransform, PrintsRvecAndTranslation) {
  const RigidTransform X =
      RigidTransform::FromRvecTvec(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(1, -2, 0.25));
  std::ostringstream out;
  out << X;
  EXPECT_EQ(out.str(), "RigidTransform(rvec=[0, 0, 0.5], p=[1, -2, 0.25])");
  // The stream's own precision is restored.
  EXPECT_EQ(out.precision(), std::ostringstream().precision());
}

}  // namespace
}  // namespace graspose::geometry
