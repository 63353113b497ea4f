#include "common/metrics/odometry_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

namespace galimo {
namespace {

constexpr int kNumLengths = static_cast<int>(kKittiSegmentLengthsM.size());
constexpr double kRadToDeg = 180.0 / M_PI;

// Sums over the segments of each length, pooled over sequences (the devkit's final mean is
// unweighted over all segments, docs/design.md, "Metrics").
struct SegmentSums {
  std::array<int, kNumLengths> count{};
  std::array<double, kNumLengths> t_err_per_m{};    // sum of t_err / length
  std::array<double, kNumLengths> r_err_rad_per_m{};  // sum of r_err / length
  std::array<int, kKittiSpeedBins> speed_count{};   // the same, binned by segment speed
  std::array<double, kKittiSpeedBins> speed_t_err_per_m{};
  std::array<double, kKittiSpeedBins> speed_r_err_rad_per_m{};
};

Status CheckFinite(const Trajectory& poses, const std::string& what) {
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (!poses[i].matrix().allFinite()) {
      return Status::Error(what + " pose " + std::to_string(i) + " is not finite");
    }
  }
  return Status::Ok();
}

Status CheckPair(const Trajectory& ground_truth, const Trajectory& estimate,
                 const std::string& where) {
  if (ground_truth.size() != estimate.size()) {
    return Status::Error(where + "ground truth has " + std::to_string(ground_truth.size()) +
                         " poses, estimate has " + std::to_string(estimate.size()));
  }
  if (Status s = CheckFinite(ground_truth, where + "ground truth"); !s.ok()) return s;
  return CheckFinite(estimate, where + "estimate");
}

// dist[i]: GT path length up to frame i, accumulated in float exactly as the devkit's
// trajectoryDistances() (float dx, dy, dz; float sqrt; float sum), so segments match bit for bit.
std::vector<float> PathDistances(const Trajectory& ground_truth) {
  std::vector<float> dist(ground_truth.size(), 0.0f);
  for (std::size_t i = 1; i < ground_truth.size(); ++i) {
    const Eigen::Vector3d d = ground_truth[i - 1].translation() - ground_truth[i].translation();
    const float dx = static_cast<float>(d.x());
    const float dy = static_cast<float>(d.y());
    const float dz = static_cast<float>(d.z());
    dist[i] = dist[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return dist;
}

// The devkit's rotationError(): angle of E's rotation from its trace, clamped for acos.
double RotationAngle(const Eigen::Matrix4d& E) {
  const double d = 0.5 * (E(0, 0) + E(1, 1) + E(2, 2) - 1.0);
  return std::acos(std::clamp(d, -1.0, 1.0));
}

// All segments of one sequence (calcSequenceErrors() of the devkit). With E = inv(dEST) dGT,
// dEST = inv(est_f) est_l and dGT = inv(gt_f) gt_l, E = inv(est_l) est_f inv(gt_f) gt_l: the
// inverses of est_l are precomputed once, est_f inv(gt_f) once per start frame.
// The devkit inverts general 4x4 matrices (an estimate need not be exactly rigid); a singular pose
// would turn into inf/NaN errors, so it is reported instead.
Status AccumulateSequence(const Trajectory& gt, const Trajectory& est, SegmentSums* sums) {
  const int n = static_cast<int>(gt.size());
  const std::vector<float> dist = PathDistances(gt);
  std::vector<Eigen::Matrix4d> est_inverse(gt.size());
  for (int i = 0; i < n; ++i) {
    est_inverse[i] = est[i].matrix().inverse();
    if (!est_inverse[i].allFinite()) {
      return Status::Error("estimate pose " + std::to_string(i) + " is singular");
    }
  }
  for (int first = 0; first < n; first += kKittiStepFrames) {
    const Eigen::Matrix4d gt_f_inverse = gt[first].matrix().inverse();
    if (!gt_f_inverse.allFinite()) {
      return Status::Error("ground truth pose " + std::to_string(first) + " is singular");
    }
    const Eigen::Matrix4d est_f_gt_f_inv = est[first].matrix() * gt_f_inverse;
    int last = first;  // lengths ascend, so each search resumes where the shorter one stopped
    for (int k = 0; k < kNumLengths; ++k) {
      const float length = static_cast<float>(kKittiSegmentLengthsM[k]);
      const float threshold = dist[first] + length;
      while (last < n && !(dist[last] > threshold)) ++last;
      if (last == n) break;  // no frame that far: this and every longer length are skipped
      const Eigen::Matrix4d E = est_inverse[last] * est_f_gt_f_inv * gt[last].matrix();
      const double t_err = E.block<3, 1>(0, 3).norm() / length;
      const double r_err = RotationAngle(E) / length;
      sums->count[k] += 1;
      sums->t_err_per_m[k] += t_err;
      sums->r_err_rad_per_m[k] += r_err;
      // The devkit's segment speed: its length over (frames + 1) x 0.1 s.
      const double speed_mps = length / (0.1 * (last - first + 1));
      const int bin = std::min(kKittiSpeedBins - 1, static_cast<int>(speed_mps / kKittiSpeedBinMps));
      sums->speed_count[bin] += 1;
      sums->speed_t_err_per_m[bin] += t_err;
      sums->speed_r_err_rad_per_m[bin] += r_err;
    }
  }
  return Status::Ok();
}

KittiErrors Summarise(const SegmentSums& sums, int frames) {
  KittiErrors errors;
  errors.frames = frames;
  double t_sum = 0.0;
  double r_sum = 0.0;
  for (int k = 0; k < kNumLengths; ++k) {
    if (sums.count[k] == 0) continue;
    LengthErrors length;
    length.length_m = kKittiSegmentLengthsM[k];
    length.segments = sums.count[k];
    length.t_err_pct = 100.0 * sums.t_err_per_m[k] / sums.count[k];
    length.r_err_deg_per_m = kRadToDeg * sums.r_err_rad_per_m[k] / sums.count[k];
    errors.per_length.push_back(length);
    errors.segments += sums.count[k];
    t_sum += sums.t_err_per_m[k];
    r_sum += sums.r_err_rad_per_m[k];
  }
  for (int b = 0; b < kKittiSpeedBins; ++b) {
    if (sums.speed_count[b] == 0) continue;
    errors.per_speed.push_back({b * kKittiSpeedBinMps, sums.speed_count[b],
                                100.0 * sums.speed_t_err_per_m[b] / sums.speed_count[b],
                                kRadToDeg * sums.speed_r_err_rad_per_m[b] / sums.speed_count[b]});
  }
  if (errors.segments > 0) {  // otherwise both stay empty: no 0/0 NaN (docs/design.md, "Metrics")
    errors.t_err_pct = 100.0 * t_sum / errors.segments;
    errors.r_err_deg_per_m = kRadToDeg * r_sum / errors.segments;
  }
  return errors;
}

// Umeyama (1991) as evo does it (docs/design.md, "Metrics"), by Eigen::umeyama: cross-covariance
// of the centred positions, SVD U D V^T, S = diag(1, 1, -1) when det(U) det(V) < 0, R = U S V^T,
// c = trace(D S) / var(x), t = mean(y) - c R mean(x). x = estimate, y = ground truth. Eigen does
// not report the degenerate Sim(3) case (every estimated position equal, var(x) = 0): we do.
StatusOr<PositionAlignment> Umeyama(const Eigen::Matrix3Xd& x, const Eigen::Matrix3Xd& y,
                                    bool with_scale) {
  if (with_scale && !((x.colwise() - x.rowwise().mean()).squaredNorm() > 0.0)) {
    return Status::Error("Sim(3) alignment: the estimate's positions are all equal");
  }
  const Eigen::Matrix4d T_gt_est = Eigen::umeyama(x, y, with_scale);
  PositionAlignment alignment;
  alignment.scale = with_scale ? T_gt_est.topLeftCorner<3, 3>().col(0).norm() : 1.0;
  alignment.R_gt_est = T_gt_est.topLeftCorner<3, 3>() / alignment.scale;
  alignment.t_gt_est = T_gt_est.topRightCorner<3, 1>();
  return alignment;
}

Eigen::Matrix3Xd Positions(const Trajectory& poses) {
  Eigen::Matrix3Xd positions(3, static_cast<Eigen::Index>(poses.size()));
  for (std::size_t i = 0; i < poses.size(); ++i) positions.col(i) = poses[i].translation();
  return positions;
}

}  // namespace

StatusOr<KittiErrors> ComputeKittiErrors(std::span<const TrajectoryPair> sequences) {
  SegmentSums sums;
  int frames = 0;
  for (std::size_t i = 0; i < sequences.size(); ++i) {
    const TrajectoryPair& pair = sequences[i];
    const std::string where = "sequence " + std::to_string(i) + ": ";
    if (Status s = CheckPair(pair.ground_truth, pair.estimate, where); !s.ok()) return s;
    if (Status s = AccumulateSequence(pair.ground_truth, pair.estimate, &sums); !s.ok()) {
      return Status::Error(where + s.message());
    }
    frames += static_cast<int>(pair.ground_truth.size());
  }
  return Summarise(sums, frames);
}

StatusOr<KittiErrors> ComputeKittiErrors(const Trajectory& ground_truth, const Trajectory& estimate) {
  const TrajectoryPair pair{ground_truth, estimate};
  return ComputeKittiErrors(std::span<const TrajectoryPair>(&pair, 1));
}



StatusOr<PositionAlignment> AlignPositions(const Trajectory& ground_truth,
                                           const Trajectory& estimate, Alignment alignment) {
  if (Status s = CheckPair(ground_truth, estimate, ""); !s.ok()) return s;
  if (ground_truth.empty()) return Status::Error("no poses to align");
  if (alignment == Alignment::kNone) return PositionAlignment{};
  return Umeyama(Positions(estimate), Positions(ground_truth), alignment == Alignment::kSim3);
}

StatusOr<double> ComputeApeRmse(const Trajectory& ground_truth, const Trajectory& estimate,
                                Alignment alignment) {
  StatusOr<PositionAlignment> aligned = AlignPositions(ground_truth, estimate, alignment);
  if (!aligned.ok()) return aligned.status();
  double squared_sum = 0.0;
  for (std::size_t i = 0; i < ground_truth.size(); ++i) {
    const Eigen::Vector3d p_gt_est =
        aligned->scale * aligned->R_gt_est * estimate[i].translation() + aligned->t_gt_est;
    squared_sum += (ground_truth[i].translation() - p_gt_est).squaredNorm();
  }
  return std::sqrt(squared_sum / static_cast<double>(ground_truth.size()));
}

}  // namespace galimo
