#include "synth/synth_sequence.hpp"

#include <cmath>

#include "common/random.hpp"
#include "synth/pose_motion.hpp"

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

bool RouteInput::IsValid(std::string* why) const {
  if (T_cam0_cami.size() < 2) {
    *why = "poses: a route needs at least 2 (got " + std::to_string(T_cam0_cami.size()) + ")";
    return false;
  }
  if (!times_s.empty() && times_s.size() != T_cam0_cami.size()) {
    *why = "times: " + std::to_string(times_s.size()) + " times for " + std::to_string(T_cam0_cami.size()) + " poses";
    return false;
  }
  for (size_t i = 1; i < times_s.size(); ++i) {
    if (!(times_s[i] >= times_s[i - 1])) {
      *why = "times: frame " + std::to_string(i) + " is earlier than frame " + std::to_string(i - 1);
      return false;
    }
  }
  return true;
}

SequenceGenerator::SequenceGenerator(const SynthOptions& options) : SequenceGenerator(options, nullptr) {}

SequenceGenerator::SequenceGenerator(const SynthOptions& options, const RouteInput& route)
    : SequenceGenerator(options, &route) {}

SequenceGenerator::SequenceGenerator(const SynthOptions& options, const RouteInput* route)
    : options_(options), calibration_(KittiCalibration00()) {
  T_velo_cam_ = Eigen::Isometry3d(calibration_.T_cam0_velo.matrix().inverse());
  options_.lidar.skew = options_.lidar_skew;
  const int poses = route ? static_cast<int>(route->T_cam0_cami.size()) : 0;
  const int n = route ? (options_.frames > 0 ? options_.frames : poses) : options_.num_frames();
  Rng rng(Rng::DeriveSeed(options_.seed, 1));
  double exposure = 1.0;
  for (int i = 0; i < n; ++i) {
    times_s_.push_back(i == 0 ? 0.0 : times_s_.back() + kFramePeriodS + rng.Uniform(-2.5e-4, 2.5e-4));
    // Auto-exposure hunting: a few percent from frame to frame, pulled back towards the target.
    exposure = 1.0 + 0.6 * (exposure - 1.0) + 0.03 * rng.Normal();
    exposure_.push_back(exposure);
  }
  if (route) {
    DriveRoute(*route);
  } else {
    DriveScenario();
  }
  renderer_ = std::make_unique<CameraRenderer>(*world_, camera_, options_.camera);
  scanner_ = std::make_unique<LidarScanner>(*world_, options_.lidar);
}

void SequenceGenerator::DriveScenario() {
  // Drive length at the scenario's top cruise speed, plus a margin.
  const double top_speed_mps = options_.scenario == Scenario::kHighway ? 25.5
                               : options_.scenario == Scenario::kUrban ? 14.5 : 11.5;
  const double route_needed = times_s_.back() * top_speed_mps + 50.0;
  world_ = World::Build(options_.scenario, options_.seed, route_needed);
  auto motion = std::make_unique<VehicleMotion>(world_->roads(), world_->motion(),
                                                Rng::DeriveSeed(options_.seed, 2), times_s_.back());
  // T_cam0_cami = T_cam_velo T_velo0_veloi T_velo_cam, with the Velodyne poses exact isometries.
  const Eigen::Isometry3d T_velo0_world = motion->T_world_velo(times_s_[0]).inverse();
  poses_.push_back(Eigen::Isometry3d::Identity());
  for (size_t i = 1; i < times_s_.size(); ++i) {
    const Eigen::Isometry3d T_velo0_veloi = T_velo0_world * motion->T_world_velo(times_s_[i]);
    poses_.push_back(Eigen::Isometry3d(calibration_.T_cam0_velo.matrix() * T_velo0_veloi.matrix() * T_velo_cam_.matrix()));
  }
  motion_ = std::move(motion);
}

void SequenceGenerator::DriveRoute(const RouteInput& route) {
  const size_t n = times_s_.size();
  poses_.assign(route.T_cam0_cami.begin(), route.T_cam0_cami.begin() + n);  // the ground truth, as given
  if (!route.times_s.empty()) times_s_.assign(route.times_s.begin(), route.times_s.begin() + n);
  RouteLayoutOptions layout_options;
  layout_options.velo_height_m = MotionOptions().velo_height_m;
  // T_world_veloi = T_world_velo0 T_velo_cam T_cam0_cami T_cam_velo.
  Eigen::Isometry3d T_world_velo0 = Eigen::Isometry3d::Identity();
  T_world_velo0.translation().z() = layout_options.velo_height_m;
  std::vector<Eigen::Isometry3d> T_world_velo;
  for (const Eigen::Isometry3d& T_cam0_cami : poses_) {
    T_world_velo.emplace_back(T_world_velo0.matrix() * T_velo_cam_.matrix() * T_cam0_cami.matrix() *
                              calibration_.T_cam0_velo.matrix());
  }
  layout_ = std::make_unique<RouteLayout>(LayOutRoute(T_world_velo, times_s_, layout_options));
  world_ = World::BuildAlongRoute(*layout_, options_.seed);
  // The sensors ride on the world's ground (route_layout.hpp, frame_lift_m).
  for (size_t i = 0; i < n; ++i) T_world_velo[i].translation().z() -= layout_->frame_lift_m[i];
  motion_ = std::make_unique<PoseMotion>(std::move(T_world_velo), times_s_, layout_->frame_s_m);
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
