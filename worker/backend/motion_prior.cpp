#include "worker/backend/motion_prior.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "worker/backend/pnp_ransac.hpp"

namespace galimo::backend {
namespace {

cv::Matx33d CameraMatrix(const CameraIntrinsics& k) {
  return {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
}

Eigen::Isometry3d ToIsometry(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Matrix3d R_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(R, R_e);
  cv::cv2eigen(t, t_e);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_e;
  T.translation() = t_e;
  return T;
}

bool IsPlausible(const Eigen::Isometry3d& T_cur_prev, const MotionPriorContext& context) {
  return T_cur_prev.matrix().allFinite() &&
         T_cur_prev.translation().norm() <= context.max_translation_m &&
         Eigen::AngleAxisd(T_cur_prev.linear()).angle() <= context.max_rotation_rad;
}

// RANSAC PnP on the features with depth in the previous frame; empty when it fails.
std::optional<MotionPriorResult> PnpPrior(const std::vector<PriorCorrespondence>& correspondences,
                                          const CameraIntrinsics& k,
                                          const MotionPriorOptions& options,
                                          const MotionPriorContext& context) {
  std::vector<Eigen::Vector3d> points_prev;
  std::vector<Eigen::Vector2d> pixels_cur;
  std::vector<int> index;
  for (int i = 0; i < static_cast<int>(correspondences.size()); ++i) {
    const PriorCorrespondence& c = correspondences[i];
    if (c.depth_prev_m <= 0.0) continue;
    points_prev.push_back(k.BackProject(c.uv_prev.x(), c.uv_prev.y(), c.depth_prev_m));
    pixels_cur.push_back(c.uv_cur);
    index.push_back(i);
  }
  if (static_cast<int>(points_prev.size()) < options.min_pnp_points) return std::nullopt;
  PnpRansacOptions ransac;
  ransac.threshold_px = options.pnp_ransac_threshold_px;
  ransac.confidence = options.pnp_ransac_confidence;
  ransac.max_iterations = options.pnp_ransac_iterations;
  ransac.seed = options.ransac_seed;
  const std::optional<PnpRansacResult> pnp = PnpRansac(points_prev, pixels_cur, k, ransac);
  if (!pnp || static_cast<int>(pnp->inliers.size()) < options.min_pnp_inliers) return std::nullopt;
  const Eigen::Isometry3d& T_init = pnp->T_camera_points;
  const std::vector<int>& inliers = pnp->inliers;
  std::vector<int> inlier_correspondences;
  for (int i : inliers) inlier_correspondences.push_back(index[i]);
  MotionPriorResult result;
  result.kind = PriorKind::kPnpEpipolar;
  result.pnp_inliers = static_cast<int>(inliers.size());
  result.T_cur_prev = RefineMotion(correspondences, inlier_correspondences, k, options, T_init);
  if (!IsPlausible(result.T_cur_prev, context)) return std::nullopt;
  return result;
}

// Metric length of the unit 5-point translation t from the features with depth: each gives the
// least-squares s of x_cur || R X_prev + s t (x_cur the normalised ray); the median of the
// positive ones. Empty with fewer than `min_points` usable features.
std::optional<double> ScaleFromDepth(const std::vector<PriorCorrespondence>& correspondences,
                                     const CameraIntrinsics& k, const Eigen::Matrix3d& R,
                                     const Eigen::Vector3d& t, int min_points) {
  std::vector<double> scales;
  for (const PriorCorrespondence& c : correspondences) {
    if (c.depth_prev_m <= 0.0) continue;
    const double d = c.depth_prev_m;
    const Eigen::Vector3d X = k.BackProject(c.uv_prev.x(), c.uv_prev.y(), d);
    const Eigen::Vector3d x = k.Ray(c.uv_cur.x(), c.uv_cur.y());
    const Eigen::Vector3d a = x.cross(R * X), b = x.cross(t);
    // A ray along t (near the epipole) says nothing about the length.
    if (b.squaredNorm() < 1e-6 * x.squaredNorm()) continue;
    const double s = -a.dot(b) / b.squaredNorm();
    if (s > 0.0) scales.push_back(s);
  }
  if (static_cast<int>(scales.size()) < min_points) return std::nullopt;
  const auto middle = scales.begin() + scales.size() / 2;
  std::nth_element(scales.begin(), middle, scales.end());
  return *middle;
}

// 5-point essential matrix (docs/design.md, "Motion prior"). The original scales the translation by
// the recent KF speed; ours takes the length from the features with depth when at least
// min_refine_depth_points of them give one (a highway start at 5 m/s prior speed was 4x short and
// the window kept that scale), else the KF speed.
std::optional<MotionPriorResult> EssentialPrior(
    const std::vector<PriorCorrespondence>& correspondences, const CameraIntrinsics& k,
    const MotionPriorOptions& options, const MotionPriorContext& context) {
  if (static_cast<int>(correspondences.size()) < options.min_essential_points) return std::nullopt;
  std::vector<cv::Point2d> prev, cur;
  double flow_sum = 0.0;
  for (const PriorCorrespondence& c : correspondences) {
    prev.emplace_back(c.uv_prev.x(), c.uv_prev.y());
    cur.emplace_back(c.uv_cur.x(), c.uv_cur.y());
    flow_sum += (c.uv_cur - c.uv_prev).norm();
  }
  MotionPriorResult result;
  result.kind = PriorKind::kEssential;
  // Standstill (original step 2): no reliable epipolar geometry, so no motion.
  if (flow_sum / correspondences.size() < options.essential_min_flow_px) return result;
  cv::Mat mask;
  const cv::Mat E = cv::findEssentialMat(prev, cur, CameraMatrix(k), cv::RANSAC,
                                         options.essential_confidence,
                                         options.essential_threshold_px, mask);
  if (E.rows < 3 || E.cols != 3) return std::nullopt;
  cv::Mat R, t;
  const int good = cv::recoverPose(E.rowRange(0, 3), prev, cur, CameraMatrix(k), R, t, mask);
  if (good < options.min_essential_points) return std::nullopt;
  result.T_cur_prev = ToIsometry(R, t);
  const std::optional<double> length = ScaleFromDepth(
      correspondences, k, result.T_cur_prev.linear(), result.T_cur_prev.translation(),
      options.min_refine_depth_points);
  const double speed = context.keyframe_speed_mps.value_or(options.prior_speed_mps);
  result.T_cur_prev.translation() *= length.value_or(speed * context.dt_s);
  if (!IsPlausible(result.T_cur_prev, context)) return std::nullopt;
  // Our addition: with a few features with depth (too few for RANSAC PnP), the paper's estimator
  // still applies, started from the scaled 5-point motion; their reprojection errors refine it.
  if (length) {
    const Eigen::Isometry3d refined = RefineMotion(correspondences, {}, k, options, result.T_cur_prev);
    if (IsPlausible(refined, context)) result.T_cur_prev = refined;
  }
  return result;
}

}  // namespace

MotionPriorResult EstimateMotionPrior(const std::vector<PriorCorrespondence>& correspondences,
                                      const CameraIntrinsics& intrinsics,
                                      const MotionPriorOptions& options,
                                      const MotionPriorContext& context) {
  if (auto pnp = PnpPrior(correspondences, intrinsics, options, context)) return *pnp;
  if (auto essential = EssentialPrior(correspondences, intrinsics, options, context)) {
    return *essential;
  }
  MotionPriorResult result;
  result.kind = PriorKind::kConstantVelocity;
  result.T_cur_prev = context.last_motion;
  return result;
}

}  // namespace galimo::backend
