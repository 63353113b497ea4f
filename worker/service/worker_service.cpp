#include "worker/service/worker_service.hpp"

#include <unistd.h>

#include <chrono>
#include <algorithm>
#include <condition_variable>
#include <deque>
#include <iterator>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include <spdlog/spdlog.h>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "proto/endpoint_file.hpp"
#include "proto/wire.hpp"

namespace galimo {
namespace {

using Clock = std::chrono::steady_clock;

std::string DefaultWorkerId() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string(host) + ":" + std::to_string(getpid());
}

std::string SoftwareVersion() { return "galimo 0.1.0"; }

// A random id of this worker process: a reconnect repeats it, so the coordinator can tell the same
// process on a new connection from another process that gives the same name.
std::string NewSession() {
  std::random_device device;
  char text[33];
  std::snprintf(text, sizeof text, "%08x%08x%08x%08x", device(), device(), device(), device());
  return text;
}

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

// A task this worker holds, from its arrival to its result's sending (or its abandon).
struct HeldTask {
  std::uint64_t local = 0;             // this process's number for it (an adoption changes its id)
  wire::Task task;                     // as the coordinator knows it now
  bool abandoned = false;              // no longer wanted: it still runs, its result is dropped
  std::optional<wire::Result> result;  // finished, not yet sent
};

}  // namespace

class WorkerService::Impl {
 public:
  Impl(WorkerOptions options, std::vector<WorkerDataset> datasets,
       std::unique_ptr<Evaluator> evaluator, zmq::context_t* context)
      : options_(std::move(options)),
        datasets_(std::move(datasets)),
        evaluator_(std::move(evaluator)),
        own_context_(context ? 0 : 1),
        context_(context ? context : &own_context_),
        signal_in_(*context_, zmq::socket_type::pair),
        signal_out_(*context_, zmq::socket_type::pair),
        dealer_context_(context ? nullptr : std::make_unique<zmq::context_t>(1)),
        session_(NewSession()) {
    if (options_.worker_id.empty()) options_.worker_id = DefaultWorkerId();
    const std::string signal = "inproc://galimo-worker-" + std::to_string(reinterpret_cast<std::uintptr_t>(this));
    signal_in_.bind(signal);
    signal_out_.connect(signal);
    heartbeat_ms_ = options_.heartbeat_ms;
    backoff_ms_ = options_.reconnect_initial_ms;
    eval_thread_ = std::thread([this] { EvalLoop(); });
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      quit_ = true;
    }
    cancel_ = true;
    cv_.notify_all();
    eval_thread_.join();
  }

  WorkerOutcome Run(const std::atomic<bool>& stop);

 private:
  void EvalLoop();
  bool Connect();                                   // false: no endpoint to connect to yet
  bool Backoff(const std::atomic<bool>& stop);
  void Send(wire::Envelope envelope);
  void SendHello();
  void SendReady();
  void Flush();  // delivers what was sent, then closes the socket (end of Run)
  Clock::time_point BeginStop();                   // the deadline of the stop grace period
  std::optional<Status> PollOnce(bool stopping);   // a fatal Status: the coordinator rejected us
  void SendPendingResults();
  bool SayGoodbye();                               // true if a task in hand was handed back
  void SendHeartbeatIfDue(Clock::time_point now);
  std::optional<Status> HandleMessage(std::vector<zmq::message_t>& frames, bool stopping);
  void HandleWelcome(const wire::Welcome& welcome);
  void HandleAbandon(const wire::Abandon& abandon);
  void StartTasks(const wire::Tasks& tasks, bool stopping);
  void Refuse(const wire::Task& task, wire::RejectReason reason, const std::string& why);
  void HandBackWaiting(const std::string& why);
  void CollectDone();
  HeldTask* Find(std::uint64_t local);
  void Drop(std::uint64_t local);
  bool Hung(Clock::time_point now) const;
  void GiveUpHungTask();
  wire::Result Evaluate(const wire::Task& task);

  WorkerOptions options_;
  std::vector<WorkerDataset> datasets_;
  std::unique_ptr<Evaluator> evaluator_;
  zmq::context_t own_context_;
  zmq::context_t* context_;
  zmq::socket_t signal_in_, signal_out_;
  // The coordinator socket lives in its own context when the service owns its contexts, so the
  // stop path can flush Goodbye (zmq_ctx_term waits out the linger) before the process exits.
  std::unique_ptr<zmq::context_t> dealer_context_;
  std::unique_ptr<zmq::socket_t> socket_;
  std::string endpoint_;  // the coordinator endpoint of the last connection attempt
  const std::string session_;

  // Socket thread only.
  bool welcomed_ = false;
  std::vector<HeldTask> held_;  // in arrival order, which is the evaluation order
  std::uint64_t next_local_ = 1;
  Clock::time_point last_heard_{}, next_heartbeat_{};
  int heartbeat_ms_ = 1000;
  int backoff_ms_ = 1000;
  std::int64_t evaluations_ = 0;

  // Shared with the evaluation thread.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::pair<std::uint64_t, wire::Task>> waiting_;  // held tasks not started yet
  std::vector<std::pair<std::uint64_t, wire::Result>> done_;  // finished, not yet collected
  bool quit_ = false;
  std::atomic<std::uint64_t> running_{0};                     // local number of the evaluation
  std::atomic<double> progress_{0.0};
  std::atomic<bool> cancel_{false};                           // stop the evaluation in hand
  std::atomic<Clock::rep> deadline_{Clock::time_point::max().time_since_epoch().count()};
  std::thread eval_thread_;
};

