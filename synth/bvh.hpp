#pragma once
// Bounding volume hierarchy over the static primitives of a world (pure).
//
// Built once with the binned surface-area heuristic (I. Wald, "On fast construction of SAH-based
// bounding volume hierarchies", 2007). The traversal visits the nearer child first and skips every
// node the ray enters beyond the current nearest hit, so a ray that meets a facade 10 m away never
// looks at the street behind it, and a ray above every roof leaves at the root.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "synth/scene.hpp"

namespace galimo::synth {

// Axis-aligned box in the world frame [m]; empty when default-constructed.
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kNoHit);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-kNoHit);

  void Extend(const Aabb& other);
  void Extend(const Eigen::Vector3d& p);
  Eigen::Vector3d Center() const { return 0.5 * (lo + hi); }
  double HalfArea() const;  // half the surface area [m^2], 0 for an empty box
};

// World box that holds `primitive` displaced horizontally by up to margin_m (vegetation sway).
Aabb BoundingBox(const Primitive& primitive, double margin_m);

class Bvh {
 public:
  Bvh() = default;
  // boxes[i] bounds item i; the items are the indices 0 .. boxes.size() - 1.
  explicit Bvh(const std::vector<Aabb>& boxes);

  // Calls visit(item, &t_max) for the items whose boxes the ray enters before *t_max, nearer
  // subtrees first. visit may lower *t_max (a nearer hit) and returns true to stop.
  template <class Visit>
  void Traverse(const Ray& ray, double* t_max, Visit&& visit) const;

  size_t num_nodes() const { return nodes_.size(); }

 private:
  // 32 bytes, two per cache line. The first child of an inner node follows it in nodes_.
  struct Node {
    float bounds[6];       // lo x, y, z, hi x, y, z [m]
    std::uint32_t offset;  // leaf: first entry of items_; inner: index of the second child
    std::uint16_t count;   // leaf: number of items; inner: 0
    std::uint16_t axis;    // inner: split axis (the first child holds the lower centres)
  };

  std::uint32_t Build(const std::vector<Aabb>& boxes, const std::vector<Eigen::Vector3d>& centers,
                      std::uint32_t first, std::uint32_t last, int depth);
  std::uint32_t SplitPoint(const std::vector<Aabb>& boxes, const std::vector<Eigen::Vector3d>& centers,
                           std::uint32_t first, std::uint32_t last, const Aabb& bounds, int depth, int* axis);

  std::vector<Node> nodes_;
  std::vector<std::uint32_t> items_;
};

template <class Visit>
void Bvh::Traverse(const Ray& ray, double* t_max, Visit&& visit) const {
  if (nodes_.empty()) return;
  float o[3], inv[3];
  bool negative[3];
  int near[3], far[3];  // per axis: 0 = lo, 3 = hi, into Node::bounds
  for (int i = 0; i < 3; ++i) {
    const double d = ray.dir[i];
    o[i] = static_cast<float>(ray.origin[i]);
    inv[i] = static_cast<float>(1.0 / (std::abs(d) > 1e-12 ? d : std::copysign(1e-12, d)));
    negative[i] = d < 0.0;
    near[i] = (negative[i] ? 3 : 0) + i;
    far[i] = (negative[i] ? 0 : 3) + i;
  }
  // The boxes are padded (BoundingBox), so float slabs never reject a box the ray truly enters.
  // The ray enters each slab at its near plane (the lower one for a positive direction).
  auto enters = [&](const Node& n) {
    const float t0 = std::max({0.0f, (n.bounds[near[0]] - o[0]) * inv[0], (n.bounds[near[1]] - o[1]) * inv[1],
                               (n.bounds[near[2]] - o[2]) * inv[2]});
    const float t1 = std::min({static_cast<float>(*t_max), (n.bounds[far[0]] - o[0]) * inv[0],
                               (n.bounds[far[1]] - o[1]) * inv[1], (n.bounds[far[2]] - o[2]) * inv[2]});
    return t0 <= t1;
  };
  std::uint32_t stack[64];
  int depth = 0;
  std::uint32_t index = 0;
  while (true) {
    const Node& n = nodes_[index];
    if (enters(n)) {
      if (n.count == 0) {
        const bool second_first = negative[n.axis];
        stack[depth++] = second_first ? index + 1 : n.offset;
        index = second_first ? n.offset : index + 1;
        continue;
      }
      for (std::uint32_t k = n.offset; k < n.offset + n.count; ++k) {
        if (visit(items_[k], t_max)) return;
      }
    }
    if (depth == 0) return;
    index = stack[--depth];
  }
}

}  // namespace galimo::synth
