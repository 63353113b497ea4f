#pragma once
// Helpers of the report tests: a synthetic job with known trajectories, a minimal XML parser for
// the SVGs, and a CSV reader.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/metrics/odometry_metrics.hpp"
#include "common/params/limo_params.hpp"
#include "cli/report/report_data.hpp"

namespace galimo::report::testing {

// ---------------------------------------------------------------------------------------------
// A synthetic job.

// A drive on the ground plane: 1.2 m per frame (12 m/s at 10 Hz) along a gently weaving heading;
// KITTI poses (camera y down, so the heading turns about y).
inline Trajectory WeavingPath(int frames, double weave) {
  Trajectory poses;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < frames; ++i) {
    const double yaw = weave * std::sin(i / 60.0);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
    T.translation() = p;
    poses.push_back(T);
    p += T.linear() * Eigen::Vector3d(0, 0, 1.2);
  }
  return poses;
}

// The same poses with every position scaled by `scale` and then the whole trajectory turned by
// `yaw_rad` about camera y (a constant SE(3) change: the KITTI metric sees only the scale).
inline Trajectory Distorted(const Trajectory& gt, double scale, double yaw_rad) {
  Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
  turn.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Trajectory est;
  for (Eigen::Isometry3d T : gt) {
    T.translation() *= scale;
    est.push_back(turn * T);
  }
  return est;
}

inline Errors ErrorsOf(const Trajectory& gt, const Trajectory& est) {
  const StatusOr<KittiErrors> kitti = ComputeKittiErrors(gt, est);
  const StatusOr<double> ape = ComputeApeRmse(gt, est);
  return {kitti->t_err_pct, kitti->r_err_deg_per_m, *ape};
}

inline SequenceRun Run(const std::string& sequence, bool holdout, int frames, double weave) {
  SequenceRun run;
  run.sequence = sequence;
  run.holdout = holdout;
  run.ground_truth = WeavingPath(frames, weave);
  run.stock = Distorted(run.ground_truth, 1.03, 0.0);
  run.tuned = Distorted(run.ground_truth, 1.01, 0.05);
  run.stock_errors = ErrorsOf(run.ground_truth, run.stock);
  run.tuned_errors = ErrorsOf(run.ground_truth, run.tuned);
  return run;
}

// Values with long binary expansions (1/3, 1/7, ...), so only exact printing reads them back.
inline LimoParams Individual(int generation, int i) {
  LimoParams p;
  p.outlier_rejection_quantile = std::fmod(0.37 * i + 0.11 * generation + 1.0 / 3.0, 1.0);
  p.max_number_landmarks_near_bin = (37 * i + 11 * generation) % 1000;
  p.max_number_landmarks_middle_bin = (53 * i + 7 * generation + 400) % 1000;
  p.max_number_landmarks_far_bin = (71 * i + 3 * generation + 100) % 1000;
  p.shrubbery_weight = std::fmod(0.13 * i + 1.0 / 7.0 + 0.05 * generation, 1.0);
  return p;
}

// Generation `g` of a population of `population`; with population 0 only the summary (best,
// mean, worst of a notional 8 individuals) is kept, as a job that does not store its population.
inline Generation MakeGeneration(int g, int population) {
  const int n = population > 0 ? population : 8;
  std::vector<double> fitness;
  for (int i = 0; i < n; ++i) {
    fitness.push_back(0.4 + 0.02 * g + 0.1 / (3.0 + i) + (i == n / 2 ? 0.05 : 0.0));
  }
  Generation gen;
  gen.generation = g;
  gen.best_fitness = *std::max_element(fitness.begin(), fitness.end());
  gen.worst_fitness = *std::min_element(fitness.begin(), fitness.end());
  double sum = 0.0;
  for (double f : fitness) sum += f;
  gen.mean_fitness = sum / n;
  for (int i = 0; i < population; ++i) gen.population.push_back(Individual(g, i));
  if (population > 0) gen.fitness = std::move(fitness);
  gen.best_chromosome = std::string(55, g % 2 ? '1' : '0');
  if (g % 2 == 0) gen.holdout_fitness = 0.35 + 0.01 * g + 1.0 / 3000.0;
  gen.holdout_errors = {{"00", 1.0 / (gen.holdout_fitness ? *gen.holdout_fitness : 1.0)}};
  return gen;
}

