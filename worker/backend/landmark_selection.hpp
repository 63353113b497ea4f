#pragma once
// Landmark selection for one window solve (pure, internal; docs/design.md, "Landmark selection"):
// semantic outliers out, cheirality, forced ground landmarks, then a voxel grid and the near /
// middle / far bins capped by the three tuned maxima.

#include <cstdint>
#include <vector>

#include "worker/backend/backend_options.hpp"
#include "worker/backend/window_state.hpp"

namespace galimo::backend {

struct BinLimits {
  int near = 400;    // max_number_landmarks_near_bin
  int middle = 400;  // max_number_landmarks_middle_bin
  int far = 400;     // max_number_landmarks_far_bin
};

struct SelectionCounts {
  int candidates = 0;  // active, not outliers, in front of every active KF observing them
  int forced = 0;      // forced ground landmarks
  int near = 0, middle = 0, far = 0;  // kept per bin (after the voxel grid for near/middle)
};

// Ids of the selected landmarks, ascending. `active` lists the active KFs oldest first;
// `draw_index` (the newest KF's index) seeds the middle-bin draw together with
// options.middle_bin_seed.
std::vector<std::uint64_t> SelectLandmarks(const std::vector<Keyframe>& keyframes,
                                           const std::vector<int>& active,
                                           const LandmarkMap& landmarks, const BinLimits& limits,
                                           const LandmarkOptions& options, int draw_index,
                                           SelectionCounts* counts = nullptr);

// Distance [m] from a point to the polyline through `path` (>= 1 point).
double DistanceToPolyline(const Eigen::Vector3d& point, const std::vector<Eigen::Vector3d>& path);

// Sum of the pixel displacements between consecutive observations of the landmark in the given
// KFs (ascending = time order, the original's pointer order fixed); 0 when seen once.
double AccumulatedFlow(const Landmark& landmark, const std::vector<Keyframe>& keyframes,
                       const std::vector<int>& active);

}  // namespace galimo::backend