void WorkerService::Impl::Send(wire::Envelope envelope) {
  envelope.set_protocol_version(options_.protocol_version ? options_.protocol_version
                                                          : wire::kProtocolVersion);
  const std::string payload = envelope.SerializeAsString();
  try {
    socket_->send(zmq::buffer(payload), zmq::send_flags::dontwait);
  } catch (const zmq::error_t& e) {
    spdlog::warn("send failed: {}", e.what());
  }
}

void WorkerService::Impl::Flush() {
  if (!socket_) return;
  socket_->set(zmq::sockopt::linger, 2000);
  socket_.reset();
  if (dealer_context_) dealer_context_->close();  // blocks until sent or 2 s passed
}

void WorkerService::Impl::SendHello() {
  wire::Envelope envelope;
  wire::WorkerHello& hello = *envelope.mutable_hello();
  hello.set_worker_id(options_.worker_id);
  hello.set_software_version(SoftwareVersion());
  hello.set_pipeline_hash(evaluator_->pipeline_hash());
  hello.set_evaluator(evaluator_->name());
  hello.set_capacity(options_.capacity);
  hello.set_session(session_);
  for (const HeldTask& held : held_) {
    if (!held.abandoned) *hello.add_in_hand() = held.task;
  }
  for (const WorkerDataset& dataset : datasets_) {
    wire::DatasetInfo& info = *hello.add_datasets();
    info.set_name(dataset.name);
    for (const WorkerSequence& s : dataset.sequences) {
      wire::SequenceInfo& sequence = *info.add_sequences();
      sequence.set_name(s.name);
      sequence.set_fingerprint(s.fingerprint);
      sequence.set_frames(s.frames);
    }
  }
  welcomed_ = false;
  Send(std::move(envelope));
}

void WorkerService::Impl::SendReady() {
  wire::Envelope ready;
  ready.mutable_ready()->set_free_slots(std::max(0, options_.capacity - static_cast<int>(held_.size())));
  Send(std::move(ready));
}

