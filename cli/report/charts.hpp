#pragma once
// The report's figures, defined once: each is a FigureSpec (the data tables behind it plus a
// gnuplot script that plots them), rendered by gnuplot to SVG (the report, the dashboard) or PDF
// (the report). The report writer and the live dashboard both use these functions, so a figure
// looks the same everywhere.
//
// Builders (XxxFigure) are pure: ReportData in, FigureSpec out. A figure whose data are missing
// (no holdout, no sensitivity sweep, no stored trajectories, ...) comes back with `missing` set to
// the reason and is left out of a report, never an error; inconsistent data (a trajectory whose
// pose count differs from its ground truth's) are an error naming the figure and the sequence.
// Rendering (RenderFigure, ConvergenceSvg) runs gnuplot as a child process (glue).
//
// Frames and units: trajectories are KITTI poses T_cam0_cami (common/geometry.hpp); a top view
// plots camera-0 x (right) horizontally and z (forward) vertically, in metres. KITTI errors are the
// devkit's t_err [%] and r_err [deg/m] (docs/design.md, "Metrics"); APE is the SE(3)-aligned
// position error [m]; speeds are shown in km/h; times in s (wall clock relative to the first
// task's start).

#include <string>
#include <variant>
#include <vector>

#include "common/options.hpp"
#include "common/status.hpp"
#include "cli/report/report_data.hpp"

namespace galimo::report {

// One value of a data table: missing, a number, or a text.
using Cell = std::variant<std::monostate, double, std::string>;
using Row = std::vector<Cell>;

// A table behind a figure. It is written as data/<name>.csv (a header row, then every row of every
// block in order; numbers as %.17g, so they read back bit for bit; missing values empty; texts
// quoted as RFC 4180 when they hold a comma, quote or line break) and given to gnuplot as the
// datablock $<name> (no header; block b is gnuplot's `index b`; column k of `columns` is gnuplot's
// column k + 1; missing and non-finite values are empty fields, which gnuplot skips; texts with
// separators replaced by '_').
struct DataTable {
  std::string name;                      // [a-z0-9_]+, unique in a report
  std::vector<std::string> columns;      // header, units in the names ("x_m", "t_err_pct")
  std::vector<std::vector<Row>> blocks;  // every row has columns.size() cells

  int RowCount() const;
};

// A figure: its tables and the gnuplot commands that draw them. The script assumes the datablocks
// of `tables` are defined, `set datafile separator comma`, and a terminal of width_in x height_in
// with the base font; it sets everything else itself.
struct FigureSpec {
  std::string name;     // file stem: figures/<name>.svg, .pdf
  std::string title;    // a few words, for headings
  std::string caption;  // one or two sentences under the figure in index.html
  double width_in = 3.5;   // a paper column; 7.16 for the full width
  double height_in = 2.6;
  std::vector<DataTable> tables;
  std::string script;
  std::string missing;  // non-empty: the figure is left out, and this says why

  bool available() const { return missing.empty(); }
};

enum class ChartFormat { kSvg, kPdf };

struct RenderOptions {
  std::string gnuplot = "gnuplot";  // the gnuplot executable, a path or a name looked up on PATH
  double timeout_s = 60.0;          // a render still running after this is killed, [0.1, 3600] s
  // Base font size [pt] (PDF; SVG the same relative size), [4, 24]. The panels' margins are fixed
  // in inches for 8 pt text: larger sizes crowd the multi-panel figures.
  int font_pt = 8;

