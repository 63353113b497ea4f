#pragma once
// What a tuning report shows (plain values): the job, its history with the population, the
// holdout curve, the stock and tuned trajectories of every fitness and holdout sequence, the
// parameter sensitivity, and when each evaluation ran. `galimo report` fills it from the
// coordinator's stored results (no dataset needed); `galimo dashboard` from a running job.

#include <optional>
#include <string>
#include <vector>

#include "common/geometry.hpp"
#include "common/params/limo_params.hpp"

namespace galimo::report {

struct Generation {
  int generation = 0;
  double best_fitness = 0.0;
  double mean_fitness = 0.0;
  double worst_fitness = 0.0;
  std::string best_chromosome;
  std::vector<LimoParams> population;  // decoded, in index order (empty when unknown)
  std::vector<double> fitness;         // of `population`, same order
  // The best chromosome so far evaluated on the holdout sequences (when the job asked for it):
  // the job's fitness formula over the holdout errors, and each sequence's error.
  std::optional<double> holdout_fitness;
  std::vector<std::pair<std::string, std::optional<double>>> holdout_errors;
};

// The job's metric values of one parameter set on one sequence.
struct Errors {
  std::optional<double> t_err_pct;
  std::optional<double> r_err_deg_per_m;
  std::optional<double> ape_rmse_m;
};

struct SequenceRun {
  std::string sequence;
  bool holdout = false;
  Trajectory ground_truth;  // KITTI poses T_cam0_cami, one per frame (empty: not stored)
  Trajectory stock;         // the stock parameters' estimate
  Trajectory tuned;         // the best parameters' estimate
  Errors stock_errors;
  Errors tuned_errors;
};

// One parameter swept alone across its range, the others at `around`'s values.
struct SensitivityCurve {
  std::string around;  // "best" or "stock"
  int param = 0;       // index into kParamTable
  std::vector<double> values;
  std::vector<std::optional<double>> fitness;  // the job's fitness; empty entries not evaluated
};

struct TaskTiming {
  std::string worker;
  double finished_unix_s = 0.0;
  double total_s = 0.0;  // wall time of the evaluation on the worker
};

struct ReportData {
  std::string job_id;
  std::string name;
  std::string state;        // queued, running, done, cancelled
  std::string metric;       // kitti_t_err or ape_rmse
  std::string fitness_kind; // inverse_mean_error or mean_inverse_error
  std::vector<std::string> sequences;
  std::vector<std::string> holdout;
  int generations = 0;      // the job's total
  std::optional<double> stock_fitness;
  std::optional<double> best_fitness;
  std::string best_chromosome;
  LimoParams best_params;
  std::vector<Generation> history;
  std::vector<SequenceRun> runs;
  std::vector<SensitivityCurve> sensitivity;
  std::vector<TaskTiming> timings;
};

}  // namespace galimo::report
