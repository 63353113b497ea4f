#include "synth/pose_motion.hpp"

#include <algorithm>

namespace galimo::synth {

PoseMotion::PoseMotion(std::vector<Eigen::Isometry3d> T_world_velo, std::vector<double> times_s,
                       std::vector<double> route_s_m)
    : poses_(std::move(T_world_velo)), times_s_(std::move(times_s)), route_s_m_(std::move(route_s_m)) {}

size_t PoseMotion::Interval(double t_s, double* fraction) const {
  const auto it = std::upper_bound(times_s_.begin(), times_s_.end(), t_s);
  const size_t i = std::clamp<size_t>(static_cast<size_t>(it - times_s_.begin()), 1, times_s_.size() - 1) - 1;
  const double dt = times_s_[i + 1] - times_s_[i];
  *fraction = dt > 0.0 ? (t_s - times_s_[i]) / dt : 0.0;
  return i;
}

Eigen::Isometry3d PoseMotion::T_world_velo(double t_s) const {
  double f = 0.0;
  const size_t i = Interval(t_s, &f);
  if (f == 0.0) return poses_[i];
  if (f == 1.0) return poses_[i + 1];
  const Eigen::Isometry3d& a = poses_[i];
  const Eigen::Isometry3d& b = poses_[i + 1];
  // Rotation: a fraction f of the relative rotation's angle about its axis (f outside [0, 1]
  // extrapolates at the same angular rate); translation: linear.
  const Eigen::AngleAxisd delta(Eigen::Quaterniond(a.linear().transpose() * b.linear()).normalized());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = a.linear() * Eigen::AngleAxisd(f * delta.angle(), delta.axis()).toRotationMatrix();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  return out;
}

double PoseMotion::RouteS(double t_s) const {
  double f = 0.0;
  const size_t i = Interval(t_s, &f);
  return route_s_m_[i] + f * (route_s_m_[i + 1] - route_s_m_[i]);
}

}  // namespace galimo::synth