  static constexpr auto Fields() {
    using O = RenderOptions;
    using options::Field;
    return std::tuple{
        Field{"gnuplot", &O::gnuplot},
        Field{"timeout_s", &O::timeout_s, options::Closed(0.1, 3600)},
        Field{"font_pt", &O::font_pt, options::Closed(4, 24)},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// ---------------------------------------------------------------------------------------------
// The figures (pure). Every builder returns a spec named as below, or an error naming it.

// "convergence": best, mean and worst fitness per generation, the stock fitness as a horizontal
// line, the holdout fitness of the best so far where present. The first plot of its script draws
// one point marker per generation on the best curve (see ConvergenceSvg for how to count them).
StatusOr<FigureSpec> ConvergenceFigure(const ReportData& data);
// "parameters": five panels (one per kParamTable row, y = the row's range and unit) plus the
// population's fitness: one dot per individual per generation, the generation's best highlighted,
// the stock value as a dashed line.
StatusOr<FigureSpec> ParametersFigure(const ReportData& data);
// "trajectories": top view of ground truth, stock and tuned, one panel per run (fitness or
// holdout in the panel title), equal axis scales.
StatusOr<FigureSpec> TrajectoriesFigure(const ReportData& data);
// "ape": the SE(3)-aligned position error of every frame, stock against tuned, one panel per run,
// the RMSE in the legend (the seed paper's "translation error over the poses").
StatusOr<FigureSpec> ApeFigure(const ReportData& data);
// "errors_length" / "errors_speed": KITTI devkit t_err [%] and r_err [deg/m] against segment
// length [m] / speed [km/h], stock against tuned, pooled over the fitness sequences and,
// separately, the holdout sequences (ComputeKittiErrors per_length / per_speed).
StatusOr<FigureSpec> ErrorsLengthFigure(const ReportData& data);
StatusOr<FigureSpec> ErrorsSpeedFigure(const ReportData& data);
// "sensitivity": the fitness against each swept parameter (one panel per swept parameter), the
// sweeps around the best and around stock, a marker at the best's and the stock's own value.
StatusOr<FigureSpec> SensitivityFigure(const ReportData& data);
// "timing": each task's evaluation time over wall-clock time (colour = worker), and each worker's
// utilisation (busy time over wall time in equal windows) with the mean over workers. Two tables:
// "timing" (one row per task) and "timing_utilisation" (one block per worker, then the mean).
StatusOr<FigureSpec> TimingFigure(const ReportData& data);

// Every figure above in report order (available or not); the first error stops it.
StatusOr<std::vector<FigureSpec>> ReportFigures(const ReportData& data);

// ---------------------------------------------------------------------------------------------
// Tables and scripts (pure).

// The CSV text of a table (see DataTable), ending in a newline.
std::string CsvText(const DataTable& table);
// The complete gnuplot script: terminal, datablocks, the figure's commands. Output goes to stdout.
std::string GnuplotScript(const FigureSpec& figure, ChartFormat format, const RenderOptions& options);

// ---------------------------------------------------------------------------------------------
// Rendering (runs gnuplot).

// The SVG text or the PDF bytes of an available figure. Errors name the figure: gnuplot missing
// (install the Debian package gnuplot-nox), failed (its message), or past options.timeout_s.
StatusOr<std::string> RenderFigure(const FigureSpec& figure, ChartFormat format,
                                   const RenderOptions& options = {});

// The dashboard's convergence chart of a job, running or done: only data.history (and, when
// known, data.stock_fitness) are read, so a ReportData filled from a status reply will do. With no
// generation yet it is an empty frame saying so.
//
// Counting the best curve's points (a browser test): the SVG holds exactly one
//   <g id="gnuplot_plot_1"> ... </g>
// (the first plot, drawn without a legend entry so no key sample is in it), and inside it one
// <use xlink:href='#gpPt6' .../> per generation and nothing else that is a <use>. So
//   document.querySelectorAll('#gnuplot_plot_1 use').length == data.history.size()
// for this SVG on a page of its own. Inside index.html every id of figure F is prefixed "F-"
// (see WriteReport), so there it is '#convergence-gnuplot_plot_1 use'.
StatusOr<std::string> ConvergenceSvg(const ReportData& data, const RenderOptions& options = {});

}  // namespace galimo::report