// (Re)opens the socket; with an endpoint file, reads it first (the coordinator's endpoint and key
// as of now). False when the file cannot be read yet: the caller backs off and tries again.
bool WorkerService::Impl::Connect() {
  std::string endpoint = options_.coordinator_endpoint;
  std::optional<wire::CurveClientKeys> keys = options_.keys;
  if (!options_.coordinator_file.empty()) {
    StatusOr<wire::CoordinatorEndpoints> published = wire::ReadEndpointFile(options_.coordinator_file);
    if (!published.ok()) {
      spdlog::warn("{}", published.message());
      return false;
    }
    endpoint = published->worker;
    if (keys && !published->public_key.empty()) keys->server_public_z85 = published->public_key;
  }
  endpoint_ = endpoint;
  try {
    socket_ = std::make_unique<zmq::socket_t>(dealer_context_ ? *dealer_context_ : *context_,
                                              zmq::socket_type::dealer);
    socket_->set(zmq::sockopt::linger, 0);
    socket_->set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(wire::kMaxMessageBytes));
    if (keys) wire::MakeCurveClient(*socket_, *keys);
    socket_->connect(endpoint);
  } catch (const zmq::error_t& e) {  // a host that does not resolve, a malformed endpoint or key
    spdlog::warn("cannot connect to {}{}: {}", endpoint,
                 options_.coordinator_file.empty() ? "" : " (from " + options_.coordinator_file.string() + ")",
                 e.what());
    socket_.reset();
    return false;
  }
  last_heard_ = Clock::now();
  next_heartbeat_ = last_heard_ + std::chrono::milliseconds(heartbeat_ms_);
  SendHello();
  return true;
}

// Waits out the back-off (collecting finished evaluations meanwhile); false if stopped.
bool WorkerService::Impl::Backoff(const std::atomic<bool>& stop) {
  while (true) {
    spdlog::warn("no answer from the coordinator at {}{} for {} ms: reconnecting in {} ms",
                 endpoint_.empty() ? "(none yet)" : endpoint_,
                 options_.coordinator_file.empty() ? "" : " (" + options_.coordinator_file.string() + ")",
                 heartbeat_ms_ * options_.liveness, backoff_ms_);
    socket_.reset();
    const auto until = Clock::now() + std::chrono::milliseconds(backoff_ms_);
    backoff_ms_ = std::min(2 * backoff_ms_, options_.reconnect_max_ms);
    while (Clock::now() < until) {
      if (stop.load()) return false;
      zmq::pollitem_t items[] = {{signal_in_.handle(), 0, ZMQ_POLLIN, 0}};
      try {
        zmq::poll(items, 1, std::chrono::milliseconds(50));
      } catch (const zmq::error_t& e) {  // EINTR: a signal (SIGTERM) arrived; `stop` says what to do
        if (e.num() != EINTR) spdlog::warn("poll: {}", e.what());
        continue;
      }
      if (items[0].revents & ZMQ_POLLIN) CollectDone();
    }
    if (Connect()) return true;
  }
}

HeldTask* WorkerService::Impl::Find(std::uint64_t local) {
  auto it = std::find_if(held_.begin(), held_.end(), [&](const HeldTask& h) { return h.local == local; });
  return it == held_.end() ? nullptr : &*it;
}

void WorkerService::Impl::Drop(std::uint64_t local) {
  held_.erase(std::remove_if(held_.begin(), held_.end(), [&](const HeldTask& h) { return h.local == local; }),
              held_.end());
}

// The evaluation thread's finished tasks: kept for sending, or dropped when abandoned (the slot is
// free again).
void WorkerService::Impl::CollectDone() {
  // One signal per call: a second one (rare) makes the next poll return at once, which costs no
  // more than reading on to "would block" here every time.
  zmq::message_t ignored;
  (void)signal_in_.recv(ignored, zmq::recv_flags::dontwait);
  std::vector<std::pair<std::uint64_t, wire::Result>> done;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done.swap(done_);
  }
  bool freed = false;
  for (auto& [local, result] : done) {
    HeldTask* held = Find(local);
    if (!held) continue;
    if (held->abandoned) {
      spdlog::info("abandoned task {} stopped", held->task.task_id());
      Drop(local);
      freed = true;
      continue;
    }
    held->result = std::move(result);
  }
  if (freed && welcomed_) SendReady();
}

