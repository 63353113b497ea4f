#include "common/metrics/odometry_metrics.hpp"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "common/kitti/kitti_dataset.hpp"
#include "common/random.hpp"

namespace galimo {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

std::string GtFile(const std::string& sequence) {
  return std::string(GALIMO_FIXTURES_DIR) + "/kitti/gt_poses/" + sequence + ".txt";
}

Trajectory LoadGt(const std::string& sequence) {
  StatusOr<Trajectory> poses = ReadPoses(GtFile(sequence));
  EXPECT_TRUE(poses.ok()) << poses.message();
  return poses.ok() ? *poses : Trajectory{};
}

// Camera driving straight ahead (+z) one metre per frame: distances are exact in float, and the
// last frame of a segment of length L starting at f is f + L + 1 (strict >).
Trajectory StraightLine(int frames) {
  Trajectory poses(frames, Eigen::Isometry3d::Identity());
  for (int i = 0; i < frames; ++i) poses[i].translation() = Eigen::Vector3d(0, 0, i);
  return poses;
}

Eigen::Isometry3d SomeRigidTransform() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1.0, 0.4).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(12.0, -3.5, 40.0);
  return T;
}

// Segment counts of docs/design.md, "Segment counts" / the fixture README (GT vs GT, devkit rules).
struct ReadmeRow {
  const char* sequence;
  int frames;
  int segments;
  std::vector<int> per_length;
};

const std::vector<ReadmeRow> kReadmeTable = {
    {"00", 4541, 3283, {445, 431, 424, 416, 408, 399, 385, 375}},
    {"01", 1101, 676, {104, 98, 91, 85, 81, 76, 72, 69}},
    {"02", 4661, 3453, {459, 451, 444, 437, 429, 422, 411, 400}},
    {"03", 801, 184, {62, 49, 37, 25, 11}},
    {"04", 271, 43, {21, 15, 7}},
    {"05", 2761, 1806, {267, 258, 248, 227, 218, 205, 196, 187}},
    {"06", 1101, 570, {100, 92, 84, 77, 66, 58, 51, 42}},
    {"07", 1101, 317, {89, 79, 58, 44, 30, 17}},
    {"08", 4071, 2813, {390, 382, 368, 357, 347, 333, 323, 313}},
    {"09", 1591, 958, {147, 140, 134, 127, 119, 108, 97, 86}},
    {"10", 1201, 464, {98, 84, 77, 68, 51, 41, 29, 16}},
};

TEST(KittiErrors, GroundTruthAgainstItselfGivesZeroAndTheReadmeSegmentCounts) {
  std::vector<Trajectory> all;
  int total_segments = 0;
  int total_frames = 0;
  for (const ReadmeRow& row : kReadmeTable) {
    SCOPED_TRACE(row.sequence);
    all.push_back(LoadGt(row.sequence));
    const StatusOr<KittiErrors> errors = ComputeKittiErrors(all.back(), all.back());
    ASSERT_TRUE(errors.ok()) << errors.message();
    EXPECT_EQ(errors->frames, row.frames);
    EXPECT_EQ(errors->segments, row.segments);
    ASSERT_EQ(errors->per_length.size(), row.per_length.size());
    for (std::size_t k = 0; k < row.per_length.size(); ++k) {
      EXPECT_EQ(errors->per_length[k].length_m, 100.0 * double(k + 1));
      EXPECT_EQ(errors->per_length[k].segments, row.per_length[k]) << "length index " << k;
      EXPECT_LT(errors->per_length[k].t_err_pct, 1e-9);
    }
    ASSERT_TRUE(errors->t_err_pct && errors->r_err_deg_per_m);
    EXPECT_LT(*errors->t_err_pct, 1e-9);
    EXPECT_LT(*errors->r_err_deg_per_m, 1e-6);  // acos near 1 turns 1e-16 rounding into ~1e-8 rad
    const StatusOr<double> ape = ComputeApeRmse(all.back(), all.back());
    ASSERT_TRUE(ape.ok()) << ape.message();
    EXPECT_LT(*ape, 1e-9);
    total_segments += row.segments;
    total_frames += row.frames;
  }
  std::vector<TrajectoryPair> pairs;
  for (const Trajectory& t : all) pairs.push_back({t, t});
  const StatusOr<KittiErrors> pooled = ComputeKittiErrors(pairs);
  ASSERT_TRUE(pooled.ok());
  EXPECT_EQ(pooled->segments, total_segments);
  EXPECT_EQ(pooled->frames, total_frames);
}

