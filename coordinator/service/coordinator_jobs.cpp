// The coordinator's jobs: loading (resume after a crash), pinning, advancing generations,
// submit / cancel / resume.

#include <chrono>

#include <spdlog/spdlog.h>

#include "coordinator/service/coordinator_impl.hpp"

namespace galimo {
namespace {

// The GA as it was right after generation `row` completed: restore the checkpoint taken while
// that generation was pending and tell it the stored fitness (the GA is deterministic, so this is
// the state an uninterrupted run had).
StatusOr<GaEngine> RestoreAfter(const GaOptions& options, const GenerationRow& row) {
  StatusOr<GaState> state = ParseGaState(row.ga_state);
  if (!state.ok()) return state.status();
  if (const Status fits = CheckGaState(options, *state); !fits.ok()) return fits;
  std::vector<double> fitness;
  try {
    fitness = nlohmann::json::parse(row.fitness_json).get<std::vector<double>>();
  } catch (const std::exception& e) {
    return Status::Error("generation " + std::to_string(row.generation) + " fitness: " + e.what());
  }
  if (fitness.size() != state->pending.size()) {
    return Status::Error("generation " + std::to_string(row.generation) +
                         ": fitness count differs from the population");
  }
  GaEngine ga = GaEngine::Restore(options, std::move(*state));
  ga.Tell(fitness);
  return ga;
}

StatusOr<GaEngine> RestoreJobGa(const GaOptions& options, const std::vector<GenerationRow>& rows) {
  if (rows.empty()) return GaEngine(options);
  return RestoreAfter(options, rows.back());
}

}  // namespace

Status Coordinator::Impl::LoadJobs() {
  StatusOr<std::map<std::string, StoredEvaluation>> cache = store_->LoadEvaluations();
  if (!cache.ok()) return cache.status();
  cache_ = {cache->begin(), cache->end()};
  StatusOr<std::set<std::string>> trajectories = store_->LoadTrajectoryKeys();
  if (!trajectories.ok()) return trajectories.status();
  trajectory_keys_ = std::move(*trajectories);
  StatusOr<std::vector<JobRow>> rows = store_->LoadJobs();
  if (!rows.ok()) return rows.status();
  for (const JobRow& row : *rows) {
    StatusOr<std::vector<TaskResultRow>> results = store_->LoadTaskResults(row.id);
    if (!results.ok()) return results.status();
    for (const TaskResultRow& r : *results) {
      OwnEntry& own = own_[row.id][UnitKey(r.params, r.sequence)];
      own.generation = r.generation;
      if (r.evaluation.result.status != EvaluationStatus::kOk) own.not_ok = r.evaluation;
    }
    StatusOr<std::vector<GenerationRow>> generations = store_->LoadGenerations(row.id);
    if (!generations.ok()) return generations.status();
    StatusOr<std::unique_ptr<Job>> job = LoadJob(row, *generations);
    if (!job.ok()) {  // e.g. its YAML no longer parses: the row stays as it is
      spdlog::error("job {} ({}) cannot be loaded: {}", row.id, row.name, job.message());
      continue;
    }
    Job& loaded = **job;
    jobs_[row.id] = std::move(*job);
    if (loaded.running()) {
      spdlog::info("job {} ({}) continues at generation {} of {}", row.id, row.name,
                   loaded.ga().generation(), row.generations);
    }
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<Job>> Coordinator::Impl::LoadJob(
    const JobRow& row, const std::vector<GenerationRow>& generations) {
  JobSpecParse parsed = ParseJobSpec(row.yaml);
  if (!parsed.spec) return Status::Error("stored YAML no longer parses: " + parsed.errors.front());
  JobSpec spec = std::move(*parsed.spec);
  spec.ga.generations = row.generations;
  StatusOr<GaEngine> ga = RestoreJobGa(spec.ga, generations);
  if (!ga.ok()) return ga.status();
  auto job = std::make_unique<Job>(row, std::move(spec), std::move(*ga));
  if (std::optional<JobPins> pins = JobPins::FromJson(row.pins_json)) job->set_pins(*pins);
  if (!job->running()) {
    job->Stop();
  } else if (job->pins()) {
    if (job->ga().done()) job->BuildFinalUnits(LookupFor(*job));
    else job->BuildGenerationUnits(LookupFor(*job));
  }
  return job;
}

// A final evaluation of best or stock is run again (with its trajectories) when the cache holds
// its errors but not its trajectories; a failed one has none to give.
bool Coordinator::Impl::MissesTrajectory(const Unit& unit, const std::string& key) const {
  if (!unit.with_poses || trajectory_keys_.count(key)) return false;
  auto cached = cache_.find(key);
  return cached == cache_.end() || cached->second.result.status == EvaluationStatus::kOk;
}

Job::Lookup Coordinator::Impl::LookupFor(Job& job) {
  return [this, &job](const Unit& unit, bool* hit) -> std::optional<StoredEvaluation> {
    const auto& own = own_[job.row().id];
    auto mine = own.find(unit.key);
    if (mine != own.end() && mine->second.not_ok) {
      *hit = mine->second.generation != job.step_generation();
      return mine->second.not_ok;
    }
    const std::string& key = unit.evaluation_key;
    auto cached = cache_.find(key);
    if (cached == cache_.end() || MissesTrajectory(unit, key)) return std::nullopt;
    // Evaluated by this job for this very step (before a restart) is not a cache hit.
    *hit = !(mine != own.end() && mine->second.generation == job.step_generation());
    return cached->second;
  };
}

void Coordinator::Impl::PinJobs() {
  for (auto& [id, job_ptr] : jobs_) {
    Job& job = *job_ptr;
    if (!job.running() || job.pins()) continue;
    for (const auto& [rid, worker] : workers_) {
      auto dataset = worker.datasets.find(job.spec().dataset);
      if (dataset == worker.datasets.end()) continue;
      JobPins pins;
      pins.pipeline_hash = worker.hello.pipeline_hash();
      for (const std::string& sequence : job.AllSequences()) {
        auto s = dataset->second.find(sequence);
        if (s == dataset->second.end()) break;
        pins.fingerprints[sequence] = s->second.first;
        pins.frames[sequence] = s->second.second;
      }
      if (pins.fingerprints.size() != job.AllSequences().size()) continue;
      spdlog::info("job {} pinned to pipeline {} and the fingerprints of worker {}", job.id(),
                   pins.pipeline_hash, worker.hello.worker_id());
      job.set_pins(pins);
      job.row().state = "running";
      if (const Status persisted = Persist(job); !persisted.ok()) spdlog::error("{}", persisted.message());
      if (job.ga().done()) job.BuildFinalUnits(LookupFor(job));
      else job.BuildGenerationUnits(LookupFor(job));
      break;
    }
  }
}

Status Coordinator::Impl::Persist(Job& job) {
  JobRow& row = job.row();
  row.pins_json = job.pins() ? job.pins()->ToJson() : "";
  return store_->UpdateJob(row);
}

Status Coordinator::Impl::AdvanceJobs() {
  bool begun = false;
  for (auto& [id, job] : jobs_) {
    while (job->running() && job->pins() && job->phase() != JobPhase::kStopped &&
           job->StepComplete()) {
      if (!begun) {
        if (Status s = store_->Begin(); !s.ok()) return s;
        begun = true;
      }
      if (Status s = AdvanceJob(*job); !s.ok()) return s;
    }
  }
  return begun ? store_->Commit() : Status::Ok();
}

Status Coordinator::Impl::AdvanceJob(Job& job) {
  JobRow& row = job.row();
  row.cache_hits += job.step_cache_hits();
  ForgetTasksOf(job);  // the step's tasks are final: their late results are unknown from now on
  if (job.phase() == JobPhase::kFinal) {
    row.state = "done";
    job.Stop();
    spdlog::info("job {} ({}) done", job.id(), row.name);
    return Persist(job);
  }
  const std::vector<double> fitness = job.GenerationFitness();
  GenerationRow generation;
  generation.job_id = row.id;
  generation.generation = job.ga().generation();
  generation.ga_state = SerializeGaState(job.ga().state());
  generation.fitness_json = nlohmann::json(fitness).dump();
  job.ga().Tell(fitness);
  const GenerationSummary& summary = job.ga().history().back();
  generation.best_fitness = summary.best_fitness;
  generation.mean_fitness = summary.mean_fitness;
  generation.best_chromosome = summary.best_chromosome.ToString();
  generation.finished_unix_s = UnixNow();
  if (Status s = store_->PutGeneration(generation); !s.ok()) return s;
  if (Status s = Persist(job); !s.ok()) return s;
  spdlog::info("job {} generation {} done: best {:.6g} mean {:.6g}", job.id(),
               generation.generation, summary.best_fitness, summary.mean_fitness);
  if (job.ga().done()) job.BuildFinalUnits(LookupFor(job));
  else job.BuildGenerationUnits(LookupFor(job));
  return Status::Ok();
}

wire::ControlReply Coordinator::Impl::Submit(const wire::SubmitRequest& request) {
  wire::ControlReply reply;
  JobSpecParse parsed = ParseJobSpec(request.yaml());
  if (!parsed.spec) {
    for (const std::string& error : parsed.errors) reply.add_errors(error);
    return reply;
  }
  JobRow row;
  row.name = parsed.spec->name;
  row.yaml = request.yaml();
  row.dataset = parsed.spec->dataset;
  row.metric = parsed.spec->metric;
  row.fitness = std::string(ToString(parsed.spec->fitness));
  row.population = parsed.spec->ga.population;
  row.generations = parsed.spec->ga.generations;
  row.created_unix_s = UnixNow();
  StatusOr<std::int64_t> id = store_->InsertJob(row);
  if (!id.ok()) {
    reply.add_errors(id.message());
    return reply;
  }
  row.id = *id;
  GaOptions options = parsed.spec->ga;
  jobs_[row.id] = std::make_unique<Job>(row, std::move(*parsed.spec), GaEngine(options));
  spdlog::info("job {} ({}) submitted from {}", row.id, row.name, request.source());
  reply.set_ok(true);
  reply.set_job_id(std::to_string(row.id));
  return reply;
}

namespace {
Job* FindJob(std::map<std::int64_t, std::unique_ptr<Job>>& jobs, const std::string& id,
             wire::ControlReply* reply) {
  try {
    std::size_t used = 0;
    const std::int64_t number = std::stoll(id, &used);
    auto it = jobs.find(number);
    if (used == id.size() && it != jobs.end()) return it->second.get();
  } catch (const std::exception&) {
  }
  reply->add_errors("no job '" + id + "'");
  return nullptr;
}
}  // namespace

wire::ControlReply Coordinator::Impl::Cancel(const wire::CancelRequest& request) {
  wire::ControlReply reply;
  Job* job = FindJob(jobs_, request.job_id(), &reply);
  if (!job) return reply;
  if (!job->running()) {
    reply.add_errors("job " + job->id() + " is " + job->row().state + ", not running");
    return reply;
  }
  job->row().state = "cancelled";
  AbandonTasksOf(*job, "job " + job->id() + " cancelled");
  ForgetTasksOf(*job);
  job->Stop();
  if (Status s = Persist(*job); !s.ok()) reply.add_errors(s.message());
  spdlog::info("job {} cancelled", job->id());
  reply.set_ok(reply.errors_size() == 0);
  reply.set_job_id(job->id());
  return reply;
}

void Coordinator::Impl::ForgetTasksOf(const Job& job) {
  std::erase_if(tasks_, [&job](const auto& task) { return task.second.job_id == job.row().id; });
}

// Tells every worker holding a lease of `job` to stop it; each frees its slot with a Ready once
// the evaluation has stopped.
void Coordinator::Impl::AbandonTasksOf(Job& job, const std::string& reason) {
  for (auto& [key, unit] : job.units()) {
    auto holder = workers_.find(unit.worker);
    if (unit.final || holder == workers_.end()) continue;
    wire::Envelope abandon;
    abandon.mutable_abandon()->set_task_id(unit.task_id);
    abandon.mutable_abandon()->set_reason(reason);
    SendToWorker(unit.worker, abandon);
    holder->second.tasks.erase(unit.task_id);
    unit.worker.clear();
  }
}

wire::ControlReply Coordinator::Impl::Resume(const wire::ResumeRequest& request) {
  wire::ControlReply reply;
  Job* job = FindJob(jobs_, request.job_id(), &reply);
  if (!job) return reply;
  StatusOr<std::vector<GenerationRow>> loaded_rows = store_->LoadGenerations(job->row().id);
  if (!loaded_rows.ok()) return reply.add_errors(loaded_rows.message()), reply;
  std::vector<GenerationRow> rows = std::move(*loaded_rows);
  JobRow row = job->row();
  if (request.fork()) {
    const int k = request.from_generation();
    if (k < 0 || k >= static_cast<int>(rows.size())) {
      reply.add_errors("job " + job->id() + " has checkpoints of generations 0.." +
                       std::to_string(int(rows.size()) - 1) + ", not " + std::to_string(k));
      return reply;
    }
    rows.resize(k + 1);
    row.parent_id = row.id;
    row.fork_generation = k;
    row.cache_hits = row.retried = 0;
    row.created_unix_s = UnixNow();
  } else if (job->running()) {
    reply.add_errors("job " + job->id() + " is running; resume continues finished or cancelled jobs");
    return reply;
  }
  const int completed = static_cast<int>(rows.size());
  if (request.generations() > 0) row.generations = completed + request.generations();
  if (!request.fork() && row.state == "done" && row.generations <= completed) {
    reply.add_errors("job " + job->id() + " ran all its " + std::to_string(completed) +
                     " generations: give --generations N to run N more");
    return reply;
  }
  if (row.generations < completed) row.generations = completed;
  row.state = "running";
  row.message.clear();
  if (request.fork()) {
    StatusOr<std::int64_t> id = store_->InsertJob(row);
    if (!id.ok()) return reply.add_errors(id.message()), reply;
    row.id = *id;
    for (GenerationRow g : rows) {
      g.job_id = row.id;
      if (Status s = store_->PutGeneration(g); !s.ok()) return reply.add_errors(s.message()), reply;
    }
  } else if (Status s = store_->UpdateJob(row); !s.ok()) {
    return reply.add_errors(s.message()), reply;
  }
  StatusOr<std::unique_ptr<Job>> loaded = LoadJob(row, rows);
  if (!loaded.ok()) return reply.add_errors(loaded.message()), reply;
  jobs_[row.id] = std::move(*loaded);
  spdlog::info("job {} resumed: generations {} of {}", row.id, completed, row.generations);
  reply.set_ok(true);
  reply.set_job_id(std::to_string(row.id));
  return reply;
}

}  // namespace galimo
