// Lateral corner types (corner_types.h) on synthetic edge maps of every case of thesis
// Fig. 4.6: a hanging diamond whose outline and inner edges are drawn with the classes of each
// case, and the lateral points typed from them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/cloth/corners/corner_types.h"
#include "support/common/error_messages.h"

namespace graspose::cloth {
namespace {

using ::testing::HasSubstr;
using testing::MessageOf;

constexpr uint8_t kFold = 1;
constexpr uint8_t kPhysical = 2;

// A cloth hung by its top corner: a diamond, top (200, 40), left (100, 160), bottom (200, 300),
// right (300, 160). `left_upper` etc. are the classes of its four sides.
struct Diamond {
  cv::Mat band = cv::Mat::zeros(340, 400, CV_8UC1);
  cv::Mat labels = cv::Mat::zeros(340, 400, CV_8UC1);
  cv::Point top{200, 40}, left{100, 160}, bottom{200, 300}, right{300, 160};

  Diamond(uint8_t left_upper, uint8_t left_lower, uint8_t right_upper, uint8_t right_lower) {
    const std::vector<cv::Point> polygon = {top, left, bottom, right};
    cv::fillPoly(band, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255));
    cv::line(labels, top, left, cv::Scalar(left_upper), 1);
    cv::line(labels, left, bottom, cv::Scalar(left_lower), 1);
    cv::line(labels, top, right, cv::Scalar(right_upper), 1);
    cv::line(labels, right, bottom, cv::Scalar(right_lower), 1);
  }
  std::array<LateralCorner, 2> Type() const {
    return TypeLateralCorners(band, labels, CornerTypingConfig{});
  }
};

TEST(CornerTypesTest, TwoPhysicalEdgesMakeARealCorner) {
  // Fig. 4.6a, right corner; both sides here.
  const Diamond cloth(kPhysical, kPhysical, kPhysical, kPhysical);
  const std::array<LateralCorner, 2> corners = cloth.Type();
  EXPECT_EQ(corners[0].side, Side::kLeft);
  EXPECT_EQ(corners[0].pixel, cloth.left);
  EXPECT_EQ(corners[1].pixel, cloth.right);
  for (const LateralCorner& corner : corners) {
    EXPECT_EQ(corner.type, CornerType::kReal) << SideName(corner.side);
    EXPECT_EQ(corner.edges.size(), 2u);
    EXPECT_EQ(corner.GraspPixel(), corner.pixel);
  }
}

TEST(CornerTypesTest, AFoldEdgeMakesABackwardFold) {
  // Fig. 4.6a-c, left corner: the outline leaves the point as a fold on one side (or both:
  // Fig. 4.6f).
  const Diamond one(kFold, kPhysical, kPhysical, kFold);
  EXPECT_EQ(one.Type()[0].type, CornerType::kFoldedBackward);
  EXPECT_EQ(one.Type()[1].type, CornerType::kFoldedBackward);
  const Diamond both(kFold, kFold, kPhysical, kPhysical);
  EXPECT_EQ(both.Type()[0].type, CornerType::kFoldedBackward);
  EXPECT_EQ(both.Type()[1].type, CornerType::kReal);
}

TEST(CornerTypesTest, AThirdPhysicalEdgeInsideIsAForwardFold) {
  // Fig. 4.6c-e: the flap's hem runs inwards from the point and disappears (hidden corner).
  Diamond hidden(kFold, kPhysical, kPhysical, kPhysical);
  cv::line(hidden.labels, hidden.left, hidden.left + cv::Point(60, 10), cv::Scalar(kPhysical), 1);
  const LateralCorner left = hidden.Type()[0];
  EXPECT_EQ(left.type, CornerType::kForwardHidden);
  EXPECT_EQ(left.edges.size(), 3u);
  ASSERT_GT(left.hem_path.size(), 40u);
  EXPECT_EQ(left.hem_path.front(), hidden.left);
  EXPECT_NEAR(left.hem_path.back().x, hidden.left.x + 60, 2);
  EXPECT_FALSE(left.corner_pixel.has_value());

  // Fig. 4.6b: the flap's hem turns at its corner, which is in view.
  Diamond visible(kFold, kPhysical, kPhysical, kPhysical);
  const cv::Point turn = visible.left + cv::Point(40, 0);
  cv::line(visible.labels, visible.left, turn, cv::Scalar(kPhysical), 1);
  cv::line(visible.labels, turn, turn + cv::Point(0, 40), cv::Scalar(kPhysical), 1);
  const LateralCorner seen = visible.Type()[0];
  EXPECT_EQ(seen.type, CornerType::kForwardVisible);
  ASSERT_TRUE(seen.corner_pixel.has_value());
  EXPECT_LE(cv::norm(*seen.corner_pixel - turn), 3.0);
  EXPECT_EQ(seen.GraspPixel(), *seen.corner_pixel);
}

TEST(CornerTypesTest, AStraightPhysicalSideIsTheHem) {
  // The extreme point on a vertical side (a drooping corner below it): traced downwards.
  cv::Mat band = cv::Mat::zeros(300, 300, CV_8UC1);
  cv::Mat labels = cv::Mat::zeros(300, 300, CV_8UC1);
  const std::vector<cv::Point> polygon = {{150, 20}, {80, 100}, {80, 200}, {150, 280}, {220, 150}};
  cv::fillPoly(band, std::vector<std::vector<cv::Point>>{polygon}, cv::Scalar(255));
  cv::polylines(labels, std::vector<std::vector<cv::Point>>{polygon}, true, cv::Scalar(kPhysical),
                1);
  const LateralCorner left = TypeLateralCorners(band, labels, CornerTypingConfig{})[0];
  EXPECT_EQ(left.pixel, cv::Point(80, 150));
  EXPECT_EQ(left.type, CornerType::kHem);
  ASSERT_GT(left.hem_path.size(), 20u);
  EXPECT_GT(left.hem_path.back().y, left.pixel.y + 15);
}

TEST(CornerTypesTest, NoEdgesIsUnknown) {
  Diamond cloth(kPhysical, kPhysical, kPhysical, kPhysical);
  cloth.labels.setTo(0);
  const std::array<LateralCorner, 2> corners = cloth.Type();
  EXPECT_EQ(corners[0].type, CornerType::kUnknown);
  EXPECT_EQ(corners[1].type, CornerType::kUnknown);
}

TEST(CornerTypesTest, TheLargestPartIsTheCloth) {
  // A speck (the free gripper) further left than the cloth does not move the left point.
  Diamond cloth(kPhysical, kPhysical, kPhysical, kPhysical);
  cv::circle(cloth.band, cv::Point(30, 160), 5, cv::Scalar(255), cv::FILLED);
  EXPECT_EQ(LateralExtremes(cloth.band)[0], cloth.left);
}

TEST(CornerTypesTest, EdgeLabelImageDrawsTheDecisions) {
  const cv::Mat labels = EdgeLabelImage(cv::Size(4, 3), {{0, 0}, {3, 2}}, {1, 0});
  EXPECT_EQ(labels.at<uint8_t>(0, 0), kPhysical);
  EXPECT_EQ(labels.at<uint8_t>(2, 3), kFold);
  EXPECT_EQ(cv::countNonZero(labels), 2);
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                EdgeLabelImage(cv::Size(4, 3), {{0, 0}}, {});
              }),
              HasSubstr("1 pixels but 0 decisions"));
}

