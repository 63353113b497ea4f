// The figures of the odometry (report/charts.hpp): trajectories in top view, the per-frame APE,
// and the KITTI devkit errors against segment length and speed.

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/metrics/odometry_metrics.hpp"
#include "cli/report/chart_script.hpp"
#include "cli/report/charts.hpp"

namespace galimo::report {

using script::Colour;
using script::Num;
using script::Quote;

namespace {

struct Estimate {
  const char* name;  // "stock", "tuned": the table's text and the legend's
  std::string_view colour;
  const Trajectory SequenceRun::*poses;
};
constexpr Estimate kEstimates[] = {{"stock", script::kStock, &SequenceRun::stock},
                                   {"tuned", script::kTuned, &SequenceRun::tuned}};

std::string PanelTitle(const SequenceRun& run) {
  return "sequence " + run.sequence + " (" + std::string(script::SetName(run.holdout)) + ")";
}

// An estimate can be scored only against a ground truth of as many poses.
Status CheckCounts(const SequenceRun& run, const Estimate& estimate, const std::string& figure) {
  const Trajectory& poses = run.*estimate.poses;
  if (poses.size() == run.ground_truth.size()) return Status::Ok();
  return Status::Error("figure '" + figure + "': sequence " + run.sequence + ": the " +
                       estimate.name + " trajectory has " + std::to_string(poses.size()) +
                       " poses, its ground truth " + std::to_string(run.ground_truth.size()));
}

bool Scorable(const SequenceRun& run, const Estimate& estimate) {
  return !run.ground_truth.empty() && !(run.*estimate.poses).empty();
}

// Panels for n runs: at most 3 a row.
script::Panels RunPanels(int n) {
  const int cols = std::min(n, 3);
  return {(n + cols - 1) / cols, cols, {}};
}

// A column for one panel, the page for more.
double RunsWidthIn(const script::Panels& panels) {
  return panels.cols == 1 ? script::kColumnIn : script::kPageIn;
}

const std::string kGroundTruthStyle = "with lines lw 1.6 " + Colour(script::kGroundTruth);
std::string EstimateStyle(const Estimate& e) { return "with lines lw 1 " + Colour(e.colour); }

// ---------------------------------------------------------------------------------------------
// Trajectories.

std::vector<Row> PositionRows(const SequenceRun& run, const char* estimate, const Trajectory& poses) {
  std::vector<Row> rows;
  rows.reserve(poses.size());
  const std::string set(script::SetName(run.holdout));
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& p = poses[i].translation();
    rows.push_back({run.sequence, set, std::string(estimate), double(i), p.x(), p.y(), p.z()});
  }
  return rows;
}

// The top-view extent of a panel's positions [m].
struct Extent {
  double x_lo = INFINITY, x_hi = -INFINITY, z_lo = INFINITY, z_hi = -INFINITY;
  void Add(const Trajectory& poses) {
    for (const Eigen::Isometry3d& T : poses) {
      x_lo = std::min(x_lo, T.translation().x());
      x_hi = std::max(x_hi, T.translation().x());
      z_lo = std::min(z_lo, T.translation().z());
      z_hi = std::max(z_hi, T.translation().z());
    }
  }
};

struct TopView {
  std::string plots;  // "plot ..." ("" when the run has no trajectory)
  Extent extent;
};

// Adds the run's trajectories to the table and returns its panel's plot command.
TopView TrajectoryPanel(const SequenceRun& run, DataTable* table) {
  TopView view;
  auto add = [&](const char* name, const std::string& style, const Trajectory& poses) {
    if (poses.empty()) return;
    view.plots += (view.plots.empty() ? "plot " : ", \\\n  ") + std::string("$trajectories index ") +
                  std::to_string(table->blocks.size()) + " using 5:7 " + style;
    table->blocks.push_back(PositionRows(run, name, poses));
    view.extent.Add(poses);
  };
  add("ground_truth", kGroundTruthStyle, run.ground_truth);
  for (const Estimate& e : kEstimates) add(e.name, EstimateStyle(e), run.*e.poses);
  if (!view.plots.empty()) view.plots = "set title " + Quote(PanelTitle(run)) + "\n" + view.plots + "\n";
  return view;
}

// The legend: ground truth and each estimate that some run has.
std::vector<script::KeyEntry> TrajectoriesKey(const ReportData& data) {
  auto any = [&data](const Trajectory SequenceRun::*poses) {
    return std::any_of(data.runs.begin(), data.runs.end(),
                       [poses](const SequenceRun& run) { return !(run.*poses).empty(); });
  };
  std::vector<script::KeyEntry> key;
  if (any(&SequenceRun::ground_truth)) key.push_back({kGroundTruthStyle, "ground truth"});
  for (const Estimate& e : kEstimates) {
    if (any(e.poses)) key.push_back({EstimateStyle(e), e.name});
  }
  return key;
}

// A tick step of 1, 2 or 5 times a power of ten, at least `least`.
double NiceStep(double least) {
  const double decade = std::pow(10.0, std::floor(std::log10(least)));
  for (double factor : {1.0, 2.0, 5.0}) {
    if (factor * decade >= least) return factor * decade;
  }
  return 10.0 * decade;
}

// Axis ranges with the same metres per inch on x and z that fill a plot area of w x h inches
// around the extent, with 5 % room, and the same tick step on both at least 0.45 in apart (room
// for a 4-character label).
std::string EqualScaleAxes(const Extent& e, double w_in, double h_in) {
  const double m_per_in =
      std::max({(e.x_hi - e.x_lo) / w_in, (e.z_hi - e.z_lo) / h_in, 1e-3}) * 1.05;
  const double x = (e.x_lo + e.x_hi) / 2, z = (e.z_lo + e.z_hi) / 2;
  const std::string step = Num(NiceStep(0.45 * m_per_in));
  return "set xrange [" + Num(x - m_per_in * w_in / 2) + ":" + Num(x + m_per_in * w_in / 2) +
         "]\nset yrange [" + Num(z - m_per_in * h_in / 2) + ":" + Num(z + m_per_in * h_in / 2) +
         "]\nset xtics " + step + "\nset ytics " + step + "\n";
}

// ---------------------------------------------------------------------------------------------
// APE per frame.

// Position error of every frame after the SE(3) Umeyama alignment (design.md, "Metrics").
StatusOr<std::vector<double>> FrameErrors(const Trajectory& gt, const Trajectory& est) {
  StatusOr<PositionAlignment> a = AlignPositions(gt, est, Alignment::kSe3);
  if (!a.ok()) return a.status();
  std::vector<double> errors(gt.size());
  for (size_t i = 0; i < gt.size(); ++i) {
    const Eigen::Vector3d aligned = a->scale * (a->R_gt_est * est[i].translation()) + a->t_gt_est;
    errors[i] = (gt[i].translation() - aligned).norm();
  }
  return errors;
}

StatusOr<std::string> ApePanel(const SequenceRun& run, DataTable* table) {
  std::string plots;
  for (const Estimate& e : kEstimates) {
    if (!Scorable(run, e)) continue;
    if (Status status = CheckCounts(run, e, "ape"); !status.ok()) return status;
    StatusOr<std::vector<double>> errors = FrameErrors(run.ground_truth, run.*e.poses);
    if (!errors.ok()) {
      return Status::Error("figure 'ape': sequence " + run.sequence + " " + e.name + ": " +
                           errors.message());
    }
    double sum_sq = 0.0;
    std::vector<Row> rows;
    for (size_t i = 0; i < errors->size(); ++i) {
      sum_sq += (*errors)[i] * (*errors)[i];
      rows.push_back({run.sequence, std::string(script::SetName(run.holdout)), std::string(e.name),
                      double(i), (*errors)[i]});
    }
    char title[64];
    std::snprintf(title, sizeof title, "%s (RMSE %.3f m)", e.name, std::sqrt(sum_sq / rows.size()));
    plots += (plots.empty() ? "plot " : ", \\\n  ") + std::string("$ape index ") +
             std::to_string(table->blocks.size()) + " using 4:5 " + EstimateStyle(e) + " title " +
             Quote(title);
    table->blocks.push_back(std::move(rows));
  }
  if (plots.empty()) return std::string();
  return "set title " + Quote(PanelTitle(run)) + "\n" + plots + "\n";
}

// ---------------------------------------------------------------------------------------------
// KITTI errors, pooled per set.

struct Pooled {
  bool holdout = false;
  const Estimate* estimate = nullptr;
  std::string sequences;  // "04, 01"
  KittiErrors errors;
};

StatusOr<std::vector<Pooled>> PoolKittiErrors(const ReportData& data, const std::string& figure) {
  std::vector<Pooled> pooled;
  for (bool holdout : {false, true}) {
    for (const Estimate& e : kEstimates) {
      std::vector<TrajectoryPair> pairs;
      Pooled entry{holdout, &e, "", {}};
      for (const SequenceRun& run : data.runs) {
        if (run.holdout != holdout || !Scorable(run, e)) continue;
        if (Status status = CheckCounts(run, e, figure); !status.ok()) return status;
        pairs.push_back({run.ground_truth, run.*e.poses});
        entry.sequences += (entry.sequences.empty() ? "" : ", ") + run.sequence;
      }
      if (pairs.empty()) continue;
      StatusOr<KittiErrors> errors = ComputeKittiErrors(pairs);
      if (!errors.ok()) {
        return Status::Error("figure '" + figure + "': " + e.name + " on " + entry.sequences +
                             ": " + errors.message());
      }
      entry.errors = std::move(*errors);
      pooled.push_back(std::move(entry));
    }
  }
  return pooled;
}

// The rows of one pooled set against length or speed.
std::vector<Row> ErrorRows(const Pooled& p, bool speed) {
  std::vector<Row> rows;
  const std::string set(script::SetName(p.holdout)), estimate(p.estimate->name);
  if (!speed) {
    for (const LengthErrors& l : p.errors.per_length) {
      rows.push_back({set, estimate, l.length_m, double(l.segments), l.t_err_pct, l.r_err_deg_per_m});
    }
    return rows;
  }
  for (const SpeedErrors& v : p.errors.per_speed) {
    const double high = v.speed_mps + kKittiSpeedBinMps;
    rows.push_back({set, estimate, v.speed_mps, high, 3.6 * (v.speed_mps + high) / 2,
                    double(v.segments), v.t_err_pct, v.r_err_deg_per_m});
  }
  return rows;
}

// Fitness sets solid with filled points, holdout sets dashed with open ones; stock and tuned by colour.
std::string PooledStyle(const Pooled& p) {
  return std::string("with linespoints ") + (p.holdout ? "dt 2 pt 6" : "dt 1 pt 7") + " ps 0.5 " +
         Colour(p.estimate->colour);
}
std::string PooledTitle(const Pooled& p) {
  return std::string(p.estimate->name) + ", " + std::string(script::SetName(p.holdout)) + " (" +
         p.sequences + ")";
}

std::string ErrorsPanel(const std::vector<std::pair<int, const Pooled*>>& series, int x, int y,
                        const std::string& table) {
  std::string plots;
  for (const auto& [block, p] : series) {
    plots += (plots.empty() ? "plot " : ", \\\n  ") + ("$" + table) + " index " +
             std::to_string(block) + " using " + std::to_string(x) + ":" + std::to_string(y) + " " +
             PooledStyle(*p);
  }
  return plots + "\n";
}

// The x axis from 0 to a round number past the longest segment length or the fastest speed bin,
// so that a few bins are not spread over the whole width.
std::string ErrorsXAxis(const std::vector<std::pair<int, const Pooled*>>& series, bool speed) {
  double last = 0.0;
  for (const auto& [block, p] : series) {
    for (const SpeedErrors& v : p->errors.per_speed) {
      if (speed) last = std::max(last, 3.6 * (v.speed_mps + kKittiSpeedBinMps));
    }
    for (const LengthErrors& l : p->errors.per_length) {
      if (!speed) last = std::max(last, l.length_m + 100.0);
    }
  }
  const double step = speed ? 10.0 : 100.0;
  return "set xlabel " + Quote(speed ? "speed [km/h]" : "path length [m]") + "\nset xrange [0:" +
         Num(std::ceil(last / step) * step) + "]\n" + (speed ? "" : "set xtics 100\n");
}

// The table of the pooled sets against length or speed; `series` gets each non-empty set's block.
DataTable ErrorsTable(const std::string& name, const std::vector<Pooled>& pooled, bool speed,
                      std::vector<std::pair<int, const Pooled*>>* series) {
  DataTable table{name, {"set", "estimate"}, {}};
  if (speed) {
    for (const char* c : {"speed_low_mps", "speed_high_mps", "speed_kmh"}) table.columns.push_back(c);
  } else {
    table.columns.push_back("length_m");
  }
  for (const char* c : {"segments", "t_err_pct", "r_err_deg_per_m"}) table.columns.push_back(c);
  for (const Pooled& p : pooled) {
    std::vector<Row> rows = ErrorRows(p, speed);
    if (rows.empty()) continue;
    series->push_back({int(table.blocks.size()), &p});
    table.blocks.push_back(std::move(rows));
  }
  return table;
}

StatusOr<FigureSpec> ErrorsFigure(const ReportData& data, bool speed) {
  const std::string name = speed ? "errors_speed" : "errors_length";
  const std::string title = speed ? "KITTI errors against speed" : "KITTI errors against length";
  StatusOr<std::vector<Pooled>> pooled = PoolKittiErrors(data, name);
  if (!pooled.ok()) return pooled.status();
  std::vector<std::pair<int, const Pooled*>> series;
  DataTable table = ErrorsTable(name, *pooled, speed, &series);
  if (series.empty()) {
    return script::Missing(name, title, pooled->empty()
                                            ? "no estimate has a ground truth to compare with"
                                            : "no sequence is long enough for a 100 m segment");
  }
  script::Panels panels{2, 1, {}};
  for (const auto& [block, p] : series) panels.key.push_back({PooledStyle(*p), PooledTitle(*p)});
  FigureSpec figure;
  figure.name = name;
  figure.title = title;
  figure.width_in = script::kColumnIn;
  figure.height_in = script::PanelsHeightIn(panels, figure.width_in, 1.45);
  figure.tables.push_back(std::move(table));
  const int x = speed ? 5 : 3, first_error = speed ? 7 : 5;
  figure.script = std::string(script::kBeginPanels) + "set grid lc rgb \"#eeeeee\"\n" +
                  ErrorsXAxis(series, speed) + "set yrange [0:*]\nset offsets 0, 0, graph 0.08, 0\n" +
                  script::PanelStart(figure, panels, 0, "t_err [%]") + "set title \"translation\"\n" +
                  ErrorsPanel(series, x, first_error, name) +
                  script::PanelStart(figure, panels, 1, "r_err [deg/m]") + "set title \"rotation\"\n" +
                  ErrorsPanel(series, x, first_error + 1, name) + script::EndPanels(figure, panels);
  figure.caption = std::string("KITTI devkit translation and rotation errors of the segments of ") +
                   (speed ? "each " + Num(kKittiSpeedBinMps) + " m/s speed bin (at 10 Hz), plotted at the bin centre"
                          : "each length 100, 200, ..., 800 m") +
                   ", mean over the segments of the fitness sequences and, separately, of the "
                   "holdout sequences; stock against tuned.";
  return figure;
}

}  // namespace

