// Tables, scripts and rendering of the report's figures (report/charts.hpp). The figures
// themselves are built in figures_ga.cpp (GA history, sensitivity, timing) and
// figures_odometry.cpp (trajectories, APE, KITTI errors).

#include "cli/report/charts.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>

#include "cli/report/chart_script.hpp"
#include "cli/report/child_process.hpp"

namespace galimo::report {

namespace script {

std::string Num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

std::string Quote(std::string_view text) {
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '\\' || c == '"') quoted += '\\';
    quoted += (c == '\n' || c == '\r') ? ' ' : c;
  }
  return quoted + "\"";
}

std::string Colour(std::string_view rgb) { return "lc rgb \"" + std::string(rgb) + "\""; }

std::string FitnessLabel(const ReportData& data) {
  if (data.metric == "kitti_t_err") return "fitness [1/%]";
  if (data.metric == "ape_rmse") return "fitness [1/m]";
  return "fitness";
}

std::string ParamUnit(const ParamSpec& spec) {
  // kParamTable has no unit column: the integer rows are landmark counts, the others fractions.
  return spec.integer ? "landmarks [count]" : "fraction [1]";
}

std::string RangeCommand(const ParamSpec& spec, std::string_view axis) {
  const double room = 0.04 * (spec.max - spec.min);
  return "set " + std::string(axis) + "range [" + Num(spec.min - room) + ":" +
         Num(spec.max + room) + "]\n";
}

std::string GenerationAxis(double first, double last) {
  const double room = std::max(0.3, 0.02 * (last - first));
  return "set xrange [" + Num(first - room) + ":" + Num(last + room) + "]\n" +
         (last - first <= 10 ? "set xtics 1\n" : "");
}

namespace {

// Room above the legend, a legend line (gnuplot's 12 pt at 8 pt text), and the gap between the
// legend and the panels [in].
constexpr double kTopIn = 0.06;
constexpr double kKeyLineIn = 0.17;
constexpr double kKeyGapIn = 0.05;

// gnuplot gives every legend column the width of the longest entry: 0.6 em per character of the
// 8 pt font, and about 8 characters for the sample and the gaps (taken as 9, to be safe).
double KeyEntryIn(const std::vector<KeyEntry>& key) {
  size_t longest = 0;
  for (const KeyEntry& entry : key) longest = std::max(longest, entry.title.size());
  return (double(longest) + 9.0) * 0.6 * 8.0 / 72.0;
}

// The legend's columns for a figure `width_in` wide: an upper bound on the width gnuplot gives
// each entry, so that gnuplot never needs more lines than KeyIn leaves room for.
int KeyColumns(double width_in, const std::vector<KeyEntry>& key) {
  const int fit = int((width_in - 0.2) / KeyEntryIn(key));
  return std::clamp(fit, 1, std::max(1, int(key.size())));
}

// The height of the legend and the room around it [in].
double KeyIn(double width_in, const std::vector<KeyEntry>& key) {
  if (key.empty()) return kTopIn;
  const int cols = KeyColumns(width_in, key);
  const int lines = (int(key.size()) + cols - 1) / cols;
  return kTopIn + lines * kKeyLineIn + kKeyGapIn;
}

// Where the plot area of panel `index` (row-major) is: inches from the figure's left and bottom.
struct PlotBox {
  double left, right, top, bottom;
};
PlotBox PanelBox(const FigureSpec& figure, const Panels& panels, int index) {
  const double cell_w = figure.width_in / panels.cols;
  const double below_key = figure.height_in - KeyIn(figure.width_in, panels.key);
  const double cell_h = below_key / panels.rows;
  const int row = index / panels.cols, col = index % panels.cols;
  return {col * cell_w + kLeftIn, (col + 1) * cell_w - kRightIn, below_key - row * cell_h - kTitleIn,
          below_key - (row + 1) * cell_h + kBottomIn};
}

}  // namespace

double PanelsHeightIn(const Panels& panels, double width_in, double plot_height_in) {
  return KeyIn(width_in, panels.key) + panels.rows * (kTitleIn + plot_height_in + kBottomIn);
}

std::pair<double, double> PlotAreaIn(const FigureSpec& figure, const Panels& panels) {
  const PlotBox box = PanelBox(figure, panels, 0);
  return {box.right - box.left, box.top - box.bottom};
}

