// The coordinator's event loop: sockets, workers, leases and dispatch.

#include "coordinator/service/coordinator.hpp"

#include <algorithm>
#include <iterator>
#include <random>

#include <spdlog/spdlog.h>
#include <zmq_addon.hpp>

#include "coordinator/service/coordinator_impl.hpp"

namespace galimo {
namespace {

constexpr std::size_t kMaxLatencySamples = 1'000'000;

std::string ToText(const zmq::message_t& m) { return std::string(m.data<char>(), m.size()); }

zmq::socket_t MakeRouter(zmq::context_t& context) {
  zmq::socket_t socket(context, zmq::socket_type::router);
  socket.set(zmq::sockopt::router_mandatory, 1);
  socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(wire::kMaxMessageBytes));
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::rcvhwm, 100000);
  socket.set(zmq::sockopt::sndhwm, 100000);
  return socket;
}

std::string RandomId() {
  std::random_device device;
  char text[17];
  std::snprintf(text, sizeof text, "%08x%08x", device(), device());
  return text;
}

}  // namespace

Coordinator::Coordinator(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Coordinator::~Coordinator() = default;

StatusOr<std::unique_ptr<Coordinator>> Coordinator::Create(const CoordinatorOptions& options,
                                                           zmq::context_t* context) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("coordinator options: " + why);
  auto impl = std::make_unique<Impl>(options, context);
  const Status started = impl->Start();
  if (!started.ok()) return started;
  return std::unique_ptr<Coordinator>(new Coordinator(std::move(impl)));
}

Status Coordinator::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }
std::string Coordinator::worker_endpoint() const { return impl_->worker_endpoint(); }
std::string Coordinator::control_endpoint() const { return impl_->control_endpoint(); }

Coordinator::Impl::Impl(const CoordinatorOptions& options, zmq::context_t* context)
    : options_(options),
      own_context_(context ? 0 : 1),
      context_(context ? context : &own_context_),
      workers_socket_(MakeRouter(*context_)),
      control_socket_(MakeRouter(*context_)) {}

Status Coordinator::Impl::Start() {
  StatusOr<std::unique_ptr<StateStore>> store = StateStore::Open(options_.state_dir);
  if (!store.ok()) return store.status();
  store_ = std::move(*store);
  StatusOr<std::uint32_t> epoch = store_->NextBootEpoch();
  if (!epoch.ok()) return epoch.status();
  epoch_ = *epoch;
  coordinator_id_ = RandomId();
  try {
    workers_socket_.bind(options_.worker_endpoint);
    control_socket_.bind(options_.control_endpoint);
  } catch (const zmq::error_t& e) {
    return Status::Error("binding " + options_.worker_endpoint + " / " +
                         options_.control_endpoint + ": " + e.what());
  }
  worker_endpoint_ = workers_socket_.get(zmq::sockopt::last_endpoint);
  control_endpoint_ = control_socket_.get(zmq::sockopt::last_endpoint);
  started_at_ = Clock::now();
  return LoadJobs();
}

Status Coordinator::Impl::Run(const std::atomic<bool>& stop) {
  spdlog::info("coordinator {} up: workers {} control {} state {} (boot {})", coordinator_id_,
               worker_endpoint_, control_endpoint_, options_.state_dir.string(), epoch_);
  while (!stop.load()) {
    zmq::pollitem_t items[] = {{workers_socket_.handle(), 0, ZMQ_POLLIN, 0},
                               {control_socket_.handle(), 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, 2, std::chrono::milliseconds(std::min(options_.heartbeat_ms, 100)));
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      return Status::Error(std::string("poll: ") + e.what());
    }
    Status pass = Status::Ok();
    try {
      pass = Pass();
    } catch (const std::exception& e) {
      // Nothing a peer sends should get here; if a bug does, log it and keep serving: every
      // committed result is safe and the failed pass's transaction is rolled back.
      spdlog::error("event loop pass failed: {}", e.what());
      (void)store_->Rollback();
    }
    if (!pass.ok()) return pass;
  }
  wire::Envelope bye;
  bye.mutable_shutdown()->set_reason("coordinator stopping");
  for (const auto& [rid, worker] : workers_) SendToWorker(rid, bye);
  spdlog::info("coordinator {} stopped", coordinator_id_);
  return Status::Ok();
}

