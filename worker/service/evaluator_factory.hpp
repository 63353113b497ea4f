#pragma once
// The evaluators a worker can run, by name: "limo" (the default, our LIMO pipeline) or
// "analytic[:DELAY_MS]" (analytic_evaluator.hpp; for testing and benchmarking the service).

#include <filesystem>
#include <memory>
#include <string>

#include "common/status.hpp"
#include "common/evaluation/evaluation.hpp"

namespace galimo {

StatusOr<std::unique_ptr<Evaluator>> MakeEvaluator(const std::string& spec,
                                                   const std::filesystem::path& cache_dir);

}  // namespace galimo
