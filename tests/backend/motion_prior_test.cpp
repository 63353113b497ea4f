// The motion prior: PnP + epipolar on exact and noisy data, and both fallbacks.

#include <gtest/gtest.h>

#include <ceres/ceres.h>

#include "common/random.hpp"
#include "worker/backend/motion_prior.hpp"
#include "worker/backend/optimization.hpp"
#include "worker/backend/prior_costs.hpp"

namespace galimo::backend {
namespace {

const CameraIntrinsics kCamera{718.856, 718.856, 607.1928, 185.2157};

Eigen::Isometry3d TrueMotion() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.02, Eigen::Vector3d(0.1, 1, 0.05).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.05, -0.01, -0.9);  // points come closer: driving forward
  return T;
}

Eigen::Vector2d Project(const Eigen::Vector3d& p) {
  return {kCamera.fx * p.x() / p.z() + kCamera.cx, kCamera.fy * p.y() / p.z() + kCamera.cy};
}

// n random points, a share with depth, pixel noise sigma; `outliers` correspondences moved.
std::vector<PriorCorrespondence> Correspondences(int n, double depth_share, double sigma_px,
                                                 int outliers, std::uint64_t seed = 3) {
  Rng rng(seed);
  std::vector<PriorCorrespondence> out;
  while (static_cast<int>(out.size()) < n) {
    const Eigen::Vector3d p(rng.Uniform(-15, 15), rng.Uniform(-3, 1.6), rng.Uniform(4, 40));
    const Eigen::Vector2d a = Project(p), b = Project(TrueMotion() * p);
    if (a.x() < 0 || a.x() > 1241 || b.x() < 0 || b.x() > 1241 || b.y() < 0 || b.y() > 376) continue;
    PriorCorrespondence c;
    c.uv_prev = a + sigma_px * Eigen::Vector2d(rng.Normal(), rng.Normal());
    c.uv_cur = b + sigma_px * Eigen::Vector2d(rng.Normal(), rng.Normal());
    c.depth_prev_m = rng.Bernoulli(depth_share) ? p.z() : 0.0;
    if (static_cast<int>(out.size()) < outliers) c.uv_cur += Eigen::Vector2d(rng.Uniform(20, 60), 5);
    out.push_back(c);
  }
  return out;
}

double TranslationError(const Eigen::Isometry3d& T) {
  return (T.translation() - TrueMotion().translation()).norm();
}

TEST(MotionPriorTest, PnpWithEpipolarRecoversTheMotionDespiteOutliers) {
  const auto c = Correspondences(400, 0.5, 0.5, 40);
  const MotionPriorResult r = EstimateMotionPrior(c, kCamera, {}, {});
  ASSERT_EQ(r.kind, PriorKind::kPnpEpipolar);
  EXPECT_LT(TranslationError(r.T_cur_prev), 0.02);
  EXPECT_LT(Eigen::AngleAxisd(r.T_cur_prev.linear() * TrueMotion().linear().transpose()).angle(), 1e-3);
  EXPECT_GT(r.pnp_inliers, 150);
}

TEST(MotionPriorTest, ExactDataGiveTheExactMotion) {
  const MotionPriorResult r = EstimateMotionPrior(Correspondences(200, 0.5, 0.0, 0), kCamera, {}, {});
  ASSERT_EQ(r.kind, PriorKind::kPnpEpipolar);
  EXPECT_LT(TranslationError(r.T_cur_prev), 1e-6);
}

TEST(MotionPriorTest, WithoutDepthTheEssentialFallbackUsesTheKeyframeSpeed) {
  MotionPriorContext context;
  context.keyframe_speed_mps = 9.0;
  context.dt_s = 0.1;
  const MotionPriorResult r = EstimateMotionPrior(Correspondences(300, 0.0, 0.3, 0), kCamera, {}, context);
  ASSERT_EQ(r.kind, PriorKind::kEssential);
  EXPECT_NEAR(r.T_cur_prev.translation().norm(), 0.9, 1e-9);
  EXPECT_GT(r.T_cur_prev.translation().normalized().dot(TrueMotion().translation().normalized()), 0.99);
}

TEST(MotionPriorTest, WithAFewDepthsTheEssentialFallbackTakesItsLengthFromThem) {
  std::vector<PriorCorrespondence> c = Correspondences(300, 0.0, 0.3, 0);
  const std::vector<PriorCorrespondence> with_depth = Correspondences(5, 1.0, 0.3, 0, 9);
  c.insert(c.end(), with_depth.begin(), with_depth.end());  // 5 < min_pnp_points: no PnP
  MotionPriorContext context;
  context.keyframe_speed_mps = 2.0;  // a wrong speed the depths must override
  context.dt_s = 0.1;
  const MotionPriorResult r = EstimateMotionPrior(c, kCamera, {}, context);
  ASSERT_EQ(r.kind, PriorKind::kEssential);
  EXPECT_NEAR(r.T_cur_prev.translation().norm(), TrueMotion().translation().norm(), 0.03);
}

