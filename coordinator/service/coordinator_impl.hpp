#pragma once
// Private to the coordinator's .cpp files: the state of the event loop.

#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "coordinator/service/coordinator.hpp"
#include "coordinator/service/job.hpp"
#include "coordinator/service/latency_histogram.hpp"
#include "coordinator/service/rate_limited_log.hpp"
#include "coordinator/service/state_store.hpp"
#include "coordinator/service/zap_authenticator.hpp"
#include "proto/wire.hpp"

namespace galimo {

// What the coordinator knows of one worker's health, by its identity (its key with CURVE, else its
// name and process session), so a reconnect does not wipe a quarantine.
struct WorkerHealth {
  int error_streak = 0;            // consecutive infrastructure failures (error, timeout)
  int quarantines = 0;             // quarantines since its last success: the backoff doubles
  Clock::time_point quarantined_until{};
  std::string reason;              // the last infrastructure failure
};

// One connection of a worker (its ROUTER routing id).
struct WorkerInfo {
  std::string routing_id;
  std::string user_id;             // "worker:<key name>" with CURVE, "" without
  std::string identity;            // the health key: user_id, or worker_id + session without keys
  wire::WorkerHello hello;
  // dataset -> sequence -> (fingerprint, frames)
  std::map<std::string, std::map<std::string, std::pair<std::string, int>>> datasets;
  std::set<std::uint64_t> tasks;   // tasks whose lease it holds
  int free_slots = 0;              // tasks it can take now (its Ready, minus what we sent since)
  bool ready = false;
  bool stopping = false;           // it handed a task back on its way out: no more tasks
  Clock::time_point last_seen{};
  Clock::time_point connected_at{};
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
  std::optional<StoredEvaluation> not_ok;  // failed result (ok ones are in the cache)
};

struct ServiceStats {
  std::int64_t tasks_dispatched = 0;
  std::int64_t results_accepted = 0;
  std::int64_t late_results = 0;      // from a former lease holder (the lease had moved on)
  std::int64_t refused_results = 0;   // from a connection that never held that task and attempt
  std::int64_t machine_failures = 0;  // error / timeout results (retried elsewhere)
  std::int64_t adopted_tasks = 0;     // tasks in hand that reconnecting workers kept
  std::int64_t handshakes_refused = 0;
  std::int64_t control_refused = 0;   // requests a read-only client may not make
  std::int64_t messages_dropped = 0;
  LatencyHistogram latency_ms;        // task sent -> result received
};

class Coordinator::Impl {
 public:
  Impl(const CoordinatorOptions& options, zmq::context_t* context);
  ~Impl();
  Status Start();
  Status Run(const std::atomic<bool>& stop);
  std::string worker_endpoint() const { return worker_endpoint_; }
  std::string control_endpoint() const { return control_endpoint_; }
  std::string public_key() const { return own_key_.public_z85; }

 private:
  // --- start (coordinator.cpp)
  Status LockStateDir();
  Status SetUpSecurity();
  Status WatchHandshakes();

  // --- event loop (coordinator.cpp)
  struct Readable {  // which sockets the poll found readable
    bool workers, control, monitors, zap;
  };
  Status Pass(const Readable& readable);
  template <class Handle>
  void Drain(zmq::socket_t& socket, const char* what, int budget, Handle&& handle);
  void DrainWorkers();
  void DrainControl();
  void DrainSecurityEvents();
  void HandleControlFrames(std::vector<zmq::message_t>& frames);
  void SendReplies();
  void HandleWorkerFrames(std::vector<zmq::message_t>& frames);
  void Drop(const std::string& kind, const std::string& detail);
  void LogLimited(const std::string& kind, const std::string& text);
  bool SendToWorker(const std::string& rid, const wire::Envelope& envelope);  // false: not sent
  void SendHeartbeats();

  // --- workers, leases and dispatch (coordinator_workers.cpp)
  void HandleHello(const std::string& rid, const std::string& user_id,
                   const wire::WorkerHello& hello);
  void TakeOver(WorkerInfo& from, WorkerInfo& to);
  void AdoptInHand(WorkerInfo& worker, const wire::WorkerHello& hello, wire::Welcome* welcome);
  Unit* WantedUnit(const wire::Task& task, const WorkerInfo& worker, Job** job);
  void HandleReady(WorkerInfo& worker, const wire::Ready& ready);
  void HandleResult(const std::string& rid, const wire::Result& result);
  bool IsLeaseHolder(const std::string& rid, const Unit& unit, const wire::Result& result) const;
  void HandBack(WorkerInfo& worker, Job& job, Unit& unit, const wire::Result& result);
  void MachineFailure(WorkerInfo& worker, Job& job, Unit& unit, const wire::Result& result);
  void NoteMachineFailure(const WorkerInfo& worker, const std::string& reason);
  void AcceptResult(WorkerInfo& worker, Job& job, Unit& unit, const wire::Result& result);
  void FinishUnit(Job& job, Unit& unit, StoredEvaluation evaluation, const std::string& source);
  void LoseTask(Job& job, Unit& unit, const std::string& reason);
  void ReleaseLease(Unit& unit);
  void RemoveWorker(const std::string& rid, const std::string& reason);
  void ExpireWorkersAndLeases();
  void ExpireLeasesOf(WorkerInfo& worker, Clock::time_point now);
  void Dispatch();
  Job* NextJobFor(WorkerInfo& worker, Unit** unit);
  Unit* NextDispatchable(Job& job, const WorkerInfo& worker);
  bool LeasedByAnotherJob(const std::string& key, const Job& job);
  bool Eligible(WorkerInfo& worker, const Job& job);
  bool Quarantined(const WorkerInfo& worker, Clock::time_point now) const;
  struct Leased {
    Job* job;
    Unit* unit;
  };
  void Lease(WorkerInfo& worker, Job& job, Unit& unit);
  wire::Task TaskOf(const Job& job, const Unit& unit) const;
  void SendTasks(WorkerInfo& worker, const std::vector<Leased>& leased);

