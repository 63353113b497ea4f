#include "worker/service/worker_service.hpp"

#include <unistd.h>

#include <chrono>
#include <condition_variable>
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
  void Send(const wire::Envelope& envelope);
  void SendHello();
  void SendReady();
  void Flush();  // delivers what was sent, then closes the socket (end of Run)
  Clock::time_point BeginStop();                   // the deadline of the stop grace period
  std::optional<Status> PollOnce(bool stopping);   // a fatal Status: the coordinator rejected us
  void SendPendingResult();
  bool SayGoodbye();                               // true if a running task was handed back
  void SendHeartbeatIfDue(Clock::time_point now);
  std::optional<Status> HandleMessage(std::vector<zmq::message_t>& frames, bool stopping);
  void HandleWelcome(const wire::Welcome& welcome);
  void HandleAbandon(const wire::Abandon& abandon);
  void StartTask(const wire::Task& task);
  void Refuse(const wire::Task& task, wire::RejectReason reason, const std::string& why);
  void CollectDone();
  void FreeSlot();
  void Label(wire::Envelope& result) const;
  bool Hung(Clock::time_point now) const;
  void GiveUpHungTask();
  wire::Envelope Evaluate(const wire::Task& task);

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
  bool busy_ = false;       // a task is on the evaluation thread or its result is unsent
  bool abandoned_ = false;  // the coordinator no longer wants the task in hand: no result
  std::optional<wire::Task> current_task_;
  std::optional<wire::Envelope> unsent_result_;
  Clock::time_point task_deadline_ = Clock::time_point::max();
  Clock::time_point last_heard_{}, next_heartbeat_{};
  int heartbeat_ms_ = 1000;
  int backoff_ms_ = 1000;
  std::int64_t evaluations_ = 0;

  // Shared with the evaluation thread.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<wire::Task> next_;
  std::optional<wire::Envelope> done_;
  bool quit_ = false;
  std::atomic<double> progress_{0.0};
  std::atomic<bool> cancel_{false};                          // stop the evaluation in hand
  std::atomic<Clock::rep> deadline_{Clock::time_point::max().time_since_epoch().count()};
  std::thread eval_thread_;
};

void WorkerService::Impl::Send(const wire::Envelope& envelope) {
  wire::Envelope copy = envelope;
  copy.set_protocol_version(options_.protocol_version ? options_.protocol_version
                                                      : wire::kProtocolVersion);
  const std::string payload = copy.SerializeAsString();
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
  hello.set_capacity(1);
  hello.set_session(session_);
  if (busy_ && current_task_ && !abandoned_) *hello.add_in_hand() = *current_task_;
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
  Send(envelope);
}

void WorkerService::Impl::SendReady() {
  wire::Envelope ready;
  ready.mutable_ready()->set_free_slots(busy_ ? 0 : 1);
  Send(ready);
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

// Waits out the back-off (collecting a finished evaluation meanwhile); false if stopped.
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

void WorkerService::Impl::CollectDone() {
  zmq::message_t ignored;
  while (signal_in_.recv(ignored, zmq::recv_flags::dontwait)) {
  }
  std::optional<wire::Envelope> done;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done.swap(done_);
  }
  if (!done) return;
  if (abandoned_) {  // nobody wants it: the slot is free again
    spdlog::info("abandoned task {} stopped", done->result().task_id());
    FreeSlot();
    if (welcomed_) SendReady();
    return;
  }
  unsent_result_ = std::move(done);
  Label(*unsent_result_);  // the task may have been adopted under another id while it ran
}

// A result names the task in hand as the coordinator knows it now.
void WorkerService::Impl::Label(wire::Envelope& result) const {
  if (!current_task_) return;
  result.mutable_result()->set_task_id(current_task_->task_id());
  result.mutable_result()->set_attempt(current_task_->attempt());
}

void WorkerService::Impl::FreeSlot() {
  busy_ = false;
  abandoned_ = false;
  current_task_.reset();
  unsent_result_.reset();
  task_deadline_ = Clock::time_point::max();
}

