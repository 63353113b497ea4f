// The figures of the GA itself (report/charts.hpp): convergence, the population's parameters,
// the sensitivity sweeps, and the cluster's timing.

#include <algorithm>
#include <cmath>
#include <map>

#include "cli/report/chart_script.hpp"
#include "cli/report/charts.hpp"

namespace galimo::report {

using script::Colour;
using script::Num;
using script::Quote;

namespace {

// ---------------------------------------------------------------------------------------------
// Convergence.

DataTable ConvergenceTable(const ReportData& data) {
  DataTable table{"convergence",
                  {"generation", "best_fitness", "mean_fitness", "worst_fitness", "stock_fitness",
                   "holdout_fitness"},
                  {{}}};
  for (const Generation& g : data.history) {
    Row row = {double(g.generation), g.best_fitness, g.mean_fitness, g.worst_fitness};
    row.push_back(script::OptionalCell(data.stock_fitness));
    row.push_back(script::OptionalCell(g.holdout_fitness));
    table.blocks[0].push_back(std::move(row));
  }
  return table;
}

// The first plot is the point markers of the best curve, without a legend entry, so that
// <g id="gnuplot_plot_1"> holds exactly one <use> per generation (charts.hpp, ConvergenceSvg).
// A single plot (no multiplot, which would suffix the ids); the legend goes below it, with titles
// short enough for three columns.
std::string ConvergenceScript(const ReportData& data, bool holdout) {
  const std::string d = "$convergence";
  std::string s = "set xlabel \"generation\"\nset ylabel " + Quote(script::FitnessLabel(data)) +
                  "\nset key below horizontal samplen 2 maxcols 3 height 1\nset grid lc rgb \"#dddddd\"\n"
                  "set offsets 0, 0, graph 0.05, graph 0.05\n" +
                  script::GenerationAxis(data.history.front().generation,
                                         data.history.back().generation);
  s += "plot " + d + " using 1:2 with points pt 7 ps 0.5 " + Colour(script::kTuned) + " notitle, \\\n";
  s += "  " + d + " using 1:2 with lines lw 1.5 " + Colour(script::kTuned) + " title \"best\", \\\n";
  s += "  " + d + " using 1:3 with lines " + Colour(script::kMean) + " title \"mean\", \\\n";
  s += "  " + d + " using 1:4 with lines dt 3 " + Colour(script::kWorst) + " title \"worst\"";
  if (data.stock_fitness && std::isfinite(*data.stock_fitness)) {
    s += ", \\\n  " + Num(*data.stock_fitness) + " with lines dt 2 " + Colour(script::kStock) +
         " title \"stock\"";
  }
  if (holdout) {
    s += ", \\\n  " + d + " using 1:6 with linespoints pt 6 ps 0.5 " + Colour(script::kHoldout) +
         " title \"holdout\"";
  }
  return s + "\n";
}

// ---------------------------------------------------------------------------------------------
// Parameters of the population.

// Index of the best individual with a fitness (the first on ties), or -1.
int BestIndividual(const Generation& g) {
  int best = -1;
  const size_t n = std::min(g.population.size(), g.fitness.size());
  for (size_t i = 0; i < n; ++i) {
    if (std::isfinite(g.fitness[i]) && (best < 0 || g.fitness[i] > g.fitness[best])) best = int(i);
  }
  return best;
}

DataTable ParametersTable(const ReportData& data) {
  DataTable table{"parameters", {"generation", "individual", "fitness", "best_of_generation"}, {{}}};
  for (const ParamSpec& spec : kParamTable) table.columns.emplace_back(spec.name);
  for (const Generation& g : data.history) {
    const int best = BestIndividual(g);
    for (size_t i = 0; i < g.population.size(); ++i) {
      Row row = {double(g.generation), double(i), std::monostate{}, int(i) == best ? 1.0 : 0.0};
      if (i < g.fitness.size()) row[2] = g.fitness[i];
      for (const ParamSpec& spec : kParamTable) row.push_back(spec.get(g.population[i]));
      table.blocks[0].push_back(std::move(row));
    }
  }
  return table;
}

// How the parameters figure draws an individual, a generation's best and the stock value.
const std::string kIndividualStyle = "with points pt 7 ps 0.3 " + Colour(script::kPopulation);
const std::string kBestStyle = "with points pt 7 ps 0.5 " + Colour(script::kTuned);
const std::string kStockStyle = "with lines dt 2 " + Colour(script::kStock);

// One panel: every individual's value in column `column`, the generation's best on top, and
// the stock value when known.
std::string PopulationPanel(int column, const std::string& title, std::optional<double> stock) {
  const std::string d = "$parameters", c = std::to_string(column);
  std::string s = "set title " + Quote(title) + "\n";
  s += "plot " + d + " using 1:" + c + " " + kIndividualStyle + ", \\\n";
  s += "  " + d + " using 1:($4 > 0.5 ? column(" + c + ") : NaN) " + kBestStyle;
  if (stock && std::isfinite(*stock)) s += ", \\\n  " + Num(*stock) + " " + kStockStyle;
  return s + "\n";
}

script::Panels ParametersPanels() {
  return {3, 2, {{kIndividualStyle, "individual"}, {kBestStyle, "best of its generation"},
                 {kStockStyle, "stock"}}};
}

std::string ParametersScript(const FigureSpec& figure, const ReportData& data) {
  const script::Panels panels = ParametersPanels();
  std::string s(script::kBeginPanels);
  s += "set xlabel \"generation\"\nset grid lc rgb \"#eeeeee\"\n";
  s += script::GenerationAxis(data.history.front().generation, data.history.back().generation);
  for (int k = 0; k < kNumParams; ++k) {
    const ParamSpec& spec = kParamTable[k];
    s += script::PanelStart(figure, panels, k, script::ParamUnit(spec)) +
         script::RangeCommand(spec, "y") + PopulationPanel(5 + k, std::string(spec.name), spec.stock);
  }
  s += script::PanelStart(figure, panels, kNumParams, script::FitnessLabel(data)) +
       "set autoscale y\nset offsets 0, 0, graph 0.05, graph 0.05\n";
  s += PopulationPanel(3, "fitness of the population", data.stock_fitness);
  return s + script::EndPanels(figure, panels);
}

// ---------------------------------------------------------------------------------------------
// Sensitivity.

struct SweptPanel {
  int param = 0;
  struct Curve {
    std::string around;
    int sweep_block = 0;
    int own_block = -1;  // -1: no own value with a fitness to mark
    bool has_points = false;
    std::optional<double> own_value;
  };
  std::vector<Curve> curves;
};

// The parameter value and fitness of the individual a sweep is taken around, when known.
std::pair<std::optional<double>, std::optional<double>> OwnPoint(const ReportData& data,
                                                                 const SensitivityCurve& curve) {
  const ParamSpec& spec = kParamTable[curve.param];
  if (curve.around == "best") return {spec.get(data.best_params), data.best_fitness};
  if (curve.around == "stock") return {spec.stock, data.stock_fitness};
  return {std::nullopt, std::nullopt};
}

void AddSweep(const ReportData& data, const SensitivityCurve& curve, DataTable* table,
              SweptPanel* panel) {
  const std::string name(kParamTable[curve.param].name);
  SweptPanel::Curve entry{curve.around, int(table->blocks.size()), -1, false, std::nullopt};
  std::vector<Row> sweep;
  for (size_t i = 0; i < curve.values.size(); ++i) {
    Row row = {curve.around, name, double(curve.param), std::string("sweep"), curve.values[i]};
    if (i < curve.fitness.size() && curve.fitness[i]) {
      row.push_back(*curve.fitness[i]);
      entry.has_points = entry.has_points || std::isfinite(*curve.fitness[i]);
    } else {
      row.push_back(std::monostate{});
    }
    sweep.push_back(std::move(row));
  }
  table->blocks.push_back(std::move(sweep));
  const auto [value, fitness] = OwnPoint(data, curve);
  entry.own_value = value;
  if (value) {
    if (fitness && std::isfinite(*fitness)) entry.own_block = int(table->blocks.size());
    table->blocks.push_back({{curve.around, name, double(curve.param), std::string("own"), *value,
                              script::OptionalCell(fitness)}});
  }
  panel->curves.push_back(std::move(entry));
}

std::string_view AroundColour(const std::string& around) {
  if (around == "best") return script::kTuned;
  if (around == "stock") return script::kStock;
  return script::kMean;
}

std::string SweepStyle(const std::string& around) {
  return "with linespoints pt 7 ps 0.4 " + Colour(AroundColour(around));
}
std::string OwnStyle(const std::string& around) {
  return "with points pt 9 ps 1.1 " + Colour(AroundColour(around));
}

std::string SensitivityPanel(const SweptPanel& panel) {
  const ParamSpec& spec = kParamTable[panel.param];
  std::string s = "set title " + Quote(spec.name) + "\nset xlabel " + Quote(script::ParamUnit(spec)) +
                  "\n" + script::RangeCommand(spec, "x") + "unset arrow\n";
  std::string plots;
  for (const SweptPanel::Curve& c : panel.curves) {
    if (c.own_value) {
      s += "set arrow from first " + Num(*c.own_value) + ", graph 0 to first " + Num(*c.own_value) +
           ", graph 1 nohead dt 3 " + Colour(AroundColour(c.around)) + "\n";
    }
    if (!c.has_points) continue;
    plots += (plots.empty() ? "plot " : ", \\\n  ") + std::string("$sensitivity index ") +
             std::to_string(c.sweep_block) + " using 5:6 " + SweepStyle(c.around);
    if (c.own_block >= 0) {
      plots += ", \\\n  $sensitivity index " + std::to_string(c.own_block) + " using 5:6 " +
               OwnStyle(c.around);
    }
  }
  return s + plots + "\n";
}

// The legend: each kind of curve and marker drawn in some panel, once.
std::vector<script::KeyEntry> SensitivityKey(const std::vector<SweptPanel>& panels) {
  std::vector<script::KeyEntry> key;
  auto add = [&key](std::string style, std::string title) {
    const bool known = std::any_of(key.begin(), key.end(),
                                   [&title](const script::KeyEntry& e) { return e.title == title; });
    if (!known) key.push_back({std::move(style), std::move(title)});
  };
  for (const SweptPanel& panel : panels) {
    for (const SweptPanel::Curve& c : panel.curves) {
      if (c.has_points) add(SweepStyle(c.around), "around " + c.around);
      if (c.has_points && c.own_block >= 0) add(OwnStyle(c.around), c.around + "'s own value");
    }
  }
  return key;
}

// ---------------------------------------------------------------------------------------------
// Timing.

struct WorkerWindows {
  std::vector<std::string> workers;         // in order of first appearance
  std::vector<std::vector<double>> busy_s;  // [worker][window]
  double width_s = 0.0;  // window length [s]; 0 when the tasks span no time
  int windows = 0;
};

// Busy time of each worker in `windows` equal windows over [first start, last finish].
WorkerWindows Utilisation(const std::vector<TaskTiming>& timings, double t0, double t1) {
  WorkerWindows u;
  std::map<std::string, int> index;
  for (const TaskTiming& t : timings) {
    if (index.emplace(t.worker, int(u.workers.size())).second) u.workers.push_back(t.worker);
  }
  u.windows = std::clamp(int(timings.size()), 1, 40);
  u.width_s = (t1 - t0) / u.windows;
  u.busy_s.assign(u.workers.size(), std::vector<double>(u.windows, 0.0));
  for (const TaskTiming& t : timings) {
    const double start = t.finished_unix_s - t.total_s, end = t.finished_unix_s;
    for (int i = 0; i < u.windows; ++i) {
      const double lo = t0 + i * u.width_s, hi = lo + u.width_s;
      u.busy_s[index[t.worker]][i] += std::max(0.0, std::min(end, hi) - std::max(start, lo));
    }
  }
  return u;
}

DataTable UtilisationTable(const WorkerWindows& u) {
  DataTable table{"timing_utilisation",
                  {"worker", "window_start_s", "window_end_s", "busy_s", "utilisation"}, {}};
  std::vector<double> total(u.windows, 0.0);
  auto row = [&u](const std::string& worker, int i, double busy) {
    return Row{worker, i * u.width_s, (i + 1) * u.width_s, busy, busy / u.width_s};
  };
  for (size_t w = 0; w < u.workers.size(); ++w) {
    table.blocks.emplace_back();
    for (int i = 0; i < u.windows; ++i) {
      table.blocks.back().push_back(row(u.workers[w], i, u.busy_s[w][i]));
      total[i] += u.busy_s[w][i];
    }
  }
  table.blocks.emplace_back();
  for (int i = 0; i < u.windows; ++i) {
    table.blocks.back().push_back(row("mean over workers", i, total[i] / double(u.workers.size())));
  }
  return table;
}

// Wall-clock axis in s, min or h, whichever keeps the numbers readable.
std::pair<double, std::string> TimeUnit(double span_s) {
  if (span_s <= 300) return {1.0, "s"};
  if (span_s <= 3 * 3600) return {60.0, "min"};
  return {3600.0, "h"};
}

// Okabe-Ito without its yellow (too faint on white): a colour per worker, up to seven workers.
constexpr std::string_view kWorkerColours[] = {"#E69F00", "#56B4E9", "#009E73", "#0072B2",
                                               "#D55E00", "#CC79A7", "#000000"};
constexpr int kMaxColouredWorkers = int(std::size(kWorkerColours));

const std::string kEachWorkerStyle = "with lines lw 0.6 " + Colour(script::kPopulation);
const std::string kMeanWorkersStyle = "with lines lw 2 " + Colour(script::kGroundTruth);

std::string TaskStyle(const WorkerWindows& u, size_t worker) {
  const bool coloured = int(u.workers.size()) <= kMaxColouredWorkers;
  return "with points pt 7 ps 0.4 " + Colour(coloured ? kWorkerColours[worker] : script::kTuned);
}

// Top panel: the tasks, coloured by worker (one colour for all when there are too many); bottom:
// the utilisation, when the tasks span any time.
script::Panels TimingPanels(const WorkerWindows& u) {
  script::Panels panels{u.width_s > 0 ? 2 : 1, 1, {}};
  if (int(u.workers.size()) <= kMaxColouredWorkers) {
    for (size_t w = 0; w < u.workers.size(); ++w) panels.key.push_back({TaskStyle(u, w), u.workers[w]});
  } else {
    panels.key.push_back({TaskStyle(u, 0), "task (" + std::to_string(u.workers.size()) + " workers)"});
  }
  if (u.width_s > 0) {
    panels.key.push_back({kEachWorkerStyle, "each worker"});
    panels.key.push_back({kMeanWorkersStyle, "mean over workers"});
  }
  return panels;
}

std::string TasksPlot(const WorkerWindows& u, double scale) {
  const bool coloured = int(u.workers.size()) <= kMaxColouredWorkers;
  const std::string x = "($4/" + Num(scale) + ")";
  if (!coloured) return "plot $timing using " + x + ":6 " + TaskStyle(u, 0) + "\n";
  std::string s;
  for (size_t w = 0; w < u.workers.size(); ++w) {
    s += (w == 0 ? "plot " : ", \\\n  ") + std::string("$timing using ") + x + ":(int($2) == " +
         std::to_string(w) + " ? $6 : NaN) " + TaskStyle(u, w);
  }
  return s + "\n";
}

std::string UtilisationPlot(const WorkerWindows& u, double scale) {
  double peak = 0.0;  // a worker with several slots can be busy more than 100 % of the time
  for (const std::vector<double>& busy : u.busy_s) {
    for (double b : busy) peak = std::max(peak, 100.0 * b / u.width_s);
  }
  const std::string x = "(($2+$3)/2/" + Num(scale) + ")";
  return "set title \"worker utilisation\"\nset yrange [0:" + Num(std::max(105.0, 1.05 * peak)) + "]\n"
         "plot for [w=0:" + std::to_string(u.workers.size() - 1) + "] $timing_utilisation index w "
         "using " + x + ":($5*100) " + kEachWorkerStyle + " notitle, \\\n"
         "  $timing_utilisation index " + std::to_string(u.workers.size()) + " using " + x +
         ":($5*100) " + kMeanWorkersStyle + " notitle\n";
}

std::string TimingScript(const FigureSpec& figure, const WorkerWindows& u, double span_s) {
  const auto [scale, unit] = TimeUnit(span_s);
  const script::Panels panels = TimingPanels(u);
  std::string s = std::string(script::kBeginPanels) + "set xlabel " +
                  Quote("wall clock since the first task started [" + unit + "]") +
                  "\nset grid lc rgb \"#eeeeee\"\n" +
                  (span_s > 0 ? "set xrange [0:" + Num(1.02 * span_s / scale) + "]\n" : "");
  s += script::PanelStart(figure, panels, 0, "evaluation time [s]") +
       "set title \"evaluation time of each task\"\n"
       "set yrange [0:*]\nset offsets 0, 0, graph 0.08, 0\n" + TasksPlot(u, scale);
  if (panels.rows > 1) {
    s += script::PanelStart(figure, panels, 1, "busy time / wall time [%]") +
         "set offsets 0, 0, 0, 0\n" +
         UtilisationPlot(u, scale);
  }
  return s + script::EndPanels(figure, panels);
}

}  // namespace

StatusOr<FigureSpec> ConvergenceFigure(const ReportData& data) {
  if (data.history.empty()) {
    return script::Missing("convergence", "Convergence", "no generation has finished yet");
  }
  FigureSpec figure;
  figure.name = "convergence";
  figure.title = "Convergence";
  figure.width_in = script::kColumnIn;
  figure.height_in = 2.8;
  figure.tables.push_back(ConvergenceTable(data));
  const bool holdout = std::any_of(data.history.begin(), data.history.end(), [](const Generation& g) {
    return g.holdout_fitness && std::isfinite(*g.holdout_fitness);
  });
  figure.caption = "Best, mean and worst fitness of each generation" +
                   std::string(data.stock_fitness ? ", the stock parameters' fitness (dashed)" : "") +
                   (holdout ? ", and the holdout fitness of the best parameters so far" : "") + ".";
  figure.script = ConvergenceScript(data, holdout);
  return figure;
}

StatusOr<FigureSpec> ParametersFigure(const ReportData& data) {
  const bool any = std::any_of(data.history.begin(), data.history.end(),
                               [](const Generation& g) { return !g.population.empty(); });
  if (!any) {
    return script::Missing("parameters", "Parameters of the population",
                           "the population of each generation is not stored");
  }
  FigureSpec figure;
  figure.name = "parameters";
  figure.title = "Parameters of the population";
  figure.width_in = script::kPageIn;
  figure.height_in = script::PanelsHeightIn(ParametersPanels(), figure.width_in, 1.35);
  figure.tables.push_back(ParametersTable(data));
  figure.caption = "Each individual's value of the five tuned parameters (y axis: the parameter's "
                   "full range) and its fitness, per generation; the best of each generation "
                   "highlighted, the stock value dashed.";
  figure.script = ParametersScript(figure, data);
  return figure;
}

StatusOr<FigureSpec> SensitivityFigure(const ReportData& data) {
  DataTable table{"sensitivity", {"around", "param", "param_index", "kind", "value", "fitness"}, {}};
  std::vector<SweptPanel> panels;
  for (int p = 0; p < kNumParams; ++p) {
    SweptPanel panel{p, {}};
    for (const SensitivityCurve& curve : data.sensitivity) {
      if (curve.param == p) AddSweep(data, curve, &table, &panel);
    }
    const bool points = std::any_of(panel.curves.begin(), panel.curves.end(),
                                    [](const SweptPanel::Curve& c) { return c.has_points; });
    if (points) panels.push_back(std::move(panel));
  }
  if (panels.empty()) {
    return script::Missing("sensitivity", "Sensitivity", "no parameter sweep was evaluated");
  }
  const script::Panels layout{(int(panels.size()) + 1) / 2, panels.size() > 1 ? 2 : 1,
                              SensitivityKey(panels)};
  FigureSpec figure;
  figure.name = "sensitivity";
  figure.title = "Sensitivity";
  figure.width_in = script::kPageIn;
  figure.height_in = script::PanelsHeightIn(layout, figure.width_in, 1.45);
  figure.tables.push_back(std::move(table));
  figure.caption = "The fitness with one parameter swept across its range and the others held at "
                   "the best's or the stock values; the large markers and dotted lines are the "
                   "best's and the stock's own values.";
  figure.script = std::string(script::kBeginPanels) +
                  "set grid lc rgb \"#eeeeee\"\nset offsets 0, 0, graph 0.05, graph 0.05\n";
  for (size_t i = 0; i < panels.size(); ++i) {
    figure.script += script::PanelStart(figure, layout, int(i), script::FitnessLabel(data)) +
                     SensitivityPanel(panels[i]);
  }
  figure.script += script::EndPanels(figure, layout);
  return figure;
}

StatusOr<FigureSpec> TimingFigure(const ReportData& data) {
  if (data.timings.empty()) {
    return script::Missing("timing", "Timing", "no task timings are stored");
  }
  double t0 = data.timings.front().finished_unix_s - data.timings.front().total_s;
  double t1 = data.timings.front().finished_unix_s;
  for (const TaskTiming& t : data.timings) {
    t0 = std::min(t0, t.finished_unix_s - t.total_s);
    t1 = std::max(t1, t.finished_unix_s);
  }
  const WorkerWindows u = Utilisation(data.timings, t0, t1);
  std::map<std::string, int> index;
  for (size_t w = 0; w < u.workers.size(); ++w) index[u.workers[w]] = int(w);
  DataTable tasks{"timing",
                  {"worker", "worker_index", "started_s", "finished_s", "finished_unix_s", "total_s"},
                  {{}}};
  for (const TaskTiming& t : data.timings) {
    tasks.blocks[0].push_back({t.worker, double(index[t.worker]),
                               t.finished_unix_s - t.total_s - t0, t.finished_unix_s - t0,
                               t.finished_unix_s, t.total_s});
  }
  FigureSpec figure;
  figure.name = "timing";
  figure.title = "Timing";
  figure.width_in = script::kColumnIn;
  figure.height_in = script::PanelsHeightIn(TimingPanels(u), figure.width_in, 1.5);
  figure.tables.push_back(std::move(tasks));
  if (u.width_s > 0) figure.tables.push_back(UtilisationTable(u));
  figure.caption = "Each task's evaluation time at the time it finished, by worker (" +
                   std::to_string(u.workers.size()) + " workers, " +
                   std::to_string(data.timings.size()) + " tasks)";
  if (u.width_s > 0) {
    figure.caption += "; below, each worker's busy time over wall time in " +
                      std::to_string(u.windows) + " equal windows and their mean (a worker "
                      "evaluating several tasks at once can exceed 100 %)";
  }
  figure.caption += ".";
  figure.script = TimingScript(figure, u, t1 - t0);
  return figure;
}

}  // namespace galimo::report