std::string PanelStart(const FigureSpec& figure, const Panels& panels, int index,
                       std::string_view ylabel) {
  const double w = figure.width_in, h = figure.height_in;
  const PlotBox box = PanelBox(figure, panels, index);
  char text[240];
  std::snprintf(text, sizeof text,
                "set lmargin at screen %.5f\nset rmargin at screen %.5f\n"
                "set tmargin at screen %.5f\nset bmargin at screen %.5f\n",
                box.left / w, box.right / w, box.top / h, box.bottom / h);
  // The label's centre line 0.14 in from the panel's left edge: clear of the figure's border.
  return text + std::string("unset ylabel\nset label 1 ") + Quote(ylabel) + " at screen " +
         Num((box.left - kLeftIn + 0.14) / w) + ", graph 0.5 center rotate by 90\n";
}

std::string EndPanels(const FigureSpec& figure, const Panels& panels) {
  if (panels.key.empty()) return "unset multiplot\n";
  std::string s =
      "unset title\nunset xlabel\nunset ylabel\nunset border\nunset tics\nunset grid\n"
      "unset arrow\nunset label\nset offsets 0, 0, 0, 0\nset xrange [0:1]\nset yrange [0:1]\n"
      "set lmargin at screen 0\nset rmargin at screen 1\nset tmargin at screen 1\n"
      "set bmargin at screen 0\n";
  s += "set key at screen 0.5, screen " + Num(1.0 - kTopIn / figure.height_in) +
       " center top horizontal samplen 2 maxcols " +
       std::to_string(KeyColumns(figure.width_in, panels.key)) + "\n";
  // NaN draws nothing but the entry's sample in the legend.
  for (size_t i = 0; i < panels.key.size(); ++i) {
    s += (i == 0 ? "plot NaN " : ", \\\n  NaN ") + panels.key[i].style + " title " +
         Quote(panels.key[i].title);
  }
  return s + "\nunset multiplot\n";
}

FigureSpec Missing(std::string name, std::string title, std::string why) {
  FigureSpec figure;
  figure.name = std::move(name);
  figure.title = std::move(title);
  figure.missing = std::move(why);
  return figure;
}

}  // namespace script

namespace {

std::string CsvNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return script::Num(value);
}

std::string CsvText(const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + "\"";
}

std::string CsvCell(const Cell& cell) {
  if (const double* number = std::get_if<double>(&cell)) return CsvNumber(*number);
  if (const std::string* text = std::get_if<std::string>(&cell)) return CsvText(*text);
  return "";
}

// A field of the datablock: gnuplot splits at commas and treats quotes and blanks specially.
std::string DataCell(const Cell& cell) {
  if (const double* number = std::get_if<double>(&cell)) {
    return std::isfinite(*number) ? script::Num(*number) : "";
  }
  if (const std::string* text = std::get_if<std::string>(&cell)) {
    std::string safe = text->empty() ? "-" : *text;
    for (char& c : safe) {
      if (c == ',' || c == '"' || c == '\'' || c == '#' || std::isspace(static_cast<unsigned char>(c))) c = '_';
    }
    return safe;
  }
  return "";
}

void AppendRow(const Row& row, std::string (*field)(const Cell&), std::string* out) {
  for (size_t i = 0; i < row.size(); ++i) {
    if (i > 0) *out += ',';
    *out += field(row[i]);
  }
  *out += '\n';
}

std::string Datablock(const DataTable& table) {
  std::string text = "$" + table.name + " << EOD\n";
  for (size_t b = 0; b < table.blocks.size(); ++b) {
    if (b > 0) text += "\n\n";  // two blank lines: the next `index`
    for (const Row& row : table.blocks[b]) AppendRow(row, DataCell, &text);
  }
  return text + "EOD\n";
}

std::string Terminal(const FigureSpec& figure, ChartFormat format, const RenderOptions& options) {
  const std::string font = "font \"Helvetica," + std::to_string(options.font_pt) + "\"";
  if (format == ChartFormat::kPdf) {
    // pdfcairo draws a font of n pt at n * 4/3 * fontscale pt (pango's 96 dpi; its default
    // fontscale 0.5 gives 2/3 of the size asked for), so 0.75 makes the size the true one; and
    // its linewidth 1 is 0.5 pt, so 2 gives the SVG's 1 pt lines.
    return "set terminal pdfcairo size " + script::Num(figure.width_in) + "in," +
           script::Num(figure.height_in) + "in " + font + " fontscale 0.75 noenhanced linewidth 2\n";
  }
  // One SVG unit per point, so the SVG has the PDF's proportions; `dynamic` lets a page scale it.
  const long width = std::lround(72.0 * figure.width_in);
  const long height = std::lround(72.0 * figure.height_in);
  return "set terminal svg size " + std::to_string(width) + "," + std::to_string(height) +
         " dynamic " + font + " noenhanced linewidth 1 background \"#ffffff\"\n";
}

