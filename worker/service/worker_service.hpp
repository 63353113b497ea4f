#pragma once
// The worker service: one DEALER socket to the coordinator, driven by the socket thread (hello,
// heartbeats, tasks, results, reconnects), and one evaluation thread that runs one task at a time,
// so heartbeats keep flowing during minutes-long evaluations (docs/design.md, "Protocol and the
// life of a task": the Majordomo worker API's single thread would look dead). Workers hold no GA
// state.
//
// Reconnect (Paranoid Pirate): when the coordinator has been silent for liveness x heartbeat, the
// socket is closed and reopened after a back-off that doubles from 1 s to 32 s; a task in hand
// keeps running and its result is sent once the coordinator has welcomed the worker again.
// Stop (SIGTERM): the task in hand is finished if that takes less than the grace period,
// otherwise it is handed back (result "rejected"); then Goodbye, and Run returns.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/status.hpp"
#include "common/evaluation/evaluation.hpp"
#include "common/options.hpp"
#include "worker/service/worker_dataset.hpp"

namespace zmq {
class context_t;
}

namespace galimo {

struct WorkerOptions {
  std::string coordinator_endpoint = "tcp://127.0.0.1:5555";  // the coordinator's worker ROUTER
  std::string worker_id;               // unique name; empty = hostname:pid
  int heartbeat_ms = 1000;             // until the coordinator's Welcome sets it [ms], [10, 60000]
  int liveness = 3;                    // silent intervals before reconnecting, [1, 100]
  int reconnect_initial_ms = 1000;     // first back-off [ms], [1, 600000]
  int reconnect_max_ms = 32000;        // back-off cap [ms], >= reconnect_initial_ms
  double stop_grace_s = 30.0;          // on stop, wait this long for the task in hand [s], >= 0
  std::uint32_t protocol_version = 0;  // 0 = ours; other values only to test the Reject path

  static constexpr auto Fields() {
    using O = WorkerOptions;
    using options::Field;
    return std::tuple{
        Field{"coordinator_endpoint", &O::coordinator_endpoint},
        Field{"worker_id", &O::worker_id},
        Field{"heartbeat_ms", &O::heartbeat_ms, options::Closed(10, 60000)},
        Field{"liveness", &O::liveness, options::Closed(1, 100)},
        Field{"reconnect_initial_ms", &O::reconnect_initial_ms, options::Closed(1, 600000)},
        Field{"reconnect_max_ms", &O::reconnect_max_ms},
        Field{"stop_grace_s", &O::stop_grace_s, options::AtLeast(0)},
        Field{"protocol_version", &O::protocol_version},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(!coordinator_endpoint.empty(), "coordinator_endpoint", "empty")
        .Require(reconnect_max_ms >= reconnect_initial_ms, "reconnect_max_ms",
                 "must be >= reconnect_initial_ms");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct WorkerOutcome {
  Status status;                    // error: rejected by the coordinator (the reason) or broken
  bool evaluation_running = false;  // a task was handed back while still evaluating
  std::int64_t evaluations = 0;     // evaluations finished
};

class WorkerService {
 public:
  // `context` may be null (the service then owns one).
  WorkerService(WorkerOptions options, std::vector<WorkerDataset> datasets,
                std::unique_ptr<Evaluator> evaluator, zmq::context_t* context = nullptr);
  ~WorkerService();

  // Runs until `stop` becomes true or the coordinator rejects the worker.
  WorkerOutcome Run(const std::atomic<bool>& stop);

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace galimo