void WorkerService::Impl::Refuse(const wire::Task& task, wire::RejectReason reason,
                                 const std::string& why) {
  wire::Envelope envelope;
  wire::Result& result = *envelope.mutable_result();
  result.set_job_id(task.job_id());
  result.set_task_id(task.task_id());
  result.set_attempt(task.attempt());
  result.set_status(wire::RESULT_STATUS_REJECTED);
  result.set_reject_reason(reason);
  result.set_worker_id(options_.worker_id);
  result.set_message(why);
  Send(envelope);
}

void WorkerService::Impl::StartTask(const wire::Task& task) {
  busy_ = true;
  abandoned_ = false;
  current_task_ = task;
  progress_ = 0.0;
  cancel_ = false;
  task_deadline_ = task.timeout_s() > 0 ? Clock::now() + Seconds(task.timeout_s())
                                        : Clock::time_point::max();
  deadline_ = task_deadline_.time_since_epoch().count();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    next_ = task;
  }
  cv_.notify_all();
}

// The coordinator keeps the task in hand under the id and attempt it gives; the result (sent or
// still running) is relabelled so it counts.
void WorkerService::Impl::HandleWelcome(const wire::Welcome& welcome) {
  welcomed_ = true;
  heartbeat_ms_ = welcome.heartbeat_ms();
  backoff_ms_ = options_.reconnect_initial_ms;
  spdlog::info("welcomed by coordinator {} (heartbeat {} ms)", welcome.coordinator_id(), heartbeat_ms_);
  for (const wire::Adoption& adoption : welcome.adopted()) {
    if (!current_task_ || current_task_->task_id() != adoption.old_task_id()) continue;
    current_task_->set_task_id(adoption.task_id());
    current_task_->set_attempt(adoption.attempt());
    if (unsent_result_) Label(*unsent_result_);
    spdlog::info("the coordinator keeps task {} as task {}", adoption.old_task_id(), adoption.task_id());
  }
  SendReady();
}

void WorkerService::Impl::HandleAbandon(const wire::Abandon& abandon) {
  if (!busy_ || !current_task_ || current_task_->task_id() != abandon.task_id()) return;
  spdlog::info("abandoning task {}: {}", abandon.task_id(), abandon.reason());
  abandoned_ = true;
  cancel_ = true;
  if (unsent_result_) {  // finished already: drop the result, the slot is free
    FreeSlot();
    if (welcomed_) SendReady();
  }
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
    case wire::Envelope::kTask: {
      const wire::Task& task = envelope->task();
      if (busy_) {
        Refuse(task, wire::REJECT_REASON_BUSY,
               "busy with task " + std::to_string(current_task_ ? current_task_->task_id() : 0));
      } else if (stopping) {
        Refuse(task, wire::REJECT_REASON_STOPPING, "worker stopping");
      } else {
        StartTask(task);
      }
      break;
    }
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

Clock::time_point WorkerService::Impl::BeginStop() {
  spdlog::info("stopping: {}", busy_ ? "finishing the task in hand" : "idle");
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

void WorkerService::Impl::SendPendingResult() {
  if (!welcomed_ || !unsent_result_) return;
  Send(*unsent_result_);
  FreeSlot();
  ++evaluations_;
}

bool WorkerService::Impl::SayGoodbye() {
  const bool handed_back = busy_ && current_task_ && !abandoned_;
  if (handed_back) {
    Refuse(*current_task_, wire::REJECT_REASON_STOPPING, "worker stopping: task handed back");
  }
  wire::Envelope goodbye;
  goodbye.mutable_goodbye()->set_reason("worker stopping");
  Send(goodbye);
  Flush();
  return handed_back || busy_;
}

void WorkerService::Impl::SendHeartbeatIfDue(Clock::time_point now) {
  if (now < next_heartbeat_) return;
  wire::Envelope heartbeat;
  heartbeat.mutable_heartbeat()->set_task_id(current_task_ ? current_task_->task_id() : 0);
  heartbeat.mutable_heartbeat()->set_progress(busy_ ? progress_.load() : 0.0);
  Send(heartbeat);
  next_heartbeat_ = now + std::chrono::milliseconds(heartbeat_ms_);
}

// Past its time limit the evaluation was asked to stop; `hung_grace_s` later it still runs.
bool WorkerService::Impl::Hung(Clock::time_point now) const {
  return busy_ && !unsent_result_ && task_deadline_ != Clock::time_point::max() &&
         now > task_deadline_ + Seconds(options_.hung_grace_s);
}

void WorkerService::Impl::GiveUpHungTask() {
  spdlog::error("task {} still runs {} s past its time limit: giving it up, the worker exits",
                current_task_->task_id(), options_.hung_grace_s);
  wire::Envelope envelope;
  wire::Result& result = *envelope.mutable_result();
  result.set_job_id(current_task_->job_id());
  result.set_task_id(current_task_->task_id());
  result.set_attempt(current_task_->attempt());
  result.set_status(wire::RESULT_STATUS_TIMEOUT);
  result.set_worker_id(options_.worker_id);
  result.set_message("the evaluation did not stop at its time limit; the worker gave it up");
  Send(envelope);
  wire::Envelope goodbye;
  goodbye.mutable_goodbye()->set_reason("an evaluation hung");
  Send(goodbye);
  Flush();
}

// The socket thread: read, send the finished result, stop, reconnect or heartbeat.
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
    SendPendingResult();
    const auto now = Clock::now();
    if (stop_deadline && (!busy_ || now >= *stop_deadline)) {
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
        outcome.evaluation_running = busy_;
        break;
      }
      continue;
    }
    SendHeartbeatIfDue(now);
  }
  outcome.evaluations = evaluations_;
  return outcome;
}

