// The coordinator's answers to control clients: status, results, workers (JSON documents whose
// keys the CLI documents), and the dispatch of control requests.

#include <algorithm>
#include <cmath>

#include <spdlog/spdlog.h>

#include "coordinator/service/coordinator_impl.hpp"

namespace galimo {
namespace {

using nlohmann::json;

json ParamsJson(const LimoParams& params) {
  json out;
  for (const ParamSpec& spec : kParamTable) {
    const double v = spec.get(params);
    if (spec.integer) out[std::string(spec.name)] = static_cast<int>(v);
    else out[std::string(spec.name)] = v;
  }
  return out;
}

json OptionalJson(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json EvaluationJson(const StoredEvaluation& e) {
  const EvaluationResult& r = e.result;
  const char* status = r.status == EvaluationStatus::kOk ? "ok" : "failed";
  return {{"status", status},          {"message", r.message},
          {"frames", r.frames},        {"segments", r.segments},
          {"t_err_pct", OptionalJson(r.t_err_pct)},
          {"r_err_deg_per_m", OptionalJson(r.r_err_deg_per_m)},
          {"ape_rmse_m", OptionalJson(r.ape_rmse_m)},
          {"keyframes", r.keyframes},  {"prior_fallbacks", r.prior_fallbacks},
          {"frontend_s", r.frontend_s}, {"backend_s", r.backend_s},
          {"total_s", e.total_s},      {"worker", e.worker_id}};
}

// Submit, cancel and resume change jobs: with keys only admin clients may; read-only clients may
// ask (status, results, workers). Without keys the control socket is loopback only (or
// --insecure), and every client may do everything.
bool Mutates(const wire::ControlRequest& request) {
  switch (request.request_case()) {
    case wire::ControlRequest::kSubmit:
    case wire::ControlRequest::kCancel:
    case wire::ControlRequest::kResume: return true;
    default: return false;
  }
}

}  // namespace

wire::ControlReply Coordinator::Impl::HandleControl(const wire::ControlRequest& request,
                                                    const std::string& user_id) {
  wire::ControlReply reply;
  if (options_.uses_keys() && Mutates(request) && RoleOf(user_id) != "admin") {
    ++stats_.control_refused;
    spdlog::warn("refused a {} request from read-only client {}",
                 request.request_case() == wire::ControlRequest::kSubmit ? "submit" : "job-changing",
                 KeyNameOf(user_id));
    reply.add_errors("key '" + KeyNameOf(user_id) +
                     "' may only read: submit, cancel and resume need an admin key");
    return reply;
  }
  auto find = [this, &reply](const std::string& id) -> Job* {
    try {
      std::size_t used = 0;
      auto it = jobs_.find(std::stoll(id, &used));
      if (used == id.size() && it != jobs_.end()) return it->second.get();
    } catch (const std::exception&) {
    }
    reply.add_errors("no job '" + id + "'");
    return nullptr;
  };
  switch (request.request_case()) {
    case wire::ControlRequest::kSubmit: return Submit(request.submit());
    case wire::ControlRequest::kCancel: return Cancel(request.cancel());
    case wire::ControlRequest::kResume: return Resume(request.resume());
    case wire::ControlRequest::kWorkers:
      reply.set_json(WorkersJson().dump(-1, ' ', false, json::error_handler_t::replace));
      break;
    case wire::ControlRequest::kStatus:
      if (request.status().job_id().empty()) {
        json all = {{"jobs", json::array()}, {"workers", workers_.size()}, {"service", ServiceJson()}};
        for (const auto& [id, job] : jobs_) all["jobs"].push_back(StatusJson(*job));
        reply.set_json(all.dump(-1, ' ', false, json::error_handler_t::replace));
      } else if (Job* job = find(request.status().job_id())) {
        reply.set_json(StatusJson(*job).dump(-1, ' ', false, json::error_handler_t::replace));
      }
      break;
    case wire::ControlRequest::kResults:
      if (Job* job = find(request.results().job_id())) {
        StatusOr<std::string> text = ResultsText(*job, request.results().with_evaluations(),
                                                 request.results().with_report());
        if (!text.ok()) reply.add_errors("job " + request.results().job_id() + ": " + text.message());
        else reply.set_json(std::move(*text));
      }
      break;
    default: reply.add_errors("unknown request"); break;
  }
  reply.set_ok(reply.errors_size() == 0);
  return reply;
}

json Coordinator::Impl::StatusJson(const Job& job) const {
  const JobRow& row = job.row();
  const int done_generations = static_cast<int>(job.ga().history().size());
  json tasks = {{"done", job.done_count()}, {"running", job.running_count()},
                {"queued", job.queued_count()}};
  std::optional<GenerationSummary> best = job.BestEver();
  // Rate over the last minute of completions; ETA from the tasks left in this and later steps.
  const auto now = Clock::now();
  const auto& recent = const_cast<Job&>(job).recent_completions();
  const auto first = std::find_if(recent.begin(), recent.end(), [now](Clock::time_point t) {
    return now - t < std::chrono::seconds(60);
  });
  const auto in_window = static_cast<double>(std::distance(first, recent.end()));
  const double window_s =
      first == recent.end() ? 0.0 : std::chrono::duration<double>(now - *first).count();
  const double rate = window_s > 0.0 ? in_window / window_s : 0.0;
  const double per_generation = double(job.spec().ga.population) * job.spec().sequences.size();
  const double left = job.queued_count() + job.running_count() +
                      std::max(0, row.generations - done_generations - 1) * per_generation;
  int workers = 0;
  for (const auto& [rid, worker] : workers_) {
    auto e = worker.eligible.find(row.id);
    if (e != worker.eligible.end() && e->second) ++workers;
  }
  return {{"job", job.id()},
          {"name", row.name},
          {"state", row.state},
          {"generation", done_generations},
          {"generations", row.generations},
          {"phase", job.phase() == JobPhase::kFinal ? "final"
                    : job.phase() == JobPhase::kGa   ? "ga"
                                                     : "stopped"},
          {"tasks", tasks},
          {"best_fitness", best ? json(best->best_fitness) : json(nullptr)},
          {"mean_fitness", best ? json(job.ga().history().back().mean_fitness) : json(nullptr)},
          {"workers", workers},
          {"rate_tasks_per_s", rate},
          {"eta_s", job.running() && rate > 0.0 ? json(left / rate) : json(nullptr)},
          {"message", row.message.empty() ? WaitingReason(job) : row.message}};
}

// Why a running job with queued tasks gets none evaluated, for `status` ("" when it does).
std::string Coordinator::Impl::WaitingReason(const Job& job) const {
  if (!job.running() || !job.has_queued()) return "";
  if (!job.pins()) return "waiting for a worker that holds dataset " + job.spec().dataset;
  const auto now = Clock::now();
  if (now < dispatch_after_) return "waiting for busy workers to reconnect after the restart";
  std::string quarantined;
  int eligible = 0;
  for (const auto& [rid, worker] : workers_) {
    auto e = worker.eligible.find(job.row().id);
    if (e == worker.eligible.end() || !e->second) continue;
    ++eligible;
    if (!Quarantined(worker, now)) return "";
    quarantined += (quarantined.empty() ? "" : "; ") + worker.hello.worker_id() + ": " +
                   health_.at(worker.identity).reason;
  }
  if (eligible == 0) return "waiting: no connected worker can take its tasks";
  return "waiting: every eligible worker is quarantined (" + quarantined + ")";
}

json Coordinator::Impl::ServiceJson() const {
  return {{"tasks_dispatched", stats_.tasks_dispatched},
          {"results_accepted", stats_.results_accepted},
          {"late_results", stats_.late_results},
          {"refused_results", stats_.refused_results},
          {"machine_failures", stats_.machine_failures},
          {"adopted_tasks", stats_.adopted_tasks},
          {"handshakes_refused", stats_.handshakes_refused},
          {"control_refused", stats_.control_refused},
          {"messages_dropped", stats_.messages_dropped},
          {"latency_p50_ms", stats_.latency_ms.Percentile(0.50)},
          {"latency_p99_ms", stats_.latency_ms.Percentile(0.99)},
          {"authentication", options_.uses_keys() ? "curve" : "none"},
          {"uptime_s", std::chrono::duration<double>(Clock::now() - started_at_).count()}};
}

std::optional<StoredEvaluation> Coordinator::Impl::Known(const Job& job, const LimoParams& params,
                                                         const std::string& sequence) const {
  if (!job.pins()) return std::nullopt;
  const std::string params_key = FormatValues(params);
  auto own = own_.find(job.row().id);
  if (own != own_.end()) {
    auto mine = own->second.find(UnitKey(params_key, sequence));
    if (mine != own->second.end() && mine->second.not_ok) return mine->second.not_ok;
  }
  const EvaluationKey key{params_key, job.pins()->fingerprints.at(sequence), sequence,
                          job.spec().metric, job.pins()->pipeline_hash};
  auto cached = cache_.find(key.ToString());
  if (cached == cache_.end()) return std::nullopt;
  return cached->second;
}

json Coordinator::Impl::ErrorsJson(const Job& job, const LimoParams& params,
                                   const std::vector<std::string>& sequences,
                                   std::vector<std::optional<double>>* metric_values) const {
  json out = json::object();
  for (const std::string& sequence : sequences) {
    std::optional<StoredEvaluation> known = Known(job, params, sequence);
    out[sequence] = known ? EvaluationJson(*known) : json(nullptr);
    if (metric_values) metric_values->push_back(known ? job.MetricOf(*known) : std::nullopt);
  }
  return out;
}

// The evaluations are written as text row by row while the task results are read, never as one
// JSON tree: a job of 5,000 x 2 x 4 has 40,000 of them, and the tree took seconds of the event
// loop and three times the memory of the text.
StatusOr<std::string> Coordinator::Impl::ResultsText(const Job& job, bool with_evaluations, bool with_report) {
  const JobRow& row = job.row();
  json doc;
  doc["job"] = job.id();
  doc["name"] = row.name;
  doc["state"] = row.state;
  doc["generations_done"] = job.ga().history().size();
  std::int64_t unique = 0, failed = 0;
  std::string evaluations = "[";
  std::vector<TaskResultRow> results;  // kept only for the report
  const Status read = store_->ForEachTaskResult(row.id, [&](TaskResultRow&& r) {
    if (r.source == "evaluated") ++unique;
    if (r.evaluation.result.status != EvaluationStatus::kOk) ++failed;
    if (with_evaluations) {
      json e = EvaluationJson(r.evaluation);
      e["generation"] = r.generation;
      e["params"] = r.params;
      e["sequence"] = r.sequence;
      e["task"] = r.task_id;
      e["attempt"] = r.attempt;
      e["source"] = r.source;
      if (evaluations.size() > 1) evaluations += ',';
      evaluations += e.dump(-1, ' ', false, json::error_handler_t::replace);
    }
    if (with_report) results.push_back(std::move(r));
  });
  if (!read.ok()) return read;
  evaluations += ']';
  doc["evaluations"] = {{"unique", unique},
                        {"cache_hits", row.cache_hits + job.step_cache_hits()},
                        {"failed", failed},
                        {"retried", row.retried}};
  auto candidate = [&](const LimoParams& params, const std::string& chromosome) {
    std::vector<std::optional<double>> values;
    json c = {{"chromosome", chromosome}, {"params", ParamsJson(params)}};
    c["errors"] = ErrorsJson(job, params, job.spec().sequences, &values);
    const bool complete = std::all_of(c["errors"].begin(), c["errors"].end(),
                                      [](const json& e) { return !e.is_null(); });
    c["fitness"] = complete ? json(job.FitnessOf(values)) : json(nullptr);
    return c;
  };
  const std::optional<GenerationSummary> best = job.BestEver();
  const LimoParams best_params = best ? Decode(best->best_chromosome, job.spec().decoding) : LimoParams{};
  doc["best"] = best ? candidate(best_params, best->best_chromosome.ToString()) : json(nullptr);
  doc["stock"] = candidate(LimoParams{}, "");
  doc["holdout"] = {
      {"best", best ? ErrorsJson(job, best_params, job.spec().holdout, nullptr) : json(nullptr)},
      {"stock", ErrorsJson(job, LimoParams{}, job.spec().holdout, nullptr)}};
  doc["history"] = json::array();
  for (const GenerationSummary& s : job.ga().history()) {
    doc["history"].push_back({{"generation", s.generation},
                              {"best_fitness", s.best_fitness},
                              {"mean_fitness", s.mean_fitness},
                              {"best_chromosome", s.best_chromosome.ToString()}});
  }
  // Apart from the history (which equals any run's with the same seed): the worst fitness and
  // when each generation was committed.
  StatusOr<std::vector<GenerationRow>> generations = store_->LoadGenerations(row.id);
  if (!generations.ok()) return generations.status();
  doc["generation_details"] = json::array();
  for (const GenerationRow& g : *generations) {
    const json fitness = json::parse(g.fitness_json, nullptr, false);
    const bool listed = fitness.is_array() && !fitness.empty();
    doc["generation_details"].push_back(
        {{"generation", g.generation},
         {"worst_fitness", listed ? *std::min_element(fitness.begin(), fitness.end()) : json(nullptr)},
         {"finished_unix_s", g.finished_unix_s > 0.0 ? json(g.finished_unix_s) : json(nullptr)}});
  }
  doc["generations"] = row.generations;
  doc["metric"] = job.spec().metric;
  doc["fitness"] = std::string(ToString(job.spec().fitness));
  doc["sequences"] = job.spec().sequences;
  doc["holdout_sequences"] = job.spec().holdout;
  if (with_report) {
    StatusOr<json> report = ReportJson(job, results);
    if (!report.ok()) return report.status();
    doc["report"] = std::move(*report);
  }
  std::string text = doc.dump(-1, ' ', false, json::error_handler_t::replace);
  if (with_evaluations) {  // one more member of the (non-empty) object
    text.pop_back();
    text += ",\"all_evaluations\":";
    text += evaluations;
    text += '}';
  }
  return text;
}

// What each task in a worker's hand is: its job, sequence and step (generation, or -1 for the
// final evaluations).
json Coordinator::Impl::TaskDetailsJson(const WorkerInfo& worker) const {
  json out = json::array();
  for (const std::uint64_t id : worker.tasks) {
    auto task = tasks_.find(id);
    if (task == tasks_.end()) continue;
    auto job = jobs_.find(task->second.job_id);
    if (job == jobs_.end()) continue;
    const Unit* unit = job->second->FindUnit(task->second.unit_key);
    if (!unit) continue;
    out.push_back({{"task", id}, {"job", job->second->id()}, {"sequence", unit->sequence},
                   {"generation", job->second->step_generation()}});
  }
  return out;
}

json Coordinator::Impl::WorkersJson() const {
  json doc = {{"workers", json::array()}};
  const auto now = Clock::now();
  for (const auto& [rid, worker] : workers_) {
    json datasets = json::object();
    for (const auto& [name, sequences] : worker.datasets) {
      json seqs = json::object();
      for (const auto& [sequence, info] : sequences) {
        seqs[sequence] = {{"fingerprint", info.first}, {"frames", info.second}};
      }
      datasets[name] = seqs;
    }
    const auto health = health_.find(worker.identity);
    const bool quarantined = Quarantined(worker, now);
    doc["workers"].push_back(
        {{"id", worker.hello.worker_id()},
         {"key", KeyNameOf(worker.user_id)},
         {"evaluator", worker.hello.evaluator()},
         {"pipeline_hash", worker.hello.pipeline_hash()},
         {"version", worker.hello.software_version()},
         {"capacity", worker.hello.capacity()},
         {"state", quarantined       ? "quarantined"
                   : worker.stopping ? "stopping"
                   : !worker.ready   ? "joining"
                   : worker.tasks.empty() && worker.free_slots > 0 ? "idle" : "busy"},
         {"quarantine_reason", quarantined ? json(health->second.reason) : json(nullptr)},
         {"quarantine_left_s", quarantined ? json(std::chrono::duration<double>(
                                                     health->second.quarantined_until - now).count())
                                           : json(nullptr)},
         {"last_failure", health == health_.end() || health->second.reason.empty()
                              ? json(nullptr) : json(health->second.reason)},
         {"tasks", std::vector<std::uint64_t>(worker.tasks.begin(), worker.tasks.end())},
         {"task_details", TaskDetailsJson(worker)},
         {"progress", worker.progress},
         {"tasks_done", worker.tasks_done},
         {"last_seen_s", std::chrono::duration<double>(now - worker.last_seen).count()},
         {"connected_s", std::chrono::duration<double>(now - worker.connected_at).count()},
         {"datasets", datasets}});
  }
  return doc;
}

}  // namespace galimo
