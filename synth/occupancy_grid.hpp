#pragma once
// Ground footprints of the static objects of a world (pure), so that objects placed for a street
// that the route passes twice, or where two stretches meet, keep off each other and off the ego's
// track (docs/design.md, "Routes from real poses").
//
// Keep-out: a grid of square cells in the world's x, y; a primitive touches the cells whose centres
// lie inside its footprint rectangle (half.x, half.y turned by its yaw; cylinders and ellipsoids by
// their bounding rectangle) grown by half a cell's diagonal: at least every cell it overlaps.
// Objects: the footprint rectangles of their grounded parts in buckets, tested exactly (separating
// axes) against each new object's.

#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "synth/scene.hpp"

namespace galimo::synth {

// Whether the footprint rectangles of a and b (half.x, half.y turned by their yaw) overlap by more
// than slack_m along every separating axis (their four edge normals).
bool FootprintsOverlap(const Primitive& a, const Primitive& b, double slack_m);

class OccupancyGrid {
 public:
  // Covers [lo, hi] with cells of cell_m (> 0).
  OccupancyGrid(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, double cell_m);

  // Keeps every cell within radius_m of the polyline `track` free of objects.
  void KeepOut(const std::vector<Eigen::Vector2d>& track, double radius_m);
  // True if no primitive touches a kept-out cell and the footprints of the grounded ones (bottom
  // below 0.3 m: walls, trunks, car bodies, poles; not crowns or lamp arms) overlap no footprint of
  // an earlier object by more than 5 cm.
  bool Free(const std::vector<Primitive>& parts) const;
  // Records the grounded footprints of an object.
  void Occupy(const std::vector<Primitive>& parts);

 private:
  // Calls f(cell index) for every cell covered by p; stops when f returns true, and returns that.
  template <class F>
  bool AnyCell(const Primitive& p, F f) const;
  static bool Grounded(const Primitive& p) { return p.center.z() - p.half.z() < 0.3; }
  // Calls f(bucket key) for every bucket p's footprint can reach; stops when f returns true.
  template <class F>
  bool AnyBucket(const Primitive& p, F f) const;

  static constexpr double kBucketM = 8.0;
  Eigen::Vector2d lo_;
  double cell_m_;
  int nx_ = 0, ny_ = 0;
  std::vector<std::uint8_t> keep_out_;  // per cell
  std::vector<Primitive> footprints_;   // grounded parts of the objects placed
  std::unordered_map<long, std::vector<int>> buckets_;  // footprints by bucket
};

}  // namespace galimo::synth
