#include "worker/frontend/feature_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "common/random.hpp"

namespace galimo {
namespace {

// Smooth random texture (blurred seeded noise), rich in corners.
cv::Mat Texture(cv::Size size, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat noise(size, CV_32F);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) noise.at<float>(r, c) = float(rng.Uniform(0, 255));
  }
  cv::Mat blurred;
  cv::GaussianBlur(noise, blurred, cv::Size(0, 0), 2.0);
  cv::Mat out;
  cv::normalize(blurred, out, 0, 255, cv::NORM_MINMAX, CV_8U);
  return out;
}

cv::Mat Shift(const cv::Mat& image, double du, double dv) {
  const cv::Mat warp = (cv::Mat_<double>(2, 3) << 1, 0, du, 0, 1, dv);
  cv::Mat out;
  cv::warpAffine(image, out, warp, image.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return out;
}

TEST(TrackerOptions, DefaultsValidAndBadFieldNamed) {
  std::string why;
  EXPECT_TRUE(TrackerOptions{}.IsValid(&why)) << why;
  TrackerOptions bad;
  bad.lk_window_px = 14;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("lk_window_px"), std::string::npos);
}

TEST(FeatureTracker, SubpixelShiftIsRecoveredWithStableIds) {
  const cv::Mat base = Texture(cv::Size(640, 360), 1);
  FeatureTracker tracker{TrackerOptions{}};
  const TrackerStep first = tracker.Track(base);
  EXPECT_TRUE(first.current.empty());
  const TrackerStep second = tracker.Track(Shift(base, 2.3, -1.6));
  ASSERT_GT(second.current.size(), 500u);
  ASSERT_EQ(second.newborn_previous.size(), second.current.size());
  std::vector<double> errors;
  for (std::size_t i = 0; i < second.current.size(); ++i) {
    const TrackedPoint& now = second.current[i];
    const TrackedPoint& before = second.newborn_previous[i];
    ASSERT_EQ(now.track_id, before.track_id);
    if (i > 0) ASSERT_GT(now.track_id, second.current[i - 1].track_id);
    errors.push_back(std::hypot(now.u - before.u - 2.3, now.v - before.v + 1.6));
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.05);
  EXPECT_LT(errors[errors.size() * 95 / 100], 0.2);

  // The next step extends the same tracks (same ids) and only adds new ones with larger ids.
  const TrackerStep third = tracker.Track(Shift(base, 4.6, -3.2));
  std::set<std::uint64_t> before_ids;
  for (const TrackedPoint& p : second.current) before_ids.insert(p.track_id);
  int extended = 0;
  for (const TrackedPoint& p : third.current) {
    if (before_ids.count(p.track_id)) ++extended;
    else EXPECT_GT(p.track_id, *before_ids.rbegin());
  }
  EXPECT_GT(extended, 0.9 * second.current.size());
}

TEST(FeatureTracker, TracksEndAtTheirFirstMissAndIdsAreNeverReused) {
  const cv::Mat base = Texture(cv::Size(640, 360), 2);
  FeatureTracker tracker{TrackerOptions{}};
  tracker.Track(base);
  const TrackerStep second = tracker.Track(Shift(base, 1.0, 0.0));
  // Replace the right half by unrelated texture: the tracks there are lost.
  cv::Mat changed = Shift(base, 2.0, 0.0);
  Texture(cv::Size(320, 360), 99).copyTo(changed(cv::Rect(320, 0, 320, 360)));
  const TrackerStep third = tracker.Track(changed);
  std::set<std::uint64_t> alive;
  for (const TrackedPoint& p : third.current) alive.insert(p.track_id);
  int lost_right = 0, lost_left = 0;
  for (const TrackedPoint& p : second.current) {
    if (alive.count(p.track_id)) continue;
    if (p.u > 340) ++lost_right;
    if (p.u < 300) ++lost_left;
  }
  EXPECT_GT(lost_right, 100);
  EXPECT_LT(lost_left, 0.1 * lost_right);
  // Back to the original texture: the lost ids do not come back.
  const TrackerStep fourth = tracker.Track(Shift(base, 3.0, 0.0));
  for (const TrackedPoint& p : fourth.current) {
    const bool was_in_second = std::any_of(second.current.begin(), second.current.end(),
                                           [&](const TrackedPoint& q) { return q.track_id == p.track_id; });
    if (was_in_second) EXPECT_TRUE(alive.count(p.track_id)) << p.track_id;
  }
}

TEST(FeatureTracker, IsDeterministic) {
  const cv::Mat base = Texture(cv::Size(400, 300), 3);
  auto run = [&] {
    FeatureTracker tracker{TrackerOptions{}};
    std::vector<TrackedPoint> all;
    for (int k = 0; k < 4; ++k) {
      const TrackerStep step = tracker.Track(Shift(base, 1.7 * k, 0.4 * k));
      all.insert(all.end(), step.current.begin(), step.current.end());
    }
    return all;
  };
  const auto a = run();
  const auto b = run();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].track_id, b[i].track_id);
    EXPECT_EQ(a[i].u, b[i].u);
    EXPECT_EQ(a[i].v, b[i].v);
  }
}

TEST(FlowConsistency, RejectsAPointWhoseFlowDisagreesWithItsNeighbours) {
  std::vector<cv::Point2f> prev, cur;
  for (int r = 0; r < 8; ++r) {
    for (int c = 0; c < 8; ++c) {
      prev.emplace_back(20.f + 10 * c, 20.f + 10 * r);
      cur.emplace_back(prev.back() + cv::Point2f(3.0f, 1.0f));
    }
  }
  const int outlier = 3 * 8 + 4;
  cur[outlier] = prev[outlier] + cv::Point2f(3.0f + 5.0f, 1.0f);  // 5 px off in L1
  const std::vector<bool> keep = FilterByFlowConsistency(prev, cur, 200, 200, 4.0, 4);
  EXPECT_FALSE(keep[outlier]);
  int kept = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) kept += keep[i];
  // Interior points have >= 4 agreeing neighbours even next to the outlier; corner points of the
  // grid have 2 or 3 Delaunay edges only.
  EXPECT_GE(kept, 56);
  EXPECT_FALSE(keep[0]);
  // Just under the tolerance (3.9 px L1) the same point is kept.
  cur[outlier] = prev[outlier] + cv::Point2f(3.0f + 3.9f, 1.0f);
  EXPECT_TRUE(FilterByFlowConsistency(prev, cur, 200, 200, 4.0, 4)[outlier]);
}

}  // namespace
}  // namespace galimo
