#pragma once
// The dashboard's one page (HTML, CSS and script in one text; no external resource). It fetches
// /api/state every second and redraws: a row per job (state, generation k of N and the tasks of
// the current generation as progress bars, ETA, best fitness, how long after its commit the page
// showed the newest generation), the chart of the selected job, and a row per worker.
//
// For tests and scripts the page keeps stable hooks: #jobs tr[data-job], #generation-<job>
// (the number of completed generations), #chart (the inlined SVG of the convergence chart),
// #workers tr[data-worker], #errors (every script error and console.error, empty when none),
// #stale (the coordinator is unreachable), and data-shown-after-s on each job row.

#include <string_view>

namespace galimo::cli {

std::string_view DashboardPage();

}  // namespace galimo::cli