TEST(KittiErrors, LastFrameNeedsStrictlyMoreThanTheLength) {
  // 101 frames span exactly 100 m: dist[100] = 100 is not > 0 + 100, so no segment.
  const Trajectory exactly_100m = StraightLine(101);
  StatusOr<KittiErrors> errors = ComputeKittiErrors(exactly_100m, exactly_100m);
  ASSERT_TRUE(errors.ok());
  EXPECT_EQ(errors->segments, 0);
  // One more metre: exactly one segment (start 0; start 10 would need 111 m).
  const Trajectory just_over = StraightLine(102);
  errors = ComputeKittiErrors(just_over, just_over);
  ASSERT_TRUE(errors.ok());
  EXPECT_EQ(errors->segments, 1);
}

TEST(KittiErrors, ScaleErrorOfOnePercentGivesOnePercentPerChord) {
  const Trajectory gt = StraightLine(1001);
  Trajectory est = gt;
  for (Eigen::Isometry3d& pose : est) pose.translation() *= 1.01;
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(gt, est);
  ASSERT_TRUE(errors.ok());
  ASSERT_EQ(errors->per_length.size(), 8u);
  // |t(E)| = 0.01 * chord and the chord of an L-metre segment here is L + 1 metres.
  double weighted = 0.0;
  for (const LengthErrors& l : errors->per_length) {
    const double expected_pct = 1.0 * (l.length_m + 1.0) / l.length_m;
    EXPECT_NEAR(l.t_err_pct, expected_pct, 1e-9) << l.length_m;
    EXPECT_NEAR(l.r_err_deg_per_m, 0.0, 1e-9);
    EXPECT_EQ(l.segments, (1001 - int(l.length_m) - 1 + 9) / 10);  // starts f with f + L + 1 <= 1000
    weighted += expected_pct * l.segments;
  }
  EXPECT_NEAR(*errors->t_err_pct, weighted / errors->segments, 1e-9);
}

TEST(KittiErrors, ConstantYawDriftGivesTheDriftPerMetre) {
  // The estimate chains the GT motions, each followed by a yaw (about camera y, pointing down) of
  // 1 mrad: over a segment of n frames its rotation error is n mrad.
  const double yaw_rad_per_frame = 1e-3;
  const Trajectory gt = StraightLine(1001);
  Trajectory est = gt;
  const Eigen::Isometry3d yaw(Eigen::AngleAxisd(yaw_rad_per_frame, Eigen::Vector3d::UnitY()));
  for (std::size_t i = 1; i < gt.size(); ++i) est[i] = est[i - 1] * (gt[i - 1].inverse() * gt[i]) * yaw;
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(gt, est);
  ASSERT_TRUE(errors.ok());
  ASSERT_EQ(errors->per_length.size(), 8u);
  for (const LengthErrors& l : errors->per_length) {
    const double expected = kRadToDeg * yaw_rad_per_frame * (l.length_m + 1.0) / l.length_m;
    EXPECT_NEAR(l.r_err_deg_per_m, expected, 1e-9) << l.length_m;
    EXPECT_GT(l.t_err_pct, 1.0);  // an arc instead of a line: the position drifts too
  }
}

TEST(KittiErrors, LeftMultipliedRigidTransformChangesNothing) {
  const Trajectory gt = LoadGt("04");
  const Eigen::Isometry3d T = SomeRigidTransform();
  Trajectory moved = gt;
  for (Eigen::Isometry3d& pose : moved) pose = T * pose;
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(gt, moved);
  ASSERT_TRUE(errors.ok());
  EXPECT_EQ(errors->segments, 43);
  EXPECT_LT(*errors->t_err_pct, 1e-9);
  EXPECT_LT(*errors->r_err_deg_per_m, 1e-6);

  StatusOr<double> ape = ComputeApeRmse(gt, moved, Alignment::kSe3);
  ASSERT_TRUE(ape.ok());
  EXPECT_LT(*ape, 1e-6);
  ape = ComputeApeRmse(gt, moved, Alignment::kNone);
  ASSERT_TRUE(ape.ok());
  EXPECT_GT(*ape, 10.0);  // unaligned, the 42 m offset shows
}

