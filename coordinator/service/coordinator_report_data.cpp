// What a report draws beyond the results (ResultsRequest.with_report): the population of every
// generation, the overfitting curve, the sensitivity sweeps, the stored trajectories of best and
// stock, and when each evaluation finished where (docs/design.md, "The report").

#include <algorithm>

#include "coordinator/service/coordinator_impl.hpp"

namespace galimo {
namespace {

using nlohmann::json;

json ParamsArray(const LimoParams& params) {
  json values = json::array();
  for (const ParamSpec& spec : kParamTable) values.push_back(spec.get(params));
  return values;
}

}  // namespace

// The fitness of `params` over `sequences` by the job's formula, or null while any is unknown.
json Coordinator::Impl::FitnessJson(const Job& job, const LimoParams& params,
                                    const std::vector<std::string>& sequences) const {
  std::vector<std::optional<double>> values;
  for (const std::string& sequence : sequences) {
    std::optional<StoredEvaluation> known = Known(job, params, sequence);
    if (!known) return nullptr;
    values.push_back(job.MetricOf(*known));
  }
  return job.FitnessOf(values);
}

StatusOr<json> Coordinator::Impl::PopulationJson(const Job& job) const {
  StatusOr<std::vector<GenerationRow>> rows = store_->LoadGenerations(job.row().id);
  if (!rows.ok()) return rows.status();
  json out = json::array();
  for (const GenerationRow& row : *rows) {
    StatusOr<GaState> state = ParseGaState(row.ga_state);
    if (!state.ok()) return Status::Error("generation " + std::to_string(row.generation) + ": " + state.message());
    json params = json::array();
    for (const Chromosome& c : state->pending) params.push_back(ParamsArray(Decode(c, job.spec().decoding)));
    out.push_back({{"generation", row.generation}, {"params", params},
                   {"fitness", json::parse(row.fitness_json)}});
  }
  return out;
}

// The best so far after each generation the job evaluated on the holdout (every
// ReportOptions::holdout_every generations, and the last one through the final step).
json Coordinator::Impl::HoldoutCurveJson(const Job& job) const {
  json out = json::array();
  if (job.spec().holdout.empty()) return out;
  const std::vector<GenerationSummary>& history = job.ga().history();
  std::optional<GenerationSummary> best;
  for (const GenerationSummary& s : history) {
    if (!best || s.best_fitness > best->best_fitness) best = s;
    const LimoParams params = Decode(best->best_chromosome, job.spec().decoding);
    json errors = json::object();
    bool any = false;
    for (const std::string& sequence : job.spec().holdout) {
      std::optional<StoredEvaluation> known = Known(job, params, sequence);
      const std::optional<double> metric = known ? job.MetricOf(*known) : std::nullopt;
      errors[sequence] = metric ? json(*metric) : json(nullptr);
      any = any || known.has_value();
    }
    if (!any) continue;
    out.push_back({{"generation", s.generation},
                   {"fitness", FitnessJson(job, params, job.spec().holdout)},
                   {"errors", errors}});
  }
  return out;
}

json Coordinator::Impl::SensitivityJson(const Job& job) const {
  json out = json::array();
  const int points = job.spec().report.sensitivity_points;
  const std::optional<GenerationSummary> best = job.BestEver();
  if (points == 0 || !best) return out;
  const std::pair<const char*, LimoParams> around[] = {
      {"best", Decode(best->best_chromosome, job.spec().decoding)}, {"stock", LimoParams{}}};
  for (const auto& [name, params] : around) {
    for (int param = 0; param < kNumParams; ++param) {
      json values = json::array(), fitness = json::array();
      for (const double value : SweepValues(param, points)) {
        values.push_back(value);
        fitness.push_back(FitnessJson(job, WithValue(params, param, value), job.spec().sequences));
      }
      out.push_back({{"around", name}, {"param", std::string(kParamTable[param].name)},
                     {"values", values}, {"fitness", fitness}});
    }
  }
  return out;
}

// Poses of best and stock on every sequence, as stored with their final evaluations (Z85 text
// of wire::PackPoses; null where none is stored).
StatusOr<json> Coordinator::Impl::TrajectoriesJson(const Job& job) const {
  json out = json::array();
  if (!job.pins()) return out;
  const std::optional<GenerationSummary> best = job.BestEver();
  auto load = [&](const LimoParams& params, const std::string& sequence,
                  std::string* ground_truth) -> StatusOr<json> {
    const EvaluationKey key{FormatValues(params), job.pins()->fingerprints.at(sequence), sequence,
                            job.spec().metric, job.pins()->pipeline_hash};
    StatusOr<std::optional<StoredTrajectory>> stored = store_->LoadTrajectory(key);
    if (!stored.ok()) return stored.status();
    if (!*stored) return json(nullptr);
    StatusOr<Trajectory> poses = wire::UnpackPoses((*stored)->poses);
    StatusOr<Trajectory> truth = wire::UnpackPoses((*stored)->ground_truth);
    if (!poses.ok() || !truth.ok()) return Status::Error("stored trajectory of " + sequence + " is damaged");
    if (ground_truth->empty()) *ground_truth = wire::PosesToText(*truth);
    return json(wire::PosesToText(*poses));
  };
  for (const std::string& sequence : job.AllSequences()) {
    std::string ground_truth;
    StatusOr<json> stock = load(LimoParams{}, sequence, &ground_truth);
    if (!stock.ok()) return stock.status();
    StatusOr<json> tuned = best ? load(Decode(best->best_chromosome, job.spec().decoding), sequence,
                                       &ground_truth)
                                : StatusOr<json>(json(nullptr));
    if (!tuned.ok()) return tuned.status();
    const bool holdout = std::count(job.spec().holdout.begin(), job.spec().holdout.end(), sequence) > 0;
    out.push_back({{"sequence", sequence}, {"holdout", holdout},
                   {"ground_truth", ground_truth.empty() ? json(nullptr) : json(ground_truth)},
                   {"stock", *stock}, {"tuned", *tuned}});
  }
  return out;
}

StatusOr<json> Coordinator::Impl::ReportJson(const Job& job,
                                             const std::vector<TaskResultRow>& results) const {
  json report;
  StatusOr<json> population = PopulationJson(job);
  if (!population.ok()) return population.status();
  report["population"] = std::move(*population);
  report["holdout_curve"] = HoldoutCurveJson(job);
  report["sensitivity"] = SensitivityJson(job);
  StatusOr<json> trajectories = TrajectoriesJson(job);
  if (!trajectories.ok()) return trajectories.status();
  report["trajectories"] = std::move(*trajectories);
  json timings = json::array();
  for (const TaskResultRow& r : results) {
    if (r.source != "evaluated" || r.evaluation.finished_unix_s <= 0.0) continue;
    timings.push_back({{"worker", r.evaluation.worker_id},
                       {"finished_unix_s", r.evaluation.finished_unix_s},
                       {"total_s", r.evaluation.total_s}});
  }
  report["timings"] = std::move(timings);
  report["params"] = json::array();
  for (const ParamSpec& spec : kParamTable) report["params"].push_back(std::string(spec.name));
  return report;
}

}  // namespace galimo
