// `galimo bench service`: throughput, latency and memory of the coordinator, generation time
// against the ideal, and the cost of a generation checkpoint.
//
// The coordinator runs as a child process (`galimo coordinator`, so its peak RSS is its own);
// the workers are threads of this process, each a WorkerService with its own DEALER socket and
// an analytic evaluator (zero or fixed delay): cli/bench_cluster.hpp.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli/bench_cluster.hpp"
#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "coordinator/service/state_store.hpp"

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

BenchClusterOptions WorkerThreads(int workers, int capacity, int delay_ms, int sequences, bool curve) {
  BenchClusterOptions options;
  options.curve = curve;
  options.analytic_threads = workers;
  options.analytic_capacity = capacity;
  options.analytic_delay_ms = delay_ms;
  options.analytic_dataset = VirtualDataset(sequences);
  return options;
}

StatusOr<json> Throughput(const BenchOptions& opt) {
  constexpr int kSequences = 8, kGenerations = 4;
  const int population = std::max(2, opt.tasks / (kSequences * kGenerations));
  BenchCluster cluster(WorkerThreads(opt.workers, opt.capacity, opt.delay_ms, kSequences, opt.curve));
  if (!cluster.started() || !cluster.WaitWorkers(opt.workers)) return Status::Error("workers did not all join");
  const double cpu_before_s = cluster.CpuSeconds();
  StatusOr<BenchJobRun> run = RunBenchJob(cluster, BenchJobYaml(population, kGenerations, kSequences), 20);
  const double coordinator_cpu_s = cluster.CpuSeconds() - cpu_before_s;
  if (!run.ok()) return run.status();
  const std::string& job = run->job;
  const double elapsed_s = run->elapsed_s;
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
              // The most tasks in flight: a task's latency includes its wait behind the others in
              // its worker's window, so at a given rate the latency grows with this (Little's law).
              {"max_in_flight", opt.workers * opt.capacity},
              {"dispatch_latency_p50_ms", service["latency_p50_ms"]},
              {"dispatch_latency_p99_ms", service["latency_p99_ms"]},
              {"coordinator_peak_rss_mb", cluster.PeakRssMb()},
              {"coordinator_cpu_s", coordinator_cpu_s}};
}

StatusOr<json> Scaling(const BenchOptions& opt) {
  // population = 4 rounds of the workers + 1 elite: every later generation is 4 x workers tasks.
  const int population = 4 * opt.scaling_workers + 1;
  BenchCluster cluster(WorkerThreads(opt.scaling_workers, 1, opt.scaling_delay_ms, 1, opt.curve));
  if (!cluster.started() || !cluster.WaitWorkers(opt.scaling_workers)) {
    return Status::Error("workers did not all join");
  }
  StatusOr<BenchJobRun> run = RunBenchJob(cluster, BenchJobYaml(population, opt.scaling_generations, 1), 5);
  if (!run.ok()) return run.status();
  const std::string& job = run->job;
  const std::vector<double>& times = run->generation_done_s;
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
    const double took_s = times[g + 1] - times[g];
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
                "(%.2f s); dispatch latency p50 %.3f ms p99 %.3f ms (up to %d tasks in flight); "
                "coordinator peak RSS %.1f MB, CPU %.2f s\n",
                t["evaluations"].get<int>(), t["workers"].get<int>(), t["capacity"].get<int>(),
                t["delay_ms"].get<int>(),
                t["tasks_per_s"].get<double>(), t["elapsed_s"].get<double>(),
                t["dispatch_latency_p50_ms"].get<double>(), t["dispatch_latency_p99_ms"].get<double>(),
                t["max_in_flight"].get<int>(),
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
