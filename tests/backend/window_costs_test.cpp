// The analytic Jacobians of the window residuals (window_costs.hpp: reprojection, depth, ground
// plane) against central differences, at random reference rotations, rotation vectors omega (zero,
// as at the start of a solve, below Ceres's small-angle threshold, and up to 0.3 rad) and points;
// and the rotations a KF shares with its residuals.

#include <array>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "common/random.hpp"
#include "tests/backend/jacobian_check.hpp"
#include "worker/backend/window_costs.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};

struct Case {
  std::array<double, 6> pose;  // (omega, t)
  Eigen::Matrix3d reference;
  std::array<double, 3> point;
};

// omega: 0 in case 0 mod 3, 1e-9 rad (below Ceres's small-angle threshold) in 1 mod 3, else up to
// 0.3 rad.
Case RandomCase(Rng& rng, int i) {
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(rng.Uniform(-1, 1), rng.Uniform(-0.3, 0.3), rng.Uniform(-1, 1),
                         rng.Uniform(-0.3, 0.3))
          .normalized();
  const double scale = i % 3 == 0 ? 0.0 : i % 3 == 1 ? 1e-9 : 0.3;
  const Eigen::Vector3d omega =
      scale * Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  // A point 5-40 m in front of the camera, expressed in the world.
  const Eigen::Vector3d t(rng.Uniform(-5, 5), rng.Uniform(-2, 2), rng.Uniform(-5, 5));
  const Eigen::Vector3d p_cam(rng.Uniform(-8, 8), rng.Uniform(-3, 3), rng.Uniform(5, 40));
  const Eigen::Matrix3d rotation = PoseRotation(omega.data(), q.toRotationMatrix()).matrix;
  const Eigen::Vector3d p_world = rotation.transpose() * (p_cam - t);
  return {{omega.x(), omega.y(), omega.z(), t.x(), t.y(), t.z()},
          q.toRotationMatrix(),
          {p_world.x(), p_world.y(), p_world.z()}};
}

// Every Jacobian entry of a window cost on (pose, point) against central differences. The
// perturbed omegas are not the prepared one: those evaluations take the cost's own rotation.
void ExpectJacobiansMatchCentralDifferences(const ceres::CostFunction& cost, Case& c) {
  testing::ExpectJacobiansMatchCentralDifferences(cost, {c.pose.data(), c.point.data()});
}

TEST(WindowCosts, ReprojectionJacobiansMatchCentralDifferences) {
  Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    Case c = RandomCase(rng, i);
    const KeyframeRotation rotation(c.pose.data(), c.reference);
    const ReprojectionCost cost(rng.Uniform(0, 1241), rng.Uniform(0, 376), kCamera, &rotation);
    ExpectJacobiansMatchCentralDifferences(cost, c);
  }
}

TEST(WindowCosts, DepthJacobiansMatchCentralDifferences) {
  Rng rng(12);
  for (int i = 0; i < 200; ++i) {
    Case c = RandomCase(rng, i);
    const KeyframeRotation rotation(c.pose.data(), c.reference);
    const DepthCost cost(rng.Uniform(5, 40), &rotation);
    ExpectJacobiansMatchCentralDifferences(cost, c);
  }
}

TEST(WindowCosts, GroundPlaneJacobiansMatchCentralDifferences) {
  Rng rng(14);
  const bool distance_free = true;
  for (int i = 0; i < 200; ++i) {
    Case c = RandomCase(rng, i);
    const KeyframeRotation rotation(c.pose.data(), c.reference);
    const NormalReference normal(
        Eigen::Vector3d(rng.Uniform(-0.1, 0.1), -1.0, rng.Uniform(-0.1, 0.1)).normalized());
    const GroundPlaneCost cost(&rotation, &normal, &distance_free);
    // a = 0 (the start of a solve) in every third case, else up to 0.1.
    const double a_scale = i % 3 == 0 ? 0.0 : 0.1;
    std::array<double, kPlaneSize> plane{a_scale * rng.Uniform(-1, 1), a_scale * rng.Uniform(-1, 1),
                                         rng.Uniform(1.0, 2.0), 0.0, 0.0, 0.0};
    double* parameters[3] = {c.pose.data(), plane.data(), c.point.data()};
    double residual = 0.0;
    ASSERT_TRUE(cost.Evaluate(parameters, &residual, nullptr));
    testing::ExpectJacobiansMatchCentralDifferences(cost, {parameters, parameters + 3});
  }
}

