// The unfolding episode (unfold_episode.h) in the cloth world: the planner's decisions for each
// corner type, determinism for a seed, bad configs, and whole episodes with the exact labels.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <nlohmann/json.hpp>
#include <vector>

#include "graspose/cloth/unfold/unfold_episode.h"
#include "support/common/error_messages.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

LateralCorner Corner(Side side, CornerType type) {
  LateralCorner corner;
  corner.side = side;
  corner.type = type;
  corner.pixel = side == Side::kLeft ? cv::Point(100, 200) : cv::Point(300, 200);
  if (type == CornerType::kForwardVisible) corner.corner_pixel = corner.pixel + cv::Point(30, 5);
  if (type == CornerType::kForwardHidden || type == CornerType::kHem)
    corner.hem_path = {corner.pixel, corner.pixel + cv::Point(10, 10),
                       corner.pixel + cv::Point(20, 30)};
  return corner;
}

TEST(UnfoldPlannerTest, EachCornerTypeHasItsAction) {
  // Fig. 4.12c-e and the shake; the other side unknown.
  struct Case {
    CornerType type;
    UnfoldAction action;
  };
  for (const Case& c : {Case{CornerType::kReal, UnfoldAction::kGrasp},
                        Case{CornerType::kForwardVisible, UnfoldAction::kGrasp},
                        Case{CornerType::kForwardHidden, UnfoldAction::kFollowEdge},
                        Case{CornerType::kHem, UnfoldAction::kFollowEdge},
                        Case{CornerType::kFoldedBackward, UnfoldAction::kRotate},
                        Case{CornerType::kUnknown, UnfoldAction::kShake}}) {
    const PlannedAction plan =
        PlanUnfoldAction({Corner(Side::kLeft, CornerType::kUnknown), Corner(Side::kRight, c.type)});
    EXPECT_EQ(plan.action, c.action) << CornerTypeName(c.type);
    if (c.action == UnfoldAction::kGrasp || c.action == UnfoldAction::kFollowEdge) {
      EXPECT_EQ(plan.side, Side::kRight);
    }
  }
}

TEST(UnfoldPlannerTest, GraspsTheVisibleCornerAndFollowsTheTracedHem) {
  const LateralCorner visible = Corner(Side::kLeft, CornerType::kForwardVisible);
  const PlannedAction grasp =
      PlanUnfoldAction({visible, Corner(Side::kRight, CornerType::kFoldedBackward)});
  EXPECT_EQ(grasp.grasp_pixel, *visible.corner_pixel);
  const LateralCorner hidden = Corner(Side::kRight, CornerType::kForwardHidden);
  const PlannedAction follow =
      PlanUnfoldAction({Corner(Side::kLeft, CornerType::kFoldedBackward), hidden});
  EXPECT_EQ(follow.action, UnfoldAction::kFollowEdge);
  EXPECT_EQ(follow.hem_path, hidden.hem_path);
}

TEST(UnfoldPlannerTest, ARealCornerWinsOverAFold) {
  const PlannedAction plan = PlanUnfoldAction(
      {Corner(Side::kLeft, CornerType::kForwardHidden), Corner(Side::kRight, CornerType::kReal)});
  EXPECT_EQ(plan.action, UnfoldAction::kGrasp);
  EXPECT_EQ(plan.side, Side::kRight);
  const PlannedAction tie = PlanUnfoldAction(
      {Corner(Side::kLeft, CornerType::kReal), Corner(Side::kRight, CornerType::kReal)});
  EXPECT_EQ(tie.side, Side::kLeft);
}

// The cloth held by corners `a` and `b` (CornerIndices positions), `apart_m` apart, settled.
SpreadState HoldAndSettle(int a, int b, double apart_m) {
  ClothWorldConfig config;
  ClothWorld world(config);
  const std::array<int, 4> corners = world.CornerIndices();
  const Eigen::Vector3d hold(config.hold_position_m[0], config.hold_position_m[1],
                             config.hold_position_m[2]);
  world.Grasp(Gripper::kHolder, corners[a]);
  world.Grasp(Gripper::kFree, corners[b]);
  world.MoveGripper(Gripper::kHolder, geometry::RigidTransform(Eigen::Matrix3d::Identity(), hold));
  world.MoveGripper(Gripper::kFree,
                    geometry::RigidTransform(Eigen::Matrix3d::Identity(),
                                             hold + Eigen::Vector3d(apart_m, 0.0, 0.0)));
  world.Settle(2.0);
  return EvaluateSpread(world, ClothStateConfig{});
}

