#pragma once
// The report's data from the coordinator's documents: `results --with-report` (what
// `galimo report` draws) and the results without it (what the dashboard's convergence chart
// draws). The JSON keys are the ones coordinator/service/coordinator_report_data.cpp writes;
// a document that lacks one or holds the wrong type is an error naming the key.

#include <nlohmann/json.hpp>

#include "cli/report/report_data.hpp"
#include "common/status.hpp"

namespace galimo::cli {

// Every part of ReportData; `doc` must hold "report" for the population, the holdout curve, the
// sensitivity, the trajectories and the timings (without it they stay empty).
StatusOr<report::ReportData> ReportDataFromResults(const nlohmann::json& doc);

}  // namespace galimo::cli
