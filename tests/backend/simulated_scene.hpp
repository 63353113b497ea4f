#pragma once
// A simulated frontend output with known truth, for the backend tests: a static random landmark
// field (road, buildings, vegetation, far points) plus moving cars, seen from a camera that drives
// a smooth curving path at KITTI geometry, with pixel noise, LIDAR-like depth for near points,
// track births and deaths and Cityscapes labels.

#include <cstdint>

#include "common/geometry.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo::testing {

struct SceneOptions {
  int frames = 150;
  double dt_s = 0.1;
  double speed_mps = 9.0;
  double yaw_amplitude_rad = 0.6;     // heading = amplitude * sin(2 pi s / period)
  double yaw_period_m = 250.0;
  double pixel_noise_px = 0.5;
  double vegetation_pixel_noise_px = 2.0;   // leaves move: vegetation observations are noisier
  double depth_noise_m = 0.05;
  double vegetation_depth_noise_m = 0.6;
  double depth_outlier_rate = 0.02;   // depths off by +3..8 m (foreground/background mix-ups)
  double max_depth_m = 30.0;
  double depth_rate = 0.8;            // share of near non-ground observations with depth
  double points_per_m = 9.0;          // static landmarks per metre of path
  int moving_cars = 3;
  double birth_rate = 0.7;            // chance per frame that a visible untracked point is picked up
  double death_rate = 0.02;           // chance per frame that a track ends
  bool labels = true;                 // false: every label kNoLabel
  std::uint64_t seed = 1;
};

struct SimulatedScene {
  FrontendSequence tracks;
  Trajectory ground_truth;  // KITTI poses T_cam0_cami
};

SimulatedScene SimulateScene(const SceneOptions& options);

// Mean KITTI-style relative translation error [%] over segments of `length_m` starting every
// 5 frames (own helper, independent of common/metrics).
double SegmentDriftPct(const Trajectory& ground_truth, const Trajectory& estimate, double length_m);

}  // namespace galimo::testing
