#pragma once
// Levenberg-Marquardt as Ceres's TrustRegionMinimizer runs it with its default options (pure,
// internal): one driver for the backend's two least-squares problems, the motion refinement's six
// parameters (optimization.cpp) and the window bundle adjustment (schur_least_squares.hpp).
// docs/design.md, "Motion prior" and "Bundle adjustment and trimming": Ceres's per-residual
// bookkeeping and its per-solve preprocessing cost more than the residuals themselves.
//
// The problem is a class with
//   bool Linearize();                   // cost, gradient and normal equations at the point;
//                                       // false: a residual failed or the cost is not finite
//   double cost() const;                // at the point
//   double GradientMaxNorm() const;     // |J^T f|_inf at the point
//   double PointNorm() const;           // |x|
//   bool ComputeStep(double radius, double* model_cost_change, double* step_norm);
//                                       // the LM step of (J^T J + D / radius) dx = -J^T f, D the
//                                       // clamped diagonal of J^T J; false: no finite step
//   bool TryStep(double* cost);         // moves to x + dx, its cost; false: it failed
//   void Reject();                      // back to x (after TryStep)
// After TryStep, the driver either calls Linearize at the new point or Reject.

#include <algorithm>
#include <cmath>
#include <limits>

namespace galimo::backend {

// Ceres's Solver::Options defaults, but for the function tolerance (the window's is an option).
struct TrustRegionOptions {
  int max_iterations = 50;
  double function_tolerance = 1e-6;
  static constexpr double kInitialRadius = 1e4, kMaxRadius = 1e16, kMinRadius = 1e-32;
  static constexpr double kMinDiagonal = 1e-6, kMaxDiagonal = 1e32;
  static constexpr double kMinRelativeDecrease = 1e-3;
  static constexpr double kGradientTolerance = 1e-10;
  static constexpr double kParameterTolerance = 1e-8;
  static constexpr int kMaxConsecutiveInvalidSteps = 5;
};

// Ceres's Corrector (Triggs et al., "Bundle Adjustment - A Modern Synthesis"): a robust loss rho
// at s = |f|^2 enters the Gauss-Newton model through f' = residual_scaling f and
// J' = sqrt_rho1 (J - alpha_sq_norm f (f^T J)). For rho'' <= 0 (Cauchy, Huber, scaled squares)
// it is the plain weight sqrt(rho').
struct LossCorrection {
  LossCorrection(double s, const double rho[3])
      : sqrt_rho1(std::sqrt(rho[1])), residual_scaling(sqrt_rho1) {
    if (s > 0.0 && rho[2] > 0.0) {
      const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * s * rho[2] / rho[1]);
      residual_scaling = sqrt_rho1 / (1.0 - alpha);
      alpha_sq_norm = alpha / s;
    }
  }
  double sqrt_rho1, residual_scaling, alpha_sq_norm = 0.0;
};

struct TrustRegionSummary {
  double initial_cost = 0.0;
  double final_cost = 0.0;
  int iterations = 0;   // as Ceres counts them: iteration 0 and every step tried
  bool usable = false;  // Ceres's IsSolutionUsable: no failed evaluation, not too many invalid steps
};

// Minimises from the problem's point; on return the point is the solution (when usable; the
// caller restores its start otherwise, as Ceres leaves the user's parameters untouched).
template <class Problem>
TrustRegionSummary MinimizeTrustRegion(Problem& problem, const TrustRegionOptions& options) {
  using O = TrustRegionOptions;
  TrustRegionSummary summary;
  if (!problem.Linearize()) return summary;
  summary.initial_cost = summary.final_cost = problem.cost();
  summary.iterations = 1;
  summary.usable = true;
  if (problem.GradientMaxNorm() <= O::kGradientTolerance) return summary;
  double radius = O::kInitialRadius, decrease_factor = 2.0;
  int invalid_steps = 0;
  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    ++summary.iterations;
    double model_cost_change = 0.0, step_norm = 0.0;
    bool accepted = false;
    double quality = 0.0;
    if (!problem.ComputeStep(radius, &model_cost_change, &step_norm) ||
        !(model_cost_change > 0.0)) {
      if (++invalid_steps >= O::kMaxConsecutiveInvalidSteps) {
        summary.usable = false;
        return summary;
      }
    } else {
      invalid_steps = 0;
      const double x_norm = problem.PointNorm();
      if (step_norm <= O::kParameterTolerance * (x_norm + O::kParameterTolerance)) break;
      double candidate_cost = 0.0;
      if (!problem.TryStep(&candidate_cost)) candidate_cost = std::numeric_limits<double>::max();
      const double cost_change = problem.cost() - candidate_cost;
      if (std::abs(cost_change) <= options.function_tolerance * problem.cost()) {
        problem.Reject();
        break;
      }
      quality = cost_change / model_cost_change;
      accepted = quality > O::kMinRelativeDecrease;
      if (accepted) {
        if (!problem.Linearize()) {
          summary.usable = false;
          return summary;
        }
        summary.final_cost = problem.cost();
      } else {
        problem.Reject();
      }
    }
    if (accepted) {
      radius = std::min(O::kMaxRadius,
                        radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
      decrease_factor = 2.0;
      if (problem.GradientMaxNorm() <= O::kGradientTolerance) break;
    } else {
      radius /= decrease_factor;
      decrease_factor *= 2.0;
      if (radius < O::kMinRadius) break;
    }
  }
  return summary;
}

}  // namespace galimo::backend