void WorkerService::Impl::Refuse(const wire::Task& task, wire::RejectReason reason,
                                 const std::string& why) {
  wire::Envelope envelope;
  wire::Result& result = *envelope.mutable_results()->add_results();
  result.set_job_id(task.job_id());
  result.set_task_id(task.task_id());
  result.set_attempt(task.attempt());
  result.set_status(wire::RESULT_STATUS_REJECTED);
  result.set_reject_reason(reason);
  result.set_worker_id(options_.worker_id);
  result.set_message(why);
  Send(std::move(envelope));
}

// Held beyond the capacity (the coordinator's count differs from ours) or arriving while we stop:
// handed back at once. The others wait their turn on the evaluation thread.
void WorkerService::Impl::StartTasks(const wire::Tasks& tasks, bool stopping) {
  bool added = false;
  for (const wire::Task& task : tasks.tasks()) {
    if (static_cast<int>(held_.size()) >= options_.capacity) {
      Refuse(task, wire::REJECT_REASON_BUSY, "busy with " + std::to_string(held_.size()) + " task(s)");
    } else if (stopping) {
      Refuse(task, wire::REJECT_REASON_STOPPING, "worker stopping");
    } else {
      held_.push_back({next_local_++, task, false, std::nullopt});
      std::lock_guard<std::mutex> lock(mutex_);
      waiting_.emplace_back(held_.back().local, task);
      added = true;
    }
  }
  if (added) cv_.notify_all();
}

// The tasks not started yet go back to the coordinator (requeued at once, no attempt).
void WorkerService::Impl::HandBackWaiting(const std::string& why) {
  std::deque<std::pair<std::uint64_t, wire::Task>> waiting;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    waiting.swap(waiting_);
  }
  for (const auto& [local, task] : waiting) {
    if (HeldTask* held = Find(local); held && !held->abandoned) {
      Refuse(held->task, wire::REJECT_REASON_STOPPING, why);
    }
    Drop(local);
  }
}

// The coordinator keeps the tasks in hand under the ids and attempts it gives; their results
// (sent later, or still running) then count.
void WorkerService::Impl::HandleWelcome(const wire::Welcome& welcome) {
  welcomed_ = true;
  heartbeat_ms_ = welcome.heartbeat_ms();
  backoff_ms_ = options_.reconnect_initial_ms;
  spdlog::info("welcomed by coordinator {} (heartbeat {} ms)", welcome.coordinator_id(), heartbeat_ms_);
  for (const wire::Adoption& adoption : welcome.adopted()) {
    for (HeldTask& held : held_) {
      if (held.abandoned || held.task.task_id() != adoption.old_task_id()) continue;
      held.task.set_task_id(adoption.task_id());
      held.task.set_attempt(adoption.attempt());
      spdlog::info("the coordinator keeps task {} as task {}", adoption.old_task_id(), adoption.task_id());
      break;
    }
  }
  SendReady();
}

// A finished or waiting task is dropped at once; a running one is asked to stop, and its result
// dropped when it comes.
void WorkerService::Impl::HandleAbandon(const wire::Abandon& abandon) {
  auto it = std::find_if(held_.begin(), held_.end(), [&](const HeldTask& h) {
    return !h.abandoned && h.task.task_id() == abandon.task_id();
  });
  if (it == held_.end()) return;
  spdlog::info("abandoning task {}: {}", abandon.task_id(), abandon.reason());
  const std::uint64_t local = it->local;
  bool running = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::size_t before = waiting_.size();
    waiting_.erase(std::remove_if(waiting_.begin(), waiting_.end(),
                                  [&](const auto& w) { return w.first == local; }),
                   waiting_.end());
    running = waiting_.size() == before && !it->result && running_ == local;
    if (running) cancel_ = true;
  }
  if (running) {
    it->abandoned = true;
    return;
  }
  Drop(local);
  if (welcomed_) SendReady();
}

