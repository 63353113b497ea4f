#include "worker/backend/window_costs.hpp"

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace galimo::backend {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

using RowMajor3x7 = Eigen::Matrix<double, 3, 7, Eigen::RowMajor>;
using RowMajor3x3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

}  // namespace

// Ceres's UnitQuaternionRotatePoint: with v = (q_x, q_y, q_z), w = q_w and uv = 2 v x p,
// R(q) p = p + w uv + v x uv. Its derivatives (d(a x b)/da = -[b]x, d(a x b)/db = [a]x):
//   d/dw = uv,   d/dv = -2 w [p]x - 2 [v]x [p]x - [uv]x,   d/dp = I + 2 w [v]x + 2 [v]x [v]x.
void WorldToCameraWithJacobians(const double* pose, const double* p_world, double* p_cam,
                                double* d_pose, double* d_point) {
  const double w = pose[0];
  const Eigen::Vector3d v(pose[1], pose[2], pose[3]);
  const Eigen::Vector3d p(p_world[0], p_world[1], p_world[2]);
  const Eigen::Vector3d uv = 2.0 * v.cross(p);
  const Eigen::Vector3d rotated = p + w * uv + v.cross(uv);
  for (int i = 0; i < 3; ++i) p_cam[i] = rotated[i] + pose[4 + i];
  if (!d_pose && !d_point) return;
  const Eigen::Matrix3d skew_v = Skew(v);
  if (d_pose) {
    Eigen::Map<RowMajor3x7> J(d_pose);
    const Eigen::Matrix3d skew_p = Skew(p);
    J.col(0) = uv;
    J.block<3, 3>(0, 1) = -2.0 * w * skew_p - 2.0 * skew_v * skew_p - Skew(uv);
    J.block<3, 3>(0, 4).setIdentity();
  }
  if (d_point) {
    Eigen::Map<RowMajor3x3> J(d_point);
    J = Eigen::Matrix3d::Identity() + 2.0 * w * skew_v + 2.0 * skew_v * skew_v;
  }
}

bool ReprojectionCost::Evaluate(double const* const* parameters, double* residuals,
                                double** jacobians) const {
  const bool want_pose = jacobians && jacobians[0];
  const bool want_point = jacobians && jacobians[1];
  double p[3];
  double d_pose[21], d_point[9];
  WorldToCameraWithJacobians(parameters[0], parameters[1], p, want_pose ? d_pose : nullptr,
                             want_point ? d_point : nullptr);
  if (std::abs(p[2]) < 0.01) return false;
  const double inv_z = 1.0 / p[2];
  const double x = p[0] * inv_z, y = p[1] * inv_z;
  residuals[0] = k_.fx * x + k_.cx - u_;
  residuals[1] = k_.fy * y + k_.cy - v_;
  if (!want_pose && !want_point) return true;
  // d residual / d p_cam (2 x 3).
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_projection;
  d_projection << k_.fx * inv_z, 0.0, -k_.fx * x * inv_z, 0.0, k_.fy * inv_z, -k_.fy * y * inv_z;
  if (want_pose) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[0]);
    J = d_projection * Eigen::Map<const RowMajor3x7>(d_pose);
  }
  if (want_point) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = d_projection * Eigen::Map<const RowMajor3x3>(d_point);
  }
  return true;
}

bool DepthCost::Evaluate(double const* const* parameters, double* residuals,
                         double** jacobians) const {
  const bool want_pose = jacobians && jacobians[0];
  const bool want_point = jacobians && jacobians[1];
  double p[3];
  double d_pose[21], d_point[9];
  WorldToCameraWithJacobians(parameters[0], parameters[1], p, want_pose ? d_pose : nullptr,
                             want_point ? d_point : nullptr);
  residuals[0] = p[2] - depth_m_;
  residuals[1] = 0.0;
  if (want_pose) {
    for (int c = 0; c < 7; ++c) {
      jacobians[0][c] = d_pose[14 + c];  // row z of d p_cam / d pose
      jacobians[0][7 + c] = 0.0;
    }
  }
  if (want_point) {
    for (int c = 0; c < 3; ++c) {
      jacobians[1][c] = d_point[6 + c];
      jacobians[1][3 + c] = 0.0;
    }
  }
  return true;
}

bool GroundPlaneCost::Evaluate(double const* const* parameters, double* residuals,
                               double** jacobians) const {
  const double* normal = parameters[1];
  const bool want_pose = jacobians && jacobians[0];
  const bool want_point = jacobians && jacobians[3];
  double p[3];
  double d_pose[21], d_point[9];
  WorldToCameraWithJacobians(parameters[0], parameters[3], p, want_pose ? d_pose : nullptr,
                             want_point ? d_point : nullptr);
  residuals[0] = normal[0] * p[0] + normal[1] * p[1] + normal[2] * p[2] + parameters[2][0];
  residuals[1] = 0.0;
  if (!jacobians) return true;
  const Eigen::Map<const Eigen::RowVector3d> n(normal);
  if (want_pose) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.row(0) = n * Eigen::Map<const RowMajor3x7>(d_pose);
    J.row(1).setZero();
  }
  if (jacobians[1]) {
    for (int c = 0; c < 3; ++c) {
      jacobians[1][c] = p[c];
      jacobians[1][3 + c] = 0.0;
    }
  }
  if (jacobians[2]) {
    jacobians[2][0] = 1.0;
    jacobians[2][1] = 0.0;
  }
  if (want_point) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> J(jacobians[3]);
    J.row(0) = n * Eigen::Map<const RowMajor3x3>(d_point);
    J.row(1).setZero();
  }
  return true;
}

}  // namespace galimo::backend
