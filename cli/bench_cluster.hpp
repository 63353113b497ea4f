#pragma once
// A local galimo cluster for the benchmarks (glue): a `galimo coordinator` child process (so its
// peak RSS and CPU time are its own), plus workers that are either threads of this process (each a
// WorkerService with its own DEALER socket and an analytic evaluator) or `galimo worker` child
// processes (the LIMO evaluator, as on a real machine). Everything it starts is stopped, and its
// temporary directory removed, when it is destroyed; SIGINT or SIGTERM meanwhile ends RunBenchJob
// with an error, so the destructor runs (the handlers are restored after).

#include <signal.h>
#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "cli/control_client.hpp"
#include "common/status.hpp"
#include "proto/curve_keys.hpp"

namespace galimo::cli {

struct BenchClusterOptions {
  bool curve = false;  // CURVE keys on both sockets, as across machines (keys made for the run)
  int analytic_threads = 0;          // analytic worker threads
  int analytic_capacity = 1;         // tasks each holds at once (its prefetch window)
  int analytic_delay_ms = 0;         // their evaluation delay [ms]
  std::string analytic_dataset;      // their NAME=virtual:SEQ=FRAMES,... dataset
  int worker_processes = 0;          // `galimo worker` children
  std::vector<std::string> worker_args;  // their extra arguments (--dataset, --cache-dir, ...)
};

// "bench=virtual:s0=100,s1=110,...": `sequences` virtual sequences for analytic workers.
std::string VirtualDataset(int sequences);
// A GA job on that dataset: sequences s0.., the population and generations given, seed 3, elitism 1.
std::string BenchJobYaml(int population, int generations, int sequences);

class BenchCluster {
 public:
  explicit BenchCluster(const BenchClusterOptions& options);
  ~BenchCluster();
  BenchCluster(const BenchCluster&) = delete;
  BenchCluster& operator=(const BenchCluster&) = delete;

  // Whether the coordinator published its endpoints (it started).
  bool started() const { return !worker_endpoint_.empty(); }
  // Waits until `n` workers have joined (up to about `timeout_s`).
  bool WaitWorkers(int n, double timeout_s = 10.0);
  // One control request; the reply's JSON (or {"job": id} for a submit).
  StatusOr<nlohmann::json> Call(const wire::ControlRequest& request, int timeout_ms = 10000);

  double PeakRssMb() const;   // the coordinator's VmHWM [MB]
  double CpuSeconds() const;  // the coordinator's CPU time so far (utime + stime) [s]
  const std::filesystem::path& dir() const { return dir_; }

 private:
  void MakeKeys();
  void StartCoordinator();
  void StartWorkerThreads(const BenchClusterOptions& options);
  void StartWorkerProcesses(const BenchClusterOptions& options);

  std::filesystem::path dir_;
  std::string worker_endpoint_, control_, public_key_, coordinator_key_;
  std::optional<wire::CurveKey> worker_key_, admin_key_;
  pid_t pid_ = -1;
  std::vector<pid_t> worker_pids_;
  zmq::context_t context_{2};
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
  struct sigaction previous_[2] {};  // SIGINT, SIGTERM handlers before this cluster
};

// A job run to its end through the control socket: submits `yaml`, polls the status every
// `poll_ms` (each status reply goes to `on_status` when given), and returns when the job is done.
struct BenchJobRun {
  std::string job;
  double elapsed_s = 0.0;                 // submit -> done [s]
  std::vector<double> generation_done_s;  // [g] = when g generations were done (g = 0: 0 s)
};
StatusOr<BenchJobRun> RunBenchJob(BenchCluster& cluster, const std::string& yaml, int poll_ms,
                                  const std::function<void(const nlohmann::json&)>& on_status = {});

}  // namespace galimo::cli
