#include "worker/frontend/lidar_depth.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "common/random.hpp"

namespace galimo {
namespace {

// KITTI sequence 00 camera 0 and Tr (calib.txt of the fixture).
CameraIntrinsics Intrinsics() { return {718.856, 718.856, 607.1928, 185.2157}; }

Eigen::Isometry3d T_cam0_velo() {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRows<3>() << 4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -1.198459927713e-02,
      -7.210626507497e-03, 8.081198471645e-03, -9.999413164504e-01, -5.403984729748e-02,
      9.999738645903e-01, 4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01;
  return Eigen::Isometry3d(m);
}

constexpr int kWidth = 1241;
constexpr int kHeight = 376;

void AddCameraPoint(const Eigen::Vector3d& p_cam, LidarScan* scan) {
  const Eigen::Vector3d p = T_cam0_velo().inverse() * p_cam;
  scan->push_back({float(p.x()), float(p.y()), float(p.z()), 0.5f});
}

// Points of the surface z = f(x, y) (camera frame) seen at pixels (u, v) on a grid with the
// given pixel steps.
template <class DepthAt>
void AddSurface(DepthAt depth_at, double u0, double u1, double v0, double v1, double step_u,
                double step_v, LidarScan* scan) {
  const CameraIntrinsics k = Intrinsics();
  for (double v = v0; v <= v1; v += step_v) {
    for (double u = u0; u <= u1; u += step_u) {
      const Eigen::Vector3d ray = k.Ray(u, v);
      const double z = depth_at(ray);
      AddCameraPoint(z * ray, scan);
    }
  }
}

DepthOptions NoGround() {
  DepthOptions options;
  options.use_ground_fallback = false;
  return options;
}

TEST(DepthOptions, DefaultsValidAndBadFieldNamed) {
  std::string why;
  EXPECT_TRUE(DepthOptions{}.IsValid(&why)) << why;
  DepthOptions bad;
  bad.max_depth_m = -1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("max_depth_m"), std::string::npos);
}

TEST(LidarDepth, TiltedPlaneGivesTheExactDepth) {
  LidarScan scan;
  // Plane 0.2 x + z = 12 (camera frame): z = 12 / (0.2 r.x + 1) along ray r (r.z = 1).
  auto depth = [](const Eigen::Vector3d& r) { return 12.0 / (0.2 * r.x() + 1.0); };
  AddSurface(depth, 500, 700, 150, 250, 1.3, 2.9, &scan);
  const LidarDepthEstimator estimator(NoGround(), scan, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  for (const auto& [u, v] : {std::pair{600.3f, 200.6f}, {550.0f, 170.2f}, {650.7f, 230.1f}}) {
    const DepthEstimate d = estimator.Estimate(u, v);
    ASSERT_EQ(d.kind, DepthKind::kObjectPlane) << u << "," << v;
    const CameraIntrinsics k = Intrinsics();
    EXPECT_NEAR(d.depth_m, depth(k.Ray(u, v)), 1e-3);
  }
  // Outside the scanned area there are no points: no depth.
  EXPECT_EQ(estimator.Estimate(100, 100).kind, DepthKind::kNone);
}

TEST(LidarDepth, ForegroundIsTheNearestHistogramPeak) {
  // A wall at 20 m, and a pole at 8 m covering columns 598..601. The pole points come first in
  // the cloud, so they own their pixels (first point per pixel).
  LidarScan pole_first;
  AddSurface([](const Eigen::Vector3d&) { return 8.0; }, 598, 601, 161, 240, 1.0, 3.0, &pole_first);
  AddSurface([](const Eigen::Vector3d&) { return 20.0; }, 560, 640, 160, 240, 1.0, 3.0, &pole_first);
  const LidarDepthEstimator estimator(NoGround(), pole_first, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  const DepthEstimate at_pole = estimator.Estimate(599.5f, 200.0f);
  ASSERT_EQ(at_pole.kind, DepthKind::kObjectPlane);
  EXPECT_NEAR(at_pole.depth_m, 8.0, 1e-3);
  const DepthEstimate beside = estimator.Estimate(580.0f, 200.0f);
  ASSERT_EQ(beside.kind, DepthKind::kObjectPlane);
  EXPECT_NEAR(beside.depth_m, 20.0, 1e-3);
}

TEST(LidarDepth, MaxDepthGrazingAndTooFewPointsGiveNone) {
  LidarScan far;
  AddSurface([](const Eigen::Vector3d&) { return 35.0; }, 560, 640, 160, 240, 1.0, 3.0, &far);
  const LidarDepthEstimator far_estimator(NoGround(), far, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  EXPECT_EQ(far_estimator.Estimate(600, 200).kind, DepthKind::kNone);  // 35 m > 30 m
  DepthOptions longer = NoGround();
  longer.max_depth_m = 100;
  const LidarDepthEstimator long_estimator(longer, far, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  EXPECT_NEAR(long_estimator.Estimate(600, 200).depth_m, 35.0, 1e-3);

  // A plane seen almost edge-on: x = 2 + 0.02 z (|n . r| ~ 0.05 at the image centre).
  LidarScan grazing;
  auto edge_on = [](const Eigen::Vector3d& r) { return 2.0 / (r.x() - 0.02); };
  AddSurface(edge_on, 700, 760, 160, 240, 1.0, 3.0, &grazing);
  const LidarDepthEstimator grazing_estimator(NoGround(), grazing, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  EXPECT_EQ(grazing_estimator.Estimate(730, 200).kind, DepthKind::kNone);

  LidarScan sparse;
  AddSurface([](const Eigen::Vector3d&) { return 10.0; }, 600, 601, 200, 200, 1.0, 1.0, &sparse);
  const LidarDepthEstimator sparse_estimator(NoGround(), sparse, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  EXPECT_EQ(sparse_estimator.Estimate(600, 200).kind, DepthKind::kNone);  // 2 points < 3
}

// Flat ground 1.73 m below the LIDAR, with noise-free points on a 0.1 m grid, plus clutter.
LidarScan GroundScan() {
  LidarScan scan;
  for (double x = 4; x < 40; x += 0.1) {
    for (double y = -12; y < 12; y += 0.1) scan.push_back({float(x), float(y), -1.73f, 0.3f});
  }
  Rng rng(5);
  for (int i = 0; i < 3000; ++i) {  // clutter in the band (a wall at y = 8 m)
    scan.push_back({float(rng.Uniform(4, 40)), 8.0f, float(rng.Uniform(-1.4, -1.0)), 0.3f});
  }
  return scan;
}

TEST(GroundPlane, RansacFindsTheGroundAndIsSeeded) {
  std::vector<Eigen::Vector3d> points;
  for (const LidarPoint& p : GroundScan()) points.emplace_back(p.x, p.y, p.z);
  const std::optional<Plane> plane = EstimateGroundPlane(points, DepthOptions{}, 1);
  ASSERT_TRUE(plane.has_value());
  EXPECT_NEAR(plane->normal().z(), 1.0, 1e-6);
  EXPECT_NEAR(plane->offset(), 1.73, 1e-4);
  const std::optional<Plane> again = EstimateGroundPlane(points, DepthOptions{}, 1);
  EXPECT_EQ(plane->offset(), again->offset());
  EXPECT_EQ(plane->coeffs(), again->coeffs());
}

TEST(LidarDepth, FarGroundFallsBackToTheGroundPlane) {
  const LidarScan scan = GroundScan();
  const LidarDepthEstimator estimator(DepthOptions{}, scan, T_cam0_velo(), Intrinsics(), kWidth, kHeight);
  ASSERT_TRUE(estimator.ground_plane_velo().has_value());
  const CameraIntrinsics k = Intrinsics();
  int ground = 0;
  for (const double range_m : {22.0, 25.0, 28.0}) {
    // The pixel where the ground point 'range_m' ahead projects.
    const Eigen::Vector3d p_cam = T_cam0_velo() * Eigen::Vector3d(range_m, 0.3, -1.73);
    const float u = float(k.fx * p_cam.x() / p_cam.z() + k.cx);
    const float v = float(k.fy * p_cam.y() / p_cam.z() + k.cy);
    const DepthEstimate d = estimator.Estimate(u, v);
    ASSERT_NE(d.kind, DepthKind::kNone) << range_m;
    ground += d.kind == DepthKind::kGround;
    EXPECT_NEAR(d.depth_m, p_cam.z(), 0.05) << range_m;
  }
  EXPECT_GE(ground, 1);  // far ground is grazing for the object branch
}

}  // namespace
}  // namespace galimo