std::optional<Status> WorkerService::Impl::HandleMessage(std::vector<zmq::message_t>& frames,
                                                          bool stopping) {
  if (frames.size() != 1) {
    spdlog::warn("dropped a coordinator message of {} frames", frames.size());
    return std::nullopt;
  }
  StatusOr<wire::Envelope> envelope =
      wire::Decode(std::string_view(frames[0].data<char>(), frames[0].size()));
  if (!envelope.ok()) {
    spdlog::warn("dropped a coordinator message: {}", envelope.message());
    return std::nullopt;
  }
  if (envelope->body_case() == wire::Envelope::kReject) {
    return Status::Error("rejected by the coordinator: " + envelope->reject().reason());
  }
  Status valid = wire::CheckVersion(*envelope);
  if (valid.ok()) valid = wire::ValidateFromCoordinator(*envelope);
  if (!valid.ok()) {
    spdlog::warn("dropped a coordinator message: {}", valid.message());
    return std::nullopt;
  }
  last_heard_ = Clock::now();
  switch (envelope->body_case()) {
    case wire::Envelope::kWelcome: HandleWelcome(envelope->welcome()); break;
    case wire::Envelope::kTasks: StartTasks(envelope->tasks(), stopping); break;
    case wire::Envelope::kAbandon: HandleAbandon(envelope->abandon()); break;
    case wire::Envelope::kReconnect: SendHello(); break;
    case wire::Envelope::kShutdown:
      spdlog::info("coordinator shutting down: {}", envelope->shutdown().reason());
      last_heard_ = Clock::now() - std::chrono::milliseconds(heartbeat_ms_ * options_.liveness + 1);
      break;
    default: break;
  }
  return std::nullopt;
}

// Tasks not started yet are handed back at once; the one running may finish within the grace.
Clock::time_point WorkerService::Impl::BeginStop() {
  spdlog::info("stopping: {}", held_.empty() ? "idle" : "finishing the task in hand");
  HandBackWaiting("worker stopping: task handed back");
  return Clock::now() + Seconds(options_.stop_grace_s);
}

std::optional<Status> WorkerService::Impl::PollOnce(bool stopping) {
  zmq::pollitem_t items[] = {{socket_->handle(), 0, ZMQ_POLLIN, 0},
                             {signal_in_.handle(), 0, ZMQ_POLLIN, 0}};
  try {
    zmq::poll(items, 2, std::chrono::milliseconds(std::min(heartbeat_ms_, 100)));
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) spdlog::warn("poll: {}", e.what());
    return std::nullopt;
  }
  if (items[1].revents & ZMQ_POLLIN) CollectDone();
  for (int i = 0; (items[0].revents & ZMQ_POLLIN) && i < 1000; ++i) {
    std::vector<zmq::message_t> frames;
    if (!zmq::recv_multipart(*socket_, std::back_inserter(frames), zmq::recv_flags::dontwait)) break;
    if (std::optional<Status> fatal = HandleMessage(frames, stopping)) return fatal;
  }
  return std::nullopt;
}

// Every finished result in as few messages as fit, each naming its task as the coordinator knows
// it now (it may have been adopted under another id while it ran).
void WorkerService::Impl::SendPendingResults() {
  if (!welcomed_) return;
  std::vector<wire::Result> results;
  for (HeldTask& held : held_) {
    if (!held.result) continue;
    held.result->set_task_id(held.task.task_id());
    held.result->set_attempt(held.task.attempt());
    results.push_back(std::move(*held.result));
  }
  if (results.empty()) return;
  held_.erase(std::remove_if(held_.begin(), held_.end(), [](const HeldTask& h) { return h.result.has_value(); }),
              held_.end());
  for (wire::Envelope& batch : wire::Batches(results, [](wire::Envelope& e, const wire::Result& r) {
         *e.mutable_results()->add_results() = r;
       })) {
    Send(std::move(batch));
  }
  evaluations_ += static_cast<std::int64_t>(results.size());
}