wire::Envelope WorkerService::Impl::Evaluate(const wire::Task& task) {
  const auto start = Clock::now();
  EvaluationResult result;
  wire::RejectReason reject = wire::REJECT_REASON_UNSPECIFIED;
  const WorkerDataset* dataset = nullptr;
  for (const WorkerDataset& d : datasets_) {
    if (d.name == task.dataset()) dataset = &d;
  }
  const WorkerSequence* sequence = dataset ? dataset->Find(task.sequence()) : nullptr;
  if (!sequence) {
    result.status = EvaluationStatus::kRejected;
    reject = wire::REJECT_REASON_NOT_ELIGIBLE;
    result.message = "no sequence " + task.sequence() + " of dataset " + task.dataset() + " here";
  } else if (!task.fingerprint().empty() && task.fingerprint() != sequence->fingerprint) {
    result.status = EvaluationStatus::kRejected;
    reject = wire::REJECT_REASON_NOT_ELIGIBLE;
    result.message = "fingerprint of " + task.sequence() + " here is " + sequence->fingerprint;
  } else {
    EvaluationRequest request{task.dataset(), dataset->root, task.sequence(),
                              *wire::FromWire(task.params()), task.with_poses()};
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
  wire::Envelope envelope;
  wire::Result& out = *envelope.mutable_result();
  wire::ResultToWire(result, task.sequence(), &out);
  out.set_reject_reason(reject);
  out.set_job_id(task.job_id());
  out.set_task_id(task.task_id());
  out.set_attempt(task.attempt());
  out.set_worker_id(options_.worker_id);
  out.mutable_timings()->set_total_s(std::chrono::duration<double>(Clock::now() - start).count());
  spdlog::info("evaluated task {} attempt {} of job {}: {} on {} -> {}", task.task_id(),
               task.attempt(), task.job_id(), FormatValues(*wire::FromWire(task.params())),
               task.sequence(),
               result.status == EvaluationStatus::kOk
                   ? std::string("ok")
                   : std::string(NameOf(kEvaluationStatusNames, result.status)) + ": " + result.message);
  return envelope;
}

void WorkerService::Impl::EvalLoop() {
  while (true) {
    wire::Task task;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return quit_ || next_.has_value(); });
      if (quit_) return;
      task = std::move(*next_);
      next_.reset();
    }
    wire::Envelope result = Evaluate(task);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = std::move(result);
    }
    signal_out_.send(zmq::str_buffer("done"), zmq::send_flags::dontwait);
  }
}

WorkerService::WorkerService(WorkerOptions options, std::vector<WorkerDataset> datasets,
                             std::unique_ptr<Evaluator> evaluator, zmq::context_t* context)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(datasets), std::move(evaluator),
                                   context)) {}

WorkerService::~WorkerService() = default;

WorkerOutcome WorkerService::Run(const std::atomic<bool>& stop) { return impl_->Run(stop); }

}  // namespace galimo