StatusOr<FigureSpec> TrajectoriesFigure(const ReportData& data) {
  DataTable table{"trajectories", {"sequence", "set", "estimate", "frame", "x_m", "y_m", "z_m"}, {}};
  std::vector<TopView> views;
  for (const SequenceRun& run : data.runs) {
    TopView view = TrajectoryPanel(run, &table);
    if (!view.plots.empty()) views.push_back(std::move(view));
  }
  if (views.empty()) {
    return script::Missing("trajectories", "Trajectories", "no trajectories are stored");
  }
  script::Panels panels = RunPanels(int(views.size()));
  panels.key = TrajectoriesKey(data);
  FigureSpec figure;
  figure.name = "trajectories";
  figure.title = "Trajectories";
  figure.width_in = RunsWidthIn(panels);
  // Square plot areas: as wide as a panel's share of the width allows.
  const double side_in = figure.width_in / panels.cols - script::kLeftIn - script::kRightIn;
  figure.height_in = script::PanelsHeightIn(panels, figure.width_in, side_in);
  figure.tables.push_back(std::move(table));
  figure.caption = "Top view of the ground truth and the stock and tuned estimates in the frame "
                   "of camera 0 at frame 0 (x right, z forward, metres, equal scales), unaligned.";
  figure.script = std::string(script::kBeginPanels) +
                  "set grid lc rgb \"#eeeeee\"\nset xlabel \"x [m]\"\n";
  const auto [w_in, h_in] = script::PlotAreaIn(figure, panels);
  for (size_t i = 0; i < views.size(); ++i) {
    figure.script += script::PanelStart(figure, panels, int(i), "z [m]") +
                     EqualScaleAxes(views[i].extent, w_in, h_in) + views[i].plots;
  }
  figure.script += script::EndPanels(figure, panels);
  return figure;
}

