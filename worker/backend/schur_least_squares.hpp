#pragma once
// The window bundle adjustment's least squares (pure, internal): points (3 values, eliminated)
// and frame blocks (6 values: a KF's pose or its ground plane), residuals over at most one point
// and up to three blocks in all, robust losses as Ceres applies them. It is a problem for
// MinimizeTrustRegion (trust_region.hpp): the Levenberg-Marquardt step comes from the Schur
// complement on the frame blocks (dense Cholesky), as Ceres's DENSE_SCHUR without Jacobi scaling
// computes it (docs/design.md, "Bundle adjustment and trimming"). In Ceres, its per-solve
// preprocessing, per-residual bookkeeping and general block-sparse kernels were most of an
// evaluation's time; here each residual's Jacobians go straight into the blocks of the normal
// equations.
//
// The residuals are ceres::CostFunction objects (our analytic and autodiff ones) and
// ceres::LossFunction objects, so a test can hand the same problem to Ceres.

#include <array>
#include <vector>

#include <Eigen/Core>
#include <ceres/cost_function.h>
#include <ceres/evaluation_callback.h>
#include <ceres/loss_function.h>

#include "worker/backend/trust_region.hpp"

namespace galimo::backend {

class SchurLeastSquares {
 public:
  static constexpr int kPointSize = 3, kFrameSize = 6, kMaxRows = 3, kMaxBlocks = 3;

  // A parameter block of a residual: a point or a frame block, by the index Add* returned.
  struct Block {
    bool point = false;
    int index = -1;
  };

  // `prepare` (may be null) is called before every evaluation, as Ceres calls its
  // Problem::Options::evaluation_callback.
  explicit SchurLeastSquares(ceres::EvaluationCallback* prepare) : prepare_(prepare) {}

  int AddPoint(double* values);
  int AddFrame(double* values);
  // Held at its values (Ceres's SetParameterBlockConstant).
  void SetFrameConstant(int frame) { frames_[frame].constant = true; }
  // A residual over `blocks` in the cost's parameter order, at most one point, at most kMaxRows
  // rows; `loss` null = plain squares. Both must outlive this object. Returns its index.
  int AddResidual(const ceres::CostFunction* cost, const ceres::LossFunction* loss,
                  std::initializer_list<Block> blocks);
  // Leaves the residual out of later solves (Ceres's RemoveResidualBlock).
  void RemoveResidual(int residual) { residuals_[residual].removed = true; }
  // |f| of the residual at the current values, without its loss (false when it failed). It does
  // not call `prepare`: Solve leaves it prepared for the values it leaves.
  bool RawNorm(int residual, double* norm) const;

  // Minimises over the free blocks that have residuals; the values stay at the start when the
  // solution is not usable (as Ceres leaves the user's parameters).
  TrustRegionSummary Solve(const TrustRegionOptions& options);

  // MinimizeTrustRegion's problem interface (trust_region.hpp).
  bool Linearize();
  double cost() const { return cost_; }
  double GradientMaxNorm() const;
  double PointNorm() const;
  bool ComputeStep(double radius, double* model_cost_change, double* step_norm);
  bool TryStep(double* cost);
  void Reject();

 private:
  using Vector3d = Eigen::Vector3d;
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix3d = Eigen::Matrix3d;
  using Matrix36d = Eigen::Matrix<double, 3, 6>;

  struct Residual {
    const ceres::CostFunction* cost;
    const ceres::LossFunction* loss;
    std::array<Block, kMaxBlocks> blocks;
    int num_blocks = 0;
    bool removed = false;
  };
  struct Frame {
    double* values;
    bool constant = false;
    int free = -1;  // index among the free frames of the solve, -1 when not solved for
  };
  struct Point {
    double* values;
    int first_residual = 0, num_residuals = 0;  // into point_residuals_ (this solve)
    int first_pair = 0, num_pairs = 0;          // into pair_frames_ / w_ (this solve)
  };

  // Lays out the solve: the active residuals by point, the free frames, the W blocks.
  void Structure();
  // The residual's rows f (and, with jacobian_rows, its Jacobians) at the current values and
  // |f|^2, without its loss. False when its cost function failed.
  bool EvaluateRaw(const Residual& r, double* f, double** jacobian_rows, double* squared_norm) const;
  // Calls add(residual, slot of its point in solved_points_ or -1) for every residual of the
  // solve, points first: the one order of every sum over the residuals. False at the first false.
  template <class Add>
  bool ForEachResidual(Add&& add) const {
    for (int i = 0; i < static_cast<int>(solved_points_.size()); ++i) {
      const Point& p = points_[solved_points_[i]];
      for (int k = 0; k < p.num_residuals; ++k) {
        if (!add(point_residuals_[p.first_residual + k], i)) return false;
      }
    }
    for (const int index : frame_residuals_) {
      if (!add(index, -1)) return false;
    }
    return true;
  }
  // One block's Jacobian as a cost function writes it: row-major, rows x block size.
  using JacobianBuffer = std::array<double, kMaxRows * kFrameSize>;
  // Evaluates a residual with its loss; with `jacobians` (one buffer per block) the residuals
  // and Jacobians corrected for the loss (LossCorrection). False when its cost function failed.
  bool EvaluateResidual(const Residual& r, double* cost, double* f, JacobianBuffer* jacobians);
  bool Cost(double* cost);  // at the current values
  void Prepare(bool jacobians) const {
    if (prepare_) prepare_->PrepareForEvaluation(jacobians, true);
  }
  void Gather(Eigen::VectorXd* x) const;   // the solve's values, points then free frames
  void Scatter(const Eigen::VectorXd& x);  // and back

  ceres::EvaluationCallback* prepare_;
  std::vector<Residual> residuals_;
  std::vector<Frame> frames_;
  std::vector<Point> points_;

  // The solve's structure.
  std::vector<int> solved_points_;     // points with residuals
  std::vector<int> point_residuals_;   // residual indices grouped by point (in solved_points_ order)
  std::vector<int> frame_residuals_;   // residuals without a point
  std::vector<int> pair_frames_;       // per point, the free frames its residuals reach, ascending
  int num_free_ = 0;

  // The normal equations at the point: J^T J = [V W; W^T U], g = J^T f, D its clamped diagonal.
  double cost_ = 0.0;
  std::vector<Matrix3d> v_;
  std::vector<Vector3d> g_point_;
  std::vector<Matrix36d> w_;
  Eigen::MatrixXd u_;  // upper 6 x 6 blocks filled, symmetric after Linearize
  Eigen::VectorXd g_frame_;
  Eigen::VectorXd d_;  // points then free frames

  // The step and what it needs.
  std::vector<Matrix3d> v_inverse_;
  std::vector<Vector3d> w_step_;  // per pair of pair_frames_, W dx of the step
  Eigen::VectorXd step_;  // points then free frames
  Eigen::VectorXd x_;     // the values before TryStep
};

}  // namespace galimo::backend
