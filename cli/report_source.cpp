#include "cli/report_source.hpp"

#include <algorithm>

#include "common/params/limo_params.hpp"
#include "proto/wire.hpp"

namespace galimo::cli {
namespace {

using nlohmann::json;

std::optional<double> OptionalNumber(const json& v) {
  if (v.is_number()) return v.get<double>();
  return std::nullopt;
}

LimoParams ParamsFromArray(const json& values) {
  LimoParams params;
  for (int i = 0; i < kNumParams && i < static_cast<int>(values.size()); ++i) {
    kParamTable[i].set(params, values[i].get<double>());
  }
  return params;
}

LimoParams ParamsFromObject(const json& object) {
  LimoParams params;
  for (const ParamSpec& spec : kParamTable) {
    if (object.contains(spec.name)) spec.set(params, object[std::string(spec.name)].get<double>());
  }
  return params;
}

report::Errors ErrorsOf(const json& evaluation) {
  if (!evaluation.is_object()) return {};
  return {OptionalNumber(evaluation["t_err_pct"]), OptionalNumber(evaluation["r_err_deg_per_m"]),
          OptionalNumber(evaluation["ape_rmse_m"])};
}

void ReadHistory(const json& doc, report::ReportData* data) {
  for (const json& h : doc.at("history")) {
    report::Generation g;
    g.generation = h.at("generation").get<int>();
    g.best_fitness = h.at("best_fitness").get<double>();
    g.mean_fitness = h.at("mean_fitness").get<double>();
    g.worst_fitness = g.mean_fitness;  // until the details say
    g.best_chromosome = h.at("best_chromosome").get<std::string>();
    data->history.push_back(std::move(g));
  }
  for (const json& d : doc.value("generation_details", json::array())) {
    for (report::Generation& g : data->history) {
      if (g.generation == d.at("generation").get<int>()) {
        g.worst_fitness = OptionalNumber(d.at("worst_fitness")).value_or(g.mean_fitness);
      }
    }
  }
}

report::Generation* FindGeneration(report::ReportData* data, int generation) {
  for (report::Generation& g : data->history) {
    if (g.generation == generation) return &g;
  }
  return nullptr;
}

void ReadPopulation(const json& report, report::ReportData* data) {
  for (const json& p : report.at("population")) {
    report::Generation* g = FindGeneration(data, p.at("generation").get<int>());
    if (!g) continue;  // a generation still pending
    for (const json& values : p.at("params")) g->population.push_back(ParamsFromArray(values));
    g->fitness = p.at("fitness").get<std::vector<double>>();
  }
  for (const json& h : report.at("holdout_curve")) {
    report::Generation* g = FindGeneration(data, h.at("generation").get<int>());
    if (!g) continue;
    g->holdout_fitness = OptionalNumber(h.at("fitness"));
    for (const auto& [sequence, error] : h.at("errors").items()) {
      g->holdout_errors.emplace_back(sequence, OptionalNumber(error));
    }
  }
}

StatusOr<Trajectory> PosesOf(const json& text, const std::string& what) {
  if (text.is_null()) return Trajectory{};
  StatusOr<Trajectory> poses = wire::PosesFromText(text.get<std::string>());
  if (!poses.ok()) return Status::Error(what + ": " + poses.message());
  return poses;
}

Status ReadRuns(const json& doc, report::ReportData* data) {
  for (const json& t : doc.at("report").at("trajectories")) {
    report::SequenceRun run;
    run.sequence = t.at("sequence").get<std::string>();
    run.holdout = t.at("holdout").get<bool>();
    for (auto [key, out] : {std::pair{"ground_truth", &run.ground_truth},
                            std::pair{"stock", &run.stock}, std::pair{"tuned", &run.tuned}}) {
      StatusOr<Trajectory> poses = PosesOf(t.at(key), "trajectory " + std::string(key) + " of " + run.sequence);
      if (!poses.ok()) return poses.status();
      *out = std::move(*poses);
    }
    const json& best = run.holdout ? doc.at("holdout").at("best") : doc.at("best").value("errors", json());
    const json& stock = run.holdout ? doc.at("holdout").at("stock") : doc.at("stock").at("errors");
    if (best.is_object() && best.contains(run.sequence)) run.tuned_errors = ErrorsOf(best[run.sequence]);
    if (stock.is_object() && stock.contains(run.sequence)) run.stock_errors = ErrorsOf(stock[run.sequence]);
    data->runs.push_back(std::move(run));
  }
  return Status::Ok();
}

void ReadSensitivity(const json& report, report::ReportData* data) {
  for (const json& s : report.at("sensitivity")) {
    report::SensitivityCurve curve;
    curve.around = s.at("around").get<std::string>();
    const std::string name = s.at("param").get<std::string>();
    curve.param = static_cast<int>(std::find_if(kParamTable.begin(), kParamTable.end(),
                                                [&](const ParamSpec& p) { return p.name == name; }) -
                                   kParamTable.begin());
    if (curve.param >= kNumParams) continue;  // a parameter this build does not know
    curve.values = s.at("values").get<std::vector<double>>();
    for (const json& f : s.at("fitness")) curve.fitness.push_back(OptionalNumber(f));
    data->sensitivity.push_back(std::move(curve));
  }
  for (const json& t : report.at("timings")) {
    data->timings.push_back({t.at("worker").get<std::string>(), t.at("finished_unix_s").get<double>(),
                             t.at("total_s").get<double>()});
  }
}

void ReadSummary(const json& doc, report::ReportData* data) {
  data->job_id = doc.at("job").get<std::string>();
  data->name = doc.at("name").get<std::string>();
  data->state = doc.at("state").get<std::string>();
  data->metric = doc.at("metric").get<std::string>();
  data->fitness_kind = doc.at("fitness").get<std::string>();
  data->sequences = doc.at("sequences").get<std::vector<std::string>>();
  data->holdout = doc.at("holdout_sequences").get<std::vector<std::string>>();
  data->generations = doc.at("generations").get<int>();
  data->stock_fitness = OptionalNumber(doc.at("stock").at("fitness"));
  if (const json& best = doc.at("best"); best.is_object()) {
    data->best_fitness = OptionalNumber(best.at("fitness"));
    data->best_chromosome = best.at("chromosome").get<std::string>();
    data->best_params = ParamsFromObject(best.at("params"));
  }
}

}  // namespace

StatusOr<report::ReportData> ReportDataFromResults(const json& doc) {
  report::ReportData data;
  try {
    ReadSummary(doc, &data);
    ReadHistory(doc, &data);
    if (doc.contains("report")) {
      ReadPopulation(doc.at("report"), &data);
      if (Status runs = ReadRuns(doc, &data); !runs.ok()) return runs;
      ReadSensitivity(doc.at("report"), &data);
    }
  } catch (const json::exception& e) {
    return Status::Error(std::string("the coordinator's results document: ") + e.what());
  }
  return data;
}

}  // namespace galimo::cli
