#pragma once
// The analytic evaluator: THE EVALUATOR FOR TESTING AND BENCHMARKING THE SERVICE, not an odometry
// pipeline. It returns a deterministic closed-form "error" of the five decoded parameters and the
// sequence name, so a cluster run can be checked bit for bit against an in-process GA run and the
// coordinator can be measured without LIMO's cost.
//
// Per sequence s, a target t_s (each of the 5 parameters inside its range) and a base error b_s
// come from an FNV-1a hash of the name. With x_k normalised by the parameter's range,
//   t_err_pct = b_s * (1 + 4 * sum_k w_k (x_k - t_s,k)^2),  w = (3, 1, 1, 0.5, 2)
//   ape_rmse_m = 2 b_s * (1 + 6 * sum_k w_k (x_k - t_s,k)^2),  r_err_deg_per_m = 0.01 t_err_pct
// so the optimum (error b_s) is at t_s. Only +, -, *, / on doubles: the same bits on every
// IEEE-754 machine. An optional delay (sleep, with progress reports) stands in for a real run.

#include <string>

#include "common/evaluation/evaluation.hpp"
#include "common/options.hpp"

namespace galimo {

struct AnalyticEvaluatorOptions {
  int delay_ms = 0;  // time each evaluation takes [ms], [0, 3600000]

  static constexpr auto Fields() {
    return std::tuple{options::Field{"delay_ms", &AnalyticEvaluatorOptions::delay_ms,
                                     options::Closed(0, 3600000)}};
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct AnalyticOptimum {
  LimoParams params;    // the target t_s
  double base_error_pct = 0.0;  // b_s, t_err_pct at the optimum
};

// The closed form (pure).
AnalyticOptimum AnalyticOptimumOf(const std::string& sequence);
EvaluationResult AnalyticErrors(const LimoParams& params, const std::string& sequence);

class AnalyticEvaluator : public Evaluator {
 public:
  explicit AnalyticEvaluator(AnalyticEvaluatorOptions options) : options_(options) {}
  std::string name() const override { return "analytic"; }
  std::string pipeline_hash() const override { return "analytic-v2"; }
  EvaluationResult Evaluate(const EvaluationRequest& request,
                            const ProgressCallback& progress) override;

 private:
  AnalyticEvaluatorOptions options_;
};

}  // namespace galimo
