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

// R(aa), with what every point it rotates shares: the angle's sine and cosine, the unit axis, the
// left Jacobian and the matrix. Rotate(p) is ceres::AngleAxisRotatePoint's formula, operation for
// operation, so its values are Ceres's bit for bit.
class AngleAxisRotation {
 public:
  explicit AngleAxisRotation(const double* aa);

  // R(aa) p, and optionally d(R(aa) p) / d aa.
  Eigen::Vector3d Rotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_aa = nullptr) const;
  // R(aa), as ceres::AngleAxisToRotationMatrix computes it.
  const Eigen::Matrix3d& Matrix() const { return matrix_; }
  // d(R(aa) y) / d aa = -[R(aa) y]x left_jacobian() (the identity below the small-angle threshold,
  // where R(aa) y = y + aa x y).
  const Eigen::Matrix3d& left_jacobian() const { return left_jacobian_; }
  // Whether this is R(aa) for exactly these three values.
  bool Is(const double* aa) const { return aa[0] == aa_[0] && aa[1] == aa_[1] && aa[2] == aa_[2]; }

 private:
  double aa_[3];
  bool small_;  // below Ceres's small-angle threshold: R p = p + aa x p
  double cos_ = 1.0, sin_ = 0.0;
  double w_[3] = {0.0, 0.0, 0.0};
  Eigen::Matrix3d left_jacobian_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d matrix_;
};

// R(aa) and R(-aa) at the refinement's current point, computed once for all of its residuals
// (thousands per frame) instead of once in each. The solver calls Prepare() after writing a new
// point to `aa`.
class PriorRotations {
 public:
  explicit PriorRotations(const double* aa);
  void Prepare();
  const AngleAxisRotation& forward() const { return forward_; }
  const AngleAxisRotation& inverse() const { return inverse_; }

 private:
  const double* aa_;
  AngleAxisRotation forward_, inverse_;
};

// Paper eq. 1-2: a point with LIDAR depth in the previous frame, reprojected into the current one
// [px]. The camera z is clamped at 0.01 m instead of failing: a failed evaluation at the initial
// point would abort the solve.
class PriorReprojectionCost final : public ceres::SizedCostFunction<2, 3, 3> {
 public:
  // `rotations`, when given, is used wherever it holds the parameters evaluated.
  PriorReprojectionCost(const Eigen::Vector3d& p_prev, const Eigen::Vector2d& uv_cur,
                        const CameraIntrinsics& k, const PriorRotations* rotations = nullptr)
      : p_prev_(p_prev), uv_cur_(uv_cur), k_(k), rotations_(rotations) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d p_prev_;
  Eigen::Vector2d uv_cur_;
  CameraIntrinsics k_;
  const PriorRotations* rotations_;
};

// Paper eq. 3, as the Sampson distance of x_cur^T E x_prev = 0 with E = [t]x R, in pixels (scaled
// by the mean focal length) so that the Cauchy scale reads in pixels. Sampson rather than the
// algebraic error: it does not shrink with |t|, so it cannot pull the translation to zero.
// x_prev, x_cur: normalised rays (z = 1).
class PriorEpipolarCost final : public ceres::SizedCostFunction<1, 3, 3> {
 public:
  PriorEpipolarCost(const Eigen::Vector3d& x_prev, const Eigen::Vector3d& x_cur, double focal_px,
                    const PriorRotations* rotations = nullptr)
      : x_prev_(x_prev), x_cur_(x_cur), focal_px_(focal_px), rotations_(rotations) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  Eigen::Vector3d x_prev_;
  Eigen::Vector3d x_cur_;
  double focal_px_;
  const PriorRotations* rotations_;
};

}  // namespace galimo::backend
