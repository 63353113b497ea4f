#pragma once
// A generated KITTI-like sequence (pure): the world, the drive, the sensors and per-frame
// rendering. Nothing here touches files; synth_writer.hpp writes the KITTI layout.
//
// Frames: timestamps about 10 Hz with KITTI-like jitter, frame 0 at t = 0. Poses are KITTI's
// T_cam0_cami (camera 0 of frame i into camera 0 of frame 0). T_cam0_velo and P0..P3 are those of
// KITTI sequences 00-02.
//
// A sequence either drives a scenario world (a simulated drive, VehicleMotion) or clones a given
// drive (RouteInput): its poses are the ground truth written, exactly, and the world is laid out
// around them (route_layout.hpp; docs/design.md, "Routes from real poses"). World frame of a
// clone: the Velodyne of frame 0 at (0, 0, velo height) with the world's axes. The sensors ride on
// the world's ground: where a revisit's given height disagrees with the first pass, they are
// lowered by RouteLayout::frame_lift_m (the poses written stay the given ones).

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/geometry.hpp"
#include "synth/camera_renderer.hpp"
#include "synth/lidar_scanner.hpp"
#include "synth/route_layout.hpp"
#include "synth/trajectory.hpp"
#include "synth/world.hpp"

namespace galimo::synth {

struct SynthOptions {
  Scenario scenario = Scenario::kUrban;  // urban (like KITTI 04), highway (01), suburban (00)
  int frames = 0;                        // number of frames, >= 2; 0 = the scenario's default
  std::uint64_t seed = 1;                // everything random derives from it
  bool lidar_skew = true;                // sweep skewed by the motion during the 0.1 s rotation
  CameraOptions camera;
  LidarOptions lidar;                    // skew overridden by lidar_skew

  static constexpr auto Fields() {
    using O = SynthOptions;
    using options::Field;
    return std::tuple{
        Field{"scenario", &O::scenario},
        Field{"frames", &O::frames, options::Closed(0, 100000)},
        Field{"seed", &O::seed},
        Field{"lidar_skew", &O::lidar_skew},
        Field{"camera", &O::camera},
        Field{"lidar", &O::lidar},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(frames == 0 || frames >= 2, "frames", "must be >= 2 (or 0: the scenario's default)");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
  int num_frames() const;  // frames or the default
};

// A drive to clone.
struct RouteInput {
  Trajectory T_cam0_cami;        // KITTI ground truth, at least 2 poses
  std::vector<double> times_s;   // one per pose, non-decreasing; empty: KITTI's frame period

  bool IsValid(std::string* why) const;
};

struct SynthCalibration {
  std::array<Eigen::Matrix<double, 3, 4>, 4> P;  // projection matrices of cameras 0..3
  Eigen::Isometry3d T_cam0_velo = Eigen::Isometry3d::Identity();  // KITTI "Tr"
};

// The calibration of KITTI odometry sequences 00-02.
SynthCalibration KittiCalibration00();

struct SynthFrame {
  CameraFrame camera;
  LidarSweep lidar;
};

class SequenceGenerator {
 public:
  // Precondition: options.IsValid().
  explicit SequenceGenerator(const SynthOptions& options);
  // Clones the first options.frames poses of `route` (0: all); options.scenario is not used.
  // Precondition: options.IsValid(), route.IsValid(), options.frames <= the route's poses.
  SequenceGenerator(const SynthOptions& options, const RouteInput& route);

  int num_frames() const { return static_cast<int>(times_s_.size()); }
  const std::vector<double>& times_s() const { return times_s_; }
  const Trajectory& poses() const { return poses_; }  // T_cam0_cami
  // The auto-exposure's error on frame i (hunting): its exposure over the metered one, 1 = on target.
  double exposure(int frame) const { return exposure_[frame]; }
  const SynthCalibration& calibration() const { return calibration_; }
  const PinholeCamera& camera() const { return camera_; }
  const World& world() const { return *world_; }
  const EgoMotion& motion() const { return *motion_; }
  const RouteLayout* route_layout() const { return layout_.get(); }  // null: a scenario world
  Eigen::Isometry3d T_world_cam(int frame) const;

  // Renders frame i with `threads` >= 1 threads inside the frame; the frame does not depend on it.
  SynthFrame Render(int frame, int threads) const;
  CameraFrame RenderCamera(int frame, int threads) const;
  LidarSweep ScanLidar(int frame, int threads) const;

 private:
  SequenceGenerator(const SynthOptions& options, const RouteInput* route);
  void DriveScenario();
  void DriveRoute(const RouteInput& route);

  SynthOptions options_;
  SynthCalibration calibration_;
  PinholeCamera camera_;
  Eigen::Isometry3d T_velo_cam_;  // exact inverse of Tr (whose rotation is not quite orthonormal)
  std::unique_ptr<World> world_;
  std::unique_ptr<EgoMotion> motion_;
  std::unique_ptr<RouteLayout> layout_;
  std::unique_ptr<CameraRenderer> renderer_;
  std::unique_ptr<LidarScanner> scanner_;
  std::vector<double> times_s_;
  std::vector<double> exposure_;
  Trajectory poses_;
};

}  // namespace galimo::synth