StatusOr<FigureSpec> ApeFigure(const ReportData& data) {
  DataTable table{"ape", {"sequence", "set", "estimate", "frame", "error_m"}, {}};
  std::vector<std::string> panels_text;
  for (const SequenceRun& run : data.runs) {
    StatusOr<std::string> panel = ApePanel(run, &table);
    if (!panel.ok()) return panel.status();
    if (!panel->empty()) panels_text.push_back(std::move(*panel));
  }
  if (panels_text.empty()) {
    return script::Missing("ape", "Position error per frame",
                           "no estimate has a ground truth to compare with");
  }
  const script::Panels panels = RunPanels(int(panels_text.size()));
  FigureSpec figure;
  figure.name = "ape";
  figure.title = "Position error per frame";
  figure.width_in = RunsWidthIn(panels);
  figure.height_in = script::PanelsHeightIn(panels, figure.width_in, 1.5);
  figure.tables.push_back(std::move(table));
  figure.caption = "Position error of every frame after the SE(3) Umeyama alignment of the "
                   "estimate onto the ground truth (evo_ape -a), stock against tuned; the legend "
                   "gives each RMSE (the APE of the table).";
  // Each panel has its own legend (its RMSEs), in room kept free above the curves.
  figure.script = std::string(script::kBeginPanels) +
                  "set grid lc rgb \"#eeeeee\"\nset key top left samplen 2\n"
                  "set autoscale xfix\nset xlabel \"frame\"\nset yrange [0:*]\n"
                  "set offsets 0, 0, graph 0.35, 0\n";
  for (size_t i = 0; i < panels_text.size(); ++i) {
    figure.script += script::PanelStart(figure, panels, int(i), "position error [m]") + panels_text[i];
  }
  figure.script += script::EndPanels(figure, panels);
  return figure;
}

StatusOr<FigureSpec> ErrorsLengthFigure(const ReportData& data) { return ErrorsFigure(data, false); }
StatusOr<FigureSpec> ErrorsSpeedFigure(const ReportData& data) { return ErrorsFigure(data, true); }

}  // namespace galimo::report
