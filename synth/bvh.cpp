#include "synth/bvh.hpp"

#include <array>
#include <numeric>

namespace galimo::synth {
namespace {

constexpr int kBins = 16;
constexpr std::uint32_t kMaxLeafItems = 2;     // always split above this...
constexpr std::uint32_t kMaxSahLeafItems = 8;  // ...and never keep a leaf above this
// Below this depth the SAH may split unevenly; deeper, splits are at the median, which bounds the
// depth (and the traversal stack) by about kSahDepth + log2(items).
constexpr int kSahDepth = 40;
// Padding of every box [m]: covers the float rounding of the traversal at kilometres from the
// origin (~1e-4 m) with a wide margin.
constexpr double kPadM = 0.02;
// SAH cost of visiting a node relative to testing one primitive.
constexpr double kNodeCost = 0.5;

}  // namespace

void Aabb::Extend(const Aabb& other) {
  lo = lo.cwiseMin(other.lo);
  hi = hi.cwiseMax(other.hi);
}

void Aabb::Extend(const Eigen::Vector3d& p) {
  lo = lo.cwiseMin(p);
  hi = hi.cwiseMax(p);
}

double Aabb::HalfArea() const {
  if (!(hi.x() >= lo.x())) return 0.0;
  const Eigen::Vector3d e = hi - lo;
  return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
}

Aabb BoundingBox(const Primitive& p, double margin_m) {
  const double c = std::abs(p.cos_yaw), s = std::abs(p.sin_yaw);
  Eigen::Vector3d half;
  if (p.shape == Shape::kBox) {
    half = {c * p.half.x() + s * p.half.y(), s * p.half.x() + c * p.half.y(), p.half.z()};
  } else {
    const double r = std::max(p.half.x(), p.half.y());  // cylinder and ellipsoid: any yaw
    half = {r, r, p.half.z()};
  }
  half += Eigen::Vector3d(margin_m + kPadM, margin_m + kPadM, kPadM);
  Aabb box;
  box.lo = p.center - half;
  box.hi = p.center + half;
  return box;
}

Bvh::Bvh(const std::vector<Aabb>& boxes) {
  if (boxes.empty()) return;
  items_.resize(boxes.size());
  std::iota(items_.begin(), items_.end(), 0u);
  std::vector<Eigen::Vector3d> centers(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) centers[i] = boxes[i].Center();
  nodes_.reserve(2 * boxes.size());
  Build(boxes, centers, 0, static_cast<std::uint32_t>(boxes.size()), 0);
}

// Appends the subtree of items_[first, last) and returns the index of its root.
std::uint32_t Bvh::Build(const std::vector<Aabb>& boxes, const std::vector<Eigen::Vector3d>& centers,
                         std::uint32_t first, std::uint32_t last, int depth) {
  Aabb bounds;
  for (std::uint32_t k = first; k < last; ++k) bounds.Extend(boxes[items_[k]]);
  const auto index = static_cast<std::uint32_t>(nodes_.size());
  Node node{};
  for (int i = 0; i < 3; ++i) {
    node.bounds[i] = static_cast<float>(bounds.lo[i]);
    node.bounds[3 + i] = static_cast<float>(bounds.hi[i]);
  }
  nodes_.push_back(node);
  int axis = 0;
  const std::uint32_t mid = SplitPoint(boxes, centers, first, last, bounds, depth, &axis);
  if (mid == first) {
    nodes_[index].offset = first;
    nodes_[index].count = static_cast<std::uint16_t>(last - first);
    return index;
  }
  Build(boxes, centers, first, mid, depth + 1);
  const std::uint32_t second = Build(boxes, centers, mid, last, depth + 1);
  nodes_[index].offset = second;
  nodes_[index].axis = static_cast<std::uint16_t>(axis);
  return index;
}

// Partitions items_[first, last) for two children along *axis and returns the boundary, or
// returns first for a leaf (few items, or a leaf costs less than any split by the SAH).
std::uint32_t Bvh::SplitPoint(const std::vector<Aabb>& boxes, const std::vector<Eigen::Vector3d>& centers,
                              std::uint32_t first, std::uint32_t last, const Aabb& bounds, int depth,
                              int* axis) {
  const std::uint32_t n = last - first;
  if (n <= kMaxLeafItems) return first;
  Aabb centroid_bounds;
  for (std::uint32_t k = first; k < last; ++k) centroid_bounds.Extend(centers[items_[k]]);
  const Eigen::Vector3d extent = centroid_bounds.hi - centroid_bounds.lo;
  extent.maxCoeff(axis);
  std::uint32_t* const begin = items_.data() + first;
  auto median = [&] {
    std::nth_element(begin, begin + n / 2, begin + n,
                     [&](std::uint32_t a, std::uint32_t b) { return centers[a][*axis] < centers[b][*axis]; });
    return first + n / 2;
  };
  if (extent[*axis] <= 0.0 || depth >= kSahDepth) return median();
  const double scale = kBins / extent[*axis];
  auto bin_of = [&](std::uint32_t item) {
    return std::min(kBins - 1, static_cast<int>((centers[item][*axis] - centroid_bounds.lo[*axis]) * scale));
  };
  std::array<Aabb, kBins> bin_bounds;
  std::array<std::uint32_t, kBins> bin_count{};
  for (std::uint32_t k = first; k < last; ++k) {
    const int b = bin_of(items_[k]);
    bin_bounds[b].Extend(boxes[items_[k]]);
    ++bin_count[b];
  }
  // Sweep from the right for the cost of every upper part, then from the left for the best split.
  std::array<double, kBins> right_cost{};
  Aabb right;
  std::uint32_t right_n = 0;
  for (int b = kBins - 1; b > 0; --b) {
    right.Extend(bin_bounds[b]);
    right_n += bin_count[b];
    right_cost[b] = right.HalfArea() * right_n;
  }
  Aabb left;
  std::uint32_t left_n = 0;
  double best_cost = kNoHit;
  int best_bin = 0;
  for (int b = 1; b < kBins; ++b) {
    left.Extend(bin_bounds[b - 1]);
    left_n += bin_count[b - 1];
    if (left_n == 0 || left_n == n) continue;
    const double cost = left.HalfArea() * left_n + right_cost[b];
    if (cost < best_cost) best_cost = cost, best_bin = b;
  }
  if (best_bin == 0) return median();  // every centre in one bin
  if (n <= kMaxSahLeafItems && n <= kNodeCost + best_cost / bounds.HalfArea()) return first;
  std::uint32_t* const split =
      std::partition(begin, begin + n, [&](std::uint32_t item) { return bin_of(item) < best_bin; });
  return first + static_cast<std::uint32_t>(split - begin);
}

}  // namespace galimo::synth
