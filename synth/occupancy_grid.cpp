#include "synth/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {

OccupancyGrid::OccupancyGrid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double cell_m)
    : lo_(lo), cell_m_(cell_m) {
  nx_ = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell_m)) + 1;
  ny_ = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell_m)) + 1;
  cells_.assign(static_cast<size_t>(nx_) * ny_, kEmpty);
}

void OccupancyGrid::KeepOut(const std::vector<Eigen::Vector2d>& track, double radius_m) {
  const int r = static_cast<int>(std::ceil(radius_m / cell_m_)) + 1;
  for (size_t i = 0; i + 1 < track.size(); ++i) {
    const Eigen::Vector2d a = track[i], b = track[i + 1];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / cell_m_)));
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(k) / steps);
      const int cx = static_cast<int>(std::floor((p.x() - lo_.x()) / cell_m_));
      const int cy = static_cast<int>(std::floor((p.y() - lo_.y()) / cell_m_));
      for (int y = std::max(0, cy - r); y <= std::min(ny_ - 1, cy + r); ++y) {
        for (int x = std::max(0, cx - r); x <= std::min(nx_ - 1, cx + r); ++x) {
          const Eigen::Vector2d c = lo_ + cell_m_ * Eigen::Vector2d(x + 0.5, y + 0.5);
          if ((c - p).norm() <= radius_m) cells_[static_cast<size_t>(y) * nx_ + x] = kKeepOut;
        }
      }
    }
  }
}

template <class F>
bool OccupancyGrid::AnyCell(const Primitive& p, F f) const {
  const Eigen::Vector2d c = p.center.head<2>();
  const Eigen::Vector2d u(p.cos_yaw, p.sin_yaw), v(-p.sin_yaw, p.cos_yaw);
  const double reach = p.BoundingRadiusXY();
  const int x0 = std::max(0, static_cast<int>(std::floor((c.x() - reach - lo_.x()) / cell_m_)));
  const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((c.x() + reach - lo_.x()) / cell_m_)));
  const int y0 = std::max(0, static_cast<int>(std::floor((c.y() - reach - lo_.y()) / cell_m_)));
  const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((c.y() + reach - lo_.y()) / cell_m_)));
  const int cx = static_cast<int>(std::floor((c.x() - lo_.x()) / cell_m_));
  const int cy = static_cast<int>(std::floor((c.y() - lo_.y()) / cell_m_));
  if (cx >= 0 && cy >= 0 && cx < nx_ && cy < ny_ && f(static_cast<size_t>(cy) * nx_ + cx)) return true;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2d d = lo_ + cell_m_ * Eigen::Vector2d(x + 0.5, y + 0.5) - c;
      // 5 cm inside: objects that touch (facades in a row, the chunks of a hedge) do not collide.
      if (std::abs(d.dot(u)) > p.half.x() - 0.05 || std::abs(d.dot(v)) > p.half.y() - 0.05) continue;
      if (f(static_cast<size_t>(y) * nx_ + x)) return true;
    }
  }
  return false;
}

bool OccupancyGrid::Free(const std::vector<Primitive>& parts) const {
  for (const Primitive& p : parts) {
    const bool grounded = Grounded(p);
    const bool blocked = AnyCell(p, [&](size_t i) {
      return cells_[i] == kKeepOut || (grounded && cells_[i] == kObject);
    });
    if (blocked) return false;
  }
  return true;
}

void OccupancyGrid::Occupy(const std::vector<Primitive>& parts) {
  for (const Primitive& p : parts) {
    if (!Grounded(p)) continue;
    AnyCell(p, [&](size_t i) {
      if (cells_[i] == kEmpty) cells_[i] = kObject;
      return false;
    });
  }
}

}  // namespace galimo::synth
