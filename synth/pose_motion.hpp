#pragma once
// The ego motion of a given drive (pure): Velodyne poses at the frame times, interpolated between
// frames (translation linear, rotation along the geodesic) and extrapolated at the same rates
// before the first and after the last frame, where a LIDAR sweep around them needs poses.
//
// At a frame time the pose is the given one, exactly (docs/design.md, "Routes from real poses").

#include <vector>

#include <Eigen/Geometry>

#include "synth/trajectory.hpp"

namespace galimo::synth {

class PoseMotion : public EgoMotion {
 public:
  // T_world_velo: one pose per frame; times_s: the frame times (non-decreasing); route_s_m: the
  // route arc length of each frame. Precondition: equal sizes >= 2.
  PoseMotion(std::vector<Eigen::Isometry3d> T_world_velo, std::vector<double> times_s,
             std::vector<double> route_s_m);

  Eigen::Isometry3d T_world_velo(double t_s) const override;
  double RouteS(double t_s) const override;

 private:
  // Interval i (frames i, i + 1) holding t, and the fraction of t along it (< 0 or > 1 outside).
  size_t Interval(double t_s, double* fraction) const;

  std::vector<Eigen::Isometry3d> poses_;
  std::vector<double> times_s_;
  std::vector<double> route_s_m_;
};

}  // namespace galimo::synth
