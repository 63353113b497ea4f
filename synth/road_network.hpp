#pragma once
// The road network of a synthetic world (pure): straight and circular-arc segments in the ground
// plane. Segments of road 0 form the driven route in order; other roads are side streets at
// intersections. Nearest() finds the road a ground point belongs to, which decides road, sidewalk
// or terrain and gives the (s, d) coordinates for lane markings and paving.

#include <vector>

#include <Eigen/Core>

namespace galimo::synth {

struct RoadSegment {
  Eigen::Vector2d start = Eigen::Vector2d::Zero();  // world [m]
  double heading_rad = 0.0;                         // direction of travel at the start
  double length_m = 0.0;
  double curvature_per_m = 0.0;                     // 0 = straight, > 0 turns left
  double s0_m = 0.0;                                // arc length of the start along its road
  int road = 0;                                     // 0 = driven route
  int profile = 0;                                  // the world's road cross-section of it
};

struct RoadPose {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;
  double curvature_per_m = 0.0;
};

RoadPose SegmentPointAt(const RoadSegment& segment, double s_local_m);

struct RoadProjection {
  int segment = -1;      // -1: no road within reach
  double s_m = 0.0;      // arc length along the segment's road
  double d_m = 0.0;      // signed distance from the centre line, left positive
  double distance_m = 0.0;
};

// What projecting onto a segment needs of it, derived once (the trigonometry of its heading).
struct SegmentGeometry {
  explicit SegmentGeometry(const RoadSegment& segment);
  Eigen::Vector2d forward;           // unit direction at the start
  Eigen::Vector2d left;              // unit normal at the start, to the left
  Eigen::Vector2d center;            // arcs: centre of the circle
  double angle_start_rad = 0.0;      // arcs: direction from the centre to the start
  Eigen::Vector2d start, end;        // end points
  Eigen::Vector2d middle;            // the point half way along: every point of the segment lies
                                     // within half its length of it
};

// Projection of p onto one segment (clamped to its ends).
RoadProjection ProjectOntoSegment(const RoadSegment& segment, const Eigen::Vector2d& p);
RoadProjection ProjectOntoSegment(const RoadSegment& segment, const SegmentGeometry& geometry,
                                  const Eigen::Vector2d& p);

class RoadNetwork {
 public:
  RoadNetwork() = default;
  // Route segments first (road 0, chained), then side streets; reach_m bounds Nearest().
  RoadNetwork(std::vector<RoadSegment> segments, double reach_m);

  const std::vector<RoadSegment>& segments() const { return segments_; }
  double route_length_m() const { return route_length_m_; }
  // Pose on the driven route at arc length s (extrapolated straight beyond the ends).
  RoadPose RoutePose(double s_m) const;
  // Index of the route segment at arc length s (the first or last one beyond the ends), or -1
  // without a route.
  int RouteSegmentAt(double s_m) const;
  // Nearest segment within reach_m of p, or segment = -1.
  RoadProjection Nearest(const Eigen::Vector2d& p) const;

 private:
  void BuildGrid();
  int CellIndex(const Eigen::Vector2d& p) const;

  std::vector<RoadSegment> segments_;
  std::vector<SegmentGeometry> geometry_;  // per segment
  std::vector<int> route_;  // indices of road-0 segments in order
  double route_length_m_ = 0.0;
  double reach_m_ = 0.0;
  static constexpr double kCellM = 8.0;
  Eigen::Vector2d grid_min_ = Eigen::Vector2d::Zero();
  int nx_ = 0, ny_ = 0;
  // CSR: the candidates of cell c are cell_items_[begin[c], begin[c+1]), nearest first:
  // cell_bound_ holds a lower bound of each one's distance from any point of the cell [m],
  // ascending, so a search stops at the first bound beyond the nearest distance found.
  std::vector<int> cell_begin_;
  std::vector<int> cell_items_;
  std::vector<double> cell_bound_;
};

}  // namespace galimo::synth
