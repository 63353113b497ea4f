#pragma once
// The coordinator service: one process, one single-threaded event loop (zmq_poll) over two
// ROUTER sockets, one for workers (DEALER) and one for control clients (REQ), and the SQLite
// state store. It runs the GA of every job, cuts each generation into tasks of one parameter set
// on one sequence, dispatches them (longest sequence first, jobs served round robin) to workers
// that hold the job's pinned data, leases them, and advances a job once every task of its
// generation has a committed final result. Protocol: proto/galimo.proto; design notes:
// docs/design.md, "Protocol and the life of a task".

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "common/enum_names.hpp"
#include "common/options.hpp"
#include "common/status.hpp"

namespace zmq {
class context_t;
}

namespace galimo {

// How a commit reaches the disk (SQLite's synchronous): kNormal survives a killed coordinator
// (kill -9, a crash: the WAL is intact); kFull also survives a power loss or a kernel crash at
// the cost of one fsync per commit.
enum class Durability { kNormal, kFull };
inline constexpr EnumName<Durability> kDurabilityNames[] = {{Durability::kNormal, "normal"},
                                                           {Durability::kFull, "full"}};

struct CoordinatorOptions {
  std::string worker_endpoint = "tcp://127.0.0.1:5555";   // ROUTER the workers connect to
  std::string control_endpoint = "tcp://127.0.0.1:5556";  // ROUTER the CLI connects to
  std::filesystem::path state_dir = "galimo-state";       // holds galimo.sqlite (one coordinator)
  int heartbeat_ms = 1000;           // heartbeat interval both ways [ms], [10, 60000]
  int liveness = 3;                  // missed heartbeats before a worker is dead, [1, 100]
  int max_messages_per_pass = 4096;  // worker messages read per loop pass, [1, 1e6]
  int max_control_per_pass = 64;     // control requests served per loop pass, [1, 1e6]
  // CURVE (docs/design.md, "Protocol and the life of a task"): the coordinator's key pair
  // (NAME.key) and the public keys admitted on each socket (a directory of *.pub, or one file).
  // Without a secret key nothing is authenticated, and both endpoints must be loopback.
  std::filesystem::path secret_key;
  std::filesystem::path worker_keys;  // workers
  std::filesystem::path client_keys;  // control clients that may only read (status, results)
  std::filesystem::path admin_keys;   // control clients that may also submit, cancel, resume
  bool insecure = false;  // allow non-loopback endpoints without keys (anyone who reaches them)
  Durability durability = Durability::kNormal;

  static constexpr auto Fields() {
    using O = CoordinatorOptions;
    using options::Field;
    return std::tuple{
        Field{"worker_endpoint", &O::worker_endpoint},
        Field{"control_endpoint", &O::control_endpoint},
        Field{"state_dir", &O::state_dir},
        Field{"heartbeat_ms", &O::heartbeat_ms, options::Closed(10, 60000)},
        Field{"liveness", &O::liveness, options::Closed(1, 100)},
        Field{"max_messages_per_pass", &O::max_messages_per_pass, options::Closed(1, 1000000)},
        Field{"max_control_per_pass", &O::max_control_per_pass, options::Closed(1, 1000000)},
        Field{"secret_key", &O::secret_key},
        Field{"worker_keys", &O::worker_keys},
        Field{"client_keys", &O::client_keys},
        Field{"admin_keys", &O::admin_keys},
        Field{"insecure", &O::insecure},
        Field{"durability", &O::durability},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
  bool uses_keys() const { return !secret_key.empty(); }
};

class Coordinator {
 public:
  // Opens the store, binds both sockets and loads every job (unfinished ones continue).
  // `context` may be null (the coordinator then owns one).
  static StatusOr<std::unique_ptr<Coordinator>> Create(const CoordinatorOptions& options,
                                                       zmq::context_t* context = nullptr);
  ~Coordinator();

  // Runs the event loop until `stop` becomes true (or a store write fails: then an error).
  Status Run(const std::atomic<bool>& stop);

  // The endpoints actually bound (a "*" port resolved).
  std::string worker_endpoint() const;
  std::string control_endpoint() const;
  // The coordinator's CURVE public key (Z85); empty without keys.
  std::string public_key() const;

  class Impl;

 private:
  explicit Coordinator(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace galimo
