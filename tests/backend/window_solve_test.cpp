// The window bundle adjustment on exact synthetic data: it converges back to the truth from
// perturbed poses, trims gross outliers, and holds the oldest keyframe fixed.

#include <gtest/gtest.h>

#include "common/random.hpp"
#include "worker/backend/optimization.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};

struct Truth {
  std::vector<Keyframe> keyframes;
  std::vector<Eigen::Isometry3d> T_cam_world;
  LandmarkMap landmarks;
  std::vector<std::uint64_t> ids;
};

// 5 KFs 1 m apart along z; 300 landmarks in front, seen by every KF, half with depth.
Truth MakeWindow(int outliers) {
  Truth t;
  Rng rng(7);
  for (int k = 0; k < 5; ++k) {
    Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
    T_world_cam.translation() = Eigen::Vector3d(0.05 * k, 0, 1.0 * k);
    T_world_cam.linear() = Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitY()).toRotationMatrix();
    t.T_cam_world.push_back(T_world_cam.inverse());
    Keyframe kf;
    kf.frame = k;
    kf.time_s = 0.1 * k;
    kf.SetPose(t.T_cam_world.back());
    kf.plane_distance = 1.65;
    t.keyframes.push_back(kf);
  }
  for (std::uint64_t id = 1; id <= 300; ++id) {
    const Eigen::Vector3d p(rng.Uniform(-10, 10), rng.Uniform(-3, 1.6), rng.Uniform(10, 40));
    const bool with_depth = id % 2 == 0;
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector3d c = t.T_cam_world[k] * p;
      TrackObservation obs;
      obs.track_id = id;
      obs.u = static_cast<float>(kCamera.fx * c.x() / c.z() + kCamera.cx);
      obs.v = static_cast<float>(kCamera.fy * c.y() / c.z() + kCamera.cy);
      if (static_cast<int>(id) <= outliers && k == 4) obs.u += 40.0f;  // gross mismatch
      if (with_depth) obs.depth_m = static_cast<float>(c.z()), obs.depth_kind = DepthKind::kObjectPlane;
      t.keyframes[k].observations.push_back(obs);
    }
    Landmark l;
    l.id = id;
    l.p_world = {p.x(), p.y(), p.z()};
    l.keyframes = {0, 1, 2, 3, 4};
    t.landmarks.emplace(id, l);
    t.ids.push_back(id);
  }
  return t;
}

WindowInput Input(const Truth& t, double quantile) {
  WindowInput input;
  input.active = {0, 1, 2, 3, 4};
  input.selected = t.ids;
  input.quantile = quantile;
  input.intrinsics = kCamera;
  return input;
}

void Perturb(Truth& t) {
  for (int k = 1; k < 5; ++k) {
    Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
    delta.translation() = Eigen::Vector3d(0.03, -0.02, 0.05) * k;
    delta.linear() = Eigen::AngleAxisd(0.004, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    t.keyframes[k].SetPose(delta * t.T_cam_world[k]);
  }
}

double MaxPositionError(const Truth& t) {
  double worst = 0.0;
  for (int k = 0; k < 5; ++k) {
    worst = std::max(worst, (t.keyframes[k].T_cam_world().inverse().translation() -
                             t.T_cam_world[k].inverse().translation()).norm());
  }
  return worst;
}

TEST(WindowSolveTest, ConvergesBackToTheTruthAndKeepsTheOldestKeyframeFixed) {
  Truth t = MakeWindow(0);
  Perturb(t);
  const auto q0 = t.keyframes[0].q_cam_world;
  const auto t0 = t.keyframes[0].t_cam_world;
  ASSERT_GT(MaxPositionError(t), 0.1);
  const WindowSummary s = SolveWindow(Input(t, 1.0), BundleAdjustmentOptions{}, t.keyframes, t.landmarks);
  ASSERT_TRUE(s.usable);
  EXPECT_EQ(s.reprojection_residuals, 300 * 5);
  EXPECT_EQ(s.depth_residuals, 150 * 5);
  EXPECT_EQ(s.trimmed_landmarks, 0);
  EXPECT_LT(MaxPositionError(t), 1e-3);
  EXPECT_EQ(t.keyframes[0].q_cam_world, q0);
  EXPECT_EQ(t.keyframes[0].t_cam_world, t0);
}

TEST(WindowSolveTest, TrimmingRemovesTheWorstLandmarksPerResidualType) {
  Truth t = MakeWindow(/*outliers=*/20);
  Perturb(t);
  const WindowSummary s = SolveWindow(Input(t, 0.9), BundleAdjustmentOptions{}, t.keyframes, t.landmarks);
  ASSERT_TRUE(s.usable);
  // Reprojection: floor(300 * 0.9) kept -> 30 trimmed; depth: 15 of 150 (overlapping ids).
  EXPECT_GE(s.trimmed_landmarks, 30);
  EXPECT_LE(s.trimmed_landmarks, 45);
  EXPECT_EQ(s.reprojection_residuals, (300 - s.trimmed_landmarks) * 5);
  EXPECT_LT(MaxPositionError(t), 5e-3);
}

TEST(WindowSolveTest, NoTrimmingWithFewLandmarks) {
  Truth t = MakeWindow(0);
  WindowInput input = Input(t, 0.5);
  input.selected.resize(100);  // the original trims only with MORE than 100 landmarks
  const WindowSummary s = SolveWindow(input, BundleAdjustmentOptions{}, t.keyframes, t.landmarks);
  EXPECT_EQ(s.trimmed_landmarks, 0);
}

}  // namespace
}  // namespace galimo::backend
