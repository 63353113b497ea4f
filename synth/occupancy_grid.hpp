#pragma once
// Ground footprints of the static objects of a world (pure), so that objects placed for a street
// that the route passes twice, or where two stretches meet, keep off each other and off the ego's
// track (docs/design.md, "Routes from real poses").
//
// A grid of square cells in the world's x, y. A primitive covers the cells whose centres lie inside
// its footprint rectangle (half.x, half.y turned by its yaw; cylinders and ellipsoids by their
// bounding rectangle), and at least the cell of its centre. Outside the grid nothing is recorded.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "synth/scene.hpp"

namespace galimo::synth {

class OccupancyGrid {
 public:
  // Covers [lo, hi] with cells of cell_m (> 0).
  OccupancyGrid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double cell_m);

  // Keeps every cell within radius_m of the polyline `track` free of objects.
  void KeepOut(const std::vector<Eigen::Vector2d>& track, double radius_m);
  // True if no primitive touches a kept-out cell and the grounded ones (bottom below 0.3 m: walls,
  // trunks, car bodies, poles; not crowns or lamp arms) touch no cell of another object.
  bool Free(const std::vector<Primitive>& parts) const;
  // Records the grounded footprints of an object.
  void Occupy(const std::vector<Primitive>& parts);

 private:
  enum Cell : std::uint8_t { kEmpty = 0, kObject = 1, kKeepOut = 2 };
  // Calls f(cell index) for every cell covered by p; stops when f returns true, and returns that.
  template <class F>
  bool AnyCell(const Primitive& p, F f) const;
  static bool Grounded(const Primitive& p) { return p.center.z() - p.half.z() < 0.3; }

  Eigen::Vector2d lo_;
  double cell_m_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint8_t> cells_;
};

}  // namespace galimo::synth
