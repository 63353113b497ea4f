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
  if (jacobians) c.RowJacobians(Eigen::Vector3d::UnitZ(), jacobians[0], jacobians[1]);
  return true;
}

bool GroundPlaneCost::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  const double* plane = parameters[1];
  Eigen::Matrix<double, 3, 2> d_n_d_a;
  const bool want_plane = jacobians && jacobians[1];
  const Eigen::Vector3d n = normal_->Normal(plane, want_plane ? &d_n_d_a : nullptr);
  const CameraPoint c(*rotation_, parameters[0], parameters[2]);
  const Eigen::Vector3d& p = c.p_cam();
  residuals[0] = n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + plane[kPlaneDistance];
  if (!jacobians) return true;
  c.RowJacobians(n, jacobians[0], jacobians[2]);
  if (want_plane) {
    double* J = jacobians[1];
    std::fill(J, J + kPlaneSize, 0.0);
    const Eigen::RowVector2d d_a = p.transpose() * d_n_d_a;
    J[0] = d_a[0];
    J[1] = d_a[1];
    J[kPlaneDistance] = *distance_free_ ? 1.0 : 0.0;
  }
  return true;
}

NormalReference::NormalReference(const Eigen::Vector3d& normal) : n(normal) {
  // The unit axis least aligned with n, crossed with n, and n crossed with that.
  Eigen::Index axis = 0;
  n.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d b0 = n.cross(Eigen::Vector3d::Unit(axis)).normalized();
  basis.col(0) = b0;
  basis.col(1) = n.normalized().cross(b0);
}

// d (v / |v|) / d v = (I - n n^T) / |v|, and d v / d a = B.
Eigen::Vector3d NormalReference::Normal(const double* a, Eigen::Matrix<double, 3, 2>* d_a) const {
  Eigen::Vector3d normal;
  Normal(a, normal.data());
  if (d_a) {
    const Eigen::Vector3d v = n + basis * Eigen::Vector2d(a[0], a[1]);
    *d_a = (Eigen::Matrix3d::Identity() - normal * normal.transpose()) / v.norm() * basis;
  }
  return normal;
}

bool DistanceDifferenceCost::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  residuals[0] = parameters[0][kPlaneDistance] - parameters[1][kPlaneDistance];
  for (int block = 0; jacobians && block < 2; ++block) {
    if (!jacobians[block]) continue;
    std::fill(jacobians[block], jacobians[block] + kPlaneSize, 0.0);
    jacobians[block][kPlaneDistance] = *distance_free_ ? (block == 0 ? 1.0 : -1.0) : 0.0;
  }
  return true;
}

}  // namespace galimo::backend
