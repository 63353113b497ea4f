#pragma once
// The check every analytic Jacobian of the backend gets (STYLE.md): each entry of each parameter
// block's Jacobian against a central difference of the residuals.

#include <algorithm>
#include <cmath>
#include <vector>

#include <ceres/cost_function.h>
#include <gtest/gtest.h>

namespace galimo::backend::testing {

// `parameters` point at the blocks in the order of cost.parameter_block_sizes(); they are
// perturbed in place and restored. Step 1e-6 relative (to max(1, |x|)); an entry passes within
// `tolerance` relative to max(1, |numeric|).
inline void ExpectJacobiansMatchCentralDifferences(const ceres::CostFunction& cost,
                                                   std::vector<double*> parameters,
                                                   double tolerance = 1e-5) {
  const std::vector<int>& sizes = cost.parameter_block_sizes();
  const int rows = cost.num_residuals();
  ASSERT_EQ(parameters.size(), sizes.size());
  std::vector<double> residuals(rows), plus(rows), minus(rows);
  std::vector<std::vector<double>> jacobian(sizes.size());
  std::vector<double*> jacobians;
  for (size_t b = 0; b < sizes.size(); ++b) {
    jacobian[b].assign(size_t(rows) * sizes[b], 0.0);
    jacobians.push_back(jacobian[b].data());
  }
  ASSERT_TRUE(cost.Evaluate(parameters.data(), residuals.data(), jacobians.data()));
  for (size_t block = 0; block < sizes.size(); ++block) {
    for (int column = 0; column < sizes[block]; ++column) {
      double& x = parameters[block][column];
      const double original = x;
      const double step = 1e-6 * std::max(1.0, std::abs(original));
      x = original + step;
      ASSERT_TRUE(cost.Evaluate(parameters.data(), plus.data(), nullptr));
      x = original - step;
      ASSERT_TRUE(cost.Evaluate(parameters.data(), minus.data(), nullptr));
      x = original;
      for (int row = 0; row < rows; ++row) {
        const double numeric = (plus[row] - minus[row]) / (2.0 * step);
        EXPECT_NEAR(jacobian[block][row * sizes[block] + column], numeric,
                    tolerance * std::max(1.0, std::abs(numeric)))
            << "block " << block << " row " << row << " column " << column;
      }
    }
  }
}

}  // namespace galimo::backend::testing
