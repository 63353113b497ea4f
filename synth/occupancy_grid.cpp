#include "synth/occupancy_grid.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {

OccupancyGrid::OccupancyGrid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double cell_m)
    : lo_(lo), cell_m_(cell_m) {
  nx_ = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell_m)) + 1;
  ny_ = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell_m)) + 1;
  keep_out_.assign(static_cast<size_t>(nx_) * ny_, 0);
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
          if ((c - p).norm() <= radius_m) keep_out_[static_cast<size_t>(y) * nx_ + x] = 1;
        }
      }
    }
  }
}

template <class F>
bool OccupancyGrid::AnyCell(const Primitive& p, F f) const {
  const Eigen::Vector2d c = p.center.head<2>();
  const Eigen::Vector2d u(p.cos_yaw, p.sin_yaw), v(-p.sin_yaw, p.cos_yaw);
  const double reach = p.BoundingRadiusXY() + cell_m_;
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
      // Inflated by half a cell's diagonal: every cell the footprint touches (thin fences too).
      const double grow = 0.7072 * cell_m_;
      if (std::abs(d.dot(u)) > p.half.x() + grow || std::abs(d.dot(v)) > p.half.y() + grow) continue;
      if (f(static_cast<size_t>(y) * nx_ + x)) return true;
    }
  }
  return false;
}

bool FootprintsOverlap(const Primitive& a, const Primitive& b, double slack) {
  const Eigen::Vector2d axes[4] = {{a.cos_yaw, a.sin_yaw}, {-a.sin_yaw, a.cos_yaw},
                                   {b.cos_yaw, b.sin_yaw}, {-b.sin_yaw, b.cos_yaw}};
  auto reach = [](const Primitive& p, const Eigen::Vector2d& axis) {
    return p.half.x() * std::abs(axis.dot(Eigen::Vector2d(p.cos_yaw, p.sin_yaw))) +
           p.half.y() * std::abs(axis.dot(Eigen::Vector2d(-p.sin_yaw, p.cos_yaw)));
  };
  for (const Eigen::Vector2d& axis : axes) {
    const double gap = std::abs(axis.dot((a.center - b.center).head<2>())) - reach(a, axis) - reach(b, axis);
    if (gap > -slack) return false;
  }
  return true;
}

template <class F>
bool OccupancyGrid::AnyBucket(const Primitive& p, F f) const {
  const double reach = p.BoundingRadiusXY();
  const long x0 = static_cast<long>(std::floor((p.center.x() - reach) / kBucketM));
  const long x1 = static_cast<long>(std::floor((p.center.x() + reach) / kBucketM));
  const long y0 = static_cast<long>(std::floor((p.center.y() - reach) / kBucketM));
  const long y1 = static_cast<long>(std::floor((p.center.y() + reach) / kBucketM));
  for (long y = y0; y <= y1; ++y) {
    for (long x = x0; x <= x1; ++x) {
      if (f((x << 32) ^ (y & 0xffffffffL))) return true;
    }
  }
  return false;
}

bool OccupancyGrid::Free(const std::vector<Primitive>& parts) const {
  for (const Primitive& p : parts) {
    if (AnyCell(p, [&](size_t i) { return keep_out_[i] != 0; })) return false;
    if (!Grounded(p)) continue;
    const bool overlaps = AnyBucket(p, [&](long key) {
      const auto it = buckets_.find(key);
      if (it == buckets_.end()) return false;
      for (int k : it->second) {
        if (FootprintsOverlap(p, footprints_[k], 0.05)) return true;
      }
      return false;
    });
    if (overlaps) return false;
  }
  return true;
}

void OccupancyGrid::Occupy(const std::vector<Primitive>& parts) {
  for (const Primitive& p : parts) {
    if (!Grounded(p)) continue;
    const int id = static_cast<int>(footprints_.size());
    footprints_.push_back(p);
    AnyBucket(p, [&](long key) {
      buckets_[key].push_back(id);
      return false;
    });
  }
}

}  // namespace galimo::synth
