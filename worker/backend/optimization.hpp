#pragma once
// The two least-squares problems of the backend (pure, internal): the per-frame motion refinement
// of the paper's estimator (our own Levenberg-Marquardt on six parameters) and the trimmed window
// bundle adjustment (our own Levenberg-Marquardt with Schur steps, schur_least_squares.hpp). The refinement's residuals are analytic (prior_costs.hpp), as are the
// reprojection, depth and ground residuals of the window (window_costs.hpp: they are almost every
// residual block); the window's other functors are autodiff in optimization.cpp (compile time).

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "common/sensors.hpp"
#include "worker/backend/backend_options.hpp"
#include "worker/backend/window_state.hpp"

namespace galimo::backend {

// One track seen in the previous and the current frame.
struct PriorCorrespondence {
  Eigen::Vector2d uv_prev;
  Eigen::Vector2d uv_cur;
  double depth_prev_m = 0.0;  // camera z in the previous frame; 0 = no depth
};

// Minimises over T_cur_prev the Cauchy-robust sum of reprojection errors of the features with
// depth in the previous frame (paper eq. 1-2) plus Sampson epipolar errors [px] of the features
// without depth (paper eq. 3), starting from `T_cur_prev_init`. `inliers` (optional) restricts the
// reprojection terms to those indices (the RANSAC PnP inliers); empty = all with depth.
Eigen::Isometry3d RefineMotion(const std::vector<PriorCorrespondence>& correspondences,
                               const std::vector<int>& pnp_inliers,
                               const CameraIntrinsics& intrinsics,
                               const MotionPriorOptions& options,
                               const Eigen::Isometry3d& T_cur_prev_init);

struct WindowInput {
  std::vector<int> active;               // indices of the active KFs, oldest first (>= 2)
  std::vector<std::uint64_t> selected;   // selected landmark ids, ascending
  double shrubbery_weight = 1.0;
  double quantile = 1.0;                 // outlier_rejection_quantile after clamps
  CameraIntrinsics intrinsics;
};

struct WindowSummary {
  int reprojection_residuals = 0;
  int depth_residuals = 0;
  int ground_residuals = 0;
  int trimmed_landmarks = 0;
  bool scale_term = false;
  int iterations = 0;   // of the final solve
  bool usable = false;  // the final problem had residuals and its solve was usable
};

// The window bundle adjustment (docs/design.md, "Bundle adjustment and trimming"): updates the
// poses and planes of the active keyframes and the positions of the selected landmarks in place
// (only when the solution is usable). The oldest active KF is held fixed.
WindowSummary SolveWindow(const WindowInput& input, const BundleAdjustmentOptions& options,
                          std::vector<Keyframe>& keyframes, LandmarkMap& landmarks);

}  // namespace galimo::backend