bool WorkerService::Impl::SayGoodbye() {
  bool handed_back = false;
  for (const HeldTask& held : held_) {
    if (held.abandoned) continue;
    Refuse(held.task, wire::REJECT_REASON_STOPPING, "worker stopping: task handed back");
    handed_back = true;
  }
  wire::Envelope goodbye;
  goodbye.mutable_goodbye()->set_reason("worker stopping");
  Send(std::move(goodbye));
  Flush();
  return handed_back || !held_.empty();
}

void WorkerService::Impl::SendHeartbeatIfDue(Clock::time_point now) {
  if (now < next_heartbeat_) return;
  const HeldTask* running = Find(running_.load());
  wire::Envelope heartbeat;
  heartbeat.mutable_heartbeat()->set_task_id(running ? running->task.task_id() : 0);
  heartbeat.mutable_heartbeat()->set_progress(running ? progress_.load() : 0.0);
  Send(std::move(heartbeat));
  next_heartbeat_ = now + std::chrono::milliseconds(heartbeat_ms_);
}

// Past its time limit the evaluation was asked to stop; `hung_grace_s` later it still runs.
bool WorkerService::Impl::Hung(Clock::time_point now) const {
  const Clock::time_point deadline{Clock::duration(deadline_.load())};
  return running_.load() != 0 && deadline != Clock::time_point::max() &&
         now > deadline + Seconds(options_.hung_grace_s);
}

void WorkerService::Impl::GiveUpHungTask() {
  HandBackWaiting("worker giving up: an evaluation hung");
  const HeldTask* running = Find(running_.load());  // after the hand-back, which erases
  if (running && !running->abandoned) {
    spdlog::error("task {} still runs {} s past its time limit: giving it up, the worker exits",
                  running->task.task_id(), options_.hung_grace_s);
    wire::Envelope envelope;
    wire::Result& result = *envelope.mutable_results()->add_results();
    result.set_job_id(running->task.job_id());
    result.set_task_id(running->task.task_id());
    result.set_attempt(running->task.attempt());
    result.set_status(wire::RESULT_STATUS_TIMEOUT);
    result.set_worker_id(options_.worker_id);
    result.set_message("the evaluation did not stop at its time limit; the worker gave it up");
    Send(std::move(envelope));
  }
  wire::Envelope goodbye;
  goodbye.mutable_goodbye()->set_reason("an evaluation hung");
  Send(std::move(goodbye));
  Flush();
}

// The socket thread: read, send the finished results, stop, reconnect or heartbeat.
WorkerOutcome WorkerService::Impl::Run(const std::atomic<bool>& stop) {
  WorkerOutcome outcome;
  if (!Connect() && !Backoff(stop)) return outcome;
  std::optional<Clock::time_point> stop_deadline;
  while (true) {
    if (stop.load() && !stop_deadline) stop_deadline = BeginStop();
    if (std::optional<Status> fatal = PollOnce(stop_deadline.has_value())) {
      outcome.status = *fatal;
      break;
    }
    SendPendingResults();
    const auto now = Clock::now();
    if (stop_deadline && (held_.empty() || now >= *stop_deadline)) {
      outcome.evaluation_running = SayGoodbye();
      break;
    }
    if (Hung(now)) {
      GiveUpHungTask();
      outcome.hung = outcome.evaluation_running = true;
      break;
    }
    if (now - last_heard_ > std::chrono::milliseconds(heartbeat_ms_ * options_.liveness)) {
      if (!Backoff(stop)) {
        outcome.evaluation_running = !held_.empty();
        break;
      }
      continue;
    }
    SendHeartbeatIfDue(now);
  }
  outcome.evaluations = evaluations_;
  return outcome;
}

