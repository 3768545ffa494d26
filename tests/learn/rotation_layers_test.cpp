// SVD orthogonalisation layer, geodesic loss, and the end-to-end check that a tiny rotation
// regressor (ResNet -> 9 numbers -> SVD -> geodesic loss) overfits a fixed batch.
#include "graspose/learn/rotation_layers.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <torch/optim/adam.h>

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/learn/resnet.h"
#include "graspose/learn/torch_setup.h"
#include "support/common/learn_test_util.h"

namespace graspose::learn {
namespace {

using graspose::testing::LearnMessageOf;
using ::testing::HasSubstr;

using core::kPi;
// Orthonormality and det in float64: a 3x3 SVD and two products are good to ~1e-15; 1e-12
// leaves room for LAPACK's own tolerance while catching any real error.
constexpr double kOrthoToleranceDouble = 1e-12;
// The same in float32 (machine epsilon 1.2e-7).
constexpr double kOrthoToleranceFloat = 1e-5;

torch::Tensor Float64(std::initializer_list<double> values, std::vector<int64_t> shape) {
  return torch::tensor(std::vector<double>(values), torch::kFloat64).reshape(shape);
}

torch::Tensor ToTensor(const Eigen::Matrix3d& R) {
  torch::Tensor out = torch::empty({1, 3, 3}, torch::kFloat64);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[0][r][c] = R(r, c);
  }
  return out;
}

Eigen::Matrix3d ToEigen(const torch::Tensor& R) {
  const torch::Tensor cpu = R.to(torch::kFloat64).contiguous().cpu();
  Eigen::Matrix3d out;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out(r, c) = cpu[r][c].item<double>();
  }
  return out;
}

