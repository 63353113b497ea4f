#include "cli/report/report_writer.hpp"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>

#include "common/params/limo_params.hpp"

namespace galimo::report {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Text.

std::string Html(std::string_view text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

// A value for a table cell: 4 significant digits, "–" when missing.
std::string Value(const std::optional<double>& value, const char* format = "%.4g") {
  return value && std::isfinite(*value) ? Format(format, *value) : "&ndash;";
}

// The shortest text that reads back as `value`.
std::string Exact(double value) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, value).ptr;
  return std::string(buffer, end);
}

// A parameter value with as many decimals as the parameter's step ("0.363" for step 0.001, "203"
// for step 1), as the GA's grid has it; data/parameters.csv keeps the exact value.
std::string StepValue(const ParamSpec& spec, double value) {
  const int decimals = std::max(0, int(std::ceil(-std::log10(spec.step) - 1e-9)));
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

std::string Join(const std::vector<std::string>& items, std::string_view none) {
  if (items.empty()) return std::string(none);
  std::string text;
  for (const std::string& item : items) text += (text.empty() ? "" : ", ") + item;
  return text;
}

std::string RowOf(const std::string& key, const std::string& value_html) {
  return "<tr><th>" + Html(key) + "</th><td>" + value_html + "</td></tr>\n";
}

// ---------------------------------------------------------------------------------------------
// Sections.

std::string MetricText(const std::string& metric) {
  if (metric == "kitti_t_err") return "kitti_t_err (KITTI devkit translation error t_err [%])";
  if (metric == "ape_rmse") return "ape_rmse (SE(3)-aligned APE RMSE [m], the seed code's)";
  return metric;
}

// Wall time from the first task's start to the last one's end, and the evaluations' sum.
std::string TimingText(const ReportData& data) {
  if (data.timings.empty()) return "&ndash;";
  double t0 = INFINITY, t1 = -INFINITY, busy = 0.0;
  std::set<std::string> workers;
  for (const TaskTiming& t : data.timings) {
    t0 = std::min(t0, t.finished_unix_s - t.total_s);
    t1 = std::max(t1, t.finished_unix_s);
    busy += t.total_s;
    workers.insert(t.worker);
  }
  return std::to_string(data.timings.size()) + " evaluations on " + std::to_string(workers.size()) +
         " workers; " + Format("%.1f", t1 - t0) + " s wall clock, " + Format("%.1f", busy) +
         " s of evaluation";
}

std::string SummarySection(const ReportData& data) {
  std::string best = Value(data.best_fitness, "%.6g");
  if (data.best_fitness && data.stock_fitness && *data.stock_fitness > 0) {
    best += Format(" (%+.1f %% against stock)", 100.0 * (*data.best_fitness / *data.stock_fitness - 1));
  }
  std::string s = "<h2>Job</h2>\n<table class=\"summary\">\n";
  s += RowOf("job", Html(data.job_id)) + RowOf("name", Html(data.name)) + RowOf("state", Html(data.state));
  s += RowOf("metric", Html(MetricText(data.metric))) + RowOf("fitness", Html(data.fitness_kind));
  s += RowOf("fitness sequences", Html(Join(data.sequences, "none")));
  s += RowOf("holdout sequences", Html(Join(data.holdout, "none")));
  s += RowOf("generations", std::to_string(data.history.size()) +
                                (data.generations > 0 ? " of " + std::to_string(data.generations) : ""));
  s += RowOf("stock fitness", Value(data.stock_fitness, "%.6g")) + RowOf("best fitness", best);
  s += RowOf("best chromosome", "<code>" + Html(data.best_chromosome.empty() ? "-" : data.best_chromosome) + "</code>");
  s += RowOf("evaluations", TimingText(data));
  return s + "</table>\n";
}

// "0.651 (-35.3 %)": the tuned value and its change against stock (lower errors are better).
std::string TunedCell(const std::optional<double>& stock, const std::optional<double>& tuned) {
  std::string cell = Value(tuned);
  if (stock && tuned && std::isfinite(*stock) && std::isfinite(*tuned) && *stock != 0) {
    cell += Format(" <span class=\"change\">(%+.1f %%)</span>", 100.0 * (*tuned / *stock - 1));
  }
  return cell;
}

std::string ResultsSection(const ReportData& data) {
  std::string s = "<h2>Stock against tuned</h2>\n";
  if (data.runs.empty()) return s + "<p class=\"note\">No per-sequence results are stored.</p>\n";
  s += "<table class=\"results\">\n<thead><tr><th rowspan=\"2\">sequence</th><th rowspan=\"2\">set</th>"
       "<th colspan=\"2\">t_err [%]</th><th colspan=\"2\">r_err [deg/m]</th><th colspan=\"2\">APE "
       "[m]</th></tr>\n<tr><th>stock</th><th>tuned</th><th>stock</th><th>tuned</th><th>stock</th>"
       "<th>tuned</th></tr></thead>\n<tbody>\n";
  for (const SequenceRun& run : data.runs) {
    const Errors& a = run.stock_errors;
    const Errors& b = run.tuned_errors;
    s += "<tr><td>" + Html(run.sequence) + "</td><td>" + (run.holdout ? "holdout" : "fitness") +
         "</td><td>" + Value(a.t_err_pct) + "</td><td>" + TunedCell(a.t_err_pct, b.t_err_pct) +
         "</td><td>" + Value(a.r_err_deg_per_m) + "</td><td>" +
         TunedCell(a.r_err_deg_per_m, b.r_err_deg_per_m) + "</td><td>" + Value(a.ape_rmse_m) +
         "</td><td>" + TunedCell(a.ape_rmse_m, b.ape_rmse_m) + "</td></tr>\n";
  }
  return s + "</tbody></table>\n<p class=\"hint\">t_err and r_err: KITTI devkit metric (mean "
             "over 100-800 m segments); APE: RMSE of the positions after SE(3) alignment. In "
             "brackets: the tuned value's change against stock.</p>\n";
}

std::string ParamsSection(const ReportData& data) {
  const bool best_known = data.best_fitness.has_value() || !data.best_chromosome.empty();
  std::string s = "<h2>Parameters</h2>\n<table class=\"params\">\n<thead><tr><th>parameter</th>"
                  "<th>range</th><th>stock</th><th>best</th><th>meaning</th></tr></thead>\n<tbody>\n";
  for (const ParamSpec& spec : kParamTable) {
    s += "<tr><td><code>" + Html(spec.name) + "</code></td><td>[" + Exact(spec.min) + ", " +
         Exact(spec.max) + "], step " + Exact(spec.step) + "</td><td>" + StepValue(spec, spec.stock) +
         "</td><td>" + (best_known ? StepValue(spec, spec.get(data.best_params)) : "&ndash;") + "</td><td>" +
         Html(spec.description) + "</td></tr>\n";
  }
  return s + "</tbody></table>\n";
}

std::string FigureSection(const FigureSpec& figure, const std::string& svg, int number) {
  const std::string n = Html(figure.name);
  std::string links = "<a href=\"figures/" + n + ".pdf\">PDF</a> &middot; <a href=\"figures/" + n +
                      ".svg\">SVG</a>";
  for (const DataTable& table : figure.tables) {
    links += " &middot; <a href=\"data/" + Html(table.name) + ".csv\">" + Html(table.name) + ".csv</a>";
  }
  const char* width = figure.width_in > 4 ? "page" : "column";
  return "<figure id=\"figure-" + n + "\" class=\"" + width + "\">\n" + InlineSvg(svg, figure.name + "-") +
         "\n<figcaption><b>Figure " + std::to_string(number) + ": " + Html(figure.title) + ".</b> " +
         Html(figure.caption) + " <span class=\"files\">" + links + "</span></figcaption>\n</figure>\n";
}

std::string NoteOf(const FigureSpec& figure) {
  return "<p class=\"note\" id=\"note-" + Html(figure.name) + "\">Figure &ldquo;" +
         Html(figure.title) + "&rdquo; (" + Html(figure.name) + ") left out: " +
         Html(figure.missing) + ".</p>\n";
}

constexpr std::string_view kCss = R"(
body { font-family: Helvetica, Arial, sans-serif; font-size: 15px; line-height: 1.4; color: #222;
       max-width: 1040px; margin: 1.5em auto; padding: 0 1em; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { font-size: 1.25em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.5em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
table.results td:nth-child(n+3) { text-align: right; font-variant-numeric: tabular-nums; }
thead th { background: #f3f3f3; } table.summary th { background: #f8f8f8; font-weight: normal; }
.change, .hint, .files { color: #666; font-size: 0.9em; } .note { color: #8a5a00; }
figure { margin: 1.5em 0; } figure.column { max-width: 560px; } figure.page { max-width: 1040px; }
figure svg { width: 100%; height: auto; display: block; }
figcaption { margin-top: 0.4em; }
)";

// ---------------------------------------------------------------------------------------------
// Files.

Status WriteFile(const fs::path& path, std::string_view bytes) {
  const fs::path temporary = path.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.close();
    if (!out) return Status::Error("cannot write " + temporary.string());
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) return Status::Error("cannot rename " + temporary.string() + " to " + path.string() + ": " + ec.message());
  return Status::Ok();
}

struct Rendered {
  std::vector<FigureSpec> figures;
  std::vector<std::string> svgs, pdfs;  // empty for a figure without data
};

StatusOr<Rendered> RenderAll(const ReportData& data, const RenderOptions& options) {
  StatusOr<std::vector<FigureSpec>> figures = ReportFigures(data);
  if (!figures.ok()) return figures.status();
  Rendered r{std::move(*figures), {}, {}};
  for (const FigureSpec& figure : r.figures) {
    r.svgs.emplace_back();
    r.pdfs.emplace_back();
    if (!figure.available()) continue;
    for (auto [format, out] : {std::pair{ChartFormat::kSvg, &r.svgs.back()},
                               std::pair{ChartFormat::kPdf, &r.pdfs.back()}}) {
      StatusOr<std::string> bytes = RenderFigure(figure, format, options);
      if (!bytes.ok()) return bytes.status();
      *out = std::move(*bytes);
    }
  }
  return r;
}

// Removes what an earlier report left of this figure: data/<name>.csv and data/<name>_*.csv that
// are not among its tables now, and its SVG and PDF when it has no data.
void RemoveStale(const fs::path& dir, const FigureSpec& figure) {
  std::error_code ec;
  if (!figure.available()) {
    for (const char* ext : {".svg", ".pdf"}) fs::remove(dir / "figures" / (figure.name + ext), ec);
  }
  std::set<std::string> current;
  for (const DataTable& table : figure.tables) current.insert(table.name + ".csv");
  for (const auto& entry : fs::directory_iterator(dir / "data", ec)) {
    const std::string file = entry.path().filename().string();
    const bool ours = file == figure.name + ".csv" ||
                      (file.rfind(figure.name + "_", 0) == 0 && entry.path().extension() == ".csv");
    if (ours && !current.count(file)) fs::remove(entry.path(), ec);
  }
}

// Writes one figure's SVG, PDF and CSVs (nothing for a figure without data).
Status WriteFigureFiles(const fs::path& dir, const FigureSpec& figure, const std::string& svg,
                        const std::string& pdf) {
  RemoveStale(dir, figure);
  if (!figure.available()) return Status::Ok();
  const fs::path stem = dir / "figures" / figure.name;
  if (Status s = WriteFile(stem.string() + ".svg", svg); !s.ok()) return s;
  if (Status s = WriteFile(stem.string() + ".pdf", pdf); !s.ok()) return s;
  for (const DataTable& table : figure.tables) {
    if (Status s = WriteFile(dir / "data" / (table.name + ".csv"), CsvText(table)); !s.ok()) return s;
  }
  return Status::Ok();
}

}  // namespace

std::string InlineSvg(const std::string& svg, const std::string& prefix) {
  const size_t start = svg.find("<svg");
  std::string out = svg.substr(start == std::string::npos ? 0 : start);
  // Ids and the references to them, in both quote styles gnuplot writes.
  for (std::string_view pattern : {" id=\"", " id='", "href=\"#", "href='#", "url(#"}) {
    const std::string replacement = std::string(pattern) + prefix;
    for (size_t at = out.find(pattern); at != std::string::npos;
         at = out.find(pattern, at + replacement.size())) {
      out.replace(at, pattern.size(), replacement);
    }
  }
  while (!out.empty() && std::isspace(static_cast<unsigned char>(out.back()))) out.pop_back();
  return out;
}

std::string ReportHtml(const ReportData& data, const std::vector<FigureSpec>& figures,
                       const std::vector<std::string>& svgs) {
  const std::string title = "Tuning report: " + (data.name.empty() ? data.job_id : data.name);
  std::string s = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                  "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
                  Html(title) + "</title>\n<style>" + std::string(kCss) + "</style>\n</head>\n<body>\n";
  s += "<h1>" + Html(title) + "</h1>\n<p class=\"hint\">galimo: a genetic algorithm tuning the five "
       "backend parameters of LIMO (lidar-monocular visual odometry).</p>\n";
  s += SummarySection(data) + ResultsSection(data) + ParamsSection(data) + "<h2>Figures</h2>\n";
  int number = 0;
  for (size_t i = 0; i < figures.size(); ++i) {
    s += figures[i].available() ? FigureSection(figures[i], svgs[i], ++number) : NoteOf(figures[i]);
  }
  return s + "</body>\n</html>\n";
}

Status WriteReport(const ReportData& data, const fs::path& dir, const RenderOptions& options) {
  StatusOr<Rendered> rendered = RenderAll(data, options);
  if (!rendered.ok()) return rendered.status();
  std::error_code ec;
  for (const char* sub : {"figures", "data"}) {
    fs::create_directories(dir / sub, ec);
    if (ec) return Status::Error("cannot create " + (dir / sub).string() + ": " + ec.message());
  }
  for (size_t i = 0; i < rendered->figures.size(); ++i) {
    Status status = WriteFigureFiles(dir, rendered->figures[i], rendered->svgs[i], rendered->pdfs[i]);
    if (!status.ok()) return status;
  }
  return WriteFile(dir / "index.html", ReportHtml(data, rendered->figures, rendered->svgs));
}

}  // namespace galimo::report