TEST(ClothStateTest, SpreadNeedsTwoConsecutiveCornersHeldOpen) {
  // Hanging open from the top side: spread (measured: hull / area 0.95).
  const SpreadState open = HoldAndSettle(0, 1, 0.41);
  EXPECT_TRUE(open.consecutive);
  EXPECT_GT(open.area_ratio, 0.8);
  EXPECT_TRUE(open.spread);
  // The same corners bunched together: the cloth hangs folded (measured 0.26).
  const SpreadState bunched = HoldAndSettle(0, 1, 0.08);
  EXPECT_TRUE(bunched.consecutive);
  EXPECT_LT(bunched.area_ratio, 0.6);
  EXPECT_FALSE(bunched.spread);
  // Opposite corners: not consecutive, whatever the area.
  const SpreadState diagonal = HoldAndSettle(0, 2, 0.5);
  EXPECT_FALSE(diagonal.consecutive);
  EXPECT_FALSE(diagonal.spread);
  EXPECT_EQ(diagonal.holder_corner, 0);
  EXPECT_EQ(diagonal.free_corner, 2);
}

TEST(UnfoldEpisodeTest, AnEpisodeIsDeterministicForASeed) {
  UnfoldConfig config;
  config.max_actions = 2;
  config.keep_frames = false;
  config.initial_settle_s = 1.0;
  config.action_settle_s = 0.5;
  nlohmann::json first =
      ToJson(RunUnfoldEpisode(config, UnfoldPerception::kExactLabels, nullptr, 7));
  nlohmann::json second =
      ToJson(RunUnfoldEpisode(config, UnfoldPerception::kExactLabels, nullptr, 7));
  first.erase("wall_s");
  second.erase("wall_s");
  EXPECT_EQ(first, second);
  EXPECT_GE(first.at("steps").size(), 1u);
}

// Follow-Edge in the world: the pinch walks the border loop one neighbour at a time in one
// direction, from the hem particle it took to a corner (or to the arm's reach).
TEST(UnfoldEpisodeTest, FollowEdgeSlidesAlongTheHemToACorner) {
  UnfoldConfig config;
  config.max_actions = 1;
  config.keep_frames = false;
  const ClothWorld world(config.world);
  const std::vector<int> loop = world.BorderLoop();
  const std::array<int, 4> corners = world.CornerIndices();
  const int n = static_cast<int>(loop.size());
  const auto position = [&](int particle) {
    return static_cast<int>(std::find(loop.begin(), loop.end(), particle) - loop.begin());
  };
  // Seeds whose first action is a Follow-Edge with the exact labels (seed 19 and 23 in the
  // 100-episode run of BENCHMARKS); the test fails if none of them is.
  int followed = 0;
  for (const uint64_t seed : {19, 23, 1, 11, 12}) {
    if (followed > 0) break;  // one checked Follow-Edge is enough (an episode costs ~20 s)
    const UnfoldEpisode episode =
        RunUnfoldEpisode(config, UnfoldPerception::kExactLabels, nullptr, seed);
    for (const UnfoldStep& step : episode.steps) {
      if (step.action != UnfoldAction::kFollowEdge || step.slide_path.size() < 2) continue;
      ++followed;
      const int direction =
          (position(step.slide_path[1]) - position(step.slide_path[0]) + n) % n == 1 ? 1 : -1;
      for (size_t i = 0; i + 1 < step.slide_path.size(); ++i) {
        const int from = position(step.slide_path[i]);
        const int to = position(step.slide_path[i + 1]);
        ASSERT_LT(from, n);
        ASSERT_LT(to, n);
        EXPECT_EQ((to - from + n) % n, direction == 1 ? 1 : n - 1)
            << "seed " << seed << ": particles " << step.slide_path[i] << " -> "
            << step.slide_path[i + 1] << " are not neighbours on the hem";
      }
      // It stops at the first corner after the start (or earlier only when out of reach).
      const auto is_corner = [&](int particle) {
        return std::find(corners.begin(), corners.end(), particle) != corners.end();
      };
      for (size_t i = 1; i + 1 < step.slide_path.size(); ++i) {
        EXPECT_FALSE(is_corner(step.slide_path[i])) << "seed " << seed << " passed a corner";
      }
      if (step.note != "unreachable") EXPECT_TRUE(is_corner(step.slide_path.back())) << step.note;
      EXPECT_EQ(step.free_particle, step.slide_path.back());
    }
  }
  EXPECT_GE(followed, 1) << "no Follow-Edge in the first action of seeds 19, 23, 1, 11, 12";
}

TEST(UnfoldEpisodeTest, BadConfigsNameTheValue) {
  UnfoldConfig zero;
  zero.max_actions = 0;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { RunUnfoldEpisode(zero, UnfoldPerception::kExactLabels, nullptr, 1); }),
              HasSubstr("max_actions (0) must be in [1, 200]"));
  UnfoldConfig far;
  far.free_reach_m = 0.2;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { RunUnfoldEpisode(far, UnfoldPerception::kExactLabels, nullptr, 1); }),
              HasSubstr("beyond its reach free_reach_m (0.2): an unreachable gripper pose"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] {
                RunUnfoldEpisode(UnfoldConfig{}, UnfoldPerception::kClassifier, nullptr, 1);
              }),
              HasSubstr("needs an edge model"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseUnfoldPerception("colour"); }),
              HasSubstr("\"colour\" is not one of: classifier, exact, extreme"));
}

}  // namespace
}  // namespace graspose::cloth
