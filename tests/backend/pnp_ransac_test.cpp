// EPnP and its RANSAC: exact poses from exact data (general, flat and minimal point sets), the
// inliers among gross outliers, determinism, and RANSAC's iteration count.

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/random.hpp"
#include "worker/backend/pnp_ransac.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};

Eigen::Isometry3d Motion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d(0.2, 1, -0.1).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.3, -0.05, -1.8);
  return T;
}

struct Scene {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
  std::set<int> outliers;
};

// n points seen by the camera before and after Motion(); `flat`: all on the road plane 1.65 m
// below the camera; every `outlier_every`-th pixel (0: none) moved by 20-60 px.
Scene MakeScene(int n, bool flat, double noise_px = 0.0, int outlier_every = 0, std::uint64_t seed = 5) {
  Rng rng(seed);
  Scene scene;
  while (static_cast<int>(scene.points.size()) < n) {
    const Eigen::Vector3d p(rng.Uniform(-12, 12), flat ? 1.65 : rng.Uniform(-3, 1.65), rng.Uniform(5, 40));
    const Eigen::Vector2d uv = kCamera.Project(Motion() * p);
    if (uv.x() < 0 || uv.x() > 1241 || uv.y() < 0 || uv.y() > 376) continue;
    const int i = static_cast<int>(scene.points.size());
    Eigen::Vector2d observed = uv + noise_px * Eigen::Vector2d(rng.Normal(), rng.Normal());
    if (outlier_every > 0 && i % outlier_every != 0) {
      const double angle = rng.Uniform(0, 2 * M_PI), length = rng.Uniform(20, 60);
      observed += length * Eigen::Vector2d(std::cos(angle), std::sin(angle));
      scene.outliers.insert(i);
    }
    scene.points.push_back(p);
    scene.pixels.push_back(observed);
  }
  return scene;
}

void ExpectPose(const Eigen::Isometry3d& T, double rotation_rad, double translation_m) {
  EXPECT_LT(Eigen::AngleAxisd(T.linear() * Motion().linear().transpose()).angle(), rotation_rad);
  EXPECT_LT((T.translation() - Motion().translation()).norm(), translation_m);
}

TEST(SolveEpnp, ExactDataGivesThePose) {
  for (const int n : {5, 6, 50, 500}) {
    SCOPED_TRACE(n);
    const Scene scene = MakeScene(n, false);
    const std::optional<Eigen::Isometry3d> T = SolveEpnp(scene.points, scene.pixels, kCamera);
    ASSERT_TRUE(T);
    ExpectPose(*T, 1e-7, 1e-6);
  }
  // Four points, the least EPnP takes: the null space is all of M's, and the five Gauss-Newton
  // steps end close to the pose, not on it.
  const Scene scene = MakeScene(4, false);
  const std::optional<Eigen::Isometry3d> T = SolveEpnp(scene.points, scene.pixels, kCamera);
  ASSERT_TRUE(T);
  ExpectPose(*T, 1e-6, 1e-4);
}

// A flat point set (the road: most features with depth on the highway) has no spread along its
// normal; the control points then span the plane only.
TEST(SolveEpnp, FlatPointsGiveThePose) {
  for (const int n : {5, 50}) {
    SCOPED_TRACE(n);
    const Scene scene = MakeScene(n, true);
    const std::optional<Eigen::Isometry3d> T = SolveEpnp(scene.points, scene.pixels, kCamera);
    ASSERT_TRUE(T);
    ExpectPose(*T, 1e-6, 1e-5);
  }
}

TEST(SolveEpnp, NoisyDataGivesAClosePose) {
  const Scene scene = MakeScene(300, false, 0.5);
  const std::optional<Eigen::Isometry3d> T = SolveEpnp(scene.points, scene.pixels, kCamera);
  ASSERT_TRUE(T);
  ExpectPose(*T, 2e-3, 0.05);
}