// One parameter swept around `around`'s value; entry 3 not evaluated.
inline SensitivityCurve Sweep(const std::string& around, int param, const LimoParams& centre,
                              int points) {
  const ParamSpec& spec = kParamTable[param];
  SensitivityCurve curve{around, param, {}, {}};
  for (int k = 0; k < points; ++k) {
    const double v = spec.min + (spec.max - spec.min) * k / (points - 1);
    const double x = (v - spec.get(centre)) / (spec.max - spec.min);
    curve.values.push_back(v);
    curve.fitness.push_back(k == 3 ? std::nullopt : std::optional<double>(0.6 - 0.3 * x * x + 1e-3 / 3));
  }
  return curve;
}

struct SyntheticSize {
  int generations = 6;
  int population = 8;
  int frames = 420;  // 504 m: 100-400 m segments
  int sweep_points = 11;
  int workers = 2;
};

inline ReportData Synthetic(const SyntheticSize& size = {}) {
  ReportData data;
  data.job_id = "job-0007";
  data.name = "synthetic <test> & co";
  data.state = "done";
  data.metric = "kitti_t_err";
  data.fitness_kind = "inverse_mean_error";
  data.sequences = {"04"};
  data.holdout = {"00"};
  data.generations = size.generations;
  data.stock_fitness = 0.45 + 1.0 / 300.0;
  for (int g = 0; g < size.generations; ++g) data.history.push_back(MakeGeneration(g, size.population));
  const Generation& last = data.history.back();
  data.best_fitness = last.best_fitness;
  data.best_chromosome = last.best_chromosome;
  data.best_params = last.population[size.population / 2];
  data.runs = {Run("04", false, size.frames, 0.5), Run("00", true, size.frames, 0.8)};
  for (int p = 0; p < kNumParams; ++p) {
    data.sensitivity.push_back(Sweep("best", p, data.best_params, size.sweep_points));
  }
  data.sensitivity.push_back(Sweep("stock", 0, LimoParams{}, size.sweep_points));
  data.sensitivity.push_back(Sweep("stock", 4, LimoParams{}, size.sweep_points));
  const int tasks = size.generations * size.population * 2;
  for (int k = 0; k < tasks; ++k) {
    const double total = 0.8 + 0.1 * (k % 5) + 1.0 / 7.0;
    data.timings.push_back({"worker-" + std::to_string(k % size.workers),
                            1.7e9 + 1.0 / 3.0 + 1.1 * (k / size.workers) + total, total});
  }
  return data;
}

// ---------------------------------------------------------------------------------------------
// A minimal XML parser: enough to say an SVG is well formed and to walk its elements.

struct Element {
  std::string name;
  std::map<std::string, std::string> attributes;
  std::vector<std::unique_ptr<Element>> children;
  std::string text;  // character data directly inside, entities decoded

  // Every descendant (not this) named `tag`, in document order.
  void Collect(const std::string& tag, std::vector<const Element*>* out) const {
    for (const auto& child : children) {
      if (child->name == tag) out->push_back(child.get());
      child->Collect(tag, out);
    }
  }
  const Element* FindById(const std::string& id) const {
    auto it = attributes.find("id");
    if (it != attributes.end() && it->second == id) return this;
    for (const auto& child : children) {
      if (const Element* found = child->FindById(id)) return found;
    }
    return nullptr;
  }
  // The text of this element and its descendants.
  std::string AllText() const {
    std::string all = text;
    for (const auto& child : children) all += child->AllText();
    return all;
  }
};