// A uniformly random rotation (normalised Gaussian quaternion).
Eigen::Matrix3d RandomRotation(core::Rng& rng) {
  Eigen::Vector4d q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  q.normalize();
  const double w = q(0), x = q(1), y = q(2), z = q(3);
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

torch::Tensor RandomRotations(int64_t count, core::Rng& rng) {
  std::vector<torch::Tensor> rotations;
  for (int64_t i = 0; i < count; ++i) rotations.push_back(ToTensor(RandomRotation(rng)));
  return torch::cat(rotations, 0);
}

// max |R^T R - I| and max |det R - 1| over the batch.
std::pair<double, double> OrthonormalityErrors(const torch::Tensor& R) {
  const torch::Tensor eye = torch::eye(3, R.options()).expand({R.size(0), 3, 3});
  const double ortho = (R.transpose(1, 2).matmul(R) - eye).abs().max().item<double>();
  const double det = (torch::linalg_det(R) - 1.0).abs().max().item<double>();
  return {ortho, det};
}

void ExpectRotations(const torch::Tensor& R, double tolerance, const std::string& what) {
  ASSERT_EQ(R.dim(), 3) << what;
  ASSERT_TRUE(torch::isfinite(R).all().item<bool>()) << what;
  const auto [ortho, det] = OrthonormalityErrors(R);
  EXPECT_LT(ortho, tolerance) << what;
  EXPECT_LT(det, tolerance) << what;
}

// Gradient of sum(W * SvdOrthogonalize(M)) with respect to M for a fixed random W.
torch::Tensor ProjectionGradient(const torch::Tensor& M, const torch::Tensor& W) {
  const torch::Tensor input = M.detach().clone().requires_grad_(true);
  (SvdOrthogonalize(input) * W).sum().backward();
  return input.grad();
}

// ----- SvdOrthogonalize -----

TEST(SvdOrthogonalize, RandomMatricesGiveProperRotations) {
  torch::manual_seed(1);
  const torch::Tensor M = torch::randn({256, 3, 3}, torch::kFloat64);
  ExpectRotations(SvdOrthogonalize(M), kOrthoToleranceDouble, "float64");
  ExpectRotations(SvdOrthogonalize(M.to(torch::kFloat32)), kOrthoToleranceFloat, "float32");
  EXPECT_EQ(SvdOrthogonalize(M.to(torch::kFloat32)).scalar_type(), torch::kFloat32);
}

TEST(SvdOrthogonalize, MatchesTheEigenReferenceProjection) {
  torch::manual_seed(2);
  const torch::Tensor M = torch::randn({64, 3, 3}, torch::kFloat64);
  const torch::Tensor R = SvdOrthogonalize(M);
  for (int64_t i = 0; i < M.size(0); ++i) {
    const Eigen::Matrix3d expected = geometry::ProjectToSO3(ToEigen(M[i]));
    EXPECT_LT((ToEigen(R[i]) - expected).cwiseAbs().maxCoeff(), 1e-10) << "sample " << i;
  }
}

TEST(SvdOrthogonalize, FlatRowMajorInputEqualsSquareInput) {
  torch::manual_seed(3);
  const torch::Tensor M = torch::randn({8, 3, 3}, torch::kFloat64);
  EXPECT_TRUE(torch::allclose(SvdOrthogonalize(M.reshape({8, 9})), SvdOrthogonalize(M), 0, 1e-15));
  // Row-major: element 1 of a row of 9 is M(0, 1).
  const torch::Tensor flat = Float64({3, 0, 0, 0, 2, 0, 0, 0, 1}, {1, 9});
  EXPECT_TRUE(torch::allclose(SvdOrthogonalize(flat)[0], torch::eye(3, torch::kFloat64), 0, 1e-15));
}

TEST(SvdOrthogonalize, CuratedEdgeCases) {
  core::Rng rng(4);
  const Eigen::Matrix3d R0 = RandomRotation(rng);
  const torch::Tensor R0_tensor = ToTensor(R0);
  struct Case {
    std::string name;
    torch::Tensor input;
    std::optional<torch::Tensor> expected;  // When the nearest rotation is unique.
  };
  const torch::Tensor u = Float64({1, 2, 3}, {1, 3, 1});
  const torch::Tensor v = Float64({-1, 0.5, 2}, {1, 1, 3});
  const torch::Tensor w = Float64({0, 1, -1}, {1, 3, 1});
  const torch::Tensor z = Float64({2, -1, 0.5}, {1, 1, 3});
  std::vector<Case> cases = {
      {"exact rotation", R0_tensor, R0_tensor},
      {"identity", torch::eye(3, torch::kFloat64).unsqueeze(0),
       torch::eye(3, torch::kFloat64).unsqueeze(0)},
      {"scaled rotation (all singular values equal)", 2.5 * R0_tensor, R0_tensor},
      {"two equal singular values",
       R0_tensor.matmul(Float64({2, 0, 0, 0, 2, 0, 0, 0, 0.5}, {1, 3, 3})), R0_tensor},
      {"reflection with distinct singular values", Float64({3, 0, 0, 0, 2, 0, 0, 0, -1}, {1, 3, 3}),
       torch::eye(3, torch::kFloat64).unsqueeze(0)},
      {"rotated reflection", R0_tensor.matmul(Float64({3, 0, 0, 0, -2, 0, 0, 0, 1}, {1, 3, 3})),
       R0_tensor.matmul(Float64({1, 0, 0, 0, -1, 0, 0, 0, -1}, {1, 3, 3}))},
      {"rank 2", u.matmul(v) + w.matmul(z), std::nullopt},
      {"rank 1", u.matmul(v), std::nullopt},
      {"zero matrix", torch::zeros({1, 3, 3}, torch::kFloat64), std::nullopt},
      {"pure reflection (not unique)", Float64({1, 0, 0, 0, 1, 0, 0, 0, -1}, {1, 3, 3}),
       std::nullopt},
  };
  const torch::Tensor W = torch::randn({1, 3, 3}, torch::kFloat64);
  for (const Case& c : cases) {
    const torch::Tensor R = SvdOrthogonalize(c.input);
    ExpectRotations(R, kOrthoToleranceDouble, c.name);
    if (c.expected.has_value()) {
      EXPECT_LT((R - *c.expected).abs().max().item<double>(), 1e-12) << c.name;
    }
    // Finite gradients everywhere, also where torch's own SVD backward divides by zero.
    const torch::Tensor grad = ProjectionGradient(c.input, W);
    EXPECT_TRUE(torch::isfinite(grad).all().item<bool>()) << c.name;
    // Bounded by the regularisation where the projection is not unique (see the header).
    EXPECT_LT(grad.abs().max().item<double>(), 10.0 / kSvdGradientEpsilon) << c.name;
  }
}

TEST(SvdOrthogonalize, GradientMatchesCentralDifferences) {
  // Well-conditioned random inputs, half of them with det < 0 (the u3 flip), plus inputs with
  // repeated singular values where the projection is smooth (pairwise sums stay large).
  torch::manual_seed(5);
  core::Rng rng(5);
  std::vector<torch::Tensor> inputs;
  while (inputs.size() < 24) {
    const torch::Tensor M = torch::randn({1, 3, 3}, torch::kFloat64);
    const torch::Tensor S = torch::linalg_svdvals(M);
    const double det = torch::linalg_det(M).item<double>();
    const double gap =
        det > 0 ? S[0][2].item<double>() : S[0][1].item<double>() - S[0][2].item<double>();
    if (gap > 0.3) inputs.push_back(M);  // s3 (det > 0) or s2 - s3 (det < 0) away from 0.
  }
  inputs.push_back(ToTensor(RandomRotation(rng)));
  inputs.push_back(3.0 * ToTensor(RandomRotation(rng)));
  // Central differences in float64: truncation ~h^2 = 1e-12 and rounding ~1e-16 / h = 1e-10.
  constexpr double kStep = 1e-6;
  constexpr double kTolerance = 1e-7;
  for (size_t n = 0; n < inputs.size(); ++n) {
    const torch::Tensor M = inputs[n];
    const torch::Tensor W = torch::randn({1, 3, 3}, torch::kFloat64);
    const torch::Tensor analytic = ProjectionGradient(M, W);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        torch::Tensor plus = M.clone(), minus = M.clone();
        plus[0][r][c] += kStep;
        minus[0][r][c] -= kStep;
        const double numeric = ((SvdOrthogonalize(plus) * W).sum().item<double>() -
                                (SvdOrthogonalize(minus) * W).sum().item<double>()) /
                               (2 * kStep);
        EXPECT_NEAR(analytic[0][r][c].item<double>(), numeric, kTolerance)
            << "input " << n << " entry (" << r << ", " << c << ")";
      }
    }
  }
}

