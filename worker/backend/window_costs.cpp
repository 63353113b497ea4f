#include "worker/backend/window_costs.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace galimo::backend {

CameraPoint::CameraPoint(const KeyframeRotation& rotation, const double* pose,
                         const double* p_world)
    : rotation_(&rotation.For(pose, local_)),
      rotated_(rotation_->matrix * Eigen::Map<const Eigen::Vector3d>(p_world)),
      p_cam_(rotated_ + Eigen::Map<const Eigen::Vector3d>(pose + 3)) {}

// a . p_cam with p_cam = R p_world + t: d/d omega = a^T (-[R p]x) J_l = ((R p) x a)^T J_l,
// d/d t = a^T, d/d p_world = a^T R.
void CameraPoint::RowJacobians(const Eigen::Vector3d& a, double* d_pose, double* d_point) const {
  if (d_pose) {
    Eigen::Map<Eigen::Vector3d> d_omega(d_pose), d_t(d_pose + 3);
    d_omega = rotation_->delta.left_jacobian().transpose() * rotated_.cross(a);
    d_t = a;
  }
  if (d_point) {
    Eigen::Map<Eigen::Vector3d> d_p(d_point);
    d_p = rotation_->matrix.transpose() * a;
  }
}

bool ReprojectionCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const CameraPoint c(*rotation_, parameters[0], parameters[1]);
  const Eigen::Vector3d& p = c.p_cam();
  if (std::abs(p[2]) < 0.01) return false;
  const double inv_z = 1.0 / p[2];
  const double x = p[0] * inv_z, y = p[1] * inv_z;
  residuals[0] = k_.fx * x + k_.cx - u_;
  residuals[1] = k_.fy * y + k_.cy - v_;
  if (!jacobians) return true;
  // The rows of d residual / d p_cam.
  const Eigen::Vector3d du(k_.fx * inv_z, 0.0, -k_.fx * x * inv_z);
  const Eigen::Vector3d dv(0.0, k_.fy * inv_z, -k_.fy * y * inv_z);
  double* d_pose = jacobians[0];
  double* d_point = jacobians[1];
  c.RowJacobians(du, d_pose, d_point);
  c.RowJacobians(dv, d_pose ? d_pose + 6 : nullptr, d_point ? d_point + 3 : nullptr);
  return true;
}

bool DepthCost::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  const CameraPoint c(*rotation_, parameters[0], parameters[1]);
  residuals[0] = c.p_cam()[2] - depth_m_;
  residuals[1] = 0.0;
  if (!jacobians) return true;
  c.RowJacobians(Eigen::Vector3d::UnitZ(), jacobians[0], jacobians[1]);
  if (jacobians[0]) std::fill(jacobians[0] + 6, jacobians[0] + 12, 0.0);
  if (jacobians[1]) std::fill(jacobians[1] + 3, jacobians[1] + 6, 0.0);
  return true;
}

bool GroundPlaneCost::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> n(parameters[1]);
  const CameraPoint c(*rotation_, parameters[0], parameters[3]);
  const Eigen::Vector3d& p = c.p_cam();
  residuals[0] = n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + parameters[2][0];
  residuals[1] = 0.0;
  if (!jacobians) return true;
  c.RowJacobians(n, jacobians[0], jacobians[3]);
  if (jacobians[0]) std::fill(jacobians[0] + 6, jacobians[0] + 12, 0.0);
  if (jacobians[3]) std::fill(jacobians[3] + 3, jacobians[3] + 6, 0.0);
  if (jacobians[1]) {
    for (int i = 0; i < 3; ++i) {
      jacobians[1][i] = p[i];
      jacobians[1][3 + i] = 0.0;
    }
  }
  if (jacobians[2]) {
    jacobians[2][0] = 1.0;
    jacobians[2][1] = 0.0;
  }
  return true;
}

}  // namespace galimo::backend
