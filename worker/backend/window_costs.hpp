#pragma once
// The residuals that make up almost every block of the window bundle adjustment (reprojection,
// depth, ground plane), with analytic Jacobians (pure, internal). Autodiff of the first two was
// about 11 % of an evaluation's CPU time (10-dimensional jets for a 2 x 10 Jacobian), of the
// ground plane 2 % (14-dimensional jets); with them the linear plane-distance regulariser. The
// rest of the window's functors stay autodiff in optimization.cpp.
// tests/backend/window_costs_test.cpp checks the Jacobians against central differences.
//
// A KF pose is one block pose[6] = (omega, t) of T_cam_world = (Exp(omega) R_ref, t): R_ref is the
// KF's rotation when the window was built, omega a rotation vector that starts at 0 (docs/design.md,
// "Bundle adjustment and trimming"). A plain 6-vector has no manifold, so the solver takes the
// residuals' 2 x 6 Jacobians as they are. Exp(omega) is computed once per KF and evaluation point (WindowRotations),
// not in every residual.
//
// A KF's plane block has six values like its pose (kPlaneSize below): every block a landmark's
// residuals reach has six values (schur_least_squares.hpp's fixed frame blocks).

#include <cmath>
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
// block held when the solver last prepared an evaluation.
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

// Every active KF's rotation, prepared before each evaluation, once the point is in the parameter
// blocks (a ceres::EvaluationCallback, so that a test can hand the residuals to Ceres too).
class WindowRotations final : public ceres::EvaluationCallback {
 public:
  // Adds the rotation of the next slot (active KFs oldest first).
  void Add(const double* pose, const Eigen::Matrix3d& reference) {
    rotations_.emplace_back(pose, reference);
  }
  const KeyframeRotation& at(int slot) const { return rotations_[slot]; }
  void PrepareForEvaluation(bool /*evaluate_jacobians*/, bool /*new_evaluation_point*/) override {
    for (KeyframeRotation& rotation : rotations_) rotation.Prepare();
  }

 private:
  std::deque<KeyframeRotation> rotations_;  // a deque: the costs keep pointers
};

// A KF's ground-plane normal as two parameters a, so that the plane's block needs no manifold:
// n(a) = v / |v| with v = n_ref + B a, n_ref the normal when the window was built and B an
// orthonormal basis of the directions orthogonal to it.
struct NormalReference {
  explicit NormalReference(const Eigen::Vector3d& normal);

  template <class T>
  void Normal(const T* a, T* normal) const {
    using std::sqrt;
    T v[3];
    for (int i = 0; i < 3; ++i) v[i] = n[i] + basis(i, 0) * a[0] + basis(i, 1) * a[1];
    const T norm = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; ++i) normal[i] = v[i] / norm;
  }
  // n(a), and d n / d a (3 x 2).
  Eigen::Vector3d Normal(const double* a, Eigen::Matrix<double, 3, 2>* d_a) const;

  Eigen::Vector3d n;
  Eigen::Matrix<double, 3, 2> basis;
};

// A KF's plane block: plane[6] = (a_0, a_1, d, 0, 0, 0), the normal's two parameters, the
// distance and three values no residual depends on. Six, as many as a pose has: every frame block
// of the solver then has six values (docs/design.md, "Bundle adjustment and trimming"). A parameter whose Jacobian column is zero in every residual gets a zero step
// (its row and column of the reduced system are zero but for the damping).
constexpr int kPlaneSize = 6;
constexpr int kPlaneDistance = 2;  // index of d in the plane block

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

// Camera z of the landmark minus the measured depth [m].
class DepthCost final : public ceres::SizedCostFunction<1, 6, 3> {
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
// p_world + t (docs/design.md, "Bundle adjustment and trimming").
// Parameters: pose[6], plane[6] (normal n(a) and distance d in the KF's camera frame), p_world[3].
// While *distance_free is false, d is held: its Jacobian column is 0.
class GroundPlaneCost final : public ceres::SizedCostFunction<1, 6, kPlaneSize, 3> {
 public:
  GroundPlaneCost(const KeyframeRotation* rotation, const NormalReference* normal,
                  const bool* distance_free)
      : rotation_(rotation), normal_(normal), distance_free_(distance_free) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const KeyframeRotation* rotation_;
  const NormalReference* normal_;
  const bool* distance_free_;
};

// The plane regulariser d_0 - d_1 of two KFs' plane blocks (original addGroundplaneRegularization);
// while *distance_free is false the distances are held (zero Jacobian columns).
class DistanceDifferenceCost final : public ceres::SizedCostFunction<1, kPlaneSize, kPlaneSize> {
 public:
  explicit DistanceDifferenceCost(const bool* distance_free) : distance_free_(distance_free) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const bool* distance_free_;
};

}  // namespace galimo::backend
