#include "worker/frontend/semantic_labels.hpp"

#include <gtest/gtest.h>

namespace galimo {
namespace {

TEST(DilateLabels, GrowsDynamicClassesBy8PxInA17x17Square) {
  cv::Mat labels(60, 60, CV_8U, cv::Scalar(7));  // road
  labels.at<std::uint8_t>(30, 30) = 26;          // one car pixel
  labels.at<std::uint8_t>(10, 50) = 21;          // vegetation: not dilated
  const cv::Mat out = DilateLabels(labels, LabelOptions{});
  for (int r = 0; r < 60; ++r) {
    for (int c = 0; c < 60; ++c) {
      const bool inside = std::abs(r - 30) <= 8 && std::abs(c - 30) <= 8;
      if (inside) EXPECT_EQ(out.at<std::uint8_t>(r, c), 26) << r << "," << c;
    }
  }
  EXPECT_EQ(out.at<std::uint8_t>(30, 39), 7);
  EXPECT_EQ(out.at<std::uint8_t>(21, 30), 7);
  EXPECT_EQ(out.at<std::uint8_t>(10, 50), 21);
  EXPECT_EQ(out.at<std::uint8_t>(10, 49), 7);
}

TEST(DilateLabels, LargerIdWinsWhereGrownAreasOverlapAndClassZeroGrows) {
  cv::Mat labels(40, 80, CV_8U, cv::Scalar(7));
  labels.at<std::uint8_t>(20, 30) = 24;  // person
  labels.at<std::uint8_t>(20, 40) = 26;  // car, 10 px to the right
  labels.at<std::uint8_t>(5, 70) = 0;    // unlabeled
  const cv::Mat out = DilateLabels(labels, LabelOptions{});
  EXPECT_EQ(out.at<std::uint8_t>(20, 35), 26);  // both grown areas: painted last (larger id) wins
  EXPECT_EQ(out.at<std::uint8_t>(20, 32), 26);  // the car's area reaches 8 px left
  EXPECT_EQ(out.at<std::uint8_t>(20, 31), 24);
  EXPECT_EQ(out.at<std::uint8_t>(20, 22), 24);
  EXPECT_EQ(out.at<std::uint8_t>(20, 21), 7);
  EXPECT_EQ(out.at<std::uint8_t>(5, 63), 0);
  EXPECT_EQ(out.at<std::uint8_t>(5, 61), 7);
}

TEST(VoteLabel, CentredThreeByThreeMajorityWithSmallerIdOnTies) {
  cv::Mat labels(10, 10, CV_8U, cv::Scalar(7));
  // Column 4 and 5 are 21 in rows 3..5; window centred on (5, 4) covers columns 4..6.
  for (int r = 3; r <= 5; ++r) {
    labels.at<std::uint8_t>(r, 4) = 21;
    labels.at<std::uint8_t>(r, 5) = 21;
  }
  EXPECT_EQ(VoteLabel(labels, 5.0f, 4.0f, 3), 21);  // 6 of 9
  // The original's 2x2 window [x-1, x+1) x [y-1, y+1) at (6, 4) would see columns 5..6: 21 twice
  // and 7 twice; the centred window sees columns 5..7: 7 wins 6 to 3.
  EXPECT_EQ(VoteLabel(labels, 6.0f, 4.0f, 3), 7);
  // Nearest pixel: 5.4 rounds to 5, 5.6 to 6.
  EXPECT_EQ(VoteLabel(labels, 5.4f, 4.0f, 3), 21);
  EXPECT_EQ(VoteLabel(labels, 5.6f, 4.0f, 3), 7);
  // Tie in a clipped corner window (2x2 inside the image): 2 x 3 and 2 x 8 -> 3.
  labels.at<std::uint8_t>(0, 0) = 8;
  labels.at<std::uint8_t>(0, 1) = 3;
  labels.at<std::uint8_t>(1, 0) = 3;
  labels.at<std::uint8_t>(1, 1) = 8;
  EXPECT_EQ(VoteLabel(labels, 0.0f, 0.0f, 3), 3);
}

TEST(LabelOptions, RejectsEvenWindow) {
  LabelOptions options;
  options.vote_window_px = 2;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("vote_window_px"), std::string::npos);
}

}  // namespace
}  // namespace galimo