TEST(KittiErrors, RigidTransformOfANoisyEstimateKeepsItsError) {
  const Trajectory gt = LoadGt("04");
  Rng rng(7);
  Trajectory noisy = gt;
  for (std::size_t i = 1; i < gt.size(); ++i) {
    Eigen::Isometry3d motion = gt[i - 1].inverse() * gt[i];
    motion.translation() += 0.01 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
    noisy[i] = noisy[i - 1] * motion;
  }
  Trajectory moved = noisy;
  for (Eigen::Isometry3d& pose : moved) pose = SomeRigidTransform() * pose;
  const StatusOr<KittiErrors> a = ComputeKittiErrors(gt, noisy);
  const StatusOr<KittiErrors> b = ComputeKittiErrors(gt, moved);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(*a->t_err_pct, 0.01);
  EXPECT_NEAR(*a->t_err_pct, *b->t_err_pct, 1e-9);
  EXPECT_NEAR(*a->r_err_deg_per_m, *b->r_err_deg_per_m, 1e-7);
  const StatusOr<double> ape_a = ComputeApeRmse(gt, noisy);
  const StatusOr<double> ape_b = ComputeApeRmse(gt, moved);
  ASSERT_TRUE(ape_a.ok() && ape_b.ok());
  EXPECT_GT(*ape_a, 0.01);
  EXPECT_NEAR(*ape_a, *ape_b, 1e-9);
}

TEST(KittiErrors, PoolsSegmentsUnweightedOverSequences) {
  const Trajectory long_gt = StraightLine(1001);
  Trajectory long_est = long_gt;
  for (Eigen::Isometry3d& pose : long_est) pose.translation() *= 1.01;
  const Trajectory short_gt = StraightLine(150);  // 100 m segments only, estimated perfectly
  const std::vector<TrajectoryPair> pairs = {{long_gt, long_est}, {short_gt, short_gt}};
  const StatusOr<KittiErrors> pooled = ComputeKittiErrors(pairs);
  const StatusOr<KittiErrors> long_only = ComputeKittiErrors(long_gt, long_est);
  const StatusOr<KittiErrors> short_only = ComputeKittiErrors(short_gt, short_gt);
  ASSERT_TRUE(pooled.ok() && long_only.ok() && short_only.ok());
  EXPECT_EQ(short_only->segments, 5);  // starts 0, 10, 20, 30, 40 (f + 101 <= 149)
  EXPECT_EQ(pooled->segments, long_only->segments + short_only->segments);
  EXPECT_EQ(pooled->frames, 1151);
  const double expected = *long_only->t_err_pct * long_only->segments / pooled->segments;
  EXPECT_NEAR(*pooled->t_err_pct, expected, 1e-12);
  EXPECT_EQ(pooled->per_length[0].segments, long_only->per_length[0].segments + 5);
}

TEST(KittiErrors, UnequalCountsNameTheSequenceAndBothCounts) {
  const Trajectory gt = StraightLine(200);
  const Trajectory est = StraightLine(198);
  const std::vector<TrajectoryPair> pairs = {{gt, gt}, {gt, est}};
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(pairs);
  ASSERT_FALSE(errors.ok());
  EXPECT_NE(errors.message().find("sequence 1"), std::string::npos) << errors.message();
  EXPECT_NE(errors.message().find("200"), std::string::npos) << errors.message();
  EXPECT_NE(errors.message().find("198"), std::string::npos) << errors.message();
  EXPECT_FALSE(ComputeApeRmse(gt, est).ok());
}

TEST(KittiErrors, ShortTrajectoryHasNoSegmentAndNoNumber) {
  const Trajectory gt = StraightLine(60);  // 59 m
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(gt, gt);
  ASSERT_TRUE(errors.ok());
  EXPECT_EQ(errors->segments, 0);
  EXPECT_EQ(errors->frames, 60);
  EXPECT_FALSE(errors->t_err_pct.has_value());
  EXPECT_FALSE(errors->r_err_deg_per_m.has_value());
  EXPECT_TRUE(errors->per_length.empty());
  const StatusOr<KittiErrors> nothing = ComputeKittiErrors(std::span<const TrajectoryPair>());
  ASSERT_TRUE(nothing.ok());
  EXPECT_EQ(nothing->segments, 0);
  EXPECT_FALSE(nothing->t_err_pct.has_value());
}