wire::Result WorkerService::Impl::Evaluate(const wire::Task& task) {
  const auto start = Clock::now();
  EvaluationResult result;
  wire::RejectReason reject = wire::REJECT_REASON_UNSPECIFIED;
  const WorkerDataset* dataset = nullptr;
  for (const WorkerDataset& d : datasets_) {
    if (d.name == task.dataset()) dataset = &d;
  }
  const WorkerSequence* sequence = dataset ? dataset->Find(task.sequence()) : nullptr;
  const LimoParams params = *wire::FromWire(task.params());  // validated on arrival
  if (!sequence) {
    result.status = EvaluationStatus::kRejected;
    reject = wire::REJECT_REASON_NOT_ELIGIBLE;
    result.message = "no sequence " + task.sequence() + " of dataset " + task.dataset() + " here";
  } else if (!task.fingerprint().empty() && task.fingerprint() != sequence->fingerprint) {
    result.status = EvaluationStatus::kRejected;
    reject = wire::REJECT_REASON_NOT_ELIGIBLE;
    result.message = "fingerprint of " + task.sequence() + " here is " + sequence->fingerprint;
  } else {
    EvaluationRequest request{task.dataset(), dataset->root, task.sequence(), params, task.with_poses()};
    const auto keep_going = [this](double fraction) {
      progress_ = fraction;
      return !cancel_ && Clock::now().time_since_epoch().count() < deadline_.load();
    };
    try {
      result = evaluator_->Evaluate(request, keep_going);
    } catch (const std::exception& e) {
      result = EvaluationResult{};
      result.status = EvaluationStatus::kError;
      result.message = std::string("evaluator threw: ") + e.what();
    }
    if (result.frames == 0) result.frames = sequence->frames;
  }
  wire::Result out;
  wire::ResultToWire(result, task.sequence(), &out);
  out.set_reject_reason(reject);
  out.set_job_id(task.job_id());
  out.set_task_id(task.task_id());
  out.set_attempt(task.attempt());
  out.set_worker_id(options_.worker_id);
  out.mutable_timings()->set_total_s(std::chrono::duration<double>(Clock::now() - start).count());
  if (spdlog::should_log(spdlog::level::info)) {  // the line's arguments cost more than a task
    // A stop asked for here (its task abandoned, the worker on its way out) is no time-out, though
    // the evaluator cannot tell the two apart; its result is dropped or handed back.
    const bool asked = result.status == EvaluationStatus::kTimeout && cancel_;
    spdlog::info("evaluated task {} attempt {} of job {}: {} on {} -> {}", task.task_id(),
                 task.attempt(), task.job_id(), FormatValues(params), task.sequence(),
                 result.status == EvaluationStatus::kOk ? std::string("ok")
                 : asked ? "interrupted, " + result.message
                         : std::string(NameOf(kEvaluationStatusNames, result.status)) + ": " + result.message);
  }
  return out;
}

// Takes the held tasks in order; its time limit runs from its start, not its arrival. The socket
// thread hears of finished ones through one signal per batch collected.
void WorkerService::Impl::EvalLoop() {
  while (true) {
    std::pair<std::uint64_t, wire::Task> next;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return quit_ || !waiting_.empty(); });
      if (quit_) return;
      next = std::move(waiting_.front());
      waiting_.pop_front();
      const double timeout_s = next.second.timeout_s();
      deadline_ = (timeout_s > 0 ? Clock::now() + Seconds(timeout_s) : Clock::time_point::max())
                      .time_since_epoch().count();
      progress_ = 0.0;
      cancel_ = false;
      running_ = next.first;  // after its deadline: Hung() reads both without the lock
    }
    wire::Result result = Evaluate(next.second);
    bool first = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      first = done_.empty();
      done_.emplace_back(next.first, std::move(result));
      running_ = 0;
    }
    if (first) signal_out_.send(zmq::str_buffer("done"), zmq::send_flags::dontwait);
  }
}

WorkerService::WorkerService(WorkerOptions options, std::vector<WorkerDataset> datasets,
                             std::unique_ptr<Evaluator> evaluator, zmq::context_t* context)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(datasets), std::move(evaluator),
                                   context)) {}

WorkerService::~WorkerService() = default;

WorkerOutcome WorkerService::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }

}  // namespace galimo
