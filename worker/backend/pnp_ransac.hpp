#pragma once
// Camera motion from 3D-2D correspondences (pure, internal): EPnP (Lepetit, Moreno-Noguer, Fua,
// "EPnP: An Accurate O(n) Solution to the PnP Problem", IJCV 2009) and a RANSAC over its
// 5-point samples, the estimator that starts the motion prior (docs/design.md, "Motion prior").
//
// The same algorithms as OpenCV's solvePnPRansac with SOLVEPNP_EPNP, which the prior called
// before: 5-point samples, inliers by squared pixel error <= threshold^2, the iteration count
// lowered after each better model from the inlier share and the confidence, EPnP on the whole
// consensus set at the end. Ours works in Eigen's fixed-size types and finds EPnP's null space by
// a symmetric eigensolver where OpenCV ran Jacobi SVDs through its C interface: those SVDs were
// a sixth of a highway evaluation's instructions (docs/design.md, "Motion prior").

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/sensors.hpp"

namespace galimo::backend {

// The pose T_camera_points (x_camera = T_camera_points * x_point) that best reprojects points[i]
// onto pixels[i] (image of a pinhole camera k), or
// empty when the points are degenerate (all equal, or the solution is not finite).
// Precondition: points.size() == pixels.size() >= 4.
std::optional<Eigen::Isometry3d> SolveEpnp(const std::vector<Eigen::Vector3d>& points,
                                           const std::vector<Eigen::Vector2d>& pixels,
                                           const CameraIntrinsics& k);

struct PnpRansacOptions {
  double threshold_px = 2.0;  // inlier: reprojection error <= this [px]
  double confidence = 0.999;  // stop when a better model is this unlikely, (0, 1)
  int max_iterations = 1000;  // samples drawn at most, >= 1
  std::uint64_t seed = 0;     // the sampling's cv::RNG state at the start
};

struct PnpRansacResult {
  Eigen::Isometry3d T_camera_points = Eigen::Isometry3d::Identity();  // EPnP on the inliers
  std::vector<int> inliers;                              // of the best sample's model, ascending
};

// RANSAC over 5-point EPnP samples, then EPnP on the best model's inliers. Empty when no model has
// 5 inliers. With 5 or fewer correspondences: EPnP on all of them, all inliers. Deterministic.
// Precondition: points.size() == pixels.size() >= 4.
std::optional<PnpRansacResult> PnpRansac(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector2d>& pixels,
                                         const CameraIntrinsics& k, const PnpRansacOptions& options);

// RANSAC's iteration count after a model with `outlier_share` outliers: the samples of
// `sample_size` that give `confidence` of one all-inlier sample, never above `max_iterations`.
int RansacIterations(double confidence, double outlier_share, int sample_size, int max_iterations);

}  // namespace galimo::backend
