#include "coordinator/service/job_spec.hpp"

#include <algorithm>
#include <cmath>
#include <regex>
#include <set>

#include <yaml-cpp/yaml.h>

#include "proto/wire.hpp"

namespace galimo {
namespace {

const std::set<std::string> kTopKeys = {"name", "dataset", "sequences", "holdout", "metric", "report",
                                        "fitness", "ga", "evaluation"};
// The YAML keys of a section: the field names of its options table (YAML keys equal field names)
// but `without`, plus the keys the section reads itself.
template <class O>
std::set<std::string> KeysOf(std::initializer_list<const char*> extra, std::string_view without = {}) {
  std::set<std::string> keys(extra.begin(), extra.end());
  const O defaults;
  options::ForEachField(defaults, [&](std::string_view name, const auto&, const options::Range&) {
    if (name != without) keys.emplace(name);
  });
  return keys;
}

const std::set<std::string> kGaKeys = KeysOf<GaOptions>({"decoding", "seeds"}, "seed_chromosomes");
const std::set<std::string> kEvaluationKeys = KeysOf<EvaluationOptions>({});
const std::set<std::string> kReportKeys = KeysOf<ReportOptions>({});

// Collects problems while reading one file.
class Reader {
 public:
  std::vector<std::string> errors;

  void Problem(const std::string& key, const std::string& what) {
    errors.push_back(key + ": " + what);
  }

  void CheckKeys(const YAML::Node& map, const std::set<std::string>& known,
                 const std::string& prefix) {
    for (const auto& item : map) {
      const std::string key = item.first.Scalar();
      if (!known.count(key)) Problem(prefix + key, "unknown key");
    }
  }

  template <class T>
  void Scalar(const YAML::Node& map, const std::string& key, const std::string& path, T* out) {
    const YAML::Node node = map[key];
    if (!node) return;
    try {
      if (!node.IsScalar()) throw YAML::Exception(node.Mark(), "not a scalar");
      *out = node.as<T>();
    } catch (const YAML::Exception&) {
      Problem(path, "expected type " + TypeName<T>() + ", got '" + Text(node) + "'");
    }
  }

  // Every numeric field of `options` that the map names, by its table name.
  template <class O>
  void NumericFields(const YAML::Node& map, const std::string& prefix, O* options) {
    options::ForEachField(*options, [&](std::string_view name, auto& value, const options::Range&) {
      using T = std::remove_cvref_t<decltype(value)>;
      if constexpr (std::is_arithmetic_v<T>) Scalar(map, std::string(name), prefix + std::string(name), &value);
    });
  }

  // The problems of options::Check on `options`, under "<prefix>".
  template <class O>
  void Validate(const O& options, std::string_view prefix) {
    options::Check root;
    options::Check check = root.Nested(prefix);
    check.Fields(options);
    errors.insert(errors.end(), root.problems().begin(), root.problems().end());
  }

  std::vector<std::string> StringList(const YAML::Node& map, const std::string& key) {
    std::vector<std::string> out;
    const YAML::Node node = map[key];
    if (!node) return out;
    if (!node.IsSequence()) {
      Problem(key, "expected a list of strings");
      return out;
    }
    for (const YAML::Node& item : node) {
      if (!item.IsScalar() || item.Scalar().empty()) {
        Problem(key, "every entry must be a non-empty string");
        continue;
      }
      out.push_back(item.Scalar());
    }
    return out;
  }

