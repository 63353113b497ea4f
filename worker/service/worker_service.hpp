#pragma once
// The worker service: one DEALER socket to the coordinator, driven by the socket thread (hello,
// heartbeats, tasks, results, reconnects), and one evaluation thread that runs one task at a time
// (of the `capacity` it may hold; results go back in batches),
// so heartbeats keep flowing during minutes-long evaluations (docs/design.md, "Protocol and the
// life of a task": the Majordomo worker API's single thread would look dead). Workers hold no GA
// state.
//
// Reconnect (Paranoid Pirate): when the coordinator has been silent for liveness x heartbeat, the
// socket is closed and reopened after a back-off that doubles from 1 s to 32 s (the endpoint file,
// when given, is read again first: the coordinator may have moved). A task in hand keeps running;
// the Hello names it, and the coordinator (the same one, or a restarted one) either keeps it, with
// the task id the result must carry, or tells the worker to abandon it.
// Time limit: a task carries its timeout; past it the evaluation is asked to stop and the result
// is a timeout. An evaluation that does not stop within `hung_grace_s` more is given up: the
// worker reports the timeout, says goodbye and Run returns (outcome.hung), so its process can exit
// and be restarted by its supervisor.
// Stop (SIGTERM): the task in hand is finished if that takes less than the grace period,
// otherwise it is handed back (result "rejected", reason stopping: requeued at once); then
// Goodbye, and Run returns. A stop while the coordinator is unreachable returns at once (the
// coordinator requeues what it held when its silence expires).

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.hpp"
#include "common/evaluation/evaluation.hpp"
#include "common/options.hpp"
#include "proto/curve_keys.hpp"
#include "worker/service/worker_dataset.hpp"

namespace zmq {
class context_t;
}

namespace galimo {

struct WorkerOptions {
  std::string coordinator_endpoint = "tcp://127.0.0.1:5555";  // the coordinator's worker ROUTER
  // The coordinator's endpoint file (proto/endpoint_file.hpp), read before every (re)connect:
  // its worker= endpoint and public_key= replace coordinator_endpoint and the server key.
  std::filesystem::path coordinator_file;
  std::optional<wire::CurveClientKeys> keys;  // CURVE: own key pair and the coordinator's key
  std::string worker_id;               // display name; empty = hostname:pid
  // Tasks held at once, [1, 1024]: one evaluates, the others wait their turn. More than 1 is a
  // prefetch window that hides the round trip to the coordinator, for tasks far shorter than it
  // (the analytic evaluator); for LIMO tasks of seconds it only lengthens a generation's tail.
  int capacity = 1;
  int heartbeat_ms = 1000;             // until the coordinator's Welcome sets it [ms], [10, 60000]
  int liveness = 3;                    // silent intervals before reconnecting, [1, 100]
  int reconnect_initial_ms = 1000;     // first back-off [ms], [1, 600000]
  int reconnect_max_ms = 32000;        // back-off cap [ms], >= reconnect_initial_ms
  double stop_grace_s = 30.0;          // on stop, wait this long for the task in hand [s], >= 0
  double hung_grace_s = 30.0;          // past a task's timeout, wait this long for it to stop [s]
  std::uint32_t protocol_version = 0;  // 0 = ours; other values only to test the Reject path

  static constexpr auto Fields() {
    using O = WorkerOptions;
    using options::Field;
    return std::tuple{
        Field{"coordinator_endpoint", &O::coordinator_endpoint},
        Field{"coordinator_file", &O::coordinator_file},
        Field{"keys", &O::keys},
        Field{"worker_id", &O::worker_id},
        Field{"capacity", &O::capacity, options::Closed(1, 1024)},
        Field{"heartbeat_ms", &O::heartbeat_ms, options::Closed(10, 60000)},
        Field{"liveness", &O::liveness, options::Closed(1, 100)},
        Field{"reconnect_initial_ms", &O::reconnect_initial_ms, options::Closed(1, 600000)},
        Field{"reconnect_max_ms", &O::reconnect_max_ms},
        Field{"stop_grace_s", &O::stop_grace_s, options::AtLeast(0)},
        Field{"hung_grace_s", &O::hung_grace_s, options::AtLeast(0)},
        Field{"protocol_version", &O::protocol_version},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(!coordinator_endpoint.empty() || !coordinator_file.empty(), "coordinator_endpoint",
                  "empty (and no coordinator_file)")
        .Require(reconnect_max_ms >= reconnect_initial_ms, "reconnect_max_ms",
                 "must be >= reconnect_initial_ms");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct WorkerOutcome {
  Status status;                    // error: rejected by the coordinator (the reason) or broken
  bool evaluation_running = false;  // a task was still in hand at the end (handed back, or
                                    // abandoned when stopped while the coordinator was away)
  bool hung = false;                // an evaluation did not stop past its time limit: given up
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
