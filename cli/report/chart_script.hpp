#pragma once
// Small pieces the figure builders share (internal to galimo_report): gnuplot literals, the
// colours, axis labels of the fitness and the parameters. Pure.

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/params/limo_params.hpp"
#include "cli/report/charts.hpp"

namespace galimo::report::script {

// Okabe-Ito colours (readable by colour-blind readers and in grey print).
inline constexpr std::string_view kGroundTruth = "#000000";
inline constexpr std::string_view kStock = "#D55E00";
inline constexpr std::string_view kTuned = "#0072B2";
inline constexpr std::string_view kMean = "#009E73";
inline constexpr std::string_view kWorst = "#999999";
inline constexpr std::string_view kHoldout = "#CC79A7";
inline constexpr std::string_view kPopulation = "#A0A0A0";

// Full-width figures (two paper columns) and one column, in inches.
inline constexpr double kColumnIn = 3.5;
inline constexpr double kPageIn = 7.16;

// A number as a gnuplot literal that reads back exactly ("%.17g"; never nan or inf: those are
// a precondition violation in a script).
std::string Num(double value);
// A gnuplot double-quoted string: "...", with \ and " escaped and line breaks as spaces.
std::string Quote(std::string_view text);
// `lc rgb "#RRGGBB"`.
std::string Colour(std::string_view rgb);

// A cell from an optional number.
inline Cell OptionalCell(const std::optional<double>& value) {
  if (value) return *value;
  return std::monostate{};
}

// "fitness [1/%]" (metric kitti_t_err), "fitness [1/m]" (ape_rmse), else "fitness".
std::string FitnessLabel(const ReportData& data);
// The unit of a parameter's axis: the landmark bins count landmarks, the others are fractions.
std::string ParamUnit(const ParamSpec& spec);
// [min, max] of the spec with 4 % room on both sides, as "set yrange [a:b]" text for `axis`.
std::string RangeCommand(const ParamSpec& spec, std::string_view axis);

// "fitness" / "holdout": how a sequence's set is named in tables and titles.
inline std::string_view SetName(bool holdout) { return holdout ? "holdout" : "fitness"; }

// "set xrange" over the generations with a little room, and "set xtics 1" for a span of at most
// 10 generations (so no half generations).
std::string GenerationAxis(double first, double last);

// ---------------------------------------------------------------------------------------------
// Panels. A multi-panel figure is a multiplot of rows x cols panels placed by explicit margins,
// with one legend across the figure's full width above them (a legend inside a panel would be laid
// out for that panel's width and cover other panels' titles). The room around each plot area is
// fixed in inches for the base font (RenderOptions::font_pt 8): tick labels and the y label on
// the left, tick labels and the x label below, the panel title above.

inline constexpr double kLeftIn = 0.8;  // the y label and 7-character tick labels ("1.2e-09")
inline constexpr double kRightIn = 0.14;
inline constexpr double kBottomIn = 0.5;
inline constexpr double kTitleIn = 0.3;

// One legend entry: how its sample is drawn ("with lines lw 1.6 lc rgb ...") and its text.
struct KeyEntry {
  std::string style;
  std::string title;
};

struct Panels {
  int rows = 1;
  int cols = 1;
  std::vector<KeyEntry> key;  // the figure's legend; empty: none
};

// The height [in] of a figure whose panels' plot areas are `plot_height_in` high.
double PanelsHeightIn(const Panels& panels, double width_in, double plot_height_in);
// Width and height [in] of one panel's plot area (inside its axes).
std::pair<double, double> PlotAreaIn(const FigureSpec& figure, const Panels& panels);
// "set multiplot", no per-panel legend, and panel titles close to their plots.
inline constexpr std::string_view kBeginPanels =
    "set multiplot\nunset key\nset title offset 0, -0.4\n";
// Places panel `index` (row-major): its four margins, and its y label at a fixed distance from
// the panel's left edge (gnuplot would place it by its estimate of the tick labels' width, which
// runs off the figure for long labels such as "1.2e-09").
std::string PanelStart(const FigureSpec& figure, const Panels& panels, int index,
                       std::string_view ylabel);
// The legend, drawn as a plot of its own over the full figure, and "unset multiplot".
std::string EndPanels(const FigureSpec& figure, const Panels& panels);

// A missing figure: name and reason.
FigureSpec Missing(std::string name, std::string title, std::string why);

}  // namespace galimo::report::script
