// The coordinator's process: start (state lock, keys, sockets), the event loop and its sockets.

#include "coordinator/service/coordinator.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>

#include <spdlog/spdlog.h>
#include <zmq_addon.hpp>

#include "coordinator/service/coordinator_impl.hpp"
#include "proto/endpoint_file.hpp"

namespace galimo {
namespace {

std::string ToText(const zmq::message_t& m) { return std::string(m.data<char>(), m.size()); }

// The ZAP User-Id of the connection a message came on ("" without CURVE).
std::string UserIdOf(zmq::message_t& message) {
  const char* user = nullptr;
  try {
    user = message.gets("User-Id");
  } catch (const zmq::error_t&) {  // EINVAL: no such property (no CURVE on this socket)
  }
  return user ? user : "";
}

// Socket limits (docs/design.md, "Protocol and the life of a task"): one message at most
// kMaxMessageBytes, and modest queues per peer, so a peer cannot make the coordinator buffer
// gigabytes.
zmq::socket_t MakeRouter(zmq::context_t& context, int hwm) {
  zmq::socket_t socket(context, zmq::socket_type::router);
  socket.set(zmq::sockopt::router_mandatory, 1);
  socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(wire::kMaxMessageBytes));
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::rcvhwm, hwm);
  socket.set(zmq::sockopt::sndhwm, hwm);
  return socket;
}

std::string RandomId() {
  std::random_device device;
  char text[17];
  std::snprintf(text, sizeof text, "%08x%08x", device(), device());
  return text;
}

std::string HostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "?";
  return name;
}

constexpr int kWorkerHwm = 1000;   // messages queued per worker connection
constexpr int kControlHwm = 100;   // per control client
// Handshakes that failed: bad key, unknown key, another mechanism (a peer without CURVE).
constexpr int kHandshakeFailures = ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
                                   ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                                   ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;

}  // namespace

void CoordinatorOptions::CheckRelations(options::Check& check) const {
  check.Require(!worker_endpoint.empty(), "worker_endpoint", "empty")
      .Require(!control_endpoint.empty(), "control_endpoint", "empty")
      .Require(!state_dir.empty(), "state_dir", "empty");
  if (uses_keys()) {
    check.Require(!worker_keys.empty(), "worker_keys", "needed with a secret key (the workers' *.pub)")
        .Require(!admin_keys.empty() || !client_keys.empty(), "admin_keys",
                 "needed with a secret key (the control clients' *.pub)");
    return;
  }
  check.Require(worker_keys.empty() && client_keys.empty() && admin_keys.empty(), "secret_key",
                "needed to admit worker or client keys");
  for (const auto& [name, endpoint] : {std::pair{"worker_endpoint", &worker_endpoint},
                                       std::pair{"control_endpoint", &control_endpoint}}) {
    check.Require(insecure || wire::IsLoopbackEndpoint(*endpoint), name,
                  "'" + *endpoint + "' is reachable from other machines: give the coordinator "
                  "CURVE keys (--secret-key, --worker-keys, --admin-keys), or --insecure to let "
                  "anyone who reaches it in");
  }
}

double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::chrono::milliseconds LeaseGrace(const CoordinatorOptions& options) {
  return std::chrono::milliseconds(std::max(2000, 2 * options.heartbeat_ms * options.liveness));
}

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
std::string Coordinator::public_key() const { return impl_->public_key(); }

Coordinator::Impl::Impl(const CoordinatorOptions& options, zmq::context_t* context)
    : options_(options),
      own_context_(context ? 0 : 1),
      context_(context ? context : &own_context_),
      workers_socket_(MakeRouter(*context_, kWorkerHwm)),
      control_socket_(MakeRouter(*context_, kControlHwm)) {}

Coordinator::Impl::~Impl() {
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the state dir's lock
}

