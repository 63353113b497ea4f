#include "worker/service/analytic_evaluator.hpp"

#include <chrono>
#include <cstdint>
#include <thread>

#include "common/hash.hpp"

namespace galimo {
namespace {

constexpr double kWeights[kNumParams] = {3.0, 1.0, 1.0, 0.5, 2.0};

// Byte k of the hash as a fraction in [0, 1].
double HashFraction(std::uint64_t h, int k) { return double((h >> (8 * k)) & 0xFF) / 255.0; }

double WeightedDistance(const LimoParams& params, const LimoParams& target) {
  const ParamValues x = ToValues(params);
  const ParamValues t = ToValues(target);
  double sum = 0.0;
  for (int k = 0; k < kNumParams; ++k) {
    const double range = kParamTable[k].max - kParamTable[k].min;
    const double d = (x[k] - t[k]) / range;
    sum += kWeights[k] * d * d;
  }
  return sum;
}

}  // namespace

AnalyticOptimum AnalyticOptimumOf(const std::string& sequence) {
  const std::uint64_t h = Fnv1a(sequence);
  AnalyticOptimum optimum;
  optimum.params.outlier_rejection_quantile = 0.80 + 0.15 * HashFraction(h, 0);
  optimum.params.max_number_landmarks_near_bin = 200 + int(600 * HashFraction(h, 1));
  optimum.params.max_number_landmarks_middle_bin = 200 + int(600 * HashFraction(h, 2));
  optimum.params.max_number_landmarks_far_bin = 200 + int(600 * HashFraction(h, 3));
  optimum.params.shrubbery_weight = 0.3 + 0.6 * HashFraction(h, 4);
  optimum.base_error_pct = 0.5 + 2.0 * HashFraction(h, 5);
  return optimum;
}

EvaluationResult AnalyticErrors(const LimoParams& params, const std::string& sequence) {
  const AnalyticOptimum optimum = AnalyticOptimumOf(sequence);
  const double distance = WeightedDistance(params, optimum.params);
  EvaluationResult result;
  result.status = EvaluationStatus::kOk;
  result.t_err_pct = optimum.base_error_pct * (1.0 + 4.0 * distance);
  result.r_err_deg_per_m = 0.01 * *result.t_err_pct;
  result.ape_rmse_m = 2.0 * optimum.base_error_pct * (1.0 + 6.0 * distance);
  return result;
}

EvaluationResult AnalyticEvaluator::Evaluate(const EvaluationRequest& request,
                                             const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  constexpr int kSteps = 10;
  // Sleep to absolute times, so scheduler overshoot of one step does not add up over ten.
  for (int step = 0; options_.delay_ms > 0 && step < kSteps; ++step) {
    std::this_thread::sleep_until(start + std::chrono::microseconds(
                                              std::int64_t(options_.delay_ms) * 1000 * (step + 1) / kSteps));
    if (progress && !progress(double(step + 1) / kSteps)) {
      EvaluationResult stopped;
      stopped.status = EvaluationStatus::kTimeout;
      stopped.message = "stopped at step " + std::to_string(step + 1) + " of " + std::to_string(kSteps);
      return stopped;
    }
  }
  EvaluationResult result = AnalyticErrors(request.params, request.sequence);
  result.backend_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace galimo
