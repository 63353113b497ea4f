// The rendered sensors against the scene they were rendered from: LIDAR/camera consistency,
// label and depth images, point counts, ring angles, corner count.

#include <cmath>
#include <iostream>
#include <memory>

#include <gtest/gtest.h>

#include "synth/synth_sequence.hpp"
#include "synth/io/synth_writer.hpp"

namespace galimo::synth {
namespace {

// One short urban sequence without LIDAR skew, shared by the tests of this file.
class UrbanFrame : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SynthOptions options;
    options.scenario = Scenario::kUrban;
    options.frames = 3;
    options.seed = 7;
    options.lidar_skew = false;
    generator_ = new SequenceGenerator(options);
    frame_ = new SynthFrame(generator_->Render(kFrame, 2));
  }
  static void TearDownTestSuite() {
    delete frame_;
    delete generator_;
  }
  static constexpr int kFrame = 1;
  static SequenceGenerator* generator_;
  static SynthFrame* frame_;

  const CameraFrame& camera() const { return frame_->camera; }
  std::uint8_t LabelAt(int u, int v) const { return camera().labels[static_cast<size_t>(v) * camera().width + u]; }
  double DepthAt(int u, int v) const { return camera().depth[static_cast<size_t>(v) * camera().width + u] / 256.0; }
};

SequenceGenerator* UrbanFrame::generator_ = nullptr;
SynthFrame* UrbanFrame::frame_ = nullptr;

TEST_F(UrbanFrame, ImageHasKittiSizeAndUsesTheGreyRange) {
  ASSERT_EQ(camera().width, 1241);
  ASSERT_EQ(camera().height, 376);
  ASSERT_EQ(camera().image.size(), 1241u * 376u);
  double mean = 0.0;
  for (std::uint8_t g : camera().image) mean += g;
  mean /= camera().image.size();
  EXPECT_GT(mean, 60.0);
  EXPECT_LT(mean, 190.0);
}

TEST_F(UrbanFrame, RenderingDoesNotDependOnTheThreadCount) {
  const SynthFrame again = generator_->Render(kFrame, 3);  // frame_ was rendered by 2 threads
  EXPECT_TRUE(again.camera.image == camera().image);
  EXPECT_TRUE(again.camera.labels == camera().labels);
  EXPECT_TRUE(again.camera.depth == camera().depth);
  EXPECT_TRUE(again.lidar.points == frame_->lidar.points);
  EXPECT_TRUE(again.lidar.labels == frame_->lidar.labels);
}

TEST_F(UrbanFrame, SkyLabelIffNoDepthAndRoadInTheLowerCentre) {
  int sky = 0;
  for (size_t i = 0; i < camera().labels.size(); ++i) {
    const bool is_sky = camera().labels[i] == kLabelSky;
    ASSERT_EQ(is_sky, camera().depth[i] == 0) << "pixel " << i;
    sky += is_sky;
  }
  EXPECT_GT(sky, 1000);                       // some sky above the street...
  EXPECT_LT(sky, static_cast<int>(camera().labels.size()) / 2);  // ...but a canyon
  EXPECT_EQ(LabelAt(620, 360), kLabelRoad);
  EXPECT_EQ(LabelAt(560, 340), kLabelRoad);
  EXPECT_EQ(LabelAt(620, 5) == kLabelSky || LabelAt(620, 5) == kLabelBuilding ||
                LabelAt(620, 5) == kLabelVegetation || LabelAt(620, 5) == kLabelPole, true);
}