// One coordinator per state dir: an exclusive lock on DIR/coordinator.lock for the life of the
// process (released by the kernel when it dies, so a kill -9 leaves no stale lock). The file
// names the holder, for the message the next one prints.
Status Coordinator::Impl::LockStateDir() {
  std::error_code ec;
  std::filesystem::create_directories(options_.state_dir, ec);
  if (ec) return Status::Error("state dir " + options_.state_dir.string() + ": " + ec.message());
  const std::filesystem::path file = options_.state_dir / "coordinator.lock";
  lock_fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) return Status::Error(file.string() + ": " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    std::ifstream holder(file);
    std::string text((std::istreambuf_iterator<char>(holder)), std::istreambuf_iterator<char>());
    while (!text.empty() && text.back() == '\n') text.pop_back();
    return Status::Error("state dir " + options_.state_dir.string() +
                         " is in use by another coordinator (" + (text.empty() ? "?" : text) +
                         "; lock " + file.string() + "): one coordinator per state dir");
  }
  const std::string holder = "pid " + std::to_string(::getpid()) + " on " + HostName() + "\n";
  if (::ftruncate(lock_fd_, 0) != 0 || ::pwrite(lock_fd_, holder.data(), holder.size(), 0) < 0) {
    spdlog::warn("{}: cannot record the holder: {}", file.string(), std::strerror(errno));
  }
  return Status::Ok();
}

// With a secret key: the ZAP handler first (libzmq asks it about every handshake once it
// exists), then both sockets become CURVE servers of their domain.
Status Coordinator::Impl::SetUpSecurity() {
  if (!options_.uses_keys()) {
    if (options_.insecure &&
        !(wire::IsLoopbackEndpoint(options_.worker_endpoint) &&
          wire::IsLoopbackEndpoint(options_.control_endpoint))) {
      spdlog::warn("--insecure: no keys; anyone who reaches {} or {} can take tasks, post "
                   "results and submit or cancel jobs", options_.worker_endpoint,
                   options_.control_endpoint);
    }
    return Status::Ok();
  }
  StatusOr<wire::CurveKey> own = wire::ReadSecretKey(options_.secret_key);
  if (!own.ok()) return own.status();
  own_key_ = *own;
  zap_ = std::make_unique<ZapAuthenticator>(*context_);
  const std::pair<std::filesystem::path, std::pair<const char*, const char*>> sets[] = {
      {options_.worker_keys, {kWorkersDomain, "worker"}},
      {options_.client_keys, {kControlDomain, "read"}},
      {options_.admin_keys, {kControlDomain, "admin"}}};
  for (const auto& [path, where] : sets) {
    if (path.empty()) continue;
    StatusOr<std::map<std::string, wire::CurveKey>> keys = wire::ReadAuthorisedKeys(path);
    if (!keys.ok()) return keys.status();
    zap_->Admit(where.first, *keys, where.second);
    if (keys->empty()) {
      spdlog::warn("{} holds no *.pub: no {} key is admitted", path.string(), where.second);
    } else {
      spdlog::info("{} {} key(s) admitted from {}", keys->size(), where.second, path.string());
    }
  }
  wire::MakeCurveServer(workers_socket_, own_key_, kWorkersDomain);
  wire::MakeCurveServer(control_socket_, own_key_, kControlDomain);
  return Status::Ok();
}

// A PAIR socket per ROUTER receives its failed handshakes (counted, and logged rate-limited).
Status Coordinator::Impl::WatchHandshakes() {
  int n = 0;
  for (auto [socket, monitor] : {std::pair{&workers_socket_, &monitor_workers_},
                                 std::pair{&control_socket_, &monitor_control_}}) {
    const std::string endpoint = "inproc://galimo-monitor-" + coordinator_id_ + "-" + std::to_string(n++);
    if (zmq_socket_monitor(socket->handle(), endpoint.c_str(), kHandshakeFailures) != 0) {
      return Status::Error(std::string("socket monitor: ") + zmq_strerror(zmq_errno()));
    }
    *monitor = zmq::socket_t(*context_, zmq::socket_type::pair);
    monitor->set(zmq::sockopt::linger, 0);
    monitor->connect(endpoint);
  }
  return Status::Ok();
}

