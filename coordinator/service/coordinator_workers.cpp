// The coordinator's workers: who they are, the leases they hold, what becomes of their results,
// their health, and dispatch (docs/design.md, "Protocol and the life of a task").

#include <algorithm>

#include <spdlog/spdlog.h>

#include "coordinator/service/coordinator_impl.hpp"

namespace galimo {
namespace {

constexpr int kQuarantineAfter = 3;  // consecutive machine failures that set a worker aside
constexpr std::chrono::seconds kQuarantineBase{10};
constexpr std::chrono::seconds kQuarantineMax{900};

// Who a worker is, for its health record: with CURVE its key and the name it gives under that key
// (several workers may share a key, none can borrow another's); without keys the name plus the
// random session of its process (a name alone proves nothing).
std::string IdentityOf(const std::string& user_id, const wire::WorkerHello& hello) {
  if (!user_id.empty()) return user_id + "/" + hello.worker_id();
  return "name:" + hello.worker_id() + "/" + hello.session();
}

std::string Describe(const WorkerInfo& worker) {
  const std::string key = KeyNameOf(worker.user_id);
  return key.empty() || key == worker.hello.worker_id() ? worker.hello.worker_id()
                                                        : worker.hello.worker_id() + " (key " + key + ")";
}

}  // namespace

void Coordinator::Impl::HandleHello(const std::string& rid, const std::string& user_id,
                                    const wire::WorkerHello& hello) {
  if (options_.uses_keys() && RoleOf(user_id) != "worker") {
    wire::Envelope reject;
    reject.mutable_reject()->set_reason("this key may not act as a worker");
    SendToWorker(rid, reject);
    return Drop("hello", "from '" + user_id + "', which is no worker key");
  }
  const bool known = workers_.count(rid) > 0;
  WorkerInfo& worker = workers_[rid];
  worker.routing_id = rid;
  worker.user_id = user_id;
  worker.identity = IdentityOf(user_id, hello);
  worker.hello = hello;
  worker.datasets.clear();
  worker.eligible.clear();
  for (const wire::DatasetInfo& dataset : hello.datasets()) {
    for (const wire::SequenceInfo& sequence : dataset.sequences()) {
      worker.datasets[dataset.name()][sequence.name()] = {sequence.fingerprint(), sequence.frames()};
    }
  }
  worker.last_seen = Clock::now();
  if (!known) worker.connected_at = worker.last_seen;
  worker.ready = false;
  worker.stopping = false;
  worker.free_slots = 0;
  // An earlier connection of the same worker: the same process (session) hands its leases to the
  // new connection; with CURVE, a new process with the same name and the same key replaces it (a
  // restart). A worker that merely gives the same name, with another key or none, evicts nobody.
  std::vector<std::string> replaced;
  for (auto& [other_rid, other] : workers_) {
    if (other_rid == rid || other.identity != worker.identity) continue;
    if (other.hello.session() == hello.session()) {
      TakeOver(other, worker);
      replaced.push_back(other_rid);
    } else {
      RemoveWorker(other_rid, "replaced by a new process with the same name and key");
      break;  // RemoveWorker invalidated the iteration; at most one such connection
    }
  }
  for (const std::string& old : replaced) workers_.erase(old);
  spdlog::info("worker {} joined ({} evaluator, pipeline {}, {} dataset(s), capacity {}, {} in hand)",
               Describe(worker), hello.evaluator(), hello.pipeline_hash(), hello.datasets_size(),
               hello.capacity(), hello.in_hand_size());
  wire::Envelope welcome;
  welcome.mutable_welcome()->set_heartbeat_ms(options_.heartbeat_ms);
  welcome.mutable_welcome()->set_coordinator_id(coordinator_id_);
  AdoptInHand(worker, hello, welcome.mutable_welcome());
  SendToWorker(rid, welcome);
  for (const wire::Task& task : hello.in_hand()) {
    const bool kept = std::any_of(welcome.welcome().adopted().begin(), welcome.welcome().adopted().end(),
                                  [&](const wire::Adoption& a) { return a.old_task_id() == task.task_id(); });
    if (kept) continue;
    spdlog::info("worker {} rejoined holding task {}, no longer wanted: told to abandon it",
                 hello.worker_id(), task.task_id());
    wire::Envelope abandon;
    abandon.mutable_abandon()->set_task_id(task.task_id());
    abandon.mutable_abandon()->set_reason("no longer wanted (finished, held by another worker, or "
                                          "its job moved on)");
    SendToWorker(rid, abandon);
  }
}

// The same worker process on a new connection (its link or our socket was reset): its leases go
// with it, so its results count.
void Coordinator::Impl::TakeOver(WorkerInfo& from, WorkerInfo& to) {
  for (std::uint64_t task_id : from.tasks) {
    auto ref = tasks_.find(task_id);
    if (ref == tasks_.end() || !jobs_.count(ref->second.job_id)) continue;
    Unit* unit = jobs_.at(ref->second.job_id)->FindUnit(ref->second.unit_key);
    if (unit && unit->worker == from.routing_id) unit->worker = to.routing_id;
    to.tasks.insert(task_id);
  }
  to.tasks_done += from.tasks_done;
  to.connected_at = from.connected_at;
  spdlog::info("worker {} reconnected: it keeps {} lease(s)", Describe(to), from.tasks.size());
}

// The unit a task in hand stands for, if it is still wanted and no other connection holds it.
Unit* Coordinator::Impl::WantedUnit(const wire::Task& task, const WorkerInfo& worker, Job** job) {
  auto it = std::find_if(jobs_.begin(), jobs_.end(),
                         [&](const auto& j) { return j.second->id() == task.job_id(); });
  if (it == jobs_.end() || !it->second->running() || !it->second->pins() ||
      it->second->step_generation() != task.generation()) {
    return nullptr;
  }
  const StatusOr<LimoParams> params = wire::FromWire(task.params());
  if (!params.ok()) return nullptr;
  Unit* unit = it->second->FindUnit(UnitKey(FormatValues(*params), task.sequence()));
  if (!unit || unit->final) return nullptr;
  if (!unit->worker.empty() && unit->worker != worker.routing_id && workers_.count(unit->worker)) {
    return nullptr;  // another live worker holds it
  }
  *job = it->second.get();
  return unit;
}

// A reconnecting worker's tasks in hand (its process outlived a coordinator restart or a cut
// link): those still wanted are leased to it again, whatever task id they have now, and the
// Welcome tells it which id and attempt its result must name.
void Coordinator::Impl::AdoptInHand(WorkerInfo& worker, const wire::WorkerHello& hello,
                                    wire::Welcome* welcome) {
  for (const wire::Task& task : hello.in_hand()) {
    Job* job = nullptr;
    Unit* unit = WantedUnit(task, worker, &job);
    if (!unit) continue;
    if (unit->worker != worker.routing_id) {
      if (!unit->worker.empty()) ReleaseLease(*unit);  // its holder is gone
      Lease(worker, *job, *unit);
    }
    wire::Adoption& adoption = *welcome->add_adopted();
    adoption.set_old_task_id(task.task_id());
    adoption.set_task_id(unit->task_id);
    adoption.set_attempt(unit->attempt);
    ++stats_.adopted_tasks;
    spdlog::info("worker {} keeps task {} of job {} ({} on {}) as task {}", Describe(worker),
                 task.task_id(), job->id(), unit->params_key, unit->sequence, unit->task_id);
  }
}

void Coordinator::Impl::HandleReady(WorkerInfo& worker, const wire::Ready& ready) {
  worker.ready = true;
  const int capacity = worker.hello.capacity();
  worker.free_slots = std::clamp(std::min(ready.free_slots(), capacity - int(worker.tasks.size())),
                                 0, capacity);
}

bool Coordinator::Impl::IsLeaseHolder(const std::string& rid, const Unit& unit,
                                      const wire::Result& result) const {
  return unit.worker == rid && unit.task_id == result.task_id() && unit.attempt == result.attempt();
}

// A result counts only from the connection that holds the task's current lease; anything else is
// dropped and counted (late: an earlier attempt of the task; refused: nobody gave it that lease).
void Coordinator::Impl::HandleResult(const std::string& rid, const wire::Result& result) {
  auto w = workers_.find(rid);
  auto ref = tasks_.find(result.task_id());
  Job* job = nullptr;
  Unit* unit = nullptr;
  if (ref != tasks_.end() && jobs_.count(ref->second.job_id)) {
    job = jobs_.at(ref->second.job_id).get();
    unit = job->id() == result.job_id() ? job->FindUnit(ref->second.unit_key) : nullptr;
  }
  if (w == workers_.end() || !unit || !job->running() || !IsLeaseHolder(rid, *unit, result)) {
    // Late: an earlier holder of a unit still in this step, or a task of a finished step of ours.
    const bool ours = (result.task_id() >> 40) == epoch_ && (result.task_id() & ((1ULL << 40) - 1)) < next_task_;
    const bool late = unit ? unit->holders.count(rid) > 0 : ref == tasks_.end() && ours;
    ++(late ? stats_.late_results : stats_.refused_results);
    std::int64_t suppressed = 0;
    if (log_.Allow(late ? "late" : "refused", Clock::now(), &suppressed)) {
      spdlog::info("{} result dropped: task {} attempt {} of job {} from connection {} ('{}'){}",
                   late ? "late" : "refused", result.task_id(), result.attempt(), result.job_id(),
                   w == workers_.end() ? "unknown" : Describe(w->second), result.worker_id(),
                   late ? "" : ", which does not hold that lease");
    }
    return;
  }
  WorkerInfo& worker = w->second;
  worker.tasks.erase(result.task_id());
  worker.free_slots = std::min(worker.free_slots + 1, worker.hello.capacity());
  unit->worker.clear();
  switch (result.status()) {
    case wire::RESULT_STATUS_REJECTED: return HandBack(worker, *job, *unit, result);
    case wire::RESULT_STATUS_TIMEOUT:
    case wire::RESULT_STATUS_ERROR: return MachineFailure(worker, *job, *unit, result);
    default: return AcceptResult(worker, *job, *unit, result);
  }
}

// Handed back: not the task's fault, so not an attempt. A worker without the job's data gets none
// of its tasks; a busy one none until its Ready; a stopping one none at all.
void Coordinator::Impl::HandBack(WorkerInfo& worker, Job& job, Unit& unit,
                                 const wire::Result& result) {
  switch (result.reject_reason()) {
    case wire::REJECT_REASON_NOT_ELIGIBLE: worker.eligible[job.row().id] = false; break;
    case wire::REJECT_REASON_BUSY: worker.free_slots = 0; break;
    case wire::REJECT_REASON_STOPPING: worker.stopping = true; break;
    default: break;
  }
  spdlog::info("worker {} handed back task {} of job {}: {}", Describe(worker), result.task_id(),
               job.id(), result.message());
  --unit.attempt;
  job.Requeue(unit);
}

// One more machine failure of `worker` (an error, a timeout, a lease it let expire): after
// kQuarantineAfter in a row, or one while on probation after a quarantine, it is set aside for a
// backoff that doubles; a success ends the probation.
void Coordinator::Impl::NoteMachineFailure(const WorkerInfo& worker, const std::string& reason) {
  ++stats_.machine_failures;
  WorkerHealth& health = health_[worker.identity];
  health.reason = reason;
  if (health.quarantines == 0 && ++health.error_streak < kQuarantineAfter) return;
  const auto backoff = std::min<std::chrono::seconds>(
      kQuarantineBase * (1 << std::min(health.quarantines, 10)), kQuarantineMax);
  health.quarantined_until = Clock::now() + backoff;
  ++health.quarantines;
  health.error_streak = 0;
  spdlog::warn("worker {} quarantined for {} s: {}", Describe(worker), backoff.count(), reason);
}

// The worker failed, not the chromosome: the task goes to another worker (never this one again).
// A timeout also counts as a failure of the task (after the job's max_attempts of them it is
// final as failed).
void Coordinator::Impl::MachineFailure(WorkerInfo& worker, Job& job, Unit& unit,
                                       const wire::Result& result) {
  NoteMachineFailure(worker, std::string(result.status() == wire::RESULT_STATUS_TIMEOUT ? "timeout"
                                                                                      : "error") +
                                 ": " + result.message());
  const WorkerHealth& health = health_[worker.identity];
  unit.errored_on.insert(worker.identity);
  if (result.status() == wire::RESULT_STATUS_TIMEOUT && ++unit.failures >= job.spec().evaluation.max_attempts) {
    StoredEvaluation failed;
    failed.result.status = EvaluationStatus::kFailed;
    failed.result.message = "timed out " + std::to_string(unit.failures) + " times (task_timeout_s " +
                            std::to_string(job.spec().evaluation.task_timeout_s) + ")";
    failed.worker_id = worker.hello.worker_id();
    spdlog::warn("task {} of job {} ({} on {}) is final as failed: {}", unit.task_id, job.id(),
                 unit.params_key, unit.sequence, failed.result.message);
    return FinishUnit(job, unit, std::move(failed), "quarantined");
  }
  ++job.row().retried;
  spdlog::warn("task {} of job {} ({} on {}) goes to another worker: {} failed it ({})",
               unit.task_id, job.id(), unit.params_key, unit.sequence, Describe(worker), health.reason);
  job.Requeue(unit);
}

void Coordinator::Impl::AcceptResult(WorkerInfo& worker, Job& job, Unit& unit,
                                     const wire::Result& result) {
  WorkerHealth& health = health_[worker.identity];
  health.error_streak = 0;
  health.quarantines = 0;
  ++worker.tasks_done;
  StoredEvaluation evaluation;
  evaluation.result = wire::ResultFromWire(result);
  evaluation.worker_id = result.worker_id();
  evaluation.total_s = result.timings().total_s();
  const auto now = Clock::now();
  stats_.latency_ms.Add(std::chrono::duration<double, std::milli>(now - unit.dispatched_at).count());
  ++stats_.results_accepted;
  job.recent_completions().push_back(now);
  if (job.recent_completions().size() > 4096) job.recent_completions().pop_front();
  FinishUnit(job, unit, std::move(evaluation), "evaluated");
}

// A unit's final evaluation: stored (a success also in the fitness cache) in this pass's
// transaction, then counted. A failed write ends the pass's commit and the loop (Pass).
void Coordinator::Impl::FinishUnit(Job& job, Unit& unit, StoredEvaluation evaluation,
                                   const std::string& source) {
  const std::string& key_text = unit.evaluation_key;
  evaluation.finished_unix_s = UnixNow();
  Status stored = Status::Ok();
  EvaluationResult& result = evaluation.result;
  // Kept apart: the cache and memory hold the errors only. An evaluator that gives no poses
  // (analytic) stores an empty row, so the unit is not run again for them.
  if (unit.with_poses && result.status == EvaluationStatus::kOk) {
    stored = store_->PutTrajectory(job.KeyOf(unit), wire::PackPoses(result.poses),
                                   wire::PackPoses(result.ground_truth));
    trajectory_keys_.insert(key_text);
    result.poses.clear();
    result.ground_truth.clear();
  }
  if (stored.ok() && evaluation.result.status == EvaluationStatus::kOk &&
      cache_.emplace(key_text, evaluation).second) {
    stored = store_->PutEvaluation(job.KeyOf(unit), evaluation);
  }
  TaskResultRow row{job.row().id, job.step_generation(), unit.params_key, unit.sequence,
                    unit.task_id, unit.attempt, source, evaluation};
  if (stored.ok()) stored = store_->PutTaskResult(row);
  if (!stored.ok()) spdlog::error("{}", stored.message());  // the commit fails too: Run stops
  OwnEntry& own = own_[job.row().id][unit.key];
  own.generation = job.step_generation();
  if (evaluation.result.status != EvaluationStatus::kOk) own.not_ok = evaluation;
  leased_keys_.erase(key_text);  // its task stays in tasks_ until the step ends (late results)
  job.MarkFinal(unit, std::move(evaluation));
}

// The lease of `unit` ends without a result: its holder (if still connected) no longer counts it.
void Coordinator::Impl::ReleaseLease(Unit& unit) {
  auto holder = workers_.find(unit.worker);
  if (holder != workers_.end() && holder->second.tasks.erase(unit.task_id) > 0) {
    holder->second.free_slots = std::min(holder->second.free_slots + 1, holder->second.hello.capacity());
  }
  unit.worker.clear();
}

void Coordinator::Impl::LoseTask(Job& job, Unit& unit, const std::string& reason) {
  ++job.row().retried;
  ReleaseLease(unit);
  if (++unit.failures < job.spec().evaluation.max_attempts) {
    spdlog::warn("task {} of job {} ({} on {}) goes back to the queue after attempt {}: {}",
                 unit.task_id, job.id(), unit.params_key, unit.sequence, unit.attempt, reason);
    job.Requeue(unit);
    return;
  }
  StoredEvaluation failed;
  failed.result.status = EvaluationStatus::kFailed;
  failed.result.message = "failed after " + std::to_string(unit.failures) + " attempts: " + reason;
  spdlog::warn("task {} of job {} is final as failed: {}", unit.task_id, job.id(), failed.result.message);
  FinishUnit(job, unit, std::move(failed), "quarantined");
}

void Coordinator::Impl::RemoveWorker(const std::string& rid, const std::string& reason) {
  auto it = workers_.find(rid);
  if (it == workers_.end()) return;
  spdlog::warn("worker {} removed: {}", Describe(it->second), reason);
  const std::set<std::uint64_t> held = it->second.tasks;
  for (std::uint64_t task_id : held) {
    auto ref = tasks_.find(task_id);
    if (ref == tasks_.end() || !jobs_.count(ref->second.job_id)) continue;
    Job& job = *jobs_.at(ref->second.job_id);
    Unit* unit = job.FindUnit(ref->second.unit_key);
    if (unit && !unit->final && unit->worker == rid && unit->task_id == task_id) {
      if (it->second.stopping) {  // handed back on its way out: requeued at once, no attempt
        ReleaseLease(*unit);
        --unit->attempt;
        job.Requeue(*unit);
      } else {
        LoseTask(job, *unit, "worker " + Describe(it->second) + " " + reason);
      }
    }
  }
  workers_.erase(it);
}

// Silent workers every pass; leases only once the earliest of them is due (a pass may handle a
// few results only, and scanning every lease then would cost more than the results).
void Coordinator::Impl::ExpireWorkersAndLeases() {
  const auto now = Clock::now();
  const auto silence = std::chrono::milliseconds(options_.heartbeat_ms * options_.liveness);
  const bool leases_due = now >= next_lease_expiry_;
  if (leases_due) next_lease_expiry_ = Clock::time_point::max();
  std::vector<std::string> dead;
  for (auto& [rid, worker] : workers_) {
    if (now - worker.last_seen > silence) {
      dead.push_back(rid);
    } else if (leases_due) {
      ExpireLeasesOf(worker, now);
    }
  }
  for (const std::string& rid : dead) {
    RemoveWorker(rid, "silent for more than " + std::to_string(silence.count()) + " ms");
  }
}

// A live worker that sits on a task past its lease and reports nothing: its failure. The leases
// it keeps set when the next scan is due.
void Coordinator::Impl::ExpireLeasesOf(WorkerInfo& worker, Clock::time_point now) {
  const std::set<std::uint64_t> held = worker.tasks;
  for (std::uint64_t task_id : held) {
    auto ref = tasks_.find(task_id);
    if (ref == tasks_.end() || !jobs_.count(ref->second.job_id)) continue;
    Job& job = *jobs_.at(ref->second.job_id);
    Unit* unit = job.FindUnit(ref->second.unit_key);
    if (!unit || unit->final || unit->worker != worker.routing_id) continue;
    if (now <= unit->deadline) {
      next_lease_expiry_ = std::min(next_lease_expiry_, unit->deadline);
      continue;
    }
    const std::string reason = "lease expired (task_timeout_s " +
                               std::to_string(job.spec().evaluation.task_timeout_s) +
                               " and no timeout report)";
    NoteMachineFailure(worker, reason);
    unit->errored_on.insert(worker.identity);
    LoseTask(job, *unit, reason);
  }
}

bool Coordinator::Impl::Quarantined(const WorkerInfo& worker, Clock::time_point now) const {
  auto health = health_.find(worker.identity);
  return health != health_.end() && now < health->second.quarantined_until;
}

bool Coordinator::Impl::Eligible(WorkerInfo& worker, const Job& job) {
  auto known = worker.eligible.find(job.row().id);
  if (known != worker.eligible.end()) return known->second;
  std::string why;
  const JobPins& pins = *job.pins();
  auto dataset = worker.datasets.find(job.spec().dataset);
  if (worker.hello.pipeline_hash() != pins.pipeline_hash) {
    why = "pipeline hash " + worker.hello.pipeline_hash() + " differs from the pinned " +
          pins.pipeline_hash;
  } else if (dataset == worker.datasets.end()) {
    why = "does not hold dataset " + job.spec().dataset;
  } else {
    for (const std::string& sequence : job.AllSequences()) {
      auto s = dataset->second.find(sequence);
      if (s == dataset->second.end()) {
        why = "lacks sequence " + sequence;
      } else if (s->second.first != pins.fingerprints.at(sequence)) {
        why = "fingerprint of sequence " + sequence + " is " + s->second.first +
              ", the job pinned " + pins.fingerprints.at(sequence);
      }
      if (!why.empty()) break;
    }
  }
  if (!why.empty()) {
    spdlog::warn("worker {} gets no tasks of job {}: {}", Describe(worker), job.id(), why);
  }
  worker.eligible[job.row().id] = why.empty();
  return why.empty();
}

Job* Coordinator::Impl::NextJobFor(WorkerInfo& worker, Unit** unit) {
  if (jobs_.empty()) return nullptr;
  // Round robin over jobs: start after the job served last.
  auto start = jobs_.upper_bound(rr_cursor_);
  for (std::size_t n = 0; n < jobs_.size(); ++n, ++start) {
    if (start == jobs_.end()) start = jobs_.begin();
    Job& job = *start->second;
    if (!job.running() || !job.pins() || !job.has_queued() || !Eligible(worker, job)) continue;
    *unit = NextDispatchable(job, worker);
    if (!*unit) continue;
    rr_cursor_ = start->first;
    return &job;
  }
  return nullptr;
}

// The job's next queued unit that this worker should evaluate. Another job may have evaluated the
// same evaluation key since the unit was built (take it from the cache), or may be evaluating it
// right now (defer it: identical evaluations across jobs run once); a unit this worker failed for
// machine reasons goes to another one.
Unit* Coordinator::Impl::NextDispatchable(Job& job, const WorkerInfo& worker) {
  constexpr int kMaxDeferred = 64;  // bounds the scan of a queue that is all deferred
  for (int deferred = 0; deferred < kMaxDeferred;) {
    Unit* unit = job.PopQueued();
    if (!unit) return nullptr;
    const std::string& key = unit->evaluation_key;
    if (auto cached = cache_.find(key); cached != cache_.end() && !MissesTrajectory(*unit, key)) {
      job.MarkCached(*unit, cached->second);
      continue;
    }
    if (!unit->errored_on.count(worker.identity) && !LeasedByAnotherJob(key, job)) return unit;
    job.Defer(*unit);
    ++deferred;
  }
  return nullptr;
}

bool Coordinator::Impl::LeasedByAnotherJob(const std::string& key, const Job& job) {
  auto lease = leased_keys_.find(key);
  if (lease == leased_keys_.end()) return false;
  if (lease->second.job_id == job.row().id) return false;
  auto other = jobs_.find(lease->second.job_id);
  const Unit* unit = other == jobs_.end() ? nullptr : other->second->FindUnit(lease->second.unit_key);
  if (unit && !unit->final && !unit->worker.empty()) return true;
  leased_keys_.erase(lease);  // the lease ended (result, requeue, cancel): forget it
  return false;
}

// Only to workers that said Ready and have a free slot, are not stopping and not quarantined; and
// not in the first liveness window after a restart, while busy workers reclaim their tasks. A
// worker's tasks of one pass travel in one message (docs/design.md, "The coordinator loop").
void Coordinator::Impl::Dispatch() {
  const auto now = Clock::now();
  if (now < dispatch_after_) return;
  for (auto& [rid, worker] : workers_) {
    if (!worker.ready || worker.stopping || Quarantined(worker, now)) continue;
    std::vector<Leased> leased;
    while (worker.free_slots > 0 && static_cast<int>(worker.tasks.size()) < worker.hello.capacity()) {
      Unit* unit = nullptr;
      Job* job = NextJobFor(worker, &unit);
      if (!job) break;
      Lease(worker, *job, *unit);
      --worker.free_slots;
      leased.push_back({job, unit});
    }
    if (!leased.empty()) SendTasks(worker, leased);
  }
}

// A worker runs its tasks one after the other, so a task may wait for those it holds already:
// its lease lasts their time limits too, plus the grace.
void Coordinator::Impl::Lease(WorkerInfo& worker, Job& job, Unit& unit) {
  if (unit.task_id == 0) {
    unit.task_id = (static_cast<std::uint64_t>(epoch_) << 40) | next_task_++;
    tasks_[unit.task_id] = {job.row().id, unit.key};
  }
  ++unit.attempt;
  unit.worker = worker.routing_id;
  unit.holders.insert(worker.routing_id);
  unit.dispatched_at = Clock::now();
  const double waits_s = job.spec().evaluation.task_timeout_s * double(worker.tasks.size() + 1);
  unit.deadline = unit.dispatched_at +
                  std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(waits_s)) +
                  LeaseGrace(options_);
  next_lease_expiry_ = std::min(next_lease_expiry_, unit.deadline);
  job.Take(unit);
  worker.tasks.insert(unit.task_id);
  leased_keys_[unit.evaluation_key] = {job.row().id, unit.key};
}

