#pragma once
// Acceleration for rays that all share one direction (shadow rays to the sun), pure.
//
// Every box is projected along the direction onto the plane perpendicular to it, where it covers a
// rectangle; a ray is a single point of that plane. A uniform grid on the plane lists per cell the
// boxes whose rectangles overlap it, so a ray looks up one cell and tests only boxes it can enter,
// instead of walking a hierarchy from the root.

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "synth/bvh.hpp"

namespace galimo::synth {

class ParallelRayGrid {
 public:
  ParallelRayGrid() = default;
  // boxes[i] bounds item i; dir: the unit direction of every ray that will query the grid.
  ParallelRayGrid(const std::vector<Aabb>& boxes, const Eigen::Vector3d& dir);

  // Calls visit(item) for the items whose boxes the ray origin + t dir, t in [0, t_max], may
  // enter (a superset, in item order), until visit returns true; returns whether one did.
  template <class Visit>
  bool AnyOf(const Eigen::Vector3d& origin, double t_max, Visit&& visit) const;

  size_t num_cells() const { return begin_.empty() ? 0 : begin_.size() - 1; }

 private:
  // Where item i lies in plane coordinates (u, v) and along the direction (s) [m].
  struct Extent {
    double u0, u1, v0, v1, s0, s1;
  };
  Extent Project(const Aabb& box) const;
  int Cell(double u, double v) const;  // -1 outside the grid

  Eigen::Vector3d dir_ = Eigen::Vector3d::UnitZ(), e_u_ = Eigen::Vector3d::UnitX(), e_v_ = Eigen::Vector3d::UnitY();
  double u_min_ = 0.0, v_min_ = 0.0, cell_m_ = 1.0;
  int nu_ = 0, nv_ = 0;
  std::vector<Extent> extents_;       // by item
  std::vector<std::uint32_t> begin_;  // CSR: cell c lists items_[begin_[c], begin_[c + 1])
  std::vector<std::uint32_t> items_;
};

template <class Visit>
bool ParallelRayGrid::AnyOf(const Eigen::Vector3d& origin, double t_max, Visit&& visit) const {
  const double u = e_u_.dot(origin), v = e_v_.dot(origin), s = dir_.dot(origin);
  const int cell = Cell(u, v);
  if (cell < 0) return false;
  for (std::uint32_t k = begin_[cell]; k < begin_[cell + 1]; ++k) {
    const std::uint32_t item = items_[k];
    const Extent& e = extents_[item];
    // The ray covers s .. s + t_max along the direction (dir is a unit vector).
    if (u < e.u0 || u > e.u1 || v < e.v0 || v > e.v1 || e.s1 < s || e.s0 > s + t_max) continue;
    if (visit(item)) return true;
  }
  return false;
}

}  // namespace galimo::synth