class XmlParser {
 public:
  explicit XmlParser(const std::string& text) : s_(text) {}

  // The root element, or nullptr with error() saying where the text is not well formed.
  std::unique_ptr<Element> Parse() {
    SkipProlog();
    auto root = ParseElement();
    if (!root) return nullptr;
    SkipMisc();
    if (pos_ != s_.size()) return Fail("content after the root element");
    return root;
  }
  const std::string& error() const { return error_; }

 private:
  std::unique_ptr<Element> Fail(const std::string& why) {
    if (error_.empty()) error_ = why + " at offset " + std::to_string(pos_);
    return nullptr;
  }
  bool StartsWith(const char* prefix) const { return s_.compare(pos_, std::strlen(prefix), prefix) == 0; }
  void SkipSpace() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  bool SkipPast(const char* end) {
    const size_t at = s_.find(end, pos_);
    if (at == std::string::npos) return false;
    pos_ = at + std::strlen(end);
    return true;
  }
  void SkipMisc() {
    for (;;) {
      SkipSpace();
      if (StartsWith("<?")) { SkipPast("?>"); continue; }
      if (StartsWith("<!--")) { SkipPast("-->"); continue; }
      return;
    }
  }
  void SkipProlog() {
    SkipMisc();
    if (StartsWith("<!DOCTYPE")) SkipPast(">");
    SkipMisc();
  }
  std::string Name() {
    const size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) ||
                                std::strchr("_:-.", s_[pos_]))) {
      ++pos_;
    }
    return s_.substr(start, pos_ - start);
  }
  // Appends decoded character data up to `stop` (not included); false on a bad entity or '<'.
  bool CharData(char stop, std::string* out) {
    while (pos_ < s_.size() && s_[pos_] != stop) {
      if (s_[pos_] == '<') return false;
      if (s_[pos_] != '&') { *out += s_[pos_++]; continue; }
      const size_t end = s_.find(';', pos_);
      if (end == std::string::npos) return false;
      const std::string entity = s_.substr(pos_ + 1, end - pos_ - 1);
      static const std::map<std::string, char> kNamed = {
          {"lt", '<'}, {"gt", '>'}, {"amp", '&'}, {"quot", '"'}, {"apos", '\''}};
      if (auto it = kNamed.find(entity); it != kNamed.end()) {
        *out += it->second;
      } else if (entity.size() > 1 && entity[0] == '#') {
        *out += '?';  // a character reference; its value does not matter here
      } else {
        return false;
      }
      pos_ = end + 1;
    }
    return true;
  }
  bool Attributes(Element* e) {
    for (;;) {
      SkipSpace();
      if (pos_ >= s_.size() || s_[pos_] == '>' || s_[pos_] == '/') return true;
      const std::string name = Name();
      SkipSpace();
      if (name.empty() || pos_ >= s_.size() || s_[pos_] != '=') return false;
      ++pos_;
      SkipSpace();
      if (pos_ >= s_.size() || (s_[pos_] != '"' && s_[pos_] != '\'')) return false;
      const char quote = s_[pos_++];
      std::string value;
      if (!CharData(quote, &value) || pos_ >= s_.size()) return false;
      ++pos_;
      if (!e->attributes.emplace(name, value).second) return false;  // duplicate attribute
    }
  }
  std::unique_ptr<Element> ParseElement() {
    if (!StartsWith("<")) return Fail("expected an element");
    ++pos_;
    auto e = std::make_unique<Element>();
    e->name = Name();
    if (e->name.empty() || !Attributes(e.get())) return Fail("bad start tag <" + e->name);
    if (StartsWith("/>")) { pos_ += 2; return e; }
    if (!StartsWith(">")) return Fail("unterminated start tag <" + e->name);
    ++pos_;
    return Content(std::move(e));
  }
  std::unique_ptr<Element> Content(std::unique_ptr<Element> e) {
    for (;;) {
      if (!CharData('<', &e->text)) return Fail("bad character data in <" + e->name + ">");
      if (pos_ >= s_.size()) return Fail("<" + e->name + "> is not closed");
      if (StartsWith("<!--")) { if (!SkipPast("-->")) return Fail("open comment"); continue; }
      if (StartsWith("<![CDATA[")) {
        const size_t start = pos_ + 9;
        if (!SkipPast("]]>")) return Fail("open CDATA");
        e->text += s_.substr(start, pos_ - 3 - start);
        continue;
      }
      if (StartsWith("</")) {
        pos_ += 2;
        const std::string name = Name();
        SkipSpace();
        if (name != e->name || !StartsWith(">")) return Fail("</" + name + "> closes <" + e->name + ">");
        ++pos_;
        return e;
      }
      auto child = ParseElement();
      if (!child) return nullptr;
      e->children.push_back(std::move(child));
    }
  }

  const std::string& s_;
  size_t pos_ = 0;
  std::string error_;
};

