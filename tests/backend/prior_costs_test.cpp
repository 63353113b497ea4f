// The analytic Jacobians of the motion refinement's residuals (prior_costs.hpp) against central
// differences, at random frame-to-frame motions (including rotations below Ceres's small-angle
// threshold and a clamped camera z), and the residuals against their definitions.

#include <array>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <ceres/rotation.h>

#include "common/random.hpp"
#include "tests/backend/jacobian_check.hpp"
#include "worker/backend/prior_costs.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};

struct Motion {
  std::array<double, 3> aa;
  std::array<double, 3> t;
};

// A frame-to-frame motion: rotation of up to `max_angle_rad` about a random axis, up to 2 m.
Motion RandomMotion(Rng& rng, double max_angle_rad) {
  const Eigen::Vector3d axis =
      Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)).normalized();
  const Eigen::Vector3d aa = rng.Uniform(0, max_angle_rad) * axis;
  return {{aa.x(), aa.y(), aa.z()}, {rng.Uniform(-0.3, 0.3), rng.Uniform(-0.1, 0.1), rng.Uniform(-2, 0)}};
}

// Every Jacobian entry of a prior cost (parameters aa, t) against central differences.
void ExpectJacobiansMatchCentralDifferences(const ceres::CostFunction& cost, Motion m) {
  testing::ExpectJacobiansMatchCentralDifferences(cost, {m.aa.data(), m.t.data()});
}

Eigen::Vector3d RandomPoint(Rng& rng) {
  return {rng.Uniform(-15, 15), rng.Uniform(-3, 2), rng.Uniform(4, 40)};
}

TEST(PriorCosts, RotationJacobianMatchesCentralDifferences) {
  Rng rng(21);
  for (int i = 0; i < 100; ++i) {
    const Motion m = RandomMotion(rng, i % 2 ? 3.0 : 0.05);
    const Eigen::Vector3d p = RandomPoint(rng);
    Eigen::Matrix3d analytic;
    AngleAxisRotation(m.aa.data()).Rotate(p, &analytic);
    for (int column = 0; column < 3; ++column) {
      std::array<double, 3> plus = m.aa, minus = m.aa;
      plus[column] += 1e-6;
      minus[column] -= 1e-6;
      const Eigen::Vector3d numeric = (AngleAxisRotation(plus.data()).Rotate(p) -
                                       AngleAxisRotation(minus.data()).Rotate(p)) / 2e-6;
      EXPECT_LT((analytic.col(column) - numeric).norm(), 1e-6 * p.norm()) << "column " << column;
    }
  }
}

TEST(PriorCosts, SmallAngleRotationJacobianIsTheCrossProductMatrix) {
  const std::array<double, 3> aa{1e-9, -2e-9, 0.5e-9};  // below Ceres's threshold
  const Eigen::Vector3d p(3.0, -1.0, 12.0);
  Eigen::Matrix3d analytic;
  AngleAxisRotation(aa.data()).Rotate(p, &analytic);
  Eigen::Matrix3d minus_skew_p;
  minus_skew_p << 0.0, p.z(), -p.y(), -p.z(), 0.0, p.x(), p.y(), -p.x(), 0.0;
  EXPECT_LT((analytic - minus_skew_p).norm(), 1e-12);
}

TEST(PriorCosts, ReprojectionJacobiansMatchCentralDifferences) {
  Rng rng(22);
  for (int i = 0; i < 200; ++i) {
    const Motion m = RandomMotion(rng, i % 2 ? 0.1 : 1e-3);
    const PriorReprojectionCost cost(RandomPoint(rng), {rng.Uniform(0, 1241), rng.Uniform(0, 376)},
                                     kCamera);
    ExpectJacobiansMatchCentralDifferences(cost, m);
  }
}

TEST(PriorCosts, ReprojectionClampsTheCameraZ) {
  const Motion m{{0, 0, 0}, {0, 0, -5}};  // the point ends 1 m behind the camera
  const PriorReprojectionCost cost({1.0, 0.5, 4.0}, {600, 180}, kCamera);
  ExpectJacobiansMatchCentralDifferences(cost, m);
  const double* parameters[2] = {m.aa.data(), m.t.data()};
  double residuals[2];
  ASSERT_TRUE(cost.Evaluate(parameters, residuals, nullptr));
  EXPECT_NEAR(residuals[0], kCamera.fx * 1.0 / 0.01 + kCamera.cx - 600, 1e-6);
}

TEST(PriorCosts, EpipolarJacobiansMatchCentralDifferences) {
  Rng rng(23);
  for (int i = 0; i < 200; ++i) {
    const Motion m = RandomMotion(rng, i % 2 ? 0.1 : 1e-3);
    const Eigen::Vector3d x_prev = kCamera.Ray(rng.Uniform(0, 1241), rng.Uniform(0, 376));
    const Eigen::Vector3d x_cur = kCamera.Ray(rng.Uniform(0, 1241), rng.Uniform(0, 376));
    ExpectJacobiansMatchCentralDifferences(PriorEpipolarCost(x_prev, x_cur, kCamera.fx), m);
  }
}

