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
};

struct JobSpecParse {
  std::optional<JobSpec> spec;      // set when errors is empty
  std::vector<std::string> errors;  // every problem, each naming its key ("ga.population: ...")
};

JobSpecParse ParseJobSpec(std::string_view yaml_text);

// Stock parameters as a chromosome (scaled decoding; the nearest codes to 0.95/400/400/400/0.9).
Chromosome StockChromosome();

}  // namespace galimo