// The last lines of gnuplot's stderr, for an error message.
std::string Tail(const std::string& err) {
  constexpr size_t kMax = 600;
  std::string tail = err.size() > kMax ? "..." + err.substr(err.size() - kMax) : err;
  while (!tail.empty() && std::isspace(static_cast<unsigned char>(tail.back()))) tail.pop_back();
  return tail;
}

// The convergence chart of a job without any finished generation: an empty frame that says so.
FigureSpec EmptyConvergence(const ReportData& data) {
  FigureSpec figure;
  figure.name = "convergence";
  figure.title = "Convergence";
  figure.width_in = script::kColumnIn;
  figure.script = "set xlabel \"generation\"\nset ylabel " + script::Quote(script::FitnessLabel(data)) +
                  "\nset xrange [0:1]\nset yrange [0:1]\nunset key\nset format x \"\"\n"
                  "set format y \"\"\nset label 1 \"no generation has finished yet\" at graph 0.5, "
                  "graph 0.5 center\nplot -1 notitle\n";
  return figure;
}

}  // namespace

int DataTable::RowCount() const {
  int rows = 0;
  for (const std::vector<Row>& block : blocks) rows += int(block.size());
  return rows;
}

void RenderOptions::CheckRelations(options::Check& check) const {
  check.Require(!gnuplot.empty(), "gnuplot", "must name the gnuplot executable");
}

std::string CsvText(const DataTable& table) {
  std::string text;
  for (size_t i = 0; i < table.columns.size(); ++i) {
    if (i > 0) text += ',';
    text += CsvText(table.columns[i]);
  }
  text += '\n';
  for (const std::vector<Row>& block : table.blocks) {
    for (const Row& row : block) AppendRow(row, CsvCell, &text);
  }
  return text;
}

std::string GnuplotScript(const FigureSpec& figure, ChartFormat format,
                          const RenderOptions& options) {
  std::string text = Terminal(figure, format, options);
  text += "set encoding utf8\nset datafile separator comma\n";
  for (const DataTable& table : figure.tables) text += Datablock(table);
  return text + figure.script;
}

StatusOr<std::string> RenderFigure(const FigureSpec& figure, ChartFormat format,
                                   const RenderOptions& options) {
  const std::string what = "figure '" + figure.name + "'";
  if (std::string why; !options.IsValid(&why)) return Status::Error(what + ": " + why);
  if (!figure.available()) return Status::Error(what + " has no data: " + figure.missing);
  StatusOr<ChildResult> run =
      RunChild({options.gnuplot}, GnuplotScript(figure, format, options), options.timeout_s);
  if (!run.ok()) {
    return Status::Error(what + ": " + run.message() +
                         " (gnuplot is needed for the charts: install the Debian package "
                         "gnuplot-nox)");
  }
  if (run->exit_code != 0 || run->out.empty()) {
    return Status::Error(what + ": gnuplot failed (exit " + std::to_string(run->exit_code) +
                         "): " + Tail(run->err));
  }
  return std::move(run->out);
}

StatusOr<std::vector<FigureSpec>> ReportFigures(const ReportData& data) {
  using Builder = StatusOr<FigureSpec> (*)(const ReportData&);
  constexpr Builder kBuilders[] = {ConvergenceFigure, ParametersFigure,   TrajectoriesFigure,
                                   ApeFigure,         ErrorsLengthFigure, ErrorsSpeedFigure,
                                   SensitivityFigure, TimingFigure};
  std::vector<FigureSpec> figures;
  for (Builder build : kBuilders) {
    StatusOr<FigureSpec> figure = build(data);
    if (!figure.ok()) return figure.status();
    figures.push_back(std::move(*figure));
  }
  return figures;
}

StatusOr<std::string> ConvergenceSvg(const ReportData& data, const RenderOptions& options) {
  StatusOr<FigureSpec> figure = ConvergenceFigure(data);
  if (!figure.ok()) return figure.status();
  if (!figure->available()) return RenderFigure(EmptyConvergence(data), ChartFormat::kSvg, options);
  return RenderFigure(*figure, ChartFormat::kSvg, options);
}

}  // namespace galimo::report