// On an exact correspondence the Sampson distance is 0; moving the current pixel by d px
// perpendicular to its epipolar line gives Sampson's first-order distance.
TEST(PriorCosts, EpipolarResidualIsTheSampsonDistanceInPixels) {
  Rng rng(24);
  const Motion m = RandomMotion(rng, 0.05);
  const Eigen::Vector3d aa(m.aa.data()), t(m.t.data());
  const Eigen::Isometry3d T_cur_prev =
      Eigen::Translation3d(t) * Eigen::AngleAxisd(aa.norm(), aa.normalized());
  const Eigen::Vector3d p_prev(2.0, -1.0, 15.0);
  const Eigen::Vector2d uv_prev = kCamera.Project(p_prev);
  const Eigen::Vector2d uv_cur = kCamera.Project(T_cur_prev * p_prev);
  const double* parameters[2] = {m.aa.data(), m.t.data()};
  double residual;
  const PriorEpipolarCost exact(kCamera.Ray(uv_prev.x(), uv_prev.y()), kCamera.Ray(uv_cur.x(), uv_cur.y()),
                                kCamera.fx);
  ASSERT_TRUE(exact.Evaluate(parameters, &residual, nullptr));
  EXPECT_NEAR(residual, 0.0, 1e-9);
  // The epipolar line in the current image: l = E x_prev (pixel units with fx = fy).
  const Eigen::Matrix3d E = (Eigen::Matrix3d() << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0)
                                .finished() * T_cur_prev.linear();
  const Eigen::Vector3d line = E * kCamera.Ray(uv_prev.x(), uv_prev.y());
  const Eigen::Vector2d normal = line.head<2>().normalized();
  const Eigen::Vector2d moved = uv_cur + 0.5 * normal;
  const PriorEpipolarCost off(kCamera.Ray(uv_prev.x(), uv_prev.y()), kCamera.Ray(moved.x(), moved.y()),
                              kCamera.fx);
  ASSERT_TRUE(off.Evaluate(parameters, &residual, nullptr));
  // Sampson: d |l_01| / sqrt(|l_01|^2 + |l'_01|^2) with l' = E^T x_cur.
  const Eigen::Vector3d line_prev = E.transpose() * kCamera.Ray(uv_cur.x(), uv_cur.y());
  const double expected = 0.5 * line.head<2>().norm() /
                          std::hypot(line.head<2>().norm(), line_prev.head<2>().norm());
  EXPECT_NEAR(std::abs(residual), expected, 1e-3);
}

// Residuals, then d/d aa and d/d t (n x 3 each, row-major), of a cost (parameters aa, t).
std::vector<double> EvaluateAll(const ceres::CostFunction& cost, const Motion& m) {
  const int n = cost.num_residuals();
  std::vector<double> out(7 * n);
  const double* parameters[2] = {m.aa.data(), m.t.data()};
  double* jacobians[2] = {out.data() + n, out.data() + 4 * n};
  EXPECT_TRUE(cost.Evaluate(parameters, out.data(), jacobians));
  return out;
}

// AngleAxisRotation rotates as ceres::AngleAxisRotatePoint and builds Ceres's matrix, bit for bit.
TEST(PriorCosts, RotationIsCeressBitForBit) {
  Rng rng(26);
  for (int i = 0; i < 200; ++i) {
    const Motion m = RandomMotion(rng, i % 3 == 0 ? 1e-9 : (i % 2 ? 0.1 : 3.0));
    const Eigen::Vector3d p = RandomPoint(rng);
    const AngleAxisRotation rotation(m.aa.data());
    Eigen::Vector3d expected;
    ceres::AngleAxisRotatePoint(m.aa.data(), p.data(), expected.data());
    const Eigen::Vector3d rotated = rotation.Rotate(p);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(rotated[k], expected[k]) << i;
    Eigen::Matrix3d R;
    ceres::AngleAxisToRotationMatrix(m.aa.data(), R.data());
    EXPECT_EQ(rotation.Matrix(), R) << i;
  }
}

// The rotation shared by the refinement's residuals (PriorRotations) gives the values a
// residual computes alone bit for bit, at small and large angles; prepared for other parameters,
// a residual computes its own.
TEST(PriorCosts, SharedRotationsGiveTheSameBits) {
  Rng rng(25);
  for (int i = 0; i < 100; ++i) {
    const Motion m = RandomMotion(rng, i % 3 == 0 ? 1e-9 : (i % 2 ? 0.1 : 3.0));
    Motion stale = m;
    stale.aa[1] += 1e-3;
    PriorRotations shared(m.aa.data()), other(stale.aa.data());
    shared.Prepare();
    other.Prepare();
    const Eigen::Vector3d p = RandomPoint(rng);
    const Eigen::Vector2d uv(rng.Uniform(0, 1241), rng.Uniform(0, 376));
    const Eigen::Vector3d x_prev = kCamera.Ray(rng.Uniform(0, 1241), rng.Uniform(0, 376));
    const Eigen::Vector3d x_cur = kCamera.Ray(rng.Uniform(0, 1241), rng.Uniform(0, 376));
    for (const PriorRotations* rotations : {&shared, &other}) {
      EXPECT_EQ(EvaluateAll(PriorReprojectionCost(p, uv, kCamera, rotations), m),
                EvaluateAll(PriorReprojectionCost(p, uv, kCamera), m));
      EXPECT_EQ(EvaluateAll(PriorEpipolarCost(x_prev, x_cur, kCamera.fx, rotations), m),
                EvaluateAll(PriorEpipolarCost(x_prev, x_cur, kCamera.fx), m));
    }
  }
}

}  // namespace
}  // namespace galimo::backend
