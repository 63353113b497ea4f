// Our Schur-complement Levenberg-Marquardt (schur_least_squares.hpp) against Ceres on the same
// window-shaped problem: reprojection, depth and ground residuals with Cauchy and Huber losses,
// outliers, a constant gauge frame, frame-only residuals, a removed residual and a point left
// without residuals. After 1, 2, 4 and 50 iterations every value is Ceres's to rounding, and so
// are the costs; a failing residual makes the solve unusable and leaves the values untouched.

#include <memory>

#include <gtest/gtest.h>

#include <ceres/ceres.h>
#include <Eigen/Geometry>

#include "common/random.hpp"
#include "worker/backend/schur_least_squares.hpp"
#include "worker/backend/window_costs.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};
constexpr int kFrames = 4, kPoints = 60;

// The problem's values (points, then per frame pose[6] and plane[6]) and its residuals, over
// this object's own buffer.
struct Window {
  std::vector<double> values;
  std::vector<Eigen::Matrix3d> references;
  WindowRotations rotations;
  std::deque<NormalReference> normals;
  std::deque<ReprojectionCost> reprojection;
  std::deque<DepthCost> depth;
  std::deque<GroundPlaneCost> ground;
  bool distances_free = true;
  DistanceDifferenceCost distance{&distances_free};  // a frame-only residual of two blocks
  ceres::CauchyLoss reprojection_loss{1.6};
  ceres::CauchyLoss depth_loss{0.16};
  ceres::HuberLoss ground_loss{0.1};

  struct Term {
    const ceres::CostFunction* cost;
    const ceres::LossFunction* loss;
    std::vector<SchurLeastSquares::Block> blocks;
  };
  std::vector<Term> terms;

  double* point(int i) { return values.data() + 3 * i; }
  double* pose(int f) { return values.data() + 3 * kPoints + 12 * f; }
  double* plane(int f) { return pose(f) + 6; }
  double* block(const SchurLeastSquares::Block& b) {
    return b.point ? point(b.index) : b.index % 2 == 0 ? pose(b.index / 2) : plane(b.index / 2);
  }

  explicit Window(bool failing_point = false) {
    Rng rng(5);
    std::vector<Eigen::Isometry3d> truth;
    for (int f = 0; f < kFrames; ++f) {
      Eigen::Isometry3d T_world_cam = Eigen::Isometry3d::Identity();
      T_world_cam.translation() = Eigen::Vector3d(0.1 * f, 0.0, 1.2 * f);
      T_world_cam.linear() = Eigen::AngleAxisd(0.02 * f, Eigen::Vector3d::UnitY()).toRotationMatrix();
      truth.push_back(T_world_cam.inverse());
    }
    std::vector<Eigen::Vector3d> points;
    for (int i = 0; i < kPoints; ++i) {
      const bool on_ground = i % 4 == 0;
      points.emplace_back(rng.Uniform(-8, 8), on_ground ? 1.65 : rng.Uniform(-3, 1.5),
                          rng.Uniform(8, 35));
    }
    values.resize(3 * kPoints + 12 * kFrames);
    for (int i = 0; i < kPoints; ++i) {  // perturbed starts
      for (int c = 0; c < 3; ++c) point(i)[c] = points[i][c] + rng.Uniform(-0.2, 0.2);
    }
    if (failing_point) {  // in the plane z = 0 of frame 0 (constant, at its truth)
      const Eigen::Vector3d p = truth[0].inverse() * Eigen::Vector3d(1.0, 0.0, 0.0);
      for (int c = 0; c < 3; ++c) point(1)[c] = p[c];
    }
    for (int f = 0; f < kFrames; ++f) {
      Eigen::Isometry3d start = truth[f];
      if (f > 0) {
        start.translation() += Eigen::Vector3d(0.05, -0.03, 0.08) * f;
        start.linear() = Eigen::AngleAxisd(0.005 * f, Eigen::Vector3d(1, 2, 3).normalized()) *
                         start.linear();
      }
      references.push_back(start.linear());
      std::fill(pose(f), pose(f) + 3, 0.0);
      for (int c = 0; c < 3; ++c) pose(f)[3 + c] = start.translation()[c];
      std::fill(plane(f), plane(f) + 6, 0.0);
      plane(f)[kPlaneDistance] = 1.6;
      rotations.Add(pose(f), references[f]);
      normals.emplace_back(Eigen::Vector3d(0.02, -1.0, 0.01).normalized());
    }
    for (int i = 0; i < kPoints; ++i) {
      for (int f = 0; f < kFrames; ++f) {
        if ((i + f) % 7 == 0) continue;  // not every point in every frame
        Eigen::Vector3d c = truth[f] * points[i];
        if (failing_point && i == 1) c = Eigen::Vector3d(0.0, 0.0, 5.0);
        double u = kCamera.fx * c.x() / c.z() + kCamera.cx + rng.Uniform(-0.5, 0.5);
        if (i % 11 == 3 && f == 3) u += 30.0;  // outliers, deep in the Cauchy tail
        const double v = kCamera.fy * c.y() / c.z() + kCamera.cy + rng.Uniform(-0.5, 0.5);
        terms.push_back({&reprojection.emplace_back(u, v, kCamera, &rotations.at(f)),
                         &reprojection_loss, {{false, 2 * f}, {true, i}}});
        if (i % 2 == 0) {
          terms.push_back({&depth.emplace_back(c.z() + rng.Uniform(-0.05, 0.05), &rotations.at(f)),
                           &depth_loss, {{false, 2 * f}, {true, i}}});
        }
      }
      if (i % 4 == 0) {
        const int f = i % kFrames;
        terms.push_back({&ground.emplace_back(&rotations.at(f), &normals[f], &distances_free),
                         &ground_loss, {{false, 2 * f}, {false, 2 * f + 1}, {true, i}}});
      }
    }
    for (int f = 0; f + 1 < kFrames; ++f) {
      terms.push_back({&distance, nullptr, {{false, 2 * f + 1}, {false, 2 * f + 3}}});
    }
  }

