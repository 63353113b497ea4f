#include "synth/road_network.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

double WrapPi(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

Eigen::Vector2d Left(double heading) { return {-std::sin(heading), std::cos(heading)}; }

// Distance to the nearer end point, for points beyond a segment's ends.
RoadProjection EndProjection(const RoadSegment& seg, const SegmentGeometry& g, const Eigen::Vector2d& p,
                             int side) {
  const double da = (p - g.start).norm(), db = (p - g.end).norm();
  RoadProjection out;
  const bool at_start = da < db;
  out.s_m = seg.s0_m + (at_start ? 0.0 : seg.length_m);
  out.distance_m = at_start ? da : db;
  out.d_m = side * out.distance_m;
  return out;
}

// Lower bound of ProjectOntoSegment(seg, g, p).distance_m: the distance to the segment's line or
// circle, on which its end points lie too, and to the circle of half its length around its middle.
double DistanceLowerBound(const RoadSegment& seg, const SegmentGeometry& g, const Eigen::Vector2d& p) {
  const double to_middle = (p - g.middle).norm() - 0.5 * seg.length_m;
  if (std::abs(seg.curvature_per_m) < 1e-9) return std::max(to_middle, std::abs((p - seg.start).dot(g.left)));
  return std::max(to_middle, std::abs(1.0 / std::abs(seg.curvature_per_m) - (p - g.center).norm()));
}

// Rounding allowance of that bound [m] (both distances are computed in double precision).
constexpr double kBoundSlackM = 1e-9;

}  // namespace

RoadPose SegmentPointAt(const RoadSegment& seg, double s) {
  RoadPose pose;
  pose.curvature_per_m = seg.curvature_per_m;
  const double k = seg.curvature_per_m;
  if (std::abs(k) < 1e-9) {
    pose.position = seg.start + s * Eigen::Vector2d(std::cos(seg.heading_rad), std::sin(seg.heading_rad));
    pose.heading_rad = seg.heading_rad;
    return pose;
  }
  const Eigen::Vector2d center = seg.start + Left(seg.heading_rad) / k;
  const double a = seg.heading_rad + k * s;
  // The start lies at -Left(heading)/k from the centre; rotating by k*s moves along the arc.
  pose.position = center - Left(a) / k;
  pose.heading_rad = a;
  return pose;
}

SegmentGeometry::SegmentGeometry(const RoadSegment& seg)
    : forward(std::cos(seg.heading_rad), std::sin(seg.heading_rad)),
      left(Left(seg.heading_rad)),
      center(Eigen::Vector2d::Zero()),
      start(SegmentPointAt(seg, 0.0).position),
      end(SegmentPointAt(seg, seg.length_m).position),
      middle(SegmentPointAt(seg, 0.5 * seg.length_m).position) {
  const double k = seg.curvature_per_m;
  if (std::abs(k) >= 1e-9) {
    center = seg.start + left / k;
    angle_start_rad = std::atan2(seg.start.y() - center.y(), seg.start.x() - center.x());
  }
}

RoadProjection ProjectOntoSegment(const RoadSegment& seg, const Eigen::Vector2d& p) {
  return ProjectOntoSegment(seg, SegmentGeometry(seg), p);
}

RoadProjection ProjectOntoSegment(const RoadSegment& seg, const SegmentGeometry& g, const Eigen::Vector2d& p) {
  const double k = seg.curvature_per_m;
  RoadProjection out;
  double s = 0.0, lateral = 0.0;
  if (std::abs(k) < 1e-9) {
    const Eigen::Vector2d w = p - seg.start;
    s = w.dot(g.forward);
    lateral = w.dot(g.left);
  } else {
    const Eigen::Vector2d w = p - g.center;
    const double r = 1.0 / std::abs(k);
    s = WrapPi(std::atan2(w.y(), w.x()) - g.angle_start_rad) * (k > 0.0 ? r : -r);
    lateral = (k > 0.0 ? 1.0 : -1.0) * (r - w.norm());
  }
  const int side = lateral >= 0.0 ? 1 : -1;
  if (s < 0.0 || s > seg.length_m) return EndProjection(seg, g, p, side);
  out.s_m = seg.s0_m + s;
  out.d_m = lateral;
  out.distance_m = std::abs(lateral);
  return out;
}

RoadNetwork::RoadNetwork(std::vector<RoadSegment> segments, double reach_m)
    : segments_(std::move(segments)), reach_m_(reach_m) {
  for (int i = 0; i < static_cast<int>(segments_.size()); ++i) {
    if (segments_[i].road == 0) {
      route_.push_back(i);
      route_length_m_ = segments_[i].s0_m + segments_[i].length_m;
    }
    geometry_.emplace_back(segments_[i]);
  }
  BuildGrid();
}