 private:
  template <class T>
  static std::string TypeName() {
    if constexpr (std::is_same_v<T, std::string>) return "string";
    if constexpr (std::is_integral_v<T>) return "integer";
    return "number";
  }
  static std::string Text(const YAML::Node& node) {
    if (node.IsScalar()) return node.Scalar();
    return node.IsSequence() ? "<list>" : "<map>";
  }
};

void ReadTop(Reader& r, const YAML::Node& root, JobSpec& spec) {
  r.Scalar(root, "name", "name", &spec.name);
  r.Scalar(root, "dataset", "dataset", &spec.dataset);
  spec.sequences = r.StringList(root, "sequences");
  spec.holdout = r.StringList(root, "holdout");
  r.Scalar(root, "metric", "metric", &spec.metric);
  std::string fitness = std::string(ToString(spec.fitness));
  r.Scalar(root, "fitness", "fitness", &fitness);
  const StatusOr<FitnessKind> kind = ParseFitnessKind(fitness);
  if (kind.ok()) spec.fitness = *kind; else r.Problem("fitness", kind.message());
}

void CheckTop(Reader& r, const JobSpec& spec) {
  static const std::regex kNamePattern("[A-Za-z0-9_.-]{1,64}");
  if (spec.name.empty()) r.Problem("name", "required");
  else if (!std::regex_match(spec.name, kNamePattern)) {
    r.Problem("name", "must match [A-Za-z0-9_.-]{1,64}");
  }
  if (spec.dataset.empty()) r.Problem("dataset", "required");
  if (spec.sequences.empty()) r.Problem("sequences", "required: at least one sequence");
  const std::set<std::string> fitness_set(spec.sequences.begin(), spec.sequences.end());
  if (fitness_set.size() != spec.sequences.size()) r.Problem("sequences", "has duplicates");
  const std::set<std::string> holdout_set(spec.holdout.begin(), spec.holdout.end());
  if (holdout_set.size() != spec.holdout.size()) r.Problem("holdout", "has duplicates");
  for (const std::string& s : spec.holdout) {
    if (fitness_set.count(s)) r.Problem("holdout", "sequence " + s + " is also a fitness sequence");
  }
  if (!wire::IsKnownMetric(spec.metric)) {
    r.Problem("metric", "unknown metric '" + spec.metric + "' (expected kitti_t_err or ape_rmse)");
  }
}

void ReadSeeds(Reader& r, const YAML::Node& ga, JobSpec& spec) {
  const std::vector<std::string> seeds = r.StringList(ga, "seeds");
  for (const std::string& text : seeds) {
    if (text == "stock") {
      if (spec.decoding != Decoding::kScaled) {
        r.Problem("ga.seeds", "'stock' needs decoding: scaled (the stock chromosome comes from the "
                              "scaled encoder; its bits mean other values under reference)");
      }
      spec.ga.seed_chromosomes.push_back(StockChromosome());
      continue;
    }
    const StatusOr<Chromosome> chromosome = Chromosome::Parse(text);
    if (chromosome.ok()) spec.ga.seed_chromosomes.push_back(*chromosome);
    else r.Problem("ga.seeds", "'" + text + "': " + chromosome.message());
  }
}

void ReadGa(Reader& r, const YAML::Node& ga, JobSpec& spec) {
  r.CheckKeys(ga, kGaKeys, "ga.");
  GaOptions& o = spec.ga;
  r.NumericFields(ga, "ga.", &o);
  std::string mode = "generational", decoding = "scaled";
  r.Scalar(ga, "mode", "ga.mode", &mode);
  const StatusOr<GaMode> parsed_mode = ParseGaMode(mode);
  if (parsed_mode.ok()) o.mode = *parsed_mode; else r.Problem("ga.mode", parsed_mode.message());
  r.Scalar(ga, "decoding", "ga.decoding", &decoding);
  const StatusOr<Decoding> parsed = ParseDecoding(decoding);
  if (parsed.ok()) spec.decoding = *parsed; else r.Problem("ga.decoding", parsed.message());
  ReadSeeds(r, ga, spec);
}

void ReadEvaluation(Reader& r, const YAML::Node& node, EvaluationOptions& e) {
  r.CheckKeys(node, kEvaluationKeys, "evaluation.");
  r.NumericFields(node, "evaluation.", &e);
}

void ReadSection(Reader& r, const YAML::Node& root, const std::string& key,
                 const std::function<void(const YAML::Node&)>& read) {
  const YAML::Node node = root[key];
  if (!node) return;
  if (!node.IsMap()) {
    r.Problem(key, "expected a map");
    return;
  }
  read(node);
}

}  // namespace

Chromosome StockChromosome() { return EncodeNearest(LimoParams{}); }

JobSpecParse ParseJobSpec(std::string_view yaml_text) {
  JobSpecParse out;
  Reader r;
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    out.errors.push_back("YAML syntax: " + std::string(e.what()));
    return out;
  }
  if (!root.IsMap()) {
    out.errors.push_back("the job file must be a YAML map (name:, dataset:, sequences:, ...)");
    return out;
  }
  JobSpec spec;
  r.CheckKeys(root, kTopKeys, "");
  ReadTop(r, root, spec);
  CheckTop(r, spec);
  ReadSection(r, root, "ga", [&](const YAML::Node& n) { ReadGa(r, n, spec); });
  r.Validate(spec.ga, "ga");
  ReadSection(r, root, "evaluation",
              [&](const YAML::Node& n) { ReadEvaluation(r, n, spec.evaluation); });
  r.Validate(spec.evaluation, "evaluation");
  ReadSection(r, root, "report", [&](const YAML::Node& n) {
    r.CheckKeys(n, kReportKeys, "report.");
    r.NumericFields(n, "report.", &spec.report);
  });
  r.Validate(spec.report, "report");
  if (spec.report.holdout_every > 0 && spec.holdout.empty()) {
    r.Problem("report.holdout_every", "needs holdout sequences");
  }
  out.errors = std::move(r.errors);
  if (out.errors.empty()) out.spec = std::move(spec);
  return out;
}

}  // namespace galimo
