#pragma once
// A tuning job as its YAML file describes it (configs/jobs/example.yaml documents every key).
// ParseJobSpec is glue (yaml-cpp) but collects EVERY problem of a file, unknown keys included, so
// a refused submit names them all at once.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/options.hpp"
#include "common/params/limo_params.hpp"
#include "coordinator/ga/ga_engine.hpp"
#include "coordinator/service/fitness.hpp"

namespace galimo {

struct EvaluationOptions {
  double task_timeout_s = 3600.0;  // lease of one task on a worker [s], (0, 1e6]
  int max_attempts = 3;            // dispatches of one task before it is final as failed, [1, 100]

  static constexpr auto Fields() {
    using O = EvaluationOptions;
    return std::tuple{options::Field{"task_timeout_s", &O::task_timeout_s, options::LeftOpen(0, 1e6)},
                      options::Field{"max_attempts", &O::max_attempts, options::Closed(1, 100)}};
  }
};

// What a report of the job draws beyond the GA's own history (extra tasks, cached like any other).
struct ReportOptions {
  // Evaluate the best chromosome so far on the holdout sequences after every Kth generation (and
  // so draw the overfitting curve); 0: only at the end. [0, 1000]
  int holdout_every = 0;
  // At the end, sweep each of the five parameters alone across its range in this many evenly
  // spaced values, the others at the best's and at the stock values (fitness sequences); 0: none.
  // 0 or [3, 101]
  int sensitivity_points = 0;

  static constexpr auto Fields() {
    using O = ReportOptions;
    return std::tuple{options::Field{"holdout_every", &O::holdout_every, options::Closed(0, 1000)},
                      options::Field{"sensitivity_points", &O::sensitivity_points, options::Closed(0, 101)}};
  }
  void CheckRelations(options::Check& check) const {
    check.Require(sensitivity_points == 0 || sensitivity_points >= 3, "sensitivity_points",
                  "must be 0 or at least 3");
  }
};

struct JobSpec {
  std::string name;                    // [A-Za-z0-9_.-]{1,64}
  std::string dataset;                 // dataset name workers announce (--dataset NAME=DIR)
  std::vector<std::string> sequences;  // fitness sequences, >= 1, distinct
  std::vector<std::string> holdout;    // evaluated at the end only, disjoint from sequences
  std::string metric = "kitti_t_err";  // kitti_t_err (devkit t_err [%]) or ape_rmse [m]
  FitnessKind fitness = FitnessKind::kInverseMeanError;
  Decoding decoding = Decoding::kScaled;  // chromosome -> parameters
  GaOptions ga;                        // seed_chromosomes resolved from ga.seeds
  EvaluationOptions evaluation;
  ReportOptions report;
};

struct JobSpecParse {
  std::optional<JobSpec> spec;      // set when errors is empty
  std::vector<std::string> errors;  // every problem, each naming its key ("ga.population: ...")
};

JobSpecParse ParseJobSpec(std::string_view yaml_text);

// Stock parameters as a chromosome (scaled decoding; the nearest codes to 0.95/400/400/400/0.9).
Chromosome StockChromosome();

}  // namespace galimo