TEST(SolveEpnp, CoincidentPointsAreDegenerate) {
  const std::vector<Eigen::Vector3d> points(6, Eigen::Vector3d(1, 0, 10));
  const std::vector<Eigen::Vector2d> pixels(6, Eigen::Vector2d(600, 180));
  EXPECT_FALSE(SolveEpnp(points, pixels, kCamera));
}

// Two thirds outliers, as the features with depth on the highway: the inliers are found exactly
// and the pose from them is the true one.
TEST(PnpRansac, FindsTheInliersAmongOutliers) {
  for (const bool flat : {false, true}) {
    SCOPED_TRACE(flat);
    const Scene scene = MakeScene(300, flat, 0.0, 3);
    const std::optional<PnpRansacResult> result = PnpRansac(scene.points, scene.pixels, kCamera, {});
    ASSERT_TRUE(result);
    std::set<int> expected;
    for (int i = 0; i < 300; ++i) {
      if (!scene.outliers.count(i)) expected.insert(i);
    }
    EXPECT_EQ(std::set<int>(result->inliers.begin(), result->inliers.end()), expected);
    ExpectPose(result->T_camera_points, 1e-6, 1e-5);
  }
}

TEST(PnpRansac, IsDeterministicAndSeeded) {
  const Scene scene = MakeScene(200, false, 0.7, 2);
  PnpRansacOptions options;
  options.seed = 11;
  const std::optional<PnpRansacResult> a = PnpRansac(scene.points, scene.pixels, kCamera, options);
  const std::optional<PnpRansacResult> b = PnpRansac(scene.points, scene.pixels, kCamera, options);
  ASSERT_TRUE(a && b);
  EXPECT_EQ(a->inliers, b->inliers);
  EXPECT_EQ(a->T_camera_points.matrix(), b->T_camera_points.matrix());  // bit for bit
  ExpectPose(a->T_camera_points, 5e-3, 0.1);
  // Another seed draws other samples; with noise their best model, and so its inliers, differ.
  bool any_differs = false;
  for (std::uint64_t seed = 12; seed < 20 && !any_differs; ++seed) {
    options.seed = seed;
    const std::optional<PnpRansacResult> c = PnpRansac(scene.points, scene.pixels, kCamera, options);
    ASSERT_TRUE(c);
    any_differs = c->T_camera_points.matrix() != a->T_camera_points.matrix();
  }
  EXPECT_TRUE(any_differs);
}

TEST(PnpRansac, NoModelWithoutFiveInliers) {
  Scene scene = MakeScene(40, false);
  Rng rng(9);
  for (Eigen::Vector2d& uv : scene.pixels) uv = {rng.Uniform(0, 1241), rng.Uniform(0, 376)};
  PnpRansacOptions options;
  options.threshold_px = 0.01;
  EXPECT_FALSE(PnpRansac(scene.points, scene.pixels, kCamera, options));
}

TEST(PnpRansac, FiveOrFewerCorrespondencesAreAllInliers) {
  const Scene scene = MakeScene(5, false);
  const std::optional<PnpRansacResult> result = PnpRansac(scene.points, scene.pixels, kCamera, {});
  ASSERT_TRUE(result);
  EXPECT_EQ(result->inliers, (std::vector<int>{0, 1, 2, 3, 4}));
  ExpectPose(result->T_camera_points, 1e-7, 1e-6);
}

TEST(RansacIterations, SamplesForTheConfidence) {
  // log(1 - p) / log(1 - (1 - e)^s), rounded.
  EXPECT_EQ(RansacIterations(0.99, 0.5, 5, 1000), 145);
  EXPECT_EQ(RansacIterations(0.999, 2.0 / 3.0, 5, 5000), 1675);
  EXPECT_EQ(RansacIterations(0.999, 2.0 / 3.0, 5, 1000), 1000);  // capped
  EXPECT_EQ(RansacIterations(0.999, 0.0, 5, 1000), 0);            // all inliers: done
  EXPECT_EQ(RansacIterations(0.999, 1.0, 5, 1000), 1000);         // no inlier: never sure
}

}  // namespace
}  // namespace galimo::backend
