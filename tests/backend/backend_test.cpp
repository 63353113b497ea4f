// The pure backend on a simulated scene with known truth: accuracy, determinism, one pose per
// frame, divergence handling, parameter sensitivity, bad input.

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "tests/backend/simulated_scene.hpp"
#include "worker/backend/backend.hpp"

namespace galimo {
namespace {

using testing::SceneOptions;
using testing::SegmentDriftPct;
using testing::SimulatedScene;
using testing::SimulateScene;

// One scene shared by the tests (simulation is deterministic; building it once saves time).
const SimulatedScene& Scene() {
  static const SimulatedScene scene = SimulateScene(SceneOptions{});
  return scene;
}

const BackendResult& StockRun() {
  static const BackendResult result = RunBackend(Scene().tracks, LimoParams{});
  return result;
}

double RotationErrorDegPerM(const Trajectory& gt, const Trajectory& est) {
  const Eigen::Isometry3d delta = (est.front().inverse() * est.back()).inverse() *
                                  (gt.front().inverse() * gt.back());
  const double length = (gt.back().translation() - gt.front().translation()).norm();
  return Eigen::AngleAxisd(delta.linear()).angle() * 180.0 / M_PI / length;
}

TEST(BackendTest, StockParametersTrackTheSimulatedScene) {
  const BackendResult& result = StockRun();
  ASSERT_EQ(result.status, BackendStatus::kOk) << result.message;
  const double online = SegmentDriftPct(Scene().ground_truth, result.online_poses, 50.0);
  const double refined = SegmentDriftPct(Scene().ground_truth, result.refined_poses, 50.0);
  RecordProperty("online_drift_pct", std::to_string(online));
  std::printf("simulated scene drift: online %.3f %%, refined %.3f %%, keyframes %zu, BAs %d, "
              "iterations/BA %.1f, selected/BA %.0f, trimmed/BA %.0f\n",
              online, refined, result.keyframes.size(), result.bundle_adjustments,
              double(result.ba_iterations) / result.bundle_adjustments,
              double(result.selected_landmarks) / result.bundle_adjustments,
              double(result.trimmed_landmarks) / result.bundle_adjustments);
  EXPECT_LT(online, 2.0);
  EXPECT_LT(refined, 2.0);
  EXPECT_LT(RotationErrorDegPerM(Scene().ground_truth, result.online_poses), 0.01);
  // 10 Hz at ~9 m/s: about every 3rd frame is a keyframe (dt > 0.3 s) or a curve forces one.
  EXPECT_GT(result.keyframes.size(), Scene().tracks.frames.size() / 5);
  EXPECT_GT(result.bundle_adjustments, 20);
  EXPECT_GT(result.prior_kinds[static_cast<int>(PriorKind::kPnpEpipolar)], 140);
}

TEST(BackendTest, ExactlyOnePosePerFrameStartingAtIdentity) {
  const BackendResult& result = StockRun();
  const std::size_t n = Scene().tracks.frames.size();
  ASSERT_EQ(result.online_poses.size(), n);
  ASSERT_EQ(result.refined_poses.size(), n);
  EXPECT_TRUE(result.online_poses[0].isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(result.refined_poses[0].isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_EQ(result.prior_kinds[0] + result.prior_kinds[1] + result.prior_kinds[2], int(n) - 1);
  EXPECT_EQ(result.keyframes.front(), 0);
}

bool BitIdentical(const Trajectory& a, const Trajectory& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(a[i].matrix().data(), b[i].matrix().data(), 16 * sizeof(double)) != 0) return false;
  }
  return true;
}

TEST(BackendTest, TwoRunsGiveBitIdenticalPoses) {
  const BackendResult again = RunBackend(Scene().tracks, LimoParams{});
  EXPECT_TRUE(BitIdentical(StockRun().online_poses, again.online_poses));
  EXPECT_TRUE(BitIdentical(StockRun().refined_poses, again.refined_poses));
  EXPECT_EQ(StockRun().keyframes, again.keyframes);
}

TEST(BackendTest, DivergingConfigurationFinishesWithAStatusAndNPoses) {
  LimoParams bad;
  bad.outlier_rejection_quantile = 0.01;
  bad.max_number_landmarks_near_bin = 0;
  bad.max_number_landmarks_middle_bin = 0;
  bad.max_number_landmarks_far_bin = 0;
  for (bool clamps : {true, false}) {
    BackendOptions options;
    options.apply_rosif_clamps = clamps;
    const BackendResult result = RunBackend(Scene().tracks, bad, options);
    ASSERT_NE(result.status, BackendStatus::kBadInput) << result.message;
    ASSERT_EQ(result.online_poses.size(), Scene().tracks.frames.size());
    for (const auto& pose : result.online_poses) ASSERT_TRUE(pose.matrix().allFinite());
    EXPECT_EQ(result.status == BackendStatus::kOk, result.message.empty());
    std::printf("quantile 0.01, 0 landmarks, clamps %d: %s %s, drift %.2f %%\n", clamps,
                std::string(ToString(result.status)).c_str(), result.message.c_str(),
                SegmentDriftPct(Scene().ground_truth, result.online_poses, 50.0));
  }
}

TEST(BackendTest, TunedParametersChangeTheError) {
  const double stock = SegmentDriftPct(Scene().ground_truth, StockRun().online_poses, 50.0);
  LimoParams few;
  few.max_number_landmarks_near_bin = 20;
  few.max_number_landmarks_middle_bin = 20;
  few.max_number_landmarks_far_bin = 20;
  LimoParams trimmed;
  trimmed.outlier_rejection_quantile = 0.5;
  for (const LimoParams& params : {few, trimmed}) {
    const BackendResult result = RunBackend(Scene().tracks, params);
    const double drift = SegmentDriftPct(Scene().ground_truth, result.online_poses, 50.0);
    std::printf("%s: drift %.3f %% (stock %.3f %%)\n", FormatValues(params).c_str(), drift, stock);
    EXPECT_GT(std::abs(drift - stock), 0.1 * stock) << FormatValues(params);
  }
}

TEST(BackendTest, ShrubberyWeightActsOnlyWhereVegetationIsLabelled) {
  LimoParams low;
  low.shrubbery_weight = 0.1;
  const BackendResult labelled = RunBackend(Scene().tracks, low);
  EXPECT_FALSE(BitIdentical(labelled.online_poses, StockRun().online_poses));

  SceneOptions unlabelled_options;
  unlabelled_options.frames = 40;
  unlabelled_options.labels = false;
  const SimulatedScene unlabelled = SimulateScene(unlabelled_options);
  const BackendResult a = RunBackend(unlabelled.tracks, low);
  const BackendResult b = RunBackend(unlabelled.tracks, LimoParams{});
  ASSERT_EQ(a.status, BackendStatus::kOk) << a.message;
  EXPECT_TRUE(BitIdentical(a.online_poses, b.online_poses));
}

TEST(BackendTest, BadInputIsReportedNotCrashed) {
  FrontendSequence empty;
  empty.sequence = "xx";
  EXPECT_EQ(RunBackend(empty, LimoParams{}).status, BackendStatus::kBadInput);

  SceneOptions short_options;
  short_options.frames = 5;
  SimulatedScene scene = SimulateScene(short_options);
  std::swap(scene.tracks.frames[3].observations[0], scene.tracks.frames[3].observations[1]);
  const BackendResult unsorted = RunBackend(scene.tracks, LimoParams{});
  EXPECT_EQ(unsorted.status, BackendStatus::kBadInput);
  EXPECT_NE(unsorted.message.find("frame 3"), std::string::npos) << unsorted.message;

  LimoParams out_of_range;
  out_of_range.shrubbery_weight = 2.0;
  const BackendResult bad_params = RunBackend(SimulateScene(short_options).tracks, out_of_range);
  EXPECT_EQ(bad_params.status, BackendStatus::kBadInput);
  EXPECT_NE(bad_params.message.find("shrubbery_weight"), std::string::npos);

  BackendOptions bad_options;
  bad_options.keyframes.max_window_size = 1;
  const BackendResult invalid = RunBackend(SimulateScene(short_options).tracks, LimoParams{}, bad_options);
  EXPECT_NE(invalid.message.find("max_window_size"), std::string::npos);
}

TEST(BackendTest, ClampsFollowTheRosifLimits) {
  LimoParams p;
  p.max_number_landmarks_near_bin = 0;
  p.outlier_rejection_quantile = 0.0;
  const LimoParams clamped = ClampLikeLimo(p, BackendOptions{});
  EXPECT_EQ(clamped.max_number_landmarks_near_bin, 10);
  EXPECT_EQ(clamped.outlier_rejection_quantile, 0.01);
  BackendOptions raw;
  raw.apply_rosif_clamps = false;
  EXPECT_EQ(ClampLikeLimo(p, raw), p);
}

}  // namespace
}  // namespace galimo