TEST(KittiErrors, NonFinitePoseIsAnErrorNotANaN) {
  const Trajectory gt = StraightLine(300);
  Trajectory est = gt;
  est[123].translation().x() = std::nan("");
  const StatusOr<KittiErrors> errors = ComputeKittiErrors(gt, est);
  ASSERT_FALSE(errors.ok());
  EXPECT_NE(errors.message().find("estimate pose 123"), std::string::npos) << errors.message();
  EXPECT_FALSE(ComputeApeRmse(gt, est).ok());
  est = gt;
  est[57].matrix().topLeftCorner<3, 3>().setZero();  // a diverged run writing zeros
  const StatusOr<KittiErrors> singular = ComputeKittiErrors(gt, est);
  ASSERT_FALSE(singular.ok());
  EXPECT_NE(singular.message().find("sequence 0: estimate pose 57 is singular"), std::string::npos)
      << singular.message();
}

TEST(Ape, ConstantOffsetIsRemovedBySe3AndMeasuredWithoutAlignment) {
  const Trajectory gt = LoadGt("04");
  Trajectory est = gt;
  for (Eigen::Isometry3d& pose : est) pose.translation() += Eigen::Vector3d(3.0, 0.0, 4.0);
  StatusOr<double> ape = ComputeApeRmse(gt, est, Alignment::kNone);
  ASSERT_TRUE(ape.ok());
  EXPECT_NEAR(*ape, 5.0, 1e-9);
  ape = ComputeApeRmse(gt, est, Alignment::kSe3);
  ASSERT_TRUE(ape.ok());
  EXPECT_LT(*ape, 1e-6);
}

TEST(Ape, Sim3RemovesAScaleErrorThatSe3Cannot) {
  const Trajectory gt = LoadGt("04");
  const Eigen::Isometry3d T = SomeRigidTransform();
  Trajectory est = gt;
  for (Eigen::Isometry3d& pose : est) {
    pose.translation() *= 0.95;
    pose = T * pose;
  }
  const StatusOr<double> se3 = ComputeApeRmse(gt, est, Alignment::kSe3);
  const StatusOr<double> sim3 = ComputeApeRmse(gt, est, Alignment::kSim3);
  ASSERT_TRUE(se3.ok() && sim3.ok());
  EXPECT_GT(*se3, 1.0);
  EXPECT_LT(*sim3, 1e-6);
  const StatusOr<PositionAlignment> alignment = AlignPositions(gt, est, Alignment::kSim3);
  ASSERT_TRUE(alignment.ok());
  EXPECT_NEAR(alignment->scale, 1.0 / 0.95, 1e-9);
  EXPECT_TRUE(alignment->R_gt_est.isApprox(T.linear().transpose(), 1e-9));
}

TEST(Ape, MirroredEstimateStillGetsAProperRotation) {
  // A reflection would fit a mirrored helix perfectly; evo's S = diag(1, 1, -1) forbids it, and
  // no rotation turns a right-handed helix into a left-handed one.
  Trajectory gt(200, Eigen::Isometry3d::Identity());
  for (int i = 0; i < 200; ++i) {
    gt[i].translation() = Eigen::Vector3d(10.0 * std::cos(0.05 * i), 0.1 * i, 10.0 * std::sin(0.05 * i));
  }
  Trajectory est = gt;
  for (Eigen::Isometry3d& pose : est) pose.translation().x() *= -1.0;
  const StatusOr<PositionAlignment> alignment = AlignPositions(gt, est, Alignment::kSe3);
  ASSERT_TRUE(alignment.ok());
  EXPECT_NEAR(alignment->R_gt_est.determinant(), 1.0, 1e-9);
  const StatusOr<double> ape = ComputeApeRmse(gt, est, Alignment::kSe3);
  ASSERT_TRUE(ape.ok());
  EXPECT_GT(*ape, 1.0);
}

TEST(Ape, DegenerateInputsAreErrors) {
  const Trajectory none;
  EXPECT_FALSE(ComputeApeRmse(none, none).ok());
  const Trajectory gt = StraightLine(20);
  const Trajectory parked(20, Eigen::Isometry3d::Identity());
  const StatusOr<double> sim3 = ComputeApeRmse(gt, parked, Alignment::kSim3);
  ASSERT_FALSE(sim3.ok());
  EXPECT_NE(sim3.message().find("all equal"), std::string::npos);
  EXPECT_TRUE(ComputeApeRmse(gt, parked, Alignment::kSe3).ok());
}

TEST(Alignment, ParsesItsOwnNamesAndRejectsOthers) {
  for (Alignment a : {Alignment::kSe3, Alignment::kSim3, Alignment::kNone}) {
    const StatusOr<Alignment> parsed = ParseAlignment(ToString(a));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, a);
  }
  const StatusOr<Alignment> bad = ParseAlignment("se4");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("se4"), std::string::npos);
}

}  // namespace
}  // namespace galimo
