#pragma once
// The ego vehicle's drive along the route of a synthetic world (pure): a speed profile that keeps
// to a time-varying cruise speed, slows for curves and stops where told, and a pose model with the
// small pitch and roll a car body shows when it brakes, accelerates and turns.
//
// Vehicle frame = Velodyne frame V: x forward, y left, z up, origin at the LIDAR, mounted
// `velo_height_m` above the road.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/options.hpp"
#include "synth/road_network.hpp"

namespace galimo::synth {

struct StopPoint {
  double s_m = 0.0;     // route arc length of the stop line
  double wait_s = 2.0;  // standing time
};

struct MotionOptions {
  double start_s_m = 120.0;          // route arc length at t = 0 [m], >= 0
  double lane_offset_m = -1.75;      // lateral offset of the ego lane, left positive [m]
  double cruise_min_mps = 10.0;      // cruise speed oscillates in [min, max] [m/s], > 0
  double cruise_max_mps = 14.0;
  double initial_speed_mps = 11.0;   // speed at t = 0 [m/s], >= 0
  double max_accel_mps2 = 1.5;       // (0, 5]
  double max_brake_mps2 = 2.5;       // (0, 8]
  double max_lateral_accel_mps2 = 2.5;  // sets the speed in curves, (0, 8]
  double velo_height_m = 1.73;       // LIDAR above the road [m]
  std::vector<StopPoint> stops;      // in increasing s

  static constexpr auto Fields() {
    using O = MotionOptions;
    using options::Field;
    return std::tuple{
        Field{"start_s_m", &O::start_s_m, options::AtLeast(0)},
        Field{"lane_offset_m", &O::lane_offset_m},
        Field{"cruise_min_mps", &O::cruise_min_mps, options::Above(0)},
        Field{"cruise_max_mps", &O::cruise_max_mps},
        Field{"initial_speed_mps", &O::initial_speed_mps, options::AtLeast(0)},
        Field{"max_accel_mps2", &O::max_accel_mps2, options::LeftOpen(0, 5)},
        Field{"max_brake_mps2", &O::max_brake_mps2, options::LeftOpen(0, 8)},
        Field{"max_lateral_accel_mps2", &O::max_lateral_accel_mps2, options::LeftOpen(0, 8)},
        Field{"velo_height_m", &O::velo_height_m},
        Field{"stops", &O::stops},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// The ego vehicle's motion as the sensors see it: a simulated drive (VehicleMotion) or given poses
// (PoseMotion, pose_motion.hpp).
class EgoMotion {
 public:
  virtual ~EgoMotion() = default;
  // Pose of the Velodyne in the world at time t [s].
  virtual Eigen::Isometry3d T_world_velo(double t_s) const = 0;
  // Arc length of the ego's place along the route (road 0) at time t [m].
  virtual double RouteS(double t_s) const = 0;
};

class VehicleMotion : public EgoMotion {
 public:
  // Simulates the drive for duration_s (+ one LIDAR sweep) with steps of 10 ms.
  VehicleMotion(const RoadNetwork& roads, const MotionOptions& options, std::uint64_t seed,
                double duration_s);

  // Interpolated; t clamped to the simulation.
  Eigen::Isometry3d T_world_velo(double t_s) const override;
  double RouteS(double t_s) const override { return Sample(s_, t_s); }
  double Speed(double t_s) const { return Sample(v_, t_s); }
  double max_route_s() const { return s_.back(); }

 private:
  double Sample(const std::vector<double>& values, double t_s) const;
  double CruiseSpeed(double t_s) const;
  std::vector<double> CurveSpeedLimit() const;
  void Simulate(double duration_s);

  const RoadNetwork* roads_;
  MotionOptions options_;
  static constexpr double kDt = 0.01;
  static constexpr double kLimitStepM = 1.0;
  std::vector<double> s_, v_, a_;  // per simulation step
  double phase_[6] = {0, 0, 0, 0, 0, 0};  // oscillation phases from the seed
};

}  // namespace galimo::synth