// One pass: read, commit, count, dispatch. Results and submits are written inside one
// transaction; nothing counts (a generation advancing, a reply) before that commit returned.
Status Coordinator::Impl::Pass() {
  Status begun = store_->Begin();
  if (!begun.ok()) return begun;
  DrainWorkers();
  DrainControl();
  ExpireWorkersAndLeases();
  PinJobs();
  Status committed = store_->Commit();
  if (!committed.ok()) return committed;
  Status advanced = AdvanceJobs();
  if (!advanced.ok()) return advanced;
  Dispatch();
  for (auto& [client, payload] : pending_replies_) {
    try {
      control_socket_.send(zmq::buffer(client), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      control_socket_.send(zmq::message_t(), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      control_socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      Drop("control_reply", std::string("client gone: ") + e.what());
    }
  }
  pending_replies_.clear();
  if (Clock::now() >= next_heartbeat_) SendHeartbeats();
  return Status::Ok();
}

void Coordinator::Impl::Drop(const std::string& kind, const std::string& detail) {
  ++stats_.messages_dropped;
  std::int64_t suppressed = 0;
  if (!log_.Allow(kind, Clock::now(), &suppressed)) return;
  if (suppressed > 0) {
    spdlog::warn("dropped ({}): {} [{} similar lines suppressed]", kind, detail, suppressed);
  } else {
    spdlog::warn("dropped ({}): {}", kind, detail);
  }
}

// Reads up to `budget` multipart messages from `socket` without blocking, handing each to
// `handle`; a socket error is counted and logged as `what` and ends the drain.
template <class Handle>
void Coordinator::Impl::Drain(zmq::socket_t& socket, const char* what, int budget, Handle&& handle) {
  for (int i = 0; i < budget; ++i) {
    std::vector<zmq::message_t> frames;
    try {
      if (!zmq::recv_multipart(socket, std::back_inserter(frames), zmq::recv_flags::dontwait)) return;
    } catch (const zmq::error_t& e) {
      Drop(what, e.what());
      return;
    }
    handle(frames);
  }
}

void Coordinator::Impl::DrainWorkers() {
  Drain(workers_socket_, "worker_socket", options_.max_messages_per_pass,
        [this](std::vector<zmq::message_t>& frames) { HandleWorkerFrames(frames); });
}

void Coordinator::Impl::HandleWorkerFrames(std::vector<zmq::message_t>& frames) {
  if (frames.size() != 2) {
    Drop("frames", "worker message with " + std::to_string(frames.size()) +
                       " frames (expected routing id + 1)");
    return;
  }
  const std::string rid = ToText(frames[0]);
  StatusOr<wire::Envelope> envelope =
      wire::Decode(std::string_view(frames[1].data<char>(), frames[1].size()));
  if (!envelope.ok()) return Drop("undecodable", envelope.message());
  if (const Status version = wire::CheckVersion(*envelope); !version.ok()) {
    wire::Envelope reject;
    reject.mutable_reject()->set_reason(version.message());
    SendToWorker(rid, reject);
    return Drop("version", version.message());
  }
  if (const Status valid = wire::ValidateFromWorker(*envelope); !valid.ok()) {
    return Drop("invalid", valid.message());
  }
  auto it = workers_.find(rid);
  if (it != workers_.end()) it->second.last_seen = Clock::now();
  switch (envelope->body_case()) {
    case wire::Envelope::kHello: return HandleHello(rid, envelope->hello());
    case wire::Envelope::kResult: HandleResult(rid, envelope->result()); break;
    case wire::Envelope::kGoodbye:
      if (it != workers_.end()) RemoveWorker(rid, "said goodbye: " + envelope->goodbye().reason());
      return;
    case wire::Envelope::kReady:
      if (it != workers_.end()) it->second.ready = true;
      break;
    case wire::Envelope::kHeartbeat:
      if (it != workers_.end()) it->second.progress = envelope->heartbeat().progress();
      break;
    default: break;
  }
  if (it == workers_.end()) {
    // A worker we do not know (we restarted, or declared it dead): it must introduce itself.
    wire::Envelope reconnect;
    reconnect.mutable_reconnect()->set_reason("unknown worker: say hello");
    SendToWorker(rid, reconnect);
  }
}

void Coordinator::Impl::HandleHello(const std::string& rid, const wire::WorkerHello& hello) {
  for (auto it = workers_.begin(); it != workers_.end(); ++it) {
    if (it->first != rid && it->second.hello.worker_id() == hello.worker_id()) {
      RemoveWorker(it->first, "reconnected as a new connection");
      break;
    }
  }
  const bool known = workers_.count(rid) > 0;
  WorkerInfo& worker = workers_[rid];
  worker.routing_id = rid;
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
  spdlog::info("worker {} joined ({} evaluator, pipeline {}, {} dataset(s), capacity {})",
               hello.worker_id(), hello.evaluator(), hello.pipeline_hash(), hello.datasets_size(),
               hello.capacity());
  wire::Envelope welcome;
  welcome.mutable_welcome()->set_heartbeat_ms(options_.heartbeat_ms);
  welcome.mutable_welcome()->set_coordinator_id(coordinator_id_);
  SendToWorker(rid, welcome);
}

void Coordinator::Impl::HandleResult(const std::string& rid, const wire::Result& result) {
  auto worker = workers_.find(rid);
  if (worker != workers_.end()) {
    worker->second.tasks.erase(result.task_id());
    ++worker->second.tasks_done;
  }
  auto ref = tasks_.find(result.task_id());
  if (ref == tasks_.end()) {
    return Drop("unknown_task", "result for unknown task " + std::to_string(result.task_id()) +
                                    " from " + result.worker_id());
  }
  auto job_it = jobs_.find(ref->second.job_id);
  if (job_it == jobs_.end() || job_it->second->id() != result.job_id()) {
    return Drop("unknown_job", "result for task " + std::to_string(result.task_id()) +
                                   " names job '" + result.job_id() + "'");
  }
  Job& job = *job_it->second;
  Unit* unit = job.FindUnit(ref->second.unit_key);
  if (!unit || unit->final || unit->task_id != result.task_id() || !job.running()) {
    ++stats_.late_results;
    std::int64_t suppressed = 0;
    if (log_.Allow("late", Clock::now(), &suppressed)) {
      spdlog::info("late result dropped: task {} attempt {} of job {} from {} (already final)",
                   result.task_id(), result.attempt(), result.job_id(), result.worker_id());
    }
    return;
  }
  AcceptResult(rid, job, *unit, result);
}

void Coordinator::Impl::AcceptResult(const std::string& rid, Job& job, Unit& unit,
                                     const wire::Result& result) {
  switch (result.status()) {
    case wire::RESULT_STATUS_TIMEOUT:
      if (unit.worker == rid) {
        LoseTask(job, unit, "worker " + result.worker_id() + " timed out: " + result.message());
      }
      return;
    case wire::RESULT_STATUS_REJECTED:
      if (auto w = workers_.find(rid); w != workers_.end()) w->second.eligible[job.row().id] = false;
      spdlog::info("worker {} handed back task {} of job {}: {}", result.worker_id(),
                   result.task_id(), job.id(), result.message());
      if (unit.worker == rid) {
        --unit.attempt;  // not the task's fault
        job.Requeue(unit);
      }
      return;
    default: break;
  }
  StoredEvaluation evaluation;
  evaluation.result = wire::ResultFromWire(result);
  evaluation.worker_id = result.worker_id();
  evaluation.total_s = result.timings().total_s();
  const EvaluationKey key = KeyOf(job, unit);
  Status stored = Status::Ok();
  if (evaluation.result.status == EvaluationStatus::kOk) {
    stored = store_->PutEvaluation(key, evaluation);
    cache_.emplace(key.ToString(), evaluation);
  }
  TaskResultRow row{job.row().id, job.step_generation(), unit.params_key, unit.sequence,
                    unit.task_id, result.attempt(), "evaluated", evaluation};
  if (stored.ok()) stored = store_->PutTaskResult(row);
  if (!stored.ok()) spdlog::error("{}", stored.message());  // the commit fails too: Run stops
  OwnEntry& own = own_[job.row().id][unit.key];
  own.generation = job.step_generation();
  if (evaluation.result.status != EvaluationStatus::kOk) own.not_ok = evaluation;
  const auto now = Clock::now();
  if (stats_.latency_ms.size() < kMaxLatencySamples) {
    stats_.latency_ms.push_back(
        std::chrono::duration<float, std::milli>(now - unit.dispatched_at).count());
  }
  ++stats_.results_accepted;
  job.recent_completions().push_back(now);
  if (job.recent_completions().size() > 4096) job.recent_completions().pop_front();
  job.MarkFinal(unit, std::move(evaluation));
}

void Coordinator::Impl::LoseTask(Job& job, Unit& unit, const std::string& reason) {
  ++job.row().retried;
  if (unit.attempt < job.spec().evaluation.max_attempts) {
    spdlog::warn("task {} of job {} ({} on {}) goes back to the queue after attempt {}: {}",
                 unit.task_id, job.id(), unit.params_key, unit.sequence, unit.attempt, reason);
    job.Requeue(unit);
    return;
  }
  StoredEvaluation failed;
  failed.result.status = EvaluationStatus::kFailed;
  failed.result.message = "failed after " + std::to_string(unit.attempt) + " attempts: " + reason;
  if (auto w = workers_.find(unit.worker); w != workers_.end()) failed.worker_id = w->second.hello.worker_id();
  spdlog::warn("task {} of job {} is final as failed: {}", unit.task_id, job.id(),
               failed.result.message);
  TaskResultRow row{job.row().id, job.step_generation(), unit.params_key, unit.sequence,
                    unit.task_id, unit.attempt, "quarantined", failed};
  if (const Status stored = store_->PutTaskResult(row); !stored.ok()) {
    spdlog::error("{}", stored.message());
  }
  OwnEntry& own = own_[job.row().id][unit.key];
  own.generation = job.step_generation();
  own.not_ok = failed;
  job.MarkFinal(unit, std::move(failed));
}

void Coordinator::Impl::RemoveWorker(const std::string& rid, const std::string& reason) {
  auto it = workers_.find(rid);
  if (it == workers_.end()) return;
  spdlog::warn("worker {} removed: {}", it->second.hello.worker_id(), reason);
  for (std::uint64_t task_id : it->second.tasks) {
    auto ref = tasks_.find(task_id);
    if (ref == tasks_.end()) continue;
    auto job = jobs_.find(ref->second.job_id);
    if (job == jobs_.end()) continue;
    Unit* unit = job->second->FindUnit(ref->second.unit_key);
    if (unit && !unit->final && unit->worker == rid && unit->task_id == task_id) {
      LoseTask(*job->second, *unit, "worker " + it->second.hello.worker_id() + " " + reason);
    }
  }
  workers_.erase(it);
}

void Coordinator::Impl::ExpireWorkersAndLeases() {
  const auto now = Clock::now();
  const auto silence = std::chrono::milliseconds(options_.heartbeat_ms * options_.liveness);
  std::vector<std::string> dead;
  for (auto& [rid, worker] : workers_) {
    if (now - worker.last_seen > silence) {
      dead.push_back(rid);
      continue;
    }
    for (std::uint64_t task_id : worker.tasks) {
      auto ref = tasks_.find(task_id);
      if (ref == tasks_.end() || !jobs_.count(ref->second.job_id)) continue;
      Job& job = *jobs_.at(ref->second.job_id);
      Unit* unit = job.FindUnit(ref->second.unit_key);
      if (unit && !unit->final && unit->worker == rid && now > unit->deadline) {
        LoseTask(job, *unit, "lease expired (task_timeout_s " +
                                 std::to_string(job.spec().evaluation.task_timeout_s) + ")");
      }
    }
  }
  for (const std::string& rid : dead) {
    RemoveWorker(rid, "silent for more than " + std::to_string(silence.count()) + " ms");
  }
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
    spdlog::warn("worker {} gets no tasks of job {}: {}", worker.hello.worker_id(), job.id(), why);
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
    *unit = NextDispatchable(job);
    if (!*unit) continue;
    rr_cursor_ = start->first;
    return &job;
  }
  return nullptr;
}

// The job's next queued unit that needs a worker. Another job may have evaluated the same
// evaluation key since the unit was built (take it from the cache), or may be evaluating it right
// now (defer it: identical evaluations across jobs run once).
Unit* Coordinator::Impl::NextDispatchable(Job& job) {
  constexpr int kMaxDeferred = 64;  // bounds the scan of a queue that is all deferred
  for (int deferred = 0; deferred < kMaxDeferred;) {
    Unit* unit = job.PopQueued();
    if (!unit) return nullptr;
    const std::string key = KeyOf(job, *unit).ToString();
    if (auto cached = cache_.find(key); cached != cache_.end()) {
      job.MarkCached(*unit, cached->second);
      continue;
    }
    if (!LeasedByAnotherJob(key, job)) return unit;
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

void Coordinator::Impl::Dispatch() {
  for (auto& [rid, worker] : workers_) {
    while (worker.ready && static_cast<int>(worker.tasks.size()) < worker.hello.capacity()) {
      Unit* unit = nullptr;
      Job* job = NextJobFor(worker, &unit);
      if (!job) break;
      SendTask(worker, *job, *unit);
    }
  }
}

void Coordinator::Impl::SendTask(WorkerInfo& worker, Job& job, Unit& unit) {
  if (unit.task_id == 0) {
    unit.task_id = (static_cast<std::uint64_t>(epoch_) << 40) | next_task_++;
    tasks_[unit.task_id] = {job.row().id, unit.key};
  }
  ++unit.attempt;
  unit.worker = worker.routing_id;
  unit.dispatched_at = Clock::now();
  unit.deadline = unit.dispatched_at + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(
                                               job.spec().evaluation.task_timeout_s));
  worker.tasks.insert(unit.task_id);
  wire::Envelope envelope;
  wire::Task& task = *envelope.mutable_task();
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
  ++stats_.tasks_dispatched;
  if (!SendToWorker(worker.routing_id, envelope)) {
    // Not delivered (the peer's connection is gone): not an attempt of the task.
    worker.tasks.erase(unit.task_id);
    worker.ready = false;
    --unit.attempt;
    job.Requeue(unit);
    return;
  }
  leased_keys_[KeyOf(job, unit).ToString()] = {job.row().id, unit.key};
}

bool Coordinator::Impl::SendToWorker(const std::string& rid, const wire::Envelope& envelope) {
  const std::string payload = wire::Encode(envelope);
  try {
    if (!workers_socket_.send(zmq::buffer(rid), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      Drop("send", "worker queue full");
      return false;
    }
    workers_socket_.send(zmq::buffer(payload), zmq::send_flags::dontwait);
    return true;
  } catch (const zmq::error_t& e) {
    // EHOSTUNREACH (ROUTER_MANDATORY): the peer is gone; it expires by silence.
    Drop("send", std::string("to a departed peer: ") + e.what());
    return false;
  }
}

void Coordinator::Impl::SendHeartbeats() {
  wire::Envelope heartbeat;
  heartbeat.mutable_heartbeat();
  for (const auto& [rid, worker] : workers_) SendToWorker(rid, heartbeat);
  next_heartbeat_ = Clock::now() + std::chrono::milliseconds(options_.heartbeat_ms);
}

void Coordinator::Impl::DrainControl() {
  Drain(control_socket_, "control_socket", options_.max_messages_per_pass,
        [this](std::vector<zmq::message_t>& frames) { HandleControlFrames(frames); });
}

void Coordinator::Impl::HandleControlFrames(std::vector<zmq::message_t>& frames) {
  if (frames.size() != 3 || frames[1].size() != 0) {
    return Drop("control_frames", "control message with " + std::to_string(frames.size()) +
                                      " frames (expected a REQ envelope)");
  }
  wire::Envelope reply;
  StatusOr<wire::Envelope> request =
      wire::Decode(std::string_view(frames[2].data<char>(), frames[2].size()));
  Status valid = request.ok() ? wire::CheckVersion(*request) : request.status();
  if (valid.ok()) valid = wire::ValidateControlRequest(*request);
  if (valid.ok()) {
    *reply.mutable_control_reply() = HandleControl(request->control_request());
  } else {
    Drop("control_invalid", valid.message());
    reply.mutable_control_reply()->set_ok(false);
    reply.mutable_control_reply()->add_errors("invalid request: " + valid.message());
  }
  pending_replies_.emplace_back(ToText(frames[0]), wire::Encode(reply));
}

}  // namespace galimo
