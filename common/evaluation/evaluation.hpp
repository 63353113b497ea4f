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
#include "common/geometry.hpp"
#include "common/params/limo_params.hpp"

namespace galimo {

struct EvaluationRequest {
  std::string dataset;       // dataset name as the job names it
  std::string dataset_root;  // the worker's local root of that dataset
  std::string sequence;      // "04"
  LimoParams params;
  bool with_poses = false;   // also return the scored trajectory and the ground truth
};

enum class EvaluationStatus {
  kOk,        // errors are valid
  kFailed,    // the chromosome failed: any worker would reproduce it (the backend diverged, the
              // configuration is degenerate); its fitness is 0 and it is cached like a success
  kTimeout,   // stopped at the task's time limit (retried elsewhere)
  kRejected,  // handed back: the worker cannot do this task now (not eligible, busy, stopping)
  kError,     // this worker failed, not the chromosome (a file missing or unreadable, the cache
              // unusable, out of memory, a crash): retried on another worker, never the fitness
};
inline constexpr EnumName<EvaluationStatus> kEvaluationStatusNames[] = {
    {EvaluationStatus::kOk, "ok"},         {EvaluationStatus::kFailed, "failed"},
    {EvaluationStatus::kTimeout, "timeout"}, {EvaluationStatus::kRejected, "rejected"},
    {EvaluationStatus::kError, "error"}};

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
  Trajectory poses;                         // with_poses: the scored trajectory
  Trajectory ground_truth;                  // with_poses: poses/NN.txt
};

// Progress in [0, 1] of the current evaluation, called from the evaluating thread between steps
// (frames). Returning false asks the evaluation to stop at the next step: it then returns
// kTimeout (the caller's time limit passed).
using ProgressCallback = std::function<bool(double fraction)>;

class Evaluator {
 public:
  virtual ~Evaluator() = default;
  virtual std::string name() const = 0;
  // A hash identifying the computation (code version + options): results of different
  // pipeline hashes never share a cache entry.
  virtual std::string pipeline_hash() const = 0;
  // Thread-compatible: one call at a time per instance. Must not throw. Tells kFailed (the
  // chromosome: any worker would reproduce it) from kError (this machine: files, cache, memory).
  virtual EvaluationResult Evaluate(const EvaluationRequest& request,
                                    const ProgressCallback& progress) = 0;
};

}  // namespace galimo
