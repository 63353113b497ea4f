#pragma once
// Private to the coordinator's .cpp files: the state of the event loop.

#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "coordinator/service/coordinator.hpp"
#include "coordinator/service/job.hpp"
#include "coordinator/service/rate_limited_log.hpp"
#include "coordinator/service/state_store.hpp"
#include "proto/wire.hpp"

namespace galimo {

struct WorkerInfo {
  std::string routing_id;
  wire::WorkerHello hello;
  // dataset -> sequence -> (fingerprint, frames)
  std::map<std::string, std::map<std::string, std::pair<std::string, int>>> datasets;
  std::set<std::uint64_t> tasks;         // tasks it holds (a lease may have expired meanwhile)
  Clock::time_point last_seen{};
  Clock::time_point connected_at{};
  bool ready = false;
  std::map<std::int64_t, bool> eligible;  // job id -> may get its tasks (computed once)
  std::int64_t tasks_done = 0;
  double progress = 0.0;
};

struct TaskRef {
  std::int64_t job_id = 0;
  std::string unit_key;
};

// What this job evaluated itself, for resume (a unit it finished need not run again) and for the
// failed evaluations the cache does not hold.
struct OwnEntry {
  int generation = 0;
  std::optional<StoredEvaluation> not_ok;  // failed / quarantined result (ok ones are in the cache)
};

struct ServiceStats {
  std::int64_t tasks_dispatched = 0;
  std::int64_t results_accepted = 0;
  std::int64_t late_results = 0;
  std::int64_t messages_dropped = 0;
  std::vector<float> latency_ms;  // task sent -> result received, capped sample
};

class Coordinator::Impl {
 public:
  Impl(const CoordinatorOptions& options, zmq::context_t* context);
  Status Start();
  Status Run(const std::atomic<bool>& stop);
  std::string worker_endpoint() const { return worker_endpoint_; }
  std::string control_endpoint() const { return control_endpoint_; }

 private:
  // --- event loop (coordinator.cpp)
  Status Pass();
  template <class Handle>
  void Drain(zmq::socket_t& socket, const char* what, int budget, Handle&& handle);
  void DrainWorkers();
  void DrainControl();
  void HandleControlFrames(std::vector<zmq::message_t>& frames);
  void HandleWorkerFrames(std::vector<zmq::message_t>& frames);
  void HandleHello(const std::string& rid, const wire::WorkerHello& hello);
  void HandleResult(const std::string& rid, const wire::Result& result);
  void AcceptResult(const std::string& rid, Job& job, Unit& unit, const wire::Result& result);
  void LoseTask(Job& job, Unit& unit, const std::string& reason);
  void RemoveWorker(const std::string& rid, const std::string& reason);
  void ExpireWorkersAndLeases();
  void Dispatch();
  Job* NextJobFor(WorkerInfo& worker, Unit** unit);
  Unit* NextDispatchable(Job& job);
  bool LeasedByAnotherJob(const std::string& key, const Job& job);
  bool Eligible(WorkerInfo& worker, const Job& job);
  void SendTask(WorkerInfo& worker, Job& job, Unit& unit);
  bool SendToWorker(const std::string& rid, const wire::Envelope& envelope);  // false: not sent
  void SendHeartbeats();
  void Drop(const std::string& kind, const std::string& detail);

  // --- jobs (coordinator_jobs.cpp)
  Status LoadJobs();
  StatusOr<std::unique_ptr<Job>> LoadJob(const JobRow& row);
  void PinJobs();
  Job::Lookup LookupFor(Job& job);
  EvaluationKey KeyOf(const Job& job, const Unit& unit) const;
  Status AdvanceJobs();
  Status AdvanceJob(Job& job);
  wire::ControlReply Submit(const wire::SubmitRequest& request);
  wire::ControlReply Cancel(const wire::CancelRequest& request);
  wire::ControlReply Resume(const wire::ResumeRequest& request);
  Status Persist(Job& job);

  // --- reports (coordinator_reports.cpp)
  wire::ControlReply HandleControl(const wire::ControlRequest& request);
  nlohmann::json StatusJson(const Job& job) const;
  nlohmann::json ServiceJson() const;
  nlohmann::json ResultsJson(const Job& job, bool with_evaluations);
  nlohmann::json WorkersJson() const;
  nlohmann::json ErrorsJson(const Job& job, const LimoParams& params,
                            const std::vector<std::string>& sequences,
                            std::vector<std::optional<double>>* metric_values) const;
  std::optional<StoredEvaluation> Known(const Job& job, const LimoParams& params,
                                        const std::string& sequence) const;

  CoordinatorOptions options_;
  zmq::context_t own_context_;
  zmq::context_t* context_;
  zmq::socket_t workers_socket_;
  zmq::socket_t control_socket_;
  std::string worker_endpoint_, control_endpoint_;
  std::unique_ptr<StateStore> store_;
  std::uint32_t epoch_ = 0;
  std::uint64_t next_task_ = 1;
  std::string coordinator_id_;

  std::map<std::string, WorkerInfo> workers_;  // by routing id
  std::map<std::int64_t, std::unique_ptr<Job>> jobs_;
  std::map<std::uint64_t, TaskRef> tasks_;
  std::map<std::string, TaskRef> leased_keys_;  // EvaluationKey string -> unit holding a lease
  std::map<std::string, StoredEvaluation> cache_;                     // EvaluationKey string ->
  std::map<std::int64_t, std::map<std::string, OwnEntry>> own_;        // job -> unit key ->
  std::vector<std::pair<std::string, std::string>> pending_replies_;  // control client, payload
  std::int64_t rr_cursor_ = 0;
  Clock::time_point next_heartbeat_{};
  Clock::time_point started_at_{};
  RateLimitedLog log_;
  ServiceStats stats_;
};

}  // namespace galimo