TEST_F(UrbanFrame, DepthAndLabelsEqualTheRayCastThroughTheBvhAtEveryPixel) {
  // Cast every pixel's ray again, through the BVH instead of the renderer's image tiles, and
  // compare with the depth and label images.
  const Eigen::Isometry3d T = generator_->T_world_cam(kFrame);
  const double t = generator_->times_s()[kFrame];
  const World& world = generator_->world();
  const SceneSnapshot snap = world.Snapshot(t, generator_->motion().RouteS(t), T.translation(), 250.0);
  const PinholeCamera& cam = generator_->camera();
  int depth_wrong = 0, label_wrong = 0, hits = 0;
  for (int v = 0; v < cam.height; ++v) {
    RayHints hints;
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d d_cam = cam.k.Ray(u, v).normalized();
      Ray ray;
      ray.origin = T.translation();
      ray.dir = (T.linear() * d_cam).normalized();
      const RayHit hit = world.Raycast(ray, 250.0, snap, &hints);
      const bool sky = hit.sky() || hit.t >= 250.0;
      const double depth = sky ? 0.0 : hit.t * d_cam.z();
      const int label = sky ? int{kLabelSky} : int{hit.label};
      const bool depth_ok = std::abs(DepthAt(u, v) - depth) <= 0.5 / 256.0 + 1e-9;
      const bool label_ok = LabelAt(u, v) == label;
      if (!(depth_ok && label_ok) && depth_wrong + label_wrong < 5) {
        ADD_FAILURE() << "pixel " << u << "," << v << ": depth " << DepthAt(u, v) << " vs " << depth << ", label "
                      << int{LabelAt(u, v)} << " vs " << label;
      }
      depth_wrong += !depth_ok;
      label_wrong += !label_ok;
      hits += !sky;
    }
  }
  EXPECT_EQ(depth_wrong, 0);
  EXPECT_EQ(label_wrong, 0);
  EXPECT_GT(hits, cam.width * cam.height / 2);
}

TEST_F(UrbanFrame, LidarPointsLandOnTheirOwnSurfaceInImageAndDepth) {
  const SynthCalibration& calib = generator_->calibration();
  const PinholeCamera& cam = generator_->camera();
  int eligible = 0, consistent = 0, in_image = 0, on_sky = 0;
  for (size_t i = 0; i < frame_->lidar.points.size(); ++i) {
    const Eigen::Vector4f& p = frame_->lidar.points[i];
    const Eigen::Vector3d pc = calib.T_cam0_velo * Eigen::Vector3d(p.x(), p.y(), p.z());
    if (pc.z() < 1.0) continue;
    const Eigen::Vector2d uv = cam.k.Project(pc);
    const double u = uv.x(), v = uv.y();
    const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
    if (u0 < 2 || v0 < 2 || u0 + 3 > cam.width || v0 + 3 > cam.height) continue;
    ++in_image;
    on_sky += LabelAt(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v))) == kLabelSky;
    if (p.head<3>().norm() > 25.0) continue;
    // Away from occlusion edges: one label and smooth depth over the 4x4 neighbourhood.
    bool edge = false;
    double zmin = 1e9, zmax = 0.0;
    for (int dv = -1; dv <= 2; ++dv) {
      for (int du = -1; du <= 2; ++du) {
        edge |= LabelAt(u0 + du, v0 + dv) != LabelAt(u0, v0);
        zmin = std::min(zmin, DepthAt(u0 + du, v0 + dv));
        zmax = std::max(zmax, DepthAt(u0 + du, v0 + dv));
      }
    }
    if (edge || zmin <= 0.0 || zmax - zmin > 0.05 * zmin + 0.1) continue;
    ++eligible;
    const double fu = u - u0, fv = v - v0;
    const double z = (1 - fv) * ((1 - fu) * DepthAt(u0, v0) + fu * DepthAt(u0 + 1, v0)) +
                     fv * ((1 - fu) * DepthAt(u0, v0 + 1) + fu * DepthAt(u0 + 1, v0 + 1));
    consistent += LabelAt(u0, v0) == frame_->lidar.labels[i] && std::abs(z - pc.z()) < 0.05;
  }
  std::cout << "consistency: " << consistent << " of " << eligible << " points within 25 m ("
            << 100.0 * consistent / std::max(eligible, 1) << " %), " << in_image << " in the image, "
            << on_sky << " on sky\n";
  ASSERT_GT(eligible, 5000);
  EXPECT_GE(static_cast<double>(consistent) / eligible, 0.95) << consistent << " of " << eligible;
  EXPECT_GT(in_image, 10000);
  EXPECT_EQ(on_sky, 0);
}