wire::Task Coordinator::Impl::TaskOf(const Job& job, const Unit& unit) const {
  wire::Task task;
  task.set_job_id(job.id());
  task.set_task_id(unit.task_id);
  task.set_attempt(unit.attempt);
  task.set_generation(job.step_generation());
  task.set_individual(unit.individual);
  task.set_chromosome(unit.chromosome);
  *task.mutable_params() = wire::ToWire(unit.params);
  task.set_dataset(job.spec().dataset);
  task.set_sequence(unit.sequence);
  task.set_metric(job.spec().metric);
  task.set_fingerprint(job.pins()->fingerprints.at(unit.sequence));
  task.set_timeout_s(job.spec().evaluation.task_timeout_s);
  task.set_with_poses(unit.with_poses);
  return task;
}

// The leased units as Tasks batches; the units of a batch that was not delivered (the peer's
// connection is gone) go back to the queue, and that was no attempt of theirs.
void Coordinator::Impl::SendTasks(WorkerInfo& worker, const std::vector<Leased>& leased) {
  std::vector<wire::Task> tasks;
  tasks.reserve(leased.size());
  for (const Leased& l : leased) tasks.push_back(TaskOf(*l.job, *l.unit));
  const std::vector<wire::Envelope> batches = wire::Batches(
      tasks, [](wire::Envelope& e, const wire::Task& task) { *e.mutable_tasks()->add_tasks() = task; });
  std::size_t next = 0;
  for (const wire::Envelope& batch : batches) {
    const std::size_t end = next + batch.tasks().tasks_size();
    stats_.tasks_dispatched += static_cast<std::int64_t>(end - next);
    if (SendToWorker(worker.routing_id, batch)) {
      next = end;
      continue;
    }
    worker.ready = false;
    for (; next < end; ++next) {
      Unit& unit = *leased[next].unit;
      worker.tasks.erase(unit.task_id);
      unit.worker.clear();
      --unit.attempt;
      leased[next].job->Requeue(unit);
    }
  }
}

}  // namespace galimo