// ---------------------------------------------------------------------------------------------
// Where gnuplot's SVG texts are. gnuplot writes each text as
//   <g transform="translate(x,y)[ rotate(-90)]" font-size="s" text-anchor="start|middle|end">
//     <text>...</text></g>
// with (x, y) on the baseline. The box is an estimate a little larger than the glyphs: 0.5 em a
// character (the sans-serif fonts a browser picks for Helvetica average 0.46 em on these labels),
// from 0.75 em above the baseline to 0.25 em below.

struct TextBox {
  std::string text;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

inline TextBox BoxOf(const std::string& text, const std::map<std::string, std::string>& g) {
  double x = 0, y = 0;
  const std::string transform = g.count("transform") ? g.at("transform") : "";
  std::sscanf(transform.c_str(), "translate(%lf,%lf)", &x, &y);
  const double size = g.count("font-size") ? std::atof(g.at("font-size").c_str()) : 10.0;
  const std::string anchor = g.count("text-anchor") ? g.at("text-anchor") : "start";
  const double length = 0.5 * size * double(text.size());
  const double along0 = anchor == "end" ? -length : anchor == "middle" ? -length / 2 : 0.0;
  const double across0 = -0.75 * size, across1 = 0.25 * size;
  if (transform.find("rotate") == std::string::npos) {
    return {text, x + along0, y + across0, x + along0 + length, y + across1};
  }
  // Turned a quarter counter-clockwise: the text runs upwards, its top to the left.
  return {text, x + across0, y - along0 - length, x + across1, y - along0};
}

// Every <text> with its box, in document order.
inline void CollectTextBoxes(const Element& e, std::vector<TextBox>* out) {
  for (const auto& child : e.children) {
    if (child->name == "text") {
      const std::string text = child->AllText();
      if (text.find_first_not_of(' ') != std::string::npos) out->push_back(BoxOf(text, e.attributes));
    }
    CollectTextBoxes(*child, out);
  }
}

inline bool Overlap(const TextBox& a, const TextBox& b) {
  return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
}

// ---------------------------------------------------------------------------------------------
// CSV (RFC 4180 quoting).

inline std::vector<std::vector<std::string>> ReadCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows(1);
  std::string field;
  bool quoted = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') { field += '"'; ++i; }
      else if (c == '"') quoted = false;
      else field += c;
      continue;
    }
    if (c == '"') { quoted = true; }
    else if (c == ',') { rows.back().push_back(field); field.clear(); }
    else if (c == '\n') { rows.back().push_back(field); field.clear(); rows.emplace_back(); }
    else { field += c; }
  }
  if (rows.back().empty() && field.empty()) rows.pop_back();
  return rows;
}

// Whether the CSV field reads back as exactly `value` (same bits).
inline bool SameDouble(const std::string& field, double value) {
  char* end = nullptr;
  const double read = std::strtod(field.c_str(), &end);
  return end != field.c_str() && *end == '\0' && std::memcmp(&read, &value, sizeof value) == 0;
}

}  // namespace galimo::report::testing