TEST(MotionPriorTest, AnImplausiblyLongMotionFallsThroughToConstantVelocity) {
  MotionPriorContext context;
  context.last_motion = TrueMotion();
  context.keyframe_speed_mps = 9.0;
  context.dt_s = 0.1;
  context.max_translation_m = 0.5;  // the true 0.9 m is "too fast": PnP and 5-point both refused
  const MotionPriorResult r = EstimateMotionPrior(Correspondences(400, 0.5, 0.3, 0), kCamera, {}, context);
  EXPECT_EQ(r.kind, PriorKind::kConstantVelocity);
}

TEST(MotionPriorTest, AnImplausiblyLargeRotationFallsThroughToConstantVelocity) {
  MotionPriorContext context;
  context.last_motion = TrueMotion();
  context.keyframe_speed_mps = 9.0;
  context.dt_s = 0.1;
  context.max_rotation_rad = 0.01;  // the true 0.02 rad turn is "too fast" for both estimators
  const MotionPriorResult r = EstimateMotionPrior(Correspondences(400, 0.5, 0.3, 0), kCamera, {}, context);
  EXPECT_EQ(r.kind, PriorKind::kConstantVelocity);
  context.max_rotation_rad = 0.03;
  EXPECT_EQ(EstimateMotionPrior(Correspondences(400, 0.5, 0.3, 0), kCamera, {}, context).kind,
            PriorKind::kPnpEpipolar);
}

TEST(MotionPriorTest, TooFewCorrespondencesFallBackToConstantVelocity) {
  MotionPriorContext context;
  context.last_motion = TrueMotion();
  const MotionPriorResult r = EstimateMotionPrior(Correspondences(5, 0.5, 0.3, 0), kCamera, {}, context);
  EXPECT_EQ(r.kind, PriorKind::kConstantVelocity);
  EXPECT_TRUE(r.T_cur_prev.isApprox(TrueMotion()));
}

TEST(MotionPriorTest, RepeatedCallsAreBitIdentical) {
  const auto c = Correspondences(400, 0.5, 0.5, 40);
  const MotionPriorResult a = EstimateMotionPrior(c, kCamera, {}, {});
  const MotionPriorResult b = EstimateMotionPrior(c, kCamera, {}, {});
  EXPECT_EQ(0, std::memcmp(a.T_cur_prev.matrix().data(), b.T_cur_prev.matrix().data(), 16 * sizeof(double)));
}

// The refinement as Ceres solves it with its default options: every feature with depth a
// Cauchy reprojection residual, every depthless one (fewer than max_epipolar_points) a scaled
// Cauchy Sampson residual.
Eigen::Isometry3d CeresRefinement(const std::vector<PriorCorrespondence>& correspondences,
                                  const MotionPriorOptions& options, const Eigen::Isometry3d& init) {
  const Eigen::AngleAxisd angle_axis(init.linear());
  Eigen::Vector3d aa = angle_axis.angle() * angle_axis.axis();
  Eigen::Vector3d t = init.translation();
  ceres::Problem problem;
  for (const PriorCorrespondence& c : correspondences) {
    if (c.depth_prev_m > 0.0) {
      problem.AddResidualBlock(
          new PriorReprojectionCost(kCamera.BackProject(c.uv_prev.x(), c.uv_prev.y(), c.depth_prev_m),
                                    c.uv_cur, kCamera),
          new ceres::CauchyLoss(options.reprojection_loss_px), aa.data(), t.data());
    } else {
      problem.AddResidualBlock(
          new PriorEpipolarCost(kCamera.Ray(c.uv_prev.x(), c.uv_prev.y()),
                                kCamera.Ray(c.uv_cur.x(), c.uv_cur.y()), 0.5 * (kCamera.fx + kCamera.fy)),
          new ceres::ScaledLoss(new ceres::CauchyLoss(options.epipolar_loss_px),
                                options.epipolar_weight, ceres::TAKE_OWNERSHIP),
          aa.data(), t.data());
    }
  }
  ceres::Solver::Options solver;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(aa.norm(), aa.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// Our Levenberg-Marquardt takes Ceres's steps: after 1, 2 and 4 iterations and at convergence its
// motion is Ceres's to rounding (the linear solves differ: Cholesky of J^T J, Ceres a QR of J), from
// a start 0.3 m and 0.01 rad off, on noisy data with outliers.
TEST(MotionPriorTest, TheRefinementTakesCeressSteps) {
  const auto c = Correspondences(300, 0.5, 0.5, 30);
  Eigen::Isometry3d init = TrueMotion();
  init.translation() += Eigen::Vector3d(0.2, -0.1, 0.2);
  init.linear() = init.linear() * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int iterations : {1, 2, 4, 50}) {
    MotionPriorOptions options;
    options.max_iterations = iterations;
    const Eigen::Isometry3d ours = RefineMotion(c, {}, kCamera, options, init);
    const Eigen::Isometry3d ceres = CeresRefinement(c, options, init);
    EXPECT_LT((ours.translation() - ceres.translation()).norm(), 1e-9) << iterations;
    EXPECT_LT(Eigen::AngleAxisd(ours.linear() * ceres.linear().transpose()).angle(), 1e-9)
        << iterations;
    if (iterations == 1) {
      EXPECT_GT((ours.translation() - init.translation()).norm(), 0.01);
    }
  }
}

}  // namespace
}  // namespace galimo::backend