RoadPose RoadNetwork::RoutePose(double s) const {
  if (route_.empty()) return {};
  const RoadSegment& first = segments_[route_.front()];
  if (s < 0.0) return SegmentPointAt(first, s);  // straight extrapolation when first is straight
  auto it = std::upper_bound(route_.begin(), route_.end(), s,
                             [&](double v, int i) { return v < segments_[i].s0_m; });
  const RoadSegment& seg = segments_[*std::prev(it)];
  const double local = s - seg.s0_m;
  if (local <= seg.length_m) return SegmentPointAt(seg, local);
  RoadPose end = SegmentPointAt(seg, seg.length_m);
  end.position += (local - seg.length_m) *
                  Eigen::Vector2d(std::cos(end.heading_rad), std::sin(end.heading_rad));
  end.curvature_per_m = 0.0;
  return end;
}

int RoadNetwork::RouteSegmentAt(double s) const {
  if (route_.empty()) return -1;
  auto it = std::upper_bound(route_.begin(), route_.end(), s,
                             [&](double v, int i) { return v < segments_[i].s0_m; });
  return it == route_.begin() ? route_.front() : *std::prev(it);
}

void RoadNetwork::BuildGrid() {
  // Points every 2 m along each segment: every point of it lies within 1 m of one.
  constexpr double kSampleM = 2.0;
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  std::vector<std::vector<Eigen::Vector2d>> samples(segments_.size());
  for (size_t i = 0; i < segments_.size(); ++i) {
    for (double s = 0.0;; s += kSampleM) {
      samples[i].push_back(SegmentPointAt(segments_[i], std::min(s, segments_[i].length_m)).position);
      lo = lo.cwiseMin(samples[i].back());
      hi = hi.cwiseMax(samples[i].back());
      if (s >= segments_[i].length_m) break;
    }
  }
  const double margin = reach_m_ + kCellM;
  grid_min_ = lo - Eigen::Vector2d::Constant(margin);
  nx_ = static_cast<int>((hi.x() - lo.x() + 2 * margin) / kCellM) + 1;
  ny_ = static_cast<int>((hi.y() - lo.y() + 2 * margin) / kCellM) + 1;
  // Per cell, its candidates with the distance from the cell's centre to their nearest sample.
  std::vector<std::vector<std::pair<double, int>>> cells(static_cast<size_t>(nx_) * ny_);
  const int span = static_cast<int>(std::ceil((reach_m_ + kCellM) / kCellM));
  for (size_t i = 0; i < segments_.size(); ++i) {
    for (const Eigen::Vector2d& q : samples[i]) {
      const int cx = static_cast<int>((q.x() - grid_min_.x()) / kCellM);
      const int cy = static_cast<int>((q.y() - grid_min_.y()) / kCellM);
      for (int y = std::max(0, cy - span); y <= std::min(ny_ - 1, cy + span); ++y) {
        for (int x = std::max(0, cx - span); x <= std::min(nx_ - 1, cx + span); ++x) {
          const Eigen::Vector2d centre = grid_min_ + kCellM * Eigen::Vector2d(x + 0.5, y + 0.5);
          const double d = (q - centre).norm();
          std::vector<std::pair<double, int>>& cell = cells[static_cast<size_t>(y) * nx_ + x];
          if (cell.empty() || cell.back().second != static_cast<int>(i)) {
            cell.emplace_back(d, static_cast<int>(i));
          } else {
            cell.back().first = std::min(cell.back().first, d);
          }
        }
      }
    }
  }
  // A point of the cell lies within half its diagonal of the centre, a point of the segment
  // within half the sample spacing of a sample; a centimetre more covers the rounding.
  const double allowance = 0.5 * std::sqrt(2.0) * kCellM + 0.5 * kSampleM + 0.01;
  cell_begin_.assign(1, 0);
  for (auto& cell : cells) {
    std::sort(cell.begin(), cell.end());
    for (const auto& [d, i] : cell) {
      cell_items_.push_back(i);
      cell_bound_.push_back(d - allowance);
    }
    cell_begin_.push_back(static_cast<int>(cell_items_.size()));
  }
}

int RoadNetwork::CellIndex(const Eigen::Vector2d& p) const {
  const int x = static_cast<int>(std::floor((p.x() - grid_min_.x()) / kCellM));
  const int y = static_cast<int>(std::floor((p.y() - grid_min_.y()) / kCellM));
  if (x < 0 || y < 0 || x >= nx_ || y >= ny_) return -1;
  return y * nx_ + x;
}

RoadProjection RoadNetwork::Nearest(const Eigen::Vector2d& p) const {
  RoadProjection best;
  best.distance_m = reach_m_;
  const int cell = CellIndex(p);
  if (cell < 0) return best;
  for (int k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
    // The candidates come nearest first: none from here on can be nearer.
    if (cell_bound_[k] > best.distance_m) break;
    const int i = cell_items_[k];
    // A segment that cannot be nearer is not projected (which costs an atan2 on arcs).
    if (DistanceLowerBound(segments_[i], geometry_[i], p) - kBoundSlackM >= best.distance_m) continue;
    const RoadProjection proj = ProjectOntoSegment(segments_[i], geometry_[i], p);
    // Of equally near segments the first one counts (where chained segments meet), whatever
    // their order in the cell.
    if (proj.distance_m < best.distance_m || (proj.distance_m == best.distance_m && i < best.segment)) {
      best = proj;
      best.segment = i;
    }
  }
  return best;
}

}  // namespace galimo::synth