TEST(CornerTypesTest, JsonNamesTheType) {
  const Diamond cloth(kFold, kPhysical, kPhysical, kPhysical);
  const nlohmann::json json = ToJson(cloth.Type()[0]);
  EXPECT_EQ(json.at("type"), "backward");
  EXPECT_EQ(json.at("side"), "left");
  EXPECT_EQ(json.at("pixel"), nlohmann::json({100, 160}));
  EXPECT_EQ(json.at("edges").size(), 2u);
}

TEST(CornerTypesTest, BadInputNamesTheProblem) {
  const Diamond cloth(kPhysical, kPhysical, kPhysical, kPhysical);
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { TypeLateralCorners(cloth.band, cv::Mat::zeros(10, 10, CV_8UC1), {}); }),
              HasSubstr("labels must be CV_8UC1 of the band's size (400 x 340), not 10 x 10"));
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { TypeLateralCorners(cv::Mat::zeros(340, 400, CV_8UC1), cloth.labels, {}); }),
              HasSubstr("the band is empty"));
  CornerTypingConfig config;
  config.inner_radius_px = 20;
  EXPECT_THAT(MessageOf<std::invalid_argument>(
                  [&] { TypeLateralCorners(cloth.band, cloth.labels, config); }),
              HasSubstr("radii (20, 16)"));
}

}  // namespace
}  // namespace graspose::cloth