TEST_F(UrbanFrame, ScanHasHdl64ePointCountRangesAndRingAngles) {
  const LidarSweep& scan = frame_->lidar;
  EXPECT_GE(scan.points.size(), 100000u);
  EXPECT_LE(scan.points.size(), 130000u);
  const auto elevations = HdlRingElevationsDeg();
  int rings_seen[64] = {};
  for (size_t i = 0; i < scan.points.size(); ++i) {
    const Eigen::Vector4f& p = scan.points[i];
    const double range = p.head<3>().norm();
    ASSERT_LE(range, 120.2);
    ASSERT_GE(p.w(), 0.0f);
    ASSERT_LE(p.w(), 1.0f);
    ASSERT_NE(scan.labels[i], kLabelSky);
    const double elevation = std::atan2(p.z(), std::hypot(p.x(), p.y())) * 180.0 / M_PI;
    ASSERT_NEAR(elevation, elevations[scan.rings[i]], 1e-3) << "point " << i;
    ++rings_seen[scan.rings[i]];
  }
  for (int r = 8; r < 64; ++r) EXPECT_GT(rings_seen[r], 500) << "ring " << r;
}

TEST(Exposure, ChangesByAFewPercentFromFrameToFrame) {
  SynthOptions options;
  options.frames = 200;
  const SequenceGenerator generator(options);
  double mean_step = 0.0;
  for (int i = 1; i < generator.num_frames(); ++i) {
    const double step = std::abs(generator.exposure(i) - generator.exposure(i - 1));
    EXPECT_LT(step, 0.15) << i;
    EXPECT_NEAR(generator.exposure(i), 1.0, 0.2) << i;
    mean_step += step / (generator.num_frames() - 1);
  }
  EXPECT_GT(mean_step, 0.01);
  EXPECT_LT(mean_step, 0.06);
  EXPECT_NEAR(generator.times_s()[199] / 199.0, 0.1037, 0.0005);
}

TEST_F(UrbanFrame, ImageHasEnoughTrackableCorners) {
  const int corners = CountCorners(camera());
  std::cout << "corners: " << corners << "\n";
  EXPECT_GE(corners, 1500);
}

// Mean x of the points on a wall 30 m behind the car, left and right of the seam of the sweep.
std::pair<double, double> WallBehind(bool skew) {
  RoadSegment road;
  road.length_m = 400.0;
  MotionOptions motion_options;
  motion_options.start_s_m = 100.0;
  motion_options.cruise_min_mps = motion_options.cruise_max_mps = motion_options.initial_speed_mps = 10.0;
  World world(RoadNetwork({road}, 60.0), RoadProfile{}, motion_options, 1);
  Primitive wall;
  wall.center = {80.0, 0.0, 3.0};
  wall.half = {0.5, 30.0, 3.0};
  wall.label = kLabelWall;
  world.AddStatic(wall);
  world.Finalize();
  const VehicleMotion motion(world.roads(), world.motion(), 1, 2.0);
  LidarOptions options;
  options.skew = skew;
  options.range_sigma_m = 0.0;
  const LidarSweep sweep = LidarScanner(world, options).Scan(motion, 1.0, 3, 1);
  double left = 0.0, right = 0.0;
  int n_left = 0, n_right = 0;
  for (size_t i = 0; i < sweep.points.size(); ++i) {
    const Eigen::Vector4f& p = sweep.points[i];
    if (sweep.labels[i] != kLabelWall || p.x() > 0.0 || std::abs(p.y()) > 8.0) continue;
    if (p.y() > 0.0) left += p.x(), ++n_left;
    else right += p.x(), ++n_right;
  }
  EXPECT_GT(n_left, 100);
  EXPECT_GT(n_right, 100);
  return {left / std::max(n_left, 1), right / std::max(n_right, 1)};
}

TEST(Skew, SweepIsSkewedByTheMotionUnlessTurnedOff) {
  // The head turns clockwise from the rear: the rear-left half was measured ~50 ms before the
  // frame time (car 0.5 m further back, the wall nearer), the rear-right half ~50 ms after.
  const auto [left_skew, right_skew] = WallBehind(true);
  EXPECT_NEAR(left_skew - right_skew, 10.0 * 0.1 * 0.95, 0.2);  // 0.1 s at 10 m/s
  const auto [left, right] = WallBehind(false);
  EXPECT_NEAR(left - right, 0.0, 0.02);
  EXPECT_NEAR(left, -29.5, 0.1);  // the car at s = 110 m, the wall face at x = 80.5 m
}

}  // namespace
}  // namespace galimo::synth