TEST(SvdOrthogonalize, RejectsBadInputs) {
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([] {
                SvdOrthogonalize(torch::zeros({2, 8}));
              }),
              HasSubstr("[2, 8]"));
  EXPECT_THROW(SvdOrthogonalize(torch::zeros({2, 3, 3}, torch::kInt32)), std::invalid_argument);
  EXPECT_THROW(SvdOrthogonalize(torch::zeros({3, 3})), std::invalid_argument);
  torch::Tensor nan = torch::eye(3).unsqueeze(0).clone();
  nan[0][1][1] = std::nan("");
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] { SvdOrthogonalize(nan); }),
              HasSubstr("NaN or infinite"));
}

// ----- geodesic angles and loss -----

torch::Tensor RotationX(double angle) {
  return Float64(
      {1, 0, 0, 0, std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle)},
      {1, 3, 3});
}

TEST(GeodesicAngles, ZeroForEqualAndPiForOpposite) {
  core::Rng rng(6);
  const torch::Tensor R = RandomRotations(16, rng);
  // kGeodesicEpsilon biases a zero angle to eps / 2; rounding of R^T R adds ~1e-15.
  EXPECT_LT(GeodesicAngles(R, R).max().item<double>(), 1e-8);
  EXPECT_LT(GeodesicLoss(R, R).item<double>(), 1e-8);
  const torch::Tensor opposite = R.matmul(RotationX(kPi));
  EXPECT_NEAR(GeodesicAngles(R, opposite).min().item<double>(), kPi, 1e-7);
  EXPECT_NEAR(GeodesicLoss(R, opposite).item<double>(), kPi, 1e-7);
  // Float32 keeps about 1e-3 rad at both ends (sqrt of the rounding of R^T R at pi).
  EXPECT_NEAR(GeodesicLoss(R.to(torch::kFloat32), opposite.to(torch::kFloat32)).item<double>(), kPi,
              1e-3);
}

TEST(GeodesicAngles, MatchesTheGeometryModule) {
  core::Rng rng(7);
  const torch::Tensor A = RandomRotations(64, rng);
  const torch::Tensor B = RandomRotations(64, rng);
  const torch::Tensor angles = GeodesicAngles(A, B);
  ASSERT_EQ(angles.sizes(), (std::vector<int64_t>{64}));
  for (int64_t i = 0; i < 64; ++i) {
    EXPECT_NEAR(angles[i].item<double>(), geometry::GeodesicAngle(ToEigen(A[i]), ToEigen(B[i])),
                1e-12);
  }
  EXPECT_NEAR(GeodesicLoss(A, B).item<double>(), angles.mean().item<double>(), 1e-15);
}

TEST(GeodesicAngles, SmallAndLargeAnglesAreAccurate) {
  for (const double angle : {1e-6, 1e-3, 0.5, 2.0, kPi - 1e-3, kPi - 1e-6}) {
    EXPECT_NEAR(GeodesicAngles(torch::eye(3, torch::kFloat64).unsqueeze(0), RotationX(angle))
                    .item<double>(),
                angle, 1e-9)
        << angle;
  }
}

