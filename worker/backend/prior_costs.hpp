#pragma once
// The two residuals of the per-frame motion refinement (docs/design.md, "Motion prior"), with
// analytic Jacobians (pure, internal). Autodiff of these (6-dimensional jets through two
// angle-axis rotations per epipolar residual) was about 9 % of an evaluation's CPU time. The
// values are computed with exactly the operations the autodiff functors used (Ceres's
// AngleAxisRotatePoint), and the Jacobians differentiate that formula;
// tests/backend/prior_costs_test.cpp checks them against central differences.
//
// Parameters: angle-axis aa[3] and translation t[3] of T_cur_prev (maps points from the previous
// camera frame to the current one).

#include <Eigen/Core>
#include <ceres/sized_cost_function.h>

#include "common/sensors.hpp"

namespace galimo::backend {

// R(aa) p as ceres::AngleAxisRotatePoint computes it, and optionally d(R(aa) p) / d aa.
Eigen::Vector3d AngleAxisRotatePointWithJacobian(const double* aa, const Eigen::Vector3d& p,
                                                 Eigen::Matrix3d* d_aa = nullptr);

// Paper eq. 1-2: a point with LIDAR depth in the previous frame, reprojected into the current one
// [px]. The camera z is clamped at 0.01 m instead of failing: a failed evaluation at the initial
// point would abort the solve.
class PriorReprojectionCost final : public ceres::SizedCostFunction<2, 3, 3> {
 public:
  PriorReprojectionCost(const Eigen::Vector3d& p_prev, const Eigen::Vector2d& uv_cur,
                        const CameraIntrinsics& k)
      : p_prev_(p_prev), uv_cur_(uv_cur), k_(k) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d p_prev_;
  Eigen::Vector2d uv_cur_;
  CameraIntrinsics k_;
};

// Paper eq. 3, as the Sampson distance of x_cur^T E x_prev = 0 with E = [t]x R, in pixels (scaled
// by the mean focal length) so that the Cauchy scale reads in pixels. Sampson rather than the
// algebraic error: it does not shrink with |t|, so it cannot pull the translation to zero.
// x_prev, x_cur: normalised rays (z = 1).
class PriorEpipolarCost final : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  PriorEpipolarCost(const Eigen::Vector3d& x_prev, const Eigen::Vector3d& x_cur, double focal_px)
      : x_prev_(x_prev), x_cur_(x_cur), focal_px_(focal_px) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d x_prev_;
  Eigen::Vector3d x_cur_;
  double focal_px_;
};

}  // namespace galimo::backend
