// The analytic Jacobians of the window residuals (window_costs.hpp: reprojection, depth, ground
// plane) against central differences, at random poses (unit and slightly non-unit quaternions:
// Ceres evaluates the residual after each Plus, so the formula, not an idealised rotation, is
// what must be differentiated) and points.

#include <array>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "common/random.hpp"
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

// Compares every Jacobian entry of `cost` with a central difference (step 1e-6 relative).
void ExpectJacobiansMatchCentralDifferences(const ceres::CostFunction& cost, Case c) {
  double* parameters[2] = {c.pose.data(), c.point.data()};
  const int sizes[2] = {7, 3};
  double residuals[2];
  std::array<double, 14> d_pose{};
  std::array<double, 6> d_point{};
  double* jacobians[2] = {d_pose.data(), d_point.data()};
  ASSERT_TRUE(cost.Evaluate(parameters, residuals, jacobians));
  for (int block = 0; block < 2; ++block) {
    for (int column = 0; column < sizes[block]; ++column) {
      double& x = parameters[block][column];
      const double original = x;
      const double step = 1e-6 * std::max(1.0, std::abs(original));
      double plus[2], minus[2];
      x = original + step;
      ASSERT_TRUE(cost.Evaluate(parameters, plus, nullptr));
      x = original - step;
      ASSERT_TRUE(cost.Evaluate(parameters, minus, nullptr));
      x = original;
      for (int row = 0; row < 2; ++row) {
        const double numeric = (plus[row] - minus[row]) / (2.0 * step);
        const double analytic = jacobians[block][row * sizes[block] + column];
        EXPECT_NEAR(analytic, numeric, 1e-5 * std::max(1.0, std::abs(numeric)))
            << "block " << block << " row " << row << " column " << column;
      }
    }
  }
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
    const int sizes[4] = {7, 3, 1, 3};
    double residuals[2];
    std::array<double, 14> d_pose{};
    std::array<double, 6> d_normal{}, d_point{};
    std::array<double, 2> d_distance{};
    double* jacobians[4] = {d_pose.data(), d_normal.data(), d_distance.data(), d_point.data()};
    ASSERT_TRUE(cost.Evaluate(parameters, residuals, jacobians));
    EXPECT_EQ(residuals[1], 0.0);
    for (int block = 0; block < 4; ++block) {
      for (int column = 0; column < sizes[block]; ++column) {
        double& x = parameters[block][column];
        const double original = x;
        const double step = 1e-6 * std::max(1.0, std::abs(original));
        double plus[2], minus[2];
        x = original + step;
        ASSERT_TRUE(cost.Evaluate(parameters, plus, nullptr));
        x = original - step;
        ASSERT_TRUE(cost.Evaluate(parameters, minus, nullptr));
        x = original;
        for (int row = 0; row < 2; ++row) {
          const double numeric = (plus[row] - minus[row]) / (2.0 * step);
          EXPECT_NEAR(jacobians[block][row * sizes[block] + column], numeric,
                      1e-5 * std::max(1.0, std::abs(numeric)))
              << "block " << block << " row " << row << " column " << column;
        }
      }
    }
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