TEST(GeodesicAngles, GradientsAreFiniteNearZeroAndPi) {
  core::Rng rng(8);
  const torch::Tensor R_gt = RandomRotations(1, rng);
  for (const double angle : {0.0, 1e-9, 1e-4, kPi - 1e-4, kPi - 1e-9, kPi}) {
    for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
      const torch::Tensor R_pred =
          R_gt.matmul(RotationX(angle)).to(dtype).detach().requires_grad_(true);
      GeodesicLoss(R_pred, R_gt.to(dtype)).backward();
      EXPECT_TRUE(torch::isfinite(R_pred.grad()).all().item<bool>()) << angle << " " << dtype;
      // The angle's gradient with respect to the matrix entries is at most ~1 in size.
      EXPECT_LT(R_pred.grad().abs().max().item<double>(), 2.0) << angle << " " << dtype;
    }
  }
}

TEST(GeodesicAngles, GradientMatchesCentralDifferences) {
  core::Rng rng(9);
  constexpr double kStep = 1e-6;
  constexpr double kTolerance = 1e-7;  // As for the SVD layer: float64 central differences.
  for (const double angle : {0.3, 1.5, 2.8}) {
    const torch::Tensor R_gt = RandomRotations(1, rng);
    const torch::Tensor S = RandomRotations(1, rng);  // Turns the x axis into a random axis.
    const torch::Tensor R_pred = R_gt.matmul(S).matmul(RotationX(angle)).matmul(S.transpose(1, 2));
    const torch::Tensor input = R_pred.clone().requires_grad_(true);
    GeodesicLoss(input, R_gt).backward();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        torch::Tensor plus = R_pred.clone(), minus = R_pred.clone();
        plus[0][r][c] += kStep;
        minus[0][r][c] -= kStep;
        const double numeric =
            (GeodesicLoss(plus, R_gt).item<double>() - GeodesicLoss(minus, R_gt).item<double>()) /
            (2 * kStep);
        EXPECT_NEAR(input.grad()[0][r][c].item<double>(), numeric, kTolerance);
      }
    }
  }
}

TEST(GeodesicAngles, RejectsMismatchedInputs) {
  const torch::Tensor R = torch::eye(3).unsqueeze(0);
  EXPECT_THAT(LearnMessageOf<std::invalid_argument>([&] {
                GeodesicAngles(R, torch::eye(3).expand({2, 3, 3}));
              }),
              HasSubstr("same shape"));
  EXPECT_THROW(GeodesicAngles(R, R.to(torch::kFloat64)), std::invalid_argument);
  EXPECT_THROW(GeodesicAngles(torch::zeros({1, 9}), R), std::invalid_argument);
  EXPECT_THROW(GeodesicLoss(torch::zeros({0, 3, 3}), torch::zeros({0, 3, 3})),
               std::invalid_argument);
}

// ----- end to end -----

TEST(RotationRegression, TinyResNetOverfitsAFixedBatch) {
  // The APE rotation branch in miniature: ResNet-18 at width 8 regresses 9 numbers per image,
  // the SVD layer makes them a rotation, the geodesic loss compares it with the target.
  TorchConfig torch_config;
  torch_config.device = "auto";  // CUDA where present: the same bar must hold.
  torch_config.seed = 10;
  // One thread: ctest runs tests side by side on our two shared cores, where OpenMP's
  // spinning workers slow a two-thread run down tenfold; one thread also fixes the summation
  // order, so the step count below is the same on every machine of the same build.
  torch_config.threads = 1;
  const TorchRuntime runtime = SetUpTorch(torch_config);
  core::Rng rng(10);
  const torch::Tensor targets = RandomRotations(8, rng).to(runtime.device, torch::kFloat32);
  const torch::Tensor images = torch::randn({8, 3, 32, 32}).to(runtime.device);
  ResNetConfig config;
  config.depth = 18;
  config.base_width = 8;
  config.num_outputs = 9;
  ResNet net(config);
  net->to(runtime.device);
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(3e-3));
  // The brief's bar: below 0.05 rad (2.9 deg) within a few hundred steps.
  constexpr double kTargetLossRad = 0.05;
  constexpr int kMaxSteps = 400;
  double loss_value = kPi;
  double initial_loss = 0;
  int steps = 0;
  while (steps < kMaxSteps && loss_value >= kTargetLossRad) {
    optimizer.zero_grad();
    const torch::Tensor loss = GeodesicLoss(SvdOrthogonalize(net->forward(images)), targets);
    loss.backward();
    optimizer.step();
    loss_value = loss.item<double>();
    ASSERT_TRUE(std::isfinite(loss_value)) << "step " << steps;
    if (steps == 0) initial_loss = loss_value;
    ++steps;
  }
  RecordProperty("steps", steps);
  // Random outputs against random rotations start near the mean angle of ~2.1 rad.
  EXPECT_GT(initial_loss, 1.0);
  EXPECT_LT(loss_value, kTargetLossRad) << "after " << steps << " steps";
}

}  // namespace
}  // namespace graspose::learn
