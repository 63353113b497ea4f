#pragma once
// The residuals that make up almost every block of the window bundle adjustment (reprojection,
// depth, ground plane), with analytic Jacobians (pure, internal). Autodiff of the first two was
// about 11 % of an evaluation's CPU time (10-dimensional jets for a 2 x 10 Jacobian), of the
// ground plane 2 % (14-dimensional jets); the rest of the window's functors stay autodiff in
// optimization.cpp. tests/backend/window_costs_test.cpp checks the Jacobians against central
// differences.
//
// A KF pose is one block pose[6] = (omega, t) of T_cam_world = (Exp(omega) R_ref, t): R_ref is the
// KF's rotation when the window was built, omega a rotation vector that starts at 0 (docs/design.md,
// "Bundle adjustment and trimming"). A plain 6-vector has no manifold, so Ceres takes the residuals'
// 2 x 6 Jacobians as they are; a quaternion block made it multiply each 2 x 7 Jacobian by the
// manifold's 7 x 6 one. Exp(omega) is computed once per KF and evaluation point (WindowRotations),
// not in every residual.
//
// All residuals have two rows (the second row of depth and ground is 0) so that every residual on
// a landmark has two rows and Ceres uses its fixed-size Schur eliminator <2, 3, dynamic>.

#include <deque>
#include <optional>

#include <Eigen/Core>
#include <ceres/evaluation_callback.h>
#include <ceres/sized_cost_function.h>

#include "common/sensors.hpp"
#include "worker/backend/prior_costs.hpp"

namespace galimo::backend {

// R_cam_world = Exp(omega) R_ref at one omega, with the left Jacobian of Exp at omega.
struct PoseRotation {
  PoseRotation(const double* omega, const Eigen::Matrix3d& reference)
      : delta(omega), matrix(delta.Matrix() * reference) {}
  AngleAxisRotation delta;  // Exp(omega), ceres::AngleAxisToRotationMatrix's values
  Eigen::Matrix3d matrix;
};

// One KF's rotation in the window: the reference R_ref and Exp(omega) R_ref at the omega its pose
// block held when Ceres last prepared an evaluation.
class KeyframeRotation {
 public:
  KeyframeRotation(const double* pose, const Eigen::Matrix3d& reference)
      : pose_(pose), reference_(reference), current_(pose, reference) {}
  void Prepare() {
    if (!current_.delta.Is(pose_)) current_ = PoseRotation(pose_, reference_);
  }
  // The prepared rotation when it is for exactly this omega, else one computed into `local`.
  const PoseRotation& For(const double* omega, std::optional<PoseRotation>& local) const {
    if (current_.delta.Is(omega)) return current_;
    return local.emplace(omega, reference_);
  }
  const Eigen::Matrix3d& reference() const { return reference_; }

 private:
  const double* pose_;
  Eigen::Matrix3d reference_;
  PoseRotation current_;
};

// Every active KF's rotation, prepared before each evaluation (Problem::Options::evaluation_callback;
// Ceres writes the point to the parameter blocks first).
class WindowRotations final : public ceres::EvaluationCallback {
 public:
  KeyframeRotation& Add(const double* pose, const Eigen::Matrix3d& reference) {
    return rotations_.emplace_back(pose, reference);
  }
  void PrepareForEvaluation(bool /*evaluate_jacobians*/, bool /*new_evaluation_point*/) override {
    for (KeyframeRotation& rotation : rotations_) rotation.Prepare();
  }

 private:
  std::deque<KeyframeRotation> rotations_;  // a deque: the costs keep pointers
};

// A world point in a KF's camera, p_cam = R p_world + t with R = Exp(omega) R_ref, and the
// Jacobians of a residual row a . p_cam.
class CameraPoint {
 public:
  CameraPoint(const KeyframeRotation& rotation, const double* pose, const double* p_world);
  CameraPoint(const CameraPoint&) = delete;  // rotation_ may point into local_
  CameraPoint& operator=(const CameraPoint&) = delete;

  const Eigen::Vector3d& p_cam() const { return p_cam_; }
  // d (a . p_cam) / d pose (6 values) and / d p_world (3); either may be null.
  void RowJacobians(const Eigen::Vector3d& a, double* d_pose, double* d_point) const;

 private:
  std::optional<PoseRotation> local_;
  const PoseRotation* rotation_;
  Eigen::Vector3d rotated_;  // R p_world
  Eigen::Vector3d p_cam_;
};

// docs/design.md, "Bundle adjustment and trimming": pinhole reprojection error [px]; fails when |z|
// < 0.01 as in the original.
class ReprojectionCost final : public ceres::SizedCostFunction<2, 6, 3> {
 public:
  ReprojectionCost(double u, double v, const CameraIntrinsics& k, const KeyframeRotation* rotation)
      : u_(u), v_(v), k_(k), rotation_(rotation) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double u_, v_;
  CameraIntrinsics k_;
  const KeyframeRotation* rotation_;
};

// Camera z of the landmark minus the measured depth [m] (second row always 0).
class DepthCost final : public ceres::SizedCostFunction<2, 6, 3> {
 public:
  DepthCost(double depth_m, const KeyframeRotation* rotation)
      : depth_m_(depth_m), rotation_(rotation) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  double depth_m_;
  const KeyframeRotation* rotation_;
};

// Height of a ground landmark over the KF's local plane [m]: n . p_cam + d with p_cam = R
// p_world + t (docs/design.md, "Bundle adjustment and trimming"); second row always 0.
// Parameters: pose[6], plane normal n[3] and distance d[1] in the KF's camera frame, p_world[3].
class GroundPlaneCost final : public ceres::SizedCostFunction<2, 6, 3, 1, 3> {
 public:
  explicit GroundPlaneCost(const KeyframeRotation* rotation) : rotation_(rotation) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const KeyframeRotation* rotation_;
};

}  // namespace galimo::backend
