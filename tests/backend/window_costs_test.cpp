// The analytic Jacobians of the window residuals (window_costs.hpp: reprojection, depth, ground
// plane) against central differences, at random poses (unit and slightly non-unit quaternions:
// Ceres evaluates the residual after each Plus, so the formula, not an idealised rotation, is
// what must be differentiated) and points.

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
  std::array<double, 7> pose;
  std::array<double, 3> point;
};

Case RandomCase(Rng& rng, double quaternion_norm) {
  Eigen::Quaterniond q(rng.Uniform(-1, 1), rng.Uniform(-0.3, 0.3), rng.Uniform(-1, 1),
                       rng.Uniform(-0.3, 0.3));
  q.normalize();
  q.coeffs() *= quaternion_norm;
  // A point 5-40 m in front of the camera, expressed in the world.
  const Eigen::Vector3d t(rng.Uniform(-5, 5), rng.Uniform(-2, 2), rng.Uniform(-5, 5));
  const Eigen::Vector3d p_cam(rng.Uniform(-8, 8), rng.Uniform(-3, 3), rng.Uniform(5, 40));
  const Eigen::Vector3d p_world = q.normalized().conjugate() * (p_cam - t);
  return {{q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}, {p_world.x(), p_world.y(), p_world.z()}};
}

// Every Jacobian entry of a window cost on (pose, point) against central differences.
void ExpectJacobiansMatchCentralDifferences(const ceres::CostFunction& cost, Case c) {
  testing::ExpectJacobiansMatchCentralDifferences(cost, {c.pose.data(), c.point.data()});
}

TEST(WindowCosts, ReprojectionJacobiansMatchCentralDifferences) {
  Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    const Case c = RandomCase(rng, i % 2 ? 1.0 : 1.02);
    const ReprojectionCost cost(rng.Uniform(0, 1241), rng.Uniform(0, 376), kCamera);
    ExpectJacobiansMatchCentralDifferences(cost, c);
  }
}

TEST(WindowCosts, DepthJacobiansMatchCentralDifferences) {
  Rng rng(12);
  for (int i = 0; i < 200; ++i) {
    const Case c = RandomCase(rng, i % 2 ? 1.0 : 0.98);
    const DepthCost cost(rng.Uniform(5, 40));
    ExpectJacobiansMatchCentralDifferences(cost, c);
  }
}

TEST(WindowCosts, GroundPlaneJacobiansMatchCentralDifferences) {
  Rng rng(14);
  const GroundPlaneCost cost;
  for (int i = 0; i < 200; ++i) {
    Case c = RandomCase(rng, i % 2 ? 1.0 : 1.02);
    std::array<double, 3> normal{rng.Uniform(-0.1, 0.1), -1.0, rng.Uniform(-0.1, 0.1)};
    std::array<double, 1> distance{rng.Uniform(1.0, 2.0)};
    double* parameters[4] = {c.pose.data(), normal.data(), distance.data(), c.point.data()};
    double residuals[2];
    ASSERT_TRUE(cost.Evaluate(parameters, residuals, nullptr));
    EXPECT_EQ(residuals[1], 0.0);
    testing::ExpectJacobiansMatchCentralDifferences(cost, {parameters, parameters + 4});
  }
}

TEST(WindowCosts, ResidualsAreTheProjectionTheDepthAndTheHeightError) {
  Rng rng(13);
  const Case c = RandomCase(rng, 1.0);
  const Eigen::Quaterniond q(c.pose[0], c.pose[1], c.pose[2], c.pose[3]);
  const Eigen::Vector3d p_cam = q * Eigen::Vector3d(c.point.data()) +
                                Eigen::Vector3d(c.pose[4], c.pose[5], c.pose[6]);
  const double u = kCamera.fx * p_cam.x() / p_cam.z() + kCamera.cx;
  const double v = kCamera.fy * p_cam.y() / p_cam.z() + kCamera.cy;
  const double* parameters[2] = {c.pose.data(), c.point.data()};
  double residuals[2];
  ASSERT_TRUE(ReprojectionCost(u + 1.5, v - 2.0, kCamera).Evaluate(parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], -1.5, 1e-9);
  EXPECT_NEAR(residuals[1], 2.0, 1e-9);
  ASSERT_TRUE(DepthCost(p_cam.z() - 0.25).Evaluate(parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], 0.25, 1e-9);
  EXPECT_EQ(residuals[1], 0.0);
  // The ground plane y = 1.5 (n up, d = 1.5): the height of the point above it.
  const double normal[3] = {0.0, -1.0, 0.0}, distance = 1.5;
  const double* ground_parameters[4] = {c.pose.data(), normal, &distance, c.point.data()};
  ASSERT_TRUE(GroundPlaneCost().Evaluate(ground_parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], 1.5 - p_cam.y(), 1e-9);
}

TEST(WindowCosts, ReprojectionFailsAtTheCameraPlane) {
  const std::array<double, 7> pose{1, 0, 0, 0, 0, 0, 0};
  const std::array<double, 3> point{1.0, 0.5, 0.005};
  const double* parameters[2] = {pose.data(), point.data()};
  double residuals[2];
  EXPECT_FALSE(ReprojectionCost(600, 180, kCamera).Evaluate(parameters, residuals, nullptr));
}

}  // namespace
}  // namespace galimo::backend
