// `galimo bench service`: throughput, latency and memory of the coordinator, generation time
// against the ideal, and the cost of a generation checkpoint.
//
// The coordinator runs as a child process (`galimo coordinator`, so its peak RSS is its own);
// the workers are threads of this process, each a WorkerService with its own DEALER socket and
// an analytic evaluator (zero or fixed delay).

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <zmq.hpp>

#include "cli/cli.hpp"
#include "cli/control_client.hpp"
#include "cli/commands.hpp"
#include "coordinator/service/state_store.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint_file.hpp"
#include "worker/service/analytic_evaluator.hpp"
#include "worker/service/worker_service.hpp"

namespace galimo::cli {
namespace {

using nlohmann::json;
using BenchClock = std::chrono::steady_clock;

struct BenchOptions {
  std::string mode = "all";  // throughput | scaling | checkpoint | all
  int workers = 32;          // worker threads of the throughput mode
  int tasks = 20000;         // evaluations of the throughput job (approximately)
  int delay_ms = 0;          // evaluation delay of the throughput mode [ms]
  int capacity = 8;          // tasks each throughput worker holds at once (its prefetch window)
  int scaling_workers = 8;
  int scaling_delay_ms = 100;
  int scaling_generations = 4;
  bool curve = false;        // CURVE keys on both sockets (as across machines)
  bool json = false;
};

std::string VirtualDataset(int sequences) {
  std::string spec = "bench=virtual:";
  for (int s = 0; s < sequences; ++s) {
    spec += (s ? "," : "") + std::string("s") + std::to_string(s) + "=" + std::to_string(100 + 10 * s);
  }
  return spec;
}

std::string JobYaml(int population, int generations, int sequences) {
  std::string yaml = "name: bench\ndataset: bench\nsequences: [";
  for (int s = 0; s < sequences; ++s) yaml += (s ? ", " : "") + std::string("s") + std::to_string(s);
  return yaml + "]\nga:\n  population: " + std::to_string(population) + "\n  generations: " +
         std::to_string(generations) + "\n  seed: 3\n  elitism: 1\n";
}

// A coordinator child process plus worker threads, for one measurement.
class BenchCluster {
 public:
  BenchCluster(int workers, int capacity, int delay_ms, int sequences, bool curve) {
    dir_ = std::filesystem::temp_directory_path() / ("galimo-bench-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    if (curve) MakeKeys();
    StartCoordinator();
    const std::string dataset = VirtualDataset(sequences);
    for (int i = 0; i < workers; ++i) {
      threads_.emplace_back([this, i, capacity, delay_ms, dataset] {
        WorkerOptions options;
        options.coordinator_endpoint = worker_endpoint_;
        options.worker_id = "bench-" + std::to_string(i);
        options.capacity = capacity;
        if (worker_key_) options.keys = wire::CurveClientKeys{*worker_key_, public_key_};
        WorkerService service(options, {*LoadWorkerDataset(dataset)},
                              std::make_unique<AnalyticEvaluator>(AnalyticEvaluatorOptions{delay_ms}),
                              &context_);
        service.Run(stop_);
      });
    }
  }

  ~BenchCluster() {
    stop_ = true;
    for (std::thread& t : threads_) t.join();
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
    std::filesystem::remove_all(dir_);
  }

  bool WaitWorkers(int n) {
    for (int i = 0; i < 200; ++i) {
      wire::ControlRequest request;
      request.mutable_workers();
      StatusOr<wire::ControlReply> reply = CallCoordinator(Control(), request, 1000);
      if (reply.ok() && int(json::parse(reply->json())["workers"].size()) == n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  StatusOr<json> Call(const wire::ControlRequest& request) {
    StatusOr<wire::ControlReply> reply = CallCoordinator(Control(), request, 10000);
    if (!reply.ok()) return reply.status();
    if (!reply->ok()) return Status::Error(reply->errors(0));
    return reply->json().empty() ? json{{"job", reply->job_id()}} : json::parse(reply->json());
  }

  // Peak resident set of the coordinator process [MB] (VmHWM).
  double PeakRssMb() const {
    std::ifstream status("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(status, line)) {
      if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
    }
    return -1.0;
  }

  // CPU time the coordinator process used so far [s] (utime + stime).
  double CpuSeconds() const {
    std::ifstream stat("/proc/" + std::to_string(pid_) + "/stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    std::istringstream fields(text.substr(text.rfind(')') + 2));
    std::string field;
    double ticks = 0.0;
    for (int i = 3; i <= 15 && fields >> field; ++i) {
      if (i == 14 || i == 15) ticks += std::stod(field);
    }
    return ticks / double(::sysconf(_SC_CLK_TCK));
  }

 private:
  ResolvedControl Control() const {
    ResolvedControl target{control_, std::nullopt};
    if (admin_key_) target.keys = wire::CurveClientKeys{*admin_key_, public_key_};
    return target;
  }

  // A coordinator key, one worker key all worker threads share, and an admin key.
  void MakeKeys() {
    for (const char* sub : {"workers", "admins"}) std::filesystem::create_directories(dir_ / "keys" / sub);
    for (const auto& [name, admitted] : {std::pair{"coordinator", ""}, std::pair{"bench-worker", "workers"},
                                         std::pair{"bench-admin", "admins"}}) {
      const StatusOr<wire::CurveKey> key = wire::GenerateCurveKey(name);
      if (!key.ok() || !wire::WriteCurveKey(dir_ / "keys", *key).ok()) continue;
      if (*admitted) {
        std::filesystem::rename(dir_ / "keys" / (std::string(name) + ".pub"),
                                dir_ / "keys" / admitted / (std::string(name) + ".pub"));
      }
    }
    coordinator_key_ = (dir_ / "keys" / "coordinator.key").string();
    const StatusOr<wire::CurveKey> worker = wire::ReadSecretKey(dir_ / "keys" / "bench-worker.key");
    const StatusOr<wire::CurveKey> admin = wire::ReadSecretKey(dir_ / "keys" / "bench-admin.key");
    if (worker.ok()) worker_key_ = *worker;
    if (admin.ok()) admin_key_ = *admin;
  }

  void StartCoordinator() {
    const std::string state = (dir_ / "state").string();
    const std::string log = (dir_ / "coordinator.log").string();
    const std::string endpoint_file = (dir_ / "endpoints").string();
    pid_ = ::fork();
    if (pid_ == 0) {
      std::FILE* out = std::fopen(log.c_str(), "w");
      ::dup2(fileno(out), 1);
      ::dup2(fileno(out), 2);
      ::setenv("SPDLOG_LEVEL", "warn", 1);
      const std::string workers_dir = (dir_ / "keys" / "workers").string();
      const std::string admins_dir = (dir_ / "keys" / "admins").string();
      if (coordinator_key_.empty()) {
        ::execl("/proc/self/exe", "galimo", "coordinator", "--listen", "tcp://127.0.0.1:*",
                "--control", "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file.c_str(),
                "--state-dir", state.c_str(), nullptr);
      } else {
        ::execl("/proc/self/exe", "galimo", "coordinator", "--listen", "tcp://127.0.0.1:*",
                "--control", "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file.c_str(),
                "--state-dir", state.c_str(), "--secret-key", coordinator_key_.c_str(),
                "--worker-keys", workers_dir.c_str(), "--admin-keys", admins_dir.c_str(), nullptr);
      }
      std::_Exit(127);
    }
    // The ports the OS chose, from the coordinator's endpoint file.
    for (int i = 0; i < 400 && worker_endpoint_.empty(); ++i) {
      const StatusOr<wire::CoordinatorEndpoints> published = wire::ReadEndpointFile(endpoint_file);
      if (published.ok() && published->pid == pid_) {
        worker_endpoint_ = published->worker;
        control_ = published->control;
        public_key_ = published->public_key;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
      }
    }
  }

  std::filesystem::path dir_;
  std::string worker_endpoint_, control_, public_key_, coordinator_key_;
  std::optional<wire::CurveKey> worker_key_, admin_key_;
  pid_t pid_ = -1;
  zmq::context_t context_{2};
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

// Submits, then polls status; returns the generation-completion times (index = generations done).
StatusOr<std::vector<double>> RunJob(BenchCluster& cluster, const std::string& yaml, int poll_ms,
                                     std::string* job, double* elapsed_s) {
  wire::ControlRequest submit;
  submit.mutable_submit()->set_yaml(yaml);
  const auto start = BenchClock::now();
  StatusOr<json> submitted = cluster.Call(submit);
  if (!submitted.ok()) return submitted.status();
  *job = (*submitted)["job"].get<std::string>();
  std::vector<double> generation_done_s = {0.0};
  while (true) {
    wire::ControlRequest status;
    status.mutable_status()->set_job_id(*job);
    StatusOr<json> s = cluster.Call(status);
    if (!s.ok()) return s.status();
    const double now_s = std::chrono::duration<double>(BenchClock::now() - start).count();
    while (int(generation_done_s.size()) <= (*s)["generation"].get<int>()) generation_done_s.push_back(now_s);
    if ((*s)["state"] == "done") {
      *elapsed_s = now_s;
      return generation_done_s;
    }
    if ((*s)["state"] != "running" && (*s)["state"] != "queued") {
      return Status::Error("bench job ended " + (*s)["state"].get<std::string>());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

StatusOr<json> Throughput(const BenchOptions& opt) {
  constexpr int kSequences = 8, kGenerations = 4;
  const int population = std::max(2, opt.tasks / (kSequences * kGenerations));
  BenchCluster cluster(opt.workers, opt.capacity, opt.delay_ms, kSequences, opt.curve);
  if (!cluster.WaitWorkers(opt.workers)) return Status::Error("workers did not all join");
  std::string job;
  double elapsed_s = 0.0;
  const double cpu_before_s = cluster.CpuSeconds();
  StatusOr<std::vector<double>> run = RunJob(cluster, JobYaml(population, kGenerations, kSequences), 20, &job, &elapsed_s);
  const double coordinator_cpu_s = cluster.CpuSeconds() - cpu_before_s;
  if (!run.ok()) return run.status();
  wire::ControlRequest results, status;
  results.mutable_results()->set_job_id(job);
  status.mutable_status();
  StatusOr<json> r = cluster.Call(results);
  StatusOr<json> s = cluster.Call(status);
  if (!r.ok() || !s.ok()) return Status::Error("results / status failed");
  const int evaluations = (*r)["evaluations"]["unique"].get<int>();
  const json& service = (*s)["service"];
  return json{{"workers", opt.workers},
              {"capacity", opt.capacity},
              {"delay_ms", opt.delay_ms},
              {"evaluations", evaluations},
              {"population", population},
              {"generations", kGenerations},
              {"sequences", kSequences},
              {"elapsed_s", elapsed_s},
              {"tasks_per_s", evaluations / elapsed_s},
              {"dispatch_latency_p50_ms", service["latency_p50_ms"]},
              {"dispatch_latency_p99_ms", service["latency_p99_ms"]},
              {"coordinator_peak_rss_mb", cluster.PeakRssMb()},
              {"coordinator_cpu_s", coordinator_cpu_s}};
}

StatusOr<json> Scaling(const BenchOptions& opt) {
  // population = 4 rounds of the workers + 1 elite: every later generation is 4 x workers tasks.
  const int population = 4 * opt.scaling_workers + 1;
  BenchCluster cluster(opt.scaling_workers, 1, opt.scaling_delay_ms, 1, opt.curve);
  if (!cluster.WaitWorkers(opt.scaling_workers)) return Status::Error("workers did not all join");
  std::string job;
  double elapsed_s = 0.0;
  StatusOr<std::vector<double>> times =
      RunJob(cluster, JobYaml(population, opt.scaling_generations, 1), 5, &job, &elapsed_s);
  if (!times.ok()) return times.status();
  wire::ControlRequest results;
  results.mutable_results()->set_job_id(job);
  results.mutable_results()->set_with_evaluations(true);
  StatusOr<json> r = cluster.Call(results);
  if (!r.ok()) return r.status();
  std::map<int, int> tasks_per_generation;
  for (const json& e : (*r)["all_evaluations"]) ++tasks_per_generation[e["generation"].get<int>()];
  json generations = json::array();
  double worst = 0.0;
  for (int g = 1; g < opt.scaling_generations; ++g) {  // generation 0 includes the start-up
    const int tasks = tasks_per_generation[g];
    const double ideal_s = std::ceil(double(tasks) / opt.scaling_workers) * opt.scaling_delay_ms / 1000.0;
    const double took_s = (*times)[g + 1] - (*times)[g];
    const double ratio = ideal_s > 0 ? took_s / ideal_s : 0.0;
    worst = std::max(worst, ratio);
    generations.push_back({{"generation", g}, {"tasks", tasks}, {"seconds", took_s},
                           {"ideal_seconds", ideal_s}, {"ratio", ratio}});
  }
  return json{{"workers", opt.scaling_workers}, {"delay_ms", opt.scaling_delay_ms},
              {"population", population}, {"generations", generations}, {"worst_ratio", worst}};
}

StatusOr<json> Checkpoint() {
  const auto dir = std::filesystem::temp_directory_path() / ("galimo-bench-ckpt-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  StatusOr<std::unique_ptr<StateStore>> store = StateStore::Open(dir);
  if (!store.ok()) return store.status();
  JobRow row;
  row.name = "bench";
  row.yaml = "name: bench";
  StatusOr<std::int64_t> id = (*store)->InsertJob(row);
  if (!id.ok()) return id.status();
  row.id = *id;
  std::vector<double> ms;
  constexpr int kRepeats = 30, kResults = 100;
  for (int rep = 0; rep < kRepeats; ++rep) {
    const auto start = BenchClock::now();
    if (Status s = (*store)->Begin(); !s.ok()) return s;
    for (int i = 0; i < kResults; ++i) {
      StoredEvaluation e;
      e.result.status = EvaluationStatus::kOk;
      e.result.t_err_pct = 1.0 + i;
      e.worker_id = "w";
      const EvaluationKey key{std::to_string(rep) + "," + std::to_string(i), "fp", "04", "kitti_t_err", "p"};
      (void)(*store)->PutEvaluation(key, e);
      (void)(*store)->PutTaskResult({row.id, rep, key.params, "04", std::uint64_t(i + 1), 1, "evaluated", e});
    }
    (void)(*store)->PutGeneration({row.id, rep, std::string(6000, 's'), std::string(2000, 'f'), 1.0, 0.5, "0"});
    (void)(*store)->UpdateJob(row);
    if (Status s = (*store)->Commit(); !s.ok()) return s;
    ms.push_back(std::chrono::duration<double, std::milli>(BenchClock::now() - start).count());
  }
  store->reset();
  std::filesystem::remove_all(dir);
  std::sort(ms.begin(), ms.end());
  return json{{"results_per_generation", kResults}, {"repeats", kRepeats},
              {"median_ms", ms[ms.size() / 2]}, {"max_ms", ms.back()},
              {"note", "one transaction: 100 cache rows + 100 task results + generation + job row; WAL, synchronous=NORMAL"}};
}

void PrintReport(const json& report) {
  if (report.contains("throughput")) {
    const json& t = report["throughput"];
    std::printf("throughput: %d evaluations, %d workers of capacity %d, delay %d ms: %.0f tasks/s end to end "
                "(%.2f s); dispatch latency p50 %.3f ms p99 %.3f ms; coordinator peak RSS %.1f MB, CPU %.2f s\n",
                t["evaluations"].get<int>(), t["workers"].get<int>(), t["capacity"].get<int>(),
                t["delay_ms"].get<int>(),
                t["tasks_per_s"].get<double>(), t["elapsed_s"].get<double>(),
                t["dispatch_latency_p50_ms"].get<double>(), t["dispatch_latency_p99_ms"].get<double>(),
                t["coordinator_peak_rss_mb"].get<double>(), t["coordinator_cpu_s"].get<double>());
  }
  if (report.contains("scaling")) {
    const json& s = report["scaling"];
    std::printf("scaling: %d workers, %d ms tasks, population %d\n", s["workers"].get<int>(),
                s["delay_ms"].get<int>(), s["population"].get<int>());
    for (const json& g : s["generations"]) {
      std::printf("  generation %d: %d tasks, %.3f s vs ideal %.3f s = %.3fx\n", g["generation"].get<int>(),
                  g["tasks"].get<int>(), g["seconds"].get<double>(), g["ideal_seconds"].get<double>(),
                  g["ratio"].get<double>());
    }
    std::printf("  worst %.3fx ideal\n", s["worst_ratio"].get<double>());
  }
  if (report.contains("checkpoint")) {
    const json& c = report["checkpoint"];
    std::printf("checkpoint: commit of a generation of %d results: median %.2f ms, max %.2f ms (%d repeats)\n",
                c["results_per_generation"].get<int>(), c["median_ms"].get<double>(),
                c["max_ms"].get<double>(), c["repeats"].get<int>());
  }
}

int RunBench(const BenchOptions& opt) {
  if (opt.workers < 1 || opt.capacity < 1 || opt.capacity > 1024 || opt.tasks < 64 || opt.delay_ms < 0 ||
      opt.scaling_workers < 1) {
    return Fail("bench service", "--workers >= 1, --capacity in [1, 1024], --tasks >= 64, --delay-ms >= 0",
                kExitUsage);
  }
  spdlog::set_level(spdlog::level::warn);
  json report;
  auto run = [&](const std::string& name, const std::function<StatusOr<json>()>& measure) {
    if (opt.mode != "all" && opt.mode != name) return true;
    StatusOr<json> result = measure();
    if (!result.ok()) {
      Fail("bench service", name + ": " + result.message());
      return false;
    }
    report[name] = *result;
    return true;
  };
  if (!run("throughput", [&] { return Throughput(opt); }) ||
      !run("scaling", [&] { return Scaling(opt); }) || !run("checkpoint", [] { return Checkpoint(); })) {
    return kExitFailure;
  }
  report["authentication"] = opt.curve ? "curve" : "none";
  if (opt.json) {
    PrintJson(report);
  } else {
    std::printf("authentication: %s\n", opt.curve ? "CURVE keys on both sockets" : "none (loopback)");
    PrintReport(report);
  }
  return kExitOk;
}

}  // namespace

void AddServiceBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "service", "Coordinator throughput / latency / RSS, generation time vs ideal, checkpoint cost");
  cmd->add_option("--mode", opt->mode, "throughput | scaling | checkpoint | all")
      ->check(CLI::IsMember({"throughput", "scaling", "checkpoint", "all"}))
      ->capture_default_str();
  cmd->add_option("--workers", opt->workers, "worker threads (own DEALER each) for throughput")
      ->capture_default_str();
  cmd->add_option("--capacity", opt->capacity,
                  "tasks each throughput worker holds at once (1 = no prefetch, as LIMO workers run)")
      ->capture_default_str();
  cmd->add_option("--tasks", opt->tasks, "evaluations of the throughput job (about)")->capture_default_str();
  cmd->add_option("--delay-ms", opt->delay_ms, "analytic evaluation delay for throughput [ms]")
      ->capture_default_str();
  cmd->add_option("--scaling-workers", opt->scaling_workers, "workers of the scaling mode")->capture_default_str();
  cmd->add_option("--scaling-delay-ms", opt->scaling_delay_ms, "task delay of the scaling mode [ms]")
      ->capture_default_str();
  cmd->add_flag("--curve", opt->curve,
                "CURVE keys on both sockets, as across machines (keys made for the run)");
  cmd->add_flag("--json", opt->json, "print the report as JSON");
  cmd->footer("Throughput: a job of 8 sequences x 4 generations through a `galimo coordinator` child "
              "process; tasks/s = evaluations / (submit -> done). Dispatch latency = task leased (sent) -> "
              "result handled at the coordinator, including the time a task waits in its worker's "
              "prefetch window. Peak RSS = the coordinator's VmHWM.");
  cmd->callback([opt, &exit_code] { exit_code = RunBench(*opt); });
}

}  // namespace galimo::cli