  // Every term of point 7 removed (it stays without residuals), and one more residual.
  template <class Remove>
  void RemoveSome(Remove&& remove) {
    for (int k = 0; k < static_cast<int>(terms.size()); ++k) {
      const auto& b = terms[k].blocks;
      const bool of_point_7 = b.back().point && b.back().index == 7;
      if (of_point_7 || k == 5) remove(k);
    }
  }
};

struct Result {
  std::vector<double> values;
  double initial_cost, final_cost;
  bool usable;
};

Result Ours(int iterations, bool failing_point = false) {
  Window w(failing_point);
  SchurLeastSquares ls(&w.rotations);
  for (int i = 0; i < kPoints; ++i) ls.AddPoint(w.point(i));
  for (int f = 0; f < kFrames; ++f) ls.AddFrame(w.pose(f)), ls.AddFrame(w.plane(f));
  ls.SetFrameConstant(0);
  ls.SetFrameConstant(1);
  for (const Window::Term& t : w.terms) {
    if (t.blocks.size() == 2) {
      ls.AddResidual(t.cost, t.loss, {t.blocks[0], t.blocks[1]});
    } else {
      ls.AddResidual(t.cost, t.loss, {t.blocks[0], t.blocks[1], t.blocks[2]});
    }
  }
  w.RemoveSome([&](int k) { ls.RemoveResidual(k); });
  TrustRegionOptions options;
  options.max_iterations = iterations;
  options.function_tolerance = 1e-10;
  const TrustRegionSummary s = ls.Solve(options);
  return {w.values, s.initial_cost, s.final_cost, s.usable};
}

Result Ceres(int iterations) {
  Window w;
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.evaluation_callback = &w.rotations;
  ceres::Problem problem(problem_options);
  std::vector<ceres::ResidualBlockId> ids;
  for (const Window::Term& t : w.terms) {
    std::vector<double*> blocks;
    for (const auto& b : t.blocks) blocks.push_back(w.block(b));
    ids.push_back(problem.AddResidualBlock(const_cast<ceres::CostFunction*>(t.cost),
                                           const_cast<ceres::LossFunction*>(t.loss), blocks));
  }
  w.RemoveSome([&](int k) { problem.RemoveResidualBlock(ids[k]); });
  problem.SetParameterBlockConstant(w.pose(0));
  problem.SetParameterBlockConstant(w.plane(0));
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.jacobi_scaling = false;
  solver.max_num_iterations = iterations;
  solver.function_tolerance = 1e-10;
  solver.logging_type = ceres::SILENT;
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  for (int i = 0; i < kPoints; ++i) {
    if (problem.HasParameterBlock(w.point(i))) ordering->AddElementToGroup(w.point(i), 0);
  }
  for (int f = 0; f < kFrames; ++f) {
    for (double* p : {w.pose(f), w.plane(f)}) {
      if (problem.HasParameterBlock(p)) ordering->AddElementToGroup(p, 1);
    }
  }
  solver.linear_solver_ordering = ordering;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  return {w.values, summary.initial_cost, summary.final_cost, summary.IsSolutionUsable()};
}

TEST(SchurLeastSquares, TakesCeressStepsOnAWindow) {
  const Result start = Ours(0);
  for (int iterations : {1, 2, 4, 50}) {
    SCOPED_TRACE(iterations);
    const Result ours = Ours(iterations);
    const Result ceres = Ceres(iterations);
    ASSERT_TRUE(ours.usable);
    ASSERT_TRUE(ceres.usable);
    EXPECT_NEAR(ours.initial_cost, ceres.initial_cost, 1e-12 * ceres.initial_cost);
    EXPECT_NEAR(ours.final_cost, ceres.final_cost, 1e-9 * ceres.initial_cost);
    EXPECT_LT(ours.final_cost, 0.5 * ours.initial_cost);
    double moved = 0.0;
    for (std::size_t i = 0; i < ours.values.size(); ++i) {
      EXPECT_NEAR(ours.values[i], ceres.values[i], 1e-9 * (1.0 + std::abs(ceres.values[i])))
          << "value " << i;
      moved = std::max(moved, std::abs(ours.values[i] - start.values[i]));
    }
    EXPECT_GT(moved, 1e-3);  // the comparison is not between two unmoved starts
  }
}

TEST(SchurLeastSquares, HoldsConstantFramesAndPointsWithoutResiduals) {
  const Result start = Ours(0);
  const Result solved = Ours(50);
  for (int c = 0; c < 12; ++c) {  // frame 0's pose and plane
    EXPECT_EQ(solved.values[3 * kPoints + c], start.values[3 * kPoints + c]);
  }
  for (int c = 0; c < 3; ++c) EXPECT_EQ(solved.values[3 * 7 + c], start.values[3 * 7 + c]);
}

TEST(SchurLeastSquares, AFailingResidualLeavesTheValuesUntouched) {
  const Window reference(/*failing_point=*/true);
  const Result solved = Ours(50, /*failing_point=*/true);
  EXPECT_FALSE(solved.usable);
  EXPECT_EQ(solved.values, reference.values);
}

}  // namespace
}  // namespace galimo::backend