Status Coordinator::Impl::Start() {
  if (Status locked = LockStateDir(); !locked.ok()) return locked;
  StatusOr<std::unique_ptr<StateStore>> store =
      StateStore::Open(options_.state_dir, options_.durability == Durability::kFull);
  if (!store.ok()) return store.status();
  store_ = std::move(*store);
  StatusOr<std::uint32_t> epoch = store_->NextBootEpoch();
  if (!epoch.ok()) return epoch.status();
  epoch_ = *epoch;
  coordinator_id_ = RandomId();
  if (Status secured = SetUpSecurity(); !secured.ok()) return secured;
  if (Status watched = WatchHandshakes(); !watched.ok()) return watched;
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
  if (Status loaded = LoadJobs(); !loaded.ok()) return loaded;
  // Workers that were busy when the last coordinator died reconnect within a liveness window and
  // keep their tasks (AdoptInHand); hand out nothing before that, or those tasks would run twice.
  const bool resumed = std::any_of(jobs_.begin(), jobs_.end(),
                                   [](const auto& job) { return job.second->running(); });
  if (resumed) dispatch_after_ = started_at_ + std::chrono::milliseconds(options_.heartbeat_ms * options_.liveness);
  return Status::Ok();
}

Status Coordinator::Impl::Run(const std::atomic<bool>& stop) {
  spdlog::info("coordinator {} up: workers {} control {} state {} (boot {}, {})", coordinator_id_,
               worker_endpoint_, control_endpoint_, options_.state_dir.string(), epoch_,
               options_.uses_keys() ? "CURVE keys" : "no keys");
  Status outcome = Status::Ok();
  while (!stop.load()) {
    std::vector<zmq::pollitem_t> items = {{workers_socket_.handle(), 0, ZMQ_POLLIN, 0},
                                          {control_socket_.handle(), 0, ZMQ_POLLIN, 0},
                                          {monitor_workers_.handle(), 0, ZMQ_POLLIN, 0},
                                          {monitor_control_.handle(), 0, ZMQ_POLLIN, 0}};
    if (zap_) items.push_back({zap_->socket().handle(), 0, ZMQ_POLLIN, 0});
    try {
      zmq::poll(items.data(), items.size(),
                std::chrono::milliseconds(std::min(options_.heartbeat_ms, 100)));
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) continue;
      outcome = Status::Error(std::string("poll: ") + e.what());
      break;
    }
    const auto readable = [&](std::size_t i) { return i < items.size() && (items[i].revents & ZMQ_POLLIN); };
    try {
      outcome = Pass({readable(0), readable(1), readable(2) || readable(3), readable(4)});
    } catch (const std::exception& e) {
      // Nothing a peer sends should get here; if a bug does, the pass's transaction is rolled
      // back, and memory may be ahead of the disk: stop rather than continue diverged.
      (void)store_->Rollback();
      outcome = Status::Error(std::string("event loop pass failed: ") + e.what());
    }
    if (!outcome.ok()) break;
  }
  wire::Envelope bye;
  bye.mutable_shutdown()->set_reason(outcome.ok() ? "coordinator stopping" : "coordinator failed");
  for (const auto& [rid, worker] : workers_) SendToWorker(rid, bye);
  if (!outcome.ok()) {
    spdlog::error("coordinator {} stops: {}", coordinator_id_, outcome.message());
    return outcome;
  }
  spdlog::info("coordinator {} stopped", coordinator_id_);
  return Status::Ok();
}

// One pass: read, commit, count, dispatch. Results and submits are written inside one
// transaction; nothing counts (a generation advancing, a reply) before that commit returned. A
// failed commit ends the loop: memory may hold what the disk does not, and a restart reloads
// exactly what was committed. Only the sockets the poll found readable are read: a read that
// finds nothing costs ZeroMQ a system call, and most passes have one socket to read.
Status Coordinator::Impl::Pass(const Readable& readable) {
  if (zap_ && readable.zap) {
    for (const ZapAuthenticator::Decision& d : zap_->Answer(options_.max_messages_per_pass)) {
      if (!d.admitted) {
        LogLimited("zap", "handshake refused: " +
                              std::string(d.key_z85.empty() ? "a peer without a key" : "key " + d.key_z85) +
                              " from " + d.address + " on " + d.domain + ": not admitted");
      }
    }
  }
  if (readable.monitors) DrainSecurityEvents();
  if (Status begun = store_->Begin(); !begun.ok()) return begun;
  if (readable.workers) DrainWorkers();
  if (readable.control) DrainControl();
  ExpireWorkersAndLeases();
  PinJobs();
  if (Status committed = store_->Commit(); !committed.ok()) return committed;
  if (Status advanced = AdvanceJobs(); !advanced.ok()) return advanced;
  Dispatch();
  SendReplies();
  if (Clock::now() >= next_heartbeat_) SendHeartbeats();
  return Status::Ok();
}

