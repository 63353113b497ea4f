#include "synth/trajectory.hpp"

#include <algorithm>
#include <cmath>

#include "common/random.hpp"

namespace galimo::synth {

void MotionOptions::CheckRelations(options::Check& check) const {
  check.Require(cruise_max_mps >= cruise_min_mps, "cruise_max_mps", "must be >= cruise_min_mps");
  for (size_t i = 1; i < stops.size(); ++i) {
    check.Require(stops[i].s_m > stops[i - 1].s_m, "stops", "must be in increasing s_m");
  }
}

VehicleMotion::VehicleMotion(const RoadNetwork& roads, const MotionOptions& options,
                             std::uint64_t seed, double duration_s)
    : roads_(&roads), options_(options) {
  Rng rng(seed);
  for (double& phase : phase_) phase = rng.Uniform(0.0, 2.0 * M_PI);
  Simulate(duration_s + 0.2);
}

double VehicleMotion::CruiseSpeed(double t) const {
  // Two slow oscillations: drivers vary their speed over tens of seconds.
  const double mid = 0.5 * (options_.cruise_min_mps + options_.cruise_max_mps);
  const double amp = 0.5 * (options_.cruise_max_mps - options_.cruise_min_mps);
  const double w = 0.7 * std::sin(2.0 * M_PI * t / 23.0 + phase_[0]) +
                   0.3 * std::sin(2.0 * M_PI * t / 9.0 + phase_[1]);
  return mid + amp * w;
}

// Speed limit from curvature on a 1 m grid, then a backward pass so the car brakes in time.
std::vector<double> VehicleMotion::CurveSpeedLimit() const {
  const int n = static_cast<int>(roads_->route_length_m() / kLimitStepM) + 2;
  std::vector<double> limit(n);
  for (int i = 0; i < n; ++i) {
    const double k = std::abs(roads_->RoutePose(i * kLimitStepM).curvature_per_m);
    limit[i] = k > 1e-6 ? std::sqrt(options_.max_lateral_accel_mps2 / k) : 1e9;
  }
  const double brake = 0.7 * options_.max_brake_mps2;
  for (int i = n - 2; i >= 0; --i) {
    limit[i] = std::min(limit[i], std::sqrt(limit[i + 1] * limit[i + 1] + 2.0 * brake * kLimitStepM));
  }
  return limit;
}

void VehicleMotion::Simulate(double duration_s) {
  const std::vector<double> curve_limit = CurveSpeedLimit();
  const int steps = static_cast<int>(std::ceil(duration_s / kDt)) + 2;
  double s = options_.start_s_m, v = options_.initial_speed_mps, a = 0.0, wait = 0.0;
  size_t next_stop = 0;
  while (next_stop < options_.stops.size() && options_.stops[next_stop].s_m < s) ++next_stop;
  const double brake = 0.7 * options_.max_brake_mps2;
  for (int i = 0; i < steps; ++i) {
    s_.push_back(s);
    v_.push_back(v);
    a_.push_back(a);
    const int cell = std::clamp(static_cast<int>(s / kLimitStepM), 0, int(curve_limit.size()) - 1);
    double target = std::min(CruiseSpeed(i * kDt), curve_limit[cell]);
    if (next_stop < options_.stops.size()) {
      // Brake towards the stop line, stand there for wait_s, then drive on.
      const double gap = options_.stops[next_stop].s_m - s;
      target = std::min(target, std::sqrt(2.0 * brake * std::max(0.0, gap - 1.0)));
      if (gap < 1.0) {
        target = 0.0;
        if (v < 0.05) wait += kDt;
        if (wait >= options_.stops[next_stop].wait_s) {
          ++next_stop;
          wait = 0.0;
        }
      }
    }
    // First-order response of the acceleration (no jerk steps), bounded by the car's limits.
    const double a_cmd = std::clamp((target - v) / 0.6, -options_.max_brake_mps2, options_.max_accel_mps2);
    a += (a_cmd - a) * kDt / 0.4;
    v = std::max(0.0, v + a * kDt);
    if (v == 0.0 && a < 0.0) a = 0.0;
    s += v * kDt;
  }
}

double VehicleMotion::Sample(const std::vector<double>& values, double t_s) const {
  const double x = std::clamp(t_s / kDt, 0.0, static_cast<double>(values.size() - 1));
  const size_t i = std::min(static_cast<size_t>(x), values.size() - 2);
  const double f = x - static_cast<double>(i);
  return values[i] * (1.0 - f) + values[i + 1] * f;
}

Eigen::Isometry3d VehicleMotion::T_world_velo(double t_s) const {
  const double s = Sample(s_, t_s), v = Sample(v_, t_s), a = Sample(a_, t_s);
  const RoadPose road = roads_->RoutePose(s);
  const Eigen::Vector2d left(-std::sin(road.heading_rad), std::cos(road.heading_rad));
  const Eigen::Vector2d xy = road.position + options_.lane_offset_m * left;
  // Body motion: pitch forward under braking, roll outward in turns, plus small road oscillations.
  const double a_lat = v * v * road.curvature_per_m;
  const double wobble = std::sin(2.0 * M_PI * 1.3 * t_s + phase_[2]);
  const double pitch = -0.005 * a + 0.0015 * wobble + 0.001 * std::sin(2.0 * M_PI * 0.37 * t_s + phase_[3]);
  const double roll = 0.004 * a_lat + 0.001 * std::sin(2.0 * M_PI * 0.9 * t_s + phase_[4]);
  const double yaw = road.heading_rad + 0.002 * std::sin(2.0 * M_PI * 0.21 * t_s + phase_[5]);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX())).toRotationMatrix();
  T.translation() = Eigen::Vector3d(xy.x(), xy.y(), options_.velo_height_m + 0.008 * wobble);
  return T;
}

}  // namespace galimo::synth
