// Test helper shared by the synth tests: horizontal distance to a primitive's footprint.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "synth/scene.hpp"

namespace galimo::synth {

// Horizontal distance from p to the footprint of a primitive (a box's rectangle, an ellipsoid's
// bounding rectangle, a cylinder's circle) [m].
inline double FootprintDistance(const Primitive& q, const Eigen::Vector2d& p) {
  const Eigen::Vector2d d = p - q.center.head<2>();
  if (q.shape == Shape::kCylinder) return std::max(0.0, d.norm() - q.BoundingRadiusXY());
  const double u = std::abs(d.dot(Eigen::Vector2d(q.cos_yaw, q.sin_yaw))) - q.half.x();
  const double v = std::abs(d.dot(Eigen::Vector2d(-q.sin_yaw, q.cos_yaw))) - q.half.y();
  return std::hypot(std::max(u, 0.0), std::max(v, 0.0));
}

}  // namespace galimo::synth
