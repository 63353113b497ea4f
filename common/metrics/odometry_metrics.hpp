#pragma once
// Odometry error metrics (pure): the KITTI devkit segment metric and APE.
//
// Both take trajectories of KITTI poses (T_cam0_cami, see common/geometry.hpp), ground truth and
// estimate with one pose per frame.

#include <array>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "common/enum_names.hpp"
#include "common/geometry.hpp"
#include "common/status.hpp"

namespace galimo {

// The devkit's fixed parameters (docs/design.md, "Metrics"): segment lengths [m] and start step
// [frames].
inline constexpr std::array<double, 8> kKittiSegmentLengthsM = {100, 200, 300, 400,
                                                                500, 600, 700, 800};
inline constexpr int kKittiStepFrames = 10;

// Errors of the segments of one length (devkit lengths 100, 200, ..., 800 m).
struct LengthErrors {
  double length_m = 0.0;
  int segments = 0;
  double t_err_pct = 0.0;        // mean of t_err / length, x100
  double r_err_deg_per_m = 0.0;  // mean of r_err / length, in degrees per metre
};

// Errors of the segments whose speed (length over its frames at the devkit's 10 Hz) falls in
// [speed_mps, speed_mps + kKittiSpeedBinMps): the devkit's error-versus-speed plot.
inline constexpr double kKittiSpeedBinMps = 2.0;
inline constexpr int kKittiSpeedBins = 13;  // 0 .. 26 m/s
struct SpeedErrors {
  double speed_mps = 0.0;  // lower edge of the bin
  int segments = 0;
  double t_err_pct = 0.0;
  double r_err_deg_per_m = 0.0;
};

// The devkit result: the unweighted mean over all segments (pooled over sequences).
struct KittiErrors {
  int frames = 0;    // total over the sequences
  int segments = 0;  // 0 when no sequence has a 100 m segment
  std::optional<double> t_err_pct;        // empty when segments == 0, never NaN
  std::optional<double> r_err_deg_per_m;  // empty when segments == 0
  std::vector<LengthErrors> per_length;   // only lengths with at least one segment
  std::vector<SpeedErrors> per_speed;     // only speed bins with at least one segment
};

struct TrajectoryPair {
  const Trajectory& ground_truth;
  const Trajectory& estimate;
};

// The KITTI devkit metric, exactly (docs/design.md, "Metrics"). Error if a pair has unequal counts
// (the message names the sequence index and both counts) or a non-finite pose.
// Segment selection reproduces the devkit bit for bit: GT-only path distances accumulated in
// float, a start every 10 frames, last frame = first frame whose distance exceeds start + length
// strictly. The per-segment errors and their means are computed in double (the devkit rounds them
// to float, which differs in about the 6th significant digit).
StatusOr<KittiErrors> ComputeKittiErrors(std::span<const TrajectoryPair> sequences);
StatusOr<KittiErrors> ComputeKittiErrors(const Trajectory& ground_truth, const Trajectory& estimate);

enum class Alignment {
  kSe3,   // Umeyama rotation + translation (evo_ape -a): the seed paper's fitness
  kSim3,  // Umeyama with scale (evo_ape -a -s)
  kNone,
};

inline constexpr EnumName<Alignment> kAlignmentNames[] = {
    {Alignment::kSe3, "se3"}, {Alignment::kSim3, "sim3"}, {Alignment::kNone, "none"}};
inline std::string_view ToString(Alignment alignment) { return NameOf(kAlignmentNames, alignment); }
inline StatusOr<Alignment> ParseAlignment(std::string_view text) {
  return ParseEnum(kAlignmentNames, text, "alignment");
}

// p_gt ~ scale * R_gt_est * p_est + t_gt_est: the Umeyama alignment of the estimate's positions
// onto the ground truth's (scale 1 for kSe3; identity for kNone). Same errors as ComputeApeRmse.
struct PositionAlignment {
  Eigen::Matrix3d R_gt_est = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_gt_est = Eigen::Vector3d::Zero();  // [m]
  double scale = 1.0;
};
StatusOr<PositionAlignment> AlignPositions(const Trajectory& ground_truth,
                                           const Trajectory& estimate, Alignment alignment);

// RMSE of the position errors after aligning the estimate onto the ground truth [m], as evo_ape
// with -r trans_part (docs/design.md, "Metrics"): Umeyama est -> gt on positions,
// reflection-corrected. Error on unequal or zero counts, non-finite poses, or (Sim(3)) an estimate
// whose positions are all equal.
StatusOr<double> ComputeApeRmse(const Trajectory& ground_truth, const Trajectory& estimate,
                                Alignment alignment = Alignment::kSe3);

}  // namespace galimo