void Coordinator::Impl::SendReplies() {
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
}

void Coordinator::Impl::Drop(const std::string& kind, const std::string& detail) {
  ++stats_.messages_dropped;
  LogLimited(kind, "dropped (" + kind + "): " + detail);
}

// A warning that a peer can provoke at will: at most a few per kind and second, with the count of
// those left out.
void Coordinator::Impl::LogLimited(const std::string& kind, const std::string& text) {
  std::int64_t suppressed = 0;
  if (!log_.Allow(kind, Clock::now(), &suppressed)) return;
  if (suppressed > 0) {
    spdlog::warn("{} [{} similar lines suppressed]", text, suppressed);
  } else {
    spdlog::warn("{}", text);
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

// Failed handshakes: every one is counted; the log line is rate-limited (a scan of the port must
// not flood the log). The ZAP handler already logged unknown keys with the key and address.
void Coordinator::Impl::DrainSecurityEvents() {
  for (zmq::socket_t* monitor : {&monitor_workers_, &monitor_control_}) {
    Drain(*monitor, "monitor", options_.max_messages_per_pass,
          [this](std::vector<zmq::message_t>& frames) {
            if (frames.size() != 2 || frames[0].size() < 6) return;
            std::uint16_t event = 0;
            std::memcpy(&event, frames[0].data(), sizeof event);
            ++stats_.handshakes_refused;
            const char* why = event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH ? "key not admitted"
                              : event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL
                                  ? "protocol error (a peer without CURVE, or a wrong server key?)"
                                  : "handshake failed";
            LogLimited("handshake", std::string("handshake refused (") + why + ") on " + ToText(frames[1]));
          });
  }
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
    case wire::Envelope::kHello: return HandleHello(rid, UserIdOf(frames[1]), envelope->hello());
    case wire::Envelope::kResults:
      for (const wire::Result& result : envelope->results().results()) HandleResult(rid, result);
      return;
    case wire::Envelope::kGoodbye:  // leaving on purpose: what it held is requeued, not failed
      if (it != workers_.end()) {
        it->second.stopping = true;
        RemoveWorker(rid, "said goodbye: " + envelope->goodbye().reason());
      }
      return;
    case wire::Envelope::kReady:
      if (it != workers_.end()) HandleReady(it->second, envelope->ready());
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

// Control requests within a per-pass budget, after the workers' messages: a flood of status
// requests delays its own replies, never a heartbeat or a result.
void Coordinator::Impl::DrainControl() {
  Drain(control_socket_, "control_socket", options_.max_control_per_pass,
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
    const Clock::time_point began = Clock::now();
    *reply.mutable_control_reply() = HandleControl(request->control_request(), UserIdOf(frames[2]));
    const auto took_ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - began).count();
    if (took_ms >= options_.heartbeat_ms) {  // the workers heard nothing from us meanwhile
      const auto* field = wire::ControlRequest::descriptor()->FindFieldByNumber(
          request->control_request().request_case());
      LogLimited("slow_control", "control request " + (field ? field->name() : std::string("?")) +
                                     " took " + std::to_string(took_ms) + " ms of the event loop");
    }
  } else {
    Drop("control_invalid", valid.message());
    reply.mutable_control_reply()->set_ok(false);
    reply.mutable_control_reply()->add_errors("invalid request: " + valid.message());
  }
  pending_replies_.emplace_back(ToText(frames[0]), wire::Encode(reply));
}

}  // namespace galimo