// The plane block's normal is a unit vector, n_ref at a = 0; a held distance has a zero Jacobian
// column, and so have the block's three padding values.
TEST(WindowCosts, PlaneBlockNormalIsUnitAndHeldValuesHaveZeroColumns) {
  Rng rng(16);
  Case c = RandomCase(rng, 2);
  const KeyframeRotation rotation(c.pose.data(), c.reference);
  const Eigen::Vector3d n_ref = Eigen::Vector3d(0.05, -1.0, -0.02).normalized();
  const NormalReference normal(n_ref);
  const double zero[2] = {0.0, 0.0}, a[2] = {0.3, -0.2};
  EXPECT_EQ(normal.Normal(zero, nullptr), n_ref);
  EXPECT_NEAR(normal.Normal(a, nullptr).norm(), 1.0, 1e-15);
  EXPECT_NEAR(normal.basis.col(0).dot(n_ref), 0.0, 1e-15);
  EXPECT_NEAR(normal.basis.col(1).dot(n_ref), 0.0, 1e-15);
  EXPECT_NEAR(normal.basis.col(0).dot(normal.basis.col(1)), 0.0, 1e-15);
  const bool distance_free = false;
  const GroundPlaneCost cost(&rotation, &normal, &distance_free);
  std::array<double, kPlaneSize> plane{0.1, 0.05, 1.6, 0.0, 0.0, 0.0};
  const double* parameters[3] = {c.pose.data(), plane.data(), c.point.data()};
  double residual = 0.0, d_pose[6], d_plane[kPlaneSize], d_point[3];
  double* jacobians[3] = {d_pose, d_plane, d_point};
  ASSERT_TRUE(cost.Evaluate(parameters, &residual, jacobians));
  for (int column = kPlaneDistance; column < kPlaneSize; ++column) {
    EXPECT_EQ(d_plane[column], 0.0) << column;
  }
  EXPECT_NE(d_plane[0], 0.0);
}

TEST(WindowCosts, ResidualsAreTheProjectionTheDepthAndTheHeightError) {
  Rng rng(13);
  const Case c = RandomCase(rng, 2);
  const KeyframeRotation rotation(c.pose.data(), c.reference);
  const Eigen::Vector3d omega(c.pose[0], c.pose[1], c.pose[2]);
  const Eigen::Vector3d p_cam = Eigen::AngleAxisd(omega.norm(), omega.normalized()) *
                                    (c.reference * Eigen::Vector3d(c.point.data())) +
                                Eigen::Vector3d(c.pose[3], c.pose[4], c.pose[5]);
  const double u = kCamera.fx * p_cam.x() / p_cam.z() + kCamera.cx;
  const double v = kCamera.fy * p_cam.y() / p_cam.z() + kCamera.cy;
  const double* parameters[2] = {c.pose.data(), c.point.data()};
  double residuals[2];
  ASSERT_TRUE(ReprojectionCost(u + 1.5, v - 2.0, kCamera, &rotation)
                  .Evaluate(parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], -1.5, 1e-9);
  EXPECT_NEAR(residuals[1], 2.0, 1e-9);
  ASSERT_TRUE(DepthCost(p_cam.z() - 0.25, &rotation).Evaluate(parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], 0.25, 1e-9);
  // The ground plane y = 1.5 (n up, d = 1.5): the height of the point above it.
  const NormalReference up(Eigen::Vector3d(0.0, -1.0, 0.0));
  const double plane[kPlaneSize] = {0.0, 0.0, 1.5, 0.0, 0.0, 0.0};
  const double* ground_parameters[3] = {c.pose.data(), plane, c.point.data()};
  const bool distance_free = true;
  ASSERT_TRUE(GroundPlaneCost(&rotation, &up, &distance_free)
                  .Evaluate(ground_parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], 1.5 - p_cam.y(), 1e-9);
}

TEST(WindowCosts, ReprojectionFailsAtTheCameraPlane) {
  const std::array<double, 6> pose{0, 0, 0, 0, 0, 0};
  const std::array<double, 3> point{1.0, 0.5, 0.005};
  const KeyframeRotation rotation(pose.data(), Eigen::Matrix3d::Identity());
  const double* parameters[2] = {pose.data(), point.data()};
  double residuals[2];
  EXPECT_FALSE(
      ReprojectionCost(600, 180, kCamera, &rotation).Evaluate(parameters, residuals, nullptr));
}

// A KF's residuals share the rotation prepared for the omega its block holds, give the same bits
// as with a rotation of their own, and never use a stale one: after the block moves and before the
// next Prepare, they compute their own.
TEST(WindowCosts, SharedRotationsGiveTheSameBitsAndAreNeverStale) {
  Rng rng(15);
  Case c = RandomCase(rng, 2);
  WindowRotations rotations;
  rotations.Add(c.pose.data(), c.reference);
  const KeyframeRotation& shared = rotations.at(0);
  const ReprojectionCost cost(600, 180, kCamera, &shared);
  auto evaluate = [&](const ceres::CostFunction& f) {
    const double* parameters[2] = {c.pose.data(), c.point.data()};
    std::array<double, 2 + 12 + 6> out{};
    double* jacobians[2] = {out.data() + 2, out.data() + 14};
    EXPECT_TRUE(f.Evaluate(parameters, out.data(), jacobians));
    return out;
  };
  auto own = [&] {
    const KeyframeRotation fresh(c.pose.data(), c.reference);
    return evaluate(ReprojectionCost(600, 180, kCamera, &fresh));
  };
  EXPECT_EQ(evaluate(cost), own());
  c.pose[1] += 0.01;  // moved, not prepared yet
  EXPECT_EQ(evaluate(cost), own());
  rotations.PrepareForEvaluation(true, true);
  EXPECT_EQ(evaluate(cost), own());
}

}  // namespace
}  // namespace galimo::backend
