#pragma once
// Odometry error metrics (pure): the KITTI devkit segment metric and APE.
//
// Both take trajectories of KITTI poses (T_cam0_cami, see common/geometry.hpp), ground truth and
// estimate with one pose per frame.

#include <optional>
#include <span>
#include <vector>

#include "common/geometry.hpp"
#include "common/status.hpp"

namespace galimo {

// Errors of the segments of one length (devkit lengths 100, 200, ..., 800 m).
struct LengthErrors {
  double length_m = 0.0;
  int segments = 0;
  double t_err_pct = 0.0;        // mean of t_err / length, x100
  double r_err_deg_per_m = 0.0;  // mean of r_err / length, in degrees per metre
};

// The devkit result: the unweighted mean over all segments (pooled over sequences).
struct KittiErrors {
  int frames = 0;    // total over the sequences
  int segments = 0;  // 0 when no sequence has a 100 m segment
  std::optional<double> t_err_pct;        // empty when segments == 0, never NaN
  std::optional<double> r_err_deg_per_m;  // empty when segments == 0
  std::vector<LengthErrors> per_length;   // only lengths with at least one segment
};

struct TrajectoryPair {
  const Trajectory& ground_truth;
  const Trajectory& estimate;
};

// The KITTI devkit metric, exactly (ga-and-metrics.md B.1). Error if a pair has unequal counts.
StatusOr<KittiErrors> ComputeKittiErrors(std::span<const TrajectoryPair> sequences);
StatusOr<KittiErrors> ComputeKittiErrors(const Trajectory& ground_truth, const Trajectory& estimate);

enum class Alignment {
  kSe3,   // Umeyama rotation + translation (evo_ape -a): the seed paper's fitness
  kSim3,  // Umeyama with scale (evo_ape -a -s)
  kNone,
};

// RMSE of the position errors after aligning the estimate onto the ground truth [m].
StatusOr<double> ComputeApeRmse(const Trajectory& ground_truth, const Trajectory& estimate,
                                Alignment alignment = Alignment::kSe3);

}  // namespace galimo
