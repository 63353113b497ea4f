#include "synth/synth_sequence.hpp"

#include <cmath>

#include "common/random.hpp"

namespace galimo::synth {
namespace {

Eigen::Matrix<double, 3, 4> Rows(const std::array<double, 12>& v) {
  Eigen::Matrix<double, 3, 4> m;
  for (int i = 0; i < 12; ++i) m(i / 4, i % 4) = v[i];
  return m;
}

// KITTI's frame period: the camera is triggered by the spinning Velodyne, about 9.65 Hz, with
// timestamps jittering by a few 0.1 ms (as in KITTI's times.txt).
constexpr double kFramePeriodS = 0.10367;

}  // namespace

SynthCalibration KittiCalibration00() {
  SynthCalibration c;
  c.P[0] = Rows({718.856, 0, 607.1928, 0, 0, 718.856, 185.2157, 0, 0, 0, 1, 0});
  c.P[1] = Rows({718.856, 0, 607.1928, -386.1448, 0, 718.856, 185.2157, 0, 0, 0, 1, 0});
  c.P[2] = Rows({718.856, 0, 607.1928, 45.38225, 0, 718.856, 185.2157, -0.1130887, 0, 0, 1, 0.003779761});
  c.P[3] = Rows({718.856, 0, 607.1928, -337.2877, 0, 718.856, 185.2157, 2.369057, 0, 0, 1, 0.004915215});
  const Eigen::Matrix<double, 3, 4> tr =
      Rows({4.276802385584e-04, -9.999672484946e-01, -8.084491683471e-03, -1.198459927713e-02,
            -7.210626507497e-03, 8.081198471645e-03, -9.999413164504e-01, -5.403984729748e-02,
            9.999738645903e-01, 4.859485810390e-04, -7.206933692422e-03, -2.921968648686e-01});
  c.T_cam0_velo.linear() = tr.leftCols<3>();
  c.T_cam0_velo.translation() = tr.col(3);
  return c;
}

int SynthOptions::num_frames() const { return frames > 0 ? frames : DefaultFrames(scenario); }

SequenceGenerator::SequenceGenerator(const SynthOptions& options)
    : options_(options), calibration_(KittiCalibration00()) {
  T_velo_cam_ = Eigen::Isometry3d(calibration_.T_cam0_velo.matrix().inverse());
  options_.lidar.skew = options_.lidar_skew;
  const int n = options_.num_frames();
  Rng rng(Rng::DeriveSeed(options_.seed, 1));
  double exposure = 1.0;
  for (int i = 0; i < n; ++i) {
    times_s_.push_back(i == 0 ? 0.0 : times_s_.back() + kFramePeriodS + rng.Uniform(-2.5e-4, 2.5e-4));
    // Auto-exposure hunting: a few percent from frame to frame, pulled back towards the target.
    exposure = 1.0 + 0.6 * (exposure - 1.0) + 0.03 * rng.Normal();
    exposure_.push_back(exposure);
  }
  // Drive length at the scenario's top cruise speed, plus a margin.
  const double top_speed_mps = options_.scenario == Scenario::kHighway ? 25.5
                               : options_.scenario == Scenario::kUrban ? 14.5 : 11.5;
  const double route_needed = times_s_.back() * top_speed_mps + 50.0;
  world_ = World::Build(options_.scenario, options_.seed, route_needed);
  motion_ = std::make_unique<VehicleMotion>(world_->roads(), world_->motion(),
                                            Rng::DeriveSeed(options_.seed, 2), times_s_.back());
  renderer_ = std::make_unique<CameraRenderer>(*world_, camera_, options_.camera);
  scanner_ = std::make_unique<LidarScanner>(*world_, options_.lidar);
  // T_cam0_cami = T_cam_velo T_velo0_veloi T_velo_cam, with the Velodyne poses exact isometries.
  const Eigen::Isometry3d T_velo0_world = motion_->T_world_velo(times_s_[0]).inverse();
  poses_.push_back(Eigen::Isometry3d::Identity());
  for (int i = 1; i < n; ++i) {
    const Eigen::Isometry3d T_velo0_veloi = T_velo0_world * motion_->T_world_velo(times_s_[i]);
    poses_.push_back(Eigen::Isometry3d(calibration_.T_cam0_velo.matrix() * T_velo0_veloi.matrix() * T_velo_cam_.matrix()));
  }
}

Eigen::Isometry3d SequenceGenerator::T_world_cam(int frame) const {
  return Eigen::Isometry3d(motion_->T_world_velo(times_s_[frame]).matrix() * T_velo_cam_.matrix());
}

CameraFrame SequenceGenerator::RenderCamera(int frame, int threads) const {
  const double t = times_s_[frame];
  const Eigen::Isometry3d T = T_world_cam(frame);
  const SceneSnapshot snapshot =
      world_->Snapshot(t, motion_->RouteS(t), T.translation(), options_.camera.max_range_m);
  return renderer_->Render(T, snapshot, exposure_[frame], Rng::DeriveSeed(options_.seed, 1000 + frame), threads);
}

LidarSweep SequenceGenerator::ScanLidar(int frame, int threads) const {
  return scanner_->Scan(*motion_, times_s_[frame], Rng::DeriveSeed(options_.seed, 500000 + frame), threads);
}

SynthFrame SequenceGenerator::Render(int frame, int threads) const {
  SynthFrame out;
  out.camera = RenderCamera(frame, threads);
  out.lidar = ScanLidar(frame, threads);
  return out;
}

}  // namespace galimo::synth
