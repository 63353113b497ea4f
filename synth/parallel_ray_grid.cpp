#include "synth/parallel_ray_grid.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

constexpr double kCellM = 2.0;         // finest cell size [m]
constexpr double kMaxCells = 1 << 21;  // coarser cells beyond this (long curved routes)

}  // namespace

ParallelRayGrid::ParallelRayGrid(const std::vector<Aabb>& boxes, const Eigen::Vector3d& dir)
    : dir_(dir) {
  // Any two unit vectors perpendicular to dir and to each other span the plane.
  const Eigen::Vector3d helper = std::abs(dir.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  e_u_ = dir.cross(helper).normalized();
  e_v_ = dir.cross(e_u_);
  if (boxes.empty()) return;
  double u1 = -kNoHit, v1 = -kNoHit;
  u_min_ = v_min_ = kNoHit;
  for (const Aabb& box : boxes) {
    extents_.push_back(Project(box));
    const Extent& e = extents_.back();
    u_min_ = std::min(u_min_, e.u0), v_min_ = std::min(v_min_, e.v0);
    u1 = std::max(u1, e.u1), v1 = std::max(v1, e.v1);
  }
  cell_m_ = std::max(kCellM, std::sqrt((u1 - u_min_) * (v1 - v_min_) / kMaxCells));
  nu_ = static_cast<int>((u1 - u_min_) / cell_m_) + 1;
  nv_ = static_cast<int>((v1 - v_min_) / cell_m_) + 1;
  // Two passes: count per cell, then fill (every cell's list stays in item order).
  begin_.assign(static_cast<size_t>(nu_) * nv_ + 1, 0);
  auto for_each_cell = [&](const Extent& e, auto&& fn) {
    const int a0 = Cell(e.u0, e.v0), a1 = Cell(e.u1, e.v1);
    for (int y = a0 / nu_; y <= a1 / nu_; ++y) {
      for (int x = a0 % nu_; x <= a1 % nu_; ++x) fn(y * nu_ + x);
    }
  };
  for (const Extent& e : extents_) for_each_cell(e, [&](int c) { ++begin_[c + 1]; });
  for (size_t c = 1; c < begin_.size(); ++c) begin_[c] += begin_[c - 1];
  items_.resize(begin_.back());
  std::vector<std::uint32_t> fill(begin_.begin(), begin_.end() - 1);
  for (std::uint32_t i = 0; i < extents_.size(); ++i) {
    for_each_cell(extents_[i], [&](int c) { items_[fill[c]++] = i; });
  }
}

ParallelRayGrid::Extent ParallelRayGrid::Project(const Aabb& box) const {
  Extent e{kNoHit, -kNoHit, kNoHit, -kNoHit, kNoHit, -kNoHit};
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p((k & 1) ? box.hi.x() : box.lo.x(), (k & 2) ? box.hi.y() : box.lo.y(),
                            (k & 4) ? box.hi.z() : box.lo.z());
    const double u = e_u_.dot(p), v = e_v_.dot(p), s = dir_.dot(p);
    e.u0 = std::min(e.u0, u), e.u1 = std::max(e.u1, u);
    e.v0 = std::min(e.v0, v), e.v1 = std::max(e.v1, v);
    e.s0 = std::min(e.s0, s), e.s1 = std::max(e.s1, s);
  }
  return e;
}

int ParallelRayGrid::Cell(double u, double v) const {
  const double x = (u - u_min_) / cell_m_, y = (v - v_min_) / cell_m_;
  if (!(x >= 0.0 && y >= 0.0 && x < nu_ && y < nv_)) return -1;
  return static_cast<int>(y) * nu_ + static_cast<int>(x);
}

}  // namespace galimo::synth
