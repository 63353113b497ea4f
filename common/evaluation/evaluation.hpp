#pragma once
// The interface between a worker and whatever computes a fitness: one chromosome's decoded
// parameters on one sequence in, the per-sequence errors out. Implementations:
//   analytic  (worker/service/analytic_evaluator.hpp): closed-form, for testing the service;
//   limo      (worker/limo/limo_evaluator.hpp): our LIMO pipeline on KITTI-format data.

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "common/enum_names.hpp"
#include "common/params/limo_params.hpp"

namespace galimo {

struct EvaluationRequest {
  std::string dataset;       // dataset name as the job names it
  std::string dataset_root;  // the worker's local root of that dataset
  std::string sequence;      // "04"
  LimoParams params;
};

enum class EvaluationStatus {
  kOk,        // errors are valid
  kFailed,    // the evaluation could not be done (bad data, diverged run); message says why
  kTimeout,   // stopped by the task timeout
  kRejected,  // the worker cannot do this task (unknown dataset, fingerprint mismatch)
};
inline constexpr EnumName<EvaluationStatus> kEvaluationStatusNames[] = {
    {EvaluationStatus::kOk, "ok"}, {EvaluationStatus::kFailed, "failed"},
    {EvaluationStatus::kTimeout, "timeout"}, {EvaluationStatus::kRejected, "rejected"}};

struct EvaluationResult {
  EvaluationStatus status = EvaluationStatus::kFailed;
  std::string message;
  int frames = 0;
  int segments = 0;                         // KITTI devkit segments of the sequence
  std::optional<double> t_err_pct;          // KITTI devkit translation error [%]
  std::optional<double> r_err_deg_per_m;    // KITTI devkit rotation error [deg/m]
  std::optional<double> ape_rmse_m;         // SE(3)-aligned APE RMSE [m]
  int keyframes = 0;
  int prior_fallbacks = 0;
  double frontend_s = 0.0;                  // seconds to build or load the frontend cache
  double backend_s = 0.0;                   // seconds in the backend
};

// Progress in [0, 1] of the current evaluation; called from the evaluating thread.
using ProgressCallback = std::function<void(double fraction)>;

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual std::string name() const = 0;
  // A hash identifying the computation (code version + options): results of different
  // pipeline hashes never share a cache entry.
  virtual std::string pipeline_hash() const = 0;
  // Thread-compatible: one call at a time per instance. Must not throw.
  virtual EvaluationResult Evaluate(const EvaluationRequest& request,
                                    const ProgressCallback& progress) = 0;
};

}  // namespace galimo
