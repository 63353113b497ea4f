#pragma once
// The residuals that make up almost every block of the window bundle adjustment (reprojection,
// depth, ground plane), with analytic Jacobians (pure, internal). Autodiff of the first two was
// about 11 % of an evaluation's CPU time (10-dimensional jets for a 2 x 10 Jacobian), of the
// ground plane 2 % (14-dimensional jets); the rest of the window's functors stay autodiff in
// optimization.cpp. All differentiate exactly the formula they evaluate (Ceres's
// UnitQuaternionRotatePoint, not an idealised rotation matrix), so they agree with autodiff to
// rounding; tests/backend/window_costs_test.cpp checks them against central differences.
//
// Parameters: pose[7] = (q_w, q_x, q_y, q_z, t_x, t_y, t_z) of T_cam_world, landmark p_world[3].
// All residuals have two rows (the second row of depth and ground is 0) so that every residual on
// a landmark has two rows and Ceres uses its fixed-size Schur eliminator <2, 3, dynamic>.

#include <ceres/sized_cost_function.h>

#include "common/sensors.hpp"

namespace galimo::backend {

// p_cam = R(q) p_world + t, and optionally d p_cam / d pose (3 x 7, row-major) and
// d p_cam / d p_world (3 x 3, row-major).
void WorldToCameraWithJacobians(const double* pose, const double* p_world, double* p_cam,
                                double* d_pose, double* d_point);

// docs/design.md, "Bundle adjustment and trimming": pinhole reprojection error [px]; fails when |z|
// < 0.01 as in the original.
class ReprojectionCost final : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  ReprojectionCost(double u, double v, const CameraIntrinsics& k) : u_(u), v_(v), k_(k) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double u_, v_;
  CameraIntrinsics k_;
};

// Camera z of the landmark minus the measured depth [m] (second row always 0).
class DepthCost final : public ceres::SizedCostFunction<2, 7, 3> {
 public:
  explicit DepthCost(double depth_m) : depth_m_(depth_m) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double depth_m_;
};

// Height of a ground landmark over the KF's local plane [m]: n . p_cam + d with p_cam = R(q)
// p_world + t (docs/design.md, "Bundle adjustment and trimming"); second row always 0.
// Parameters: pose[7], plane normal n[3] and distance d[1] in the KF's camera frame, p_world[3].
class GroundPlaneCost final : public ceres::SizedCostFunction<2, 7, 3, 1, 3> {
 public:
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
};

}  // namespace galimo::backend