  // --- jobs (coordinator_jobs.cpp)
  Status LoadJobs();
  StatusOr<std::unique_ptr<Job>> LoadJob(const JobRow& row,
                                         const std::vector<GenerationRow>& generations);
  void PinJobs();
  Job::Lookup LookupFor(Job& job);
  bool MissesTrajectory(const Unit& unit, const std::string& key) const;
  Status AdvanceJobs();
  Status AdvanceJob(Job& job);
  wire::ControlReply Submit(const wire::SubmitRequest& request);
  wire::ControlReply Cancel(const wire::CancelRequest& request);
  wire::ControlReply Resume(const wire::ResumeRequest& request);
  Status Persist(Job& job);
  void AbandonTasksOf(Job& job, const std::string& reason);
  void ForgetTasksOf(const Job& job);

  // --- reports (coordinator_reports.cpp)
  wire::ControlReply HandleControl(const wire::ControlRequest& request, const std::string& user_id);
  nlohmann::json StatusJson(const Job& job) const;
  std::string WaitingReason(const Job& job) const;
  nlohmann::json ServiceJson() const;
  StatusOr<std::string> ResultsText(const Job& job, bool with_evaluations, bool with_report);
  nlohmann::json WorkersJson() const;
  nlohmann::json TaskDetailsJson(const WorkerInfo& worker) const;
  nlohmann::json ErrorsJson(const Job& job, const LimoParams& params,
                            const std::vector<std::string>& sequences,
                            std::vector<std::optional<double>>* metric_values) const;
  std::optional<StoredEvaluation> Known(const Job& job, const LimoParams& params,
                                        const std::string& sequence) const;

  // --- what a report draws (coordinator_report_data.cpp)
  StatusOr<nlohmann::json> ReportJson(const Job& job, const std::vector<TaskResultRow>& results) const;
  nlohmann::json FitnessJson(const Job& job, const LimoParams& params,
                             const std::vector<std::string>& sequences) const;
  StatusOr<nlohmann::json> PopulationJson(const Job& job) const;
  nlohmann::json HoldoutCurveJson(const Job& job) const;
  nlohmann::json SensitivityJson(const Job& job) const;
  StatusOr<nlohmann::json> TrajectoriesJson(const Job& job) const;

  CoordinatorOptions options_;
  zmq::context_t own_context_;
  zmq::context_t* context_;
  std::unique_ptr<ZapAuthenticator> zap_;  // with CURVE keys: created before the sockets bind
  zmq::socket_t workers_socket_;
  zmq::socket_t control_socket_;
  zmq::socket_t monitor_workers_, monitor_control_;  // handshake failures of each socket
  wire::CurveKey own_key_;
  std::string worker_endpoint_, control_endpoint_;
  std::unique_ptr<StateStore> store_;
  int lock_fd_ = -1;
  std::uint32_t epoch_ = 0;
  std::uint64_t next_task_ = 1;
  std::string coordinator_id_;

  std::map<std::string, WorkerInfo> workers_;        // by routing id
  std::map<std::string, WorkerHealth> health_;       // by worker identity
  std::map<std::int64_t, std::unique_ptr<Job>> jobs_;
  std::map<std::uint64_t, TaskRef> tasks_;           // tasks of the jobs' current steps
  // Hashed: looked up for every dispatch and result (docs/design.md, "The fitness cache").
  std::unordered_map<std::string, TaskRef> leased_keys_;  // EvaluationKey string -> unit leasing it
  std::unordered_map<std::string, StoredEvaluation> cache_;  // EvaluationKey string ->
  std::set<std::string> trajectory_keys_;  // EvaluationKey strings with stored trajectories
  std::map<std::int64_t, std::unordered_map<std::string, OwnEntry>> own_;  // job -> unit key ->
  std::vector<std::pair<std::string, std::string>> pending_replies_;  // control client, payload
  std::int64_t rr_cursor_ = 0;
  Clock::time_point next_heartbeat_{};
  Clock::time_point started_at_{};
  Clock::time_point next_lease_expiry_ = Clock::time_point::max();  // earliest lease deadline
  Clock::time_point dispatch_after_{};  // after a restart: reconnecting workers reclaim first
  RateLimitedLog log_;
  ServiceStats stats_;
};

// Seconds since the Unix epoch (wall clock: for reports, never for leases).
double UnixNow();

// How long the coordinator waits after a lease's task timeout for the worker's own timeout
// report, before it takes the lease back.
std::chrono::milliseconds LeaseGrace(const CoordinatorOptions& options);

}  // namespace galimo
