#pragma once
// The tuning report of one job as files (glue): a self-contained index.html plus every figure as
// SVG and PDF and the data behind it as CSV.
//
//   <dir>/index.html           title, job summary, stock against tuned per sequence (t_err [%],
//                              r_err [deg/m], APE [m]), the parameters, then every figure inline
//                              with its caption; figures without data are a note instead. Opens
//                              from disk with no network: CSS and SVGs inline, no external URL
//                              (the only "http" in it are the xmlns declarations of the SVGs).
//                              Every id of the SVG of figure F is prefixed "F-" so the inline
//                              figures cannot clash (convergence's best points:
//                              '#convergence-gnuplot_plot_1 use').
//   <dir>/figures/<name>.svg   as ConvergenceSvg and RenderFigure make it (ids unprefixed)
//   <dir>/figures/<name>.pdf   the same figure for a paper, sized for its column or page width
//   <dir>/data/<table>.csv     the exact data of each figure's tables (charts.hpp, DataTable):
//                              convergence, parameters, trajectories, ape, errors_length,
//                              errors_speed, sensitivity, timing, timing_utilisation
//
// Files are written to a temporary name and renamed; files of figures now without data are
// removed, so a report rewritten into the same directory never shows stale figures.

#include <filesystem>
#include <string>

#include "common/status.hpp"
#include "cli/report/charts.hpp"
#include "cli/report/report_data.hpp"

namespace galimo::report {

// Writes the report into `dir` (created if needed). Errors name the figure (gnuplot missing:
// install gnuplot-nox; gnuplot failed; inconsistent data) or the file that could not be written.
// Nothing is written unless every figure rendered.
Status WriteReport(const ReportData& data, const std::filesystem::path& dir,
                   const RenderOptions& options = {});

// The text of index.html for figures already rendered: `svgs[i]` is the SVG of `figures[i]`
// (empty for a figure that is not available). Pure; WriteReport calls it.
std::string ReportHtml(const ReportData& data, const std::vector<FigureSpec>& figures,
                       const std::vector<std::string>& svgs);

// `svg` (gnuplot's output) ready to inline into HTML: the XML declaration dropped, every id and
// every reference to one (href='#..', url(#..)) prefixed with `prefix`.
std::string InlineSvg(const std::string& svg, const std::string& prefix);

}  // namespace galimo::report
