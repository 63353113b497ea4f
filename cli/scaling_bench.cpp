// `galimo bench scaling`: how the cost grows.
//   length       one evaluation's wall time and peak RSS, and the frontend cache's size and load
//                time, against the sequence length (generated sequences, kept for the next run);
//   coordinator  the coordinator's time per generation, CPU and peak RSS against the population
//                and the number of (analytic, zero-cost) workers;
//   cluster      a real job on LIMO worker processes: evaluations per hour and worker utilisation
//                (busy time over wall time).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli/bench_cluster.hpp"
#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "cli/report/child_process.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "worker/limo/frontend.hpp"

namespace galimo::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kChildTimeoutS = 6 * 3600.0;  // the longest generation of a 4500-frame sequence

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0.0 : values[values.size() / 2];
}

// ---- length ----------------------------------------------------------------------------------

struct LengthOptions {
  std::string scenario = "urban";
  std::vector<int> lengths = {300, 1100, 4500};
  std::uint64_t seed = 1;
  std::string data_dir = (fs::temp_directory_path() / "galimo-bench-scaling").string();
  int runs = 1;
  bool json = false;
};

std::string LengthSequence(int frames) {
  char name[16];
  std::snprintf(name, sizeof name, "L%04d", frames);
  return name;
}

int CountLines(const fs::path& file) {
  std::ifstream in(file);
  return int(std::count(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>(), '\n'));
}

// Runs `galimo ARGS...` to its end; its result, or an error naming the command and its stderr.
StatusOr<report::ChildResult> RunSelf(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/proc/self/exe"};
  argv.insert(argv.end(), args.begin(), args.end());
  StatusOr<report::ChildResult> run = report::RunChild(argv, "", kChildTimeoutS);
  if (!run.ok()) return run.status();
  if (run->exit_code != 0) {
    return Status::Error("galimo " + args[0] + " exited " + std::to_string(run->exit_code) + ": " + run->err);
  }
  return run;
}

// Generates the sequence unless the data directory holds it with the right length.
StatusOr<double> EnsureSequence(const LengthOptions& opt, int frames) {
  const std::string name = LengthSequence(frames);
  if (CountLines(fs::path(opt.data_dir) / "poses" / (name + ".txt")) == frames) return 0.0;
  std::cerr << "bench scaling: generating " << frames << " " << opt.scenario << " frames as "
            << name << " in " << opt.data_dir << " (kept for the next run)\n";
  StatusOr<report::ChildResult> run =
      RunSelf({"synth", "--scenario", opt.scenario, "--frames", std::to_string(frames), "--seed",
               std::to_string(opt.seed), "--sequence", name, "--out", opt.data_dir});
  if (!run.ok()) return run.status();
  return run->wall_s;
}

// The frontend cache of the sequence (built when missing), its size and median load time.
StatusOr<json> MeasureCache(const LengthOptions& opt, const std::string& name, const fs::path& cache_dir) {
  StatusOr<KittiSequence> sequence = KittiSequence::Open(opt.data_dir, name);
  if (!sequence.ok()) return sequence.status();
  StatusOr<FrontendLoad> built = LoadOrBuildFrontend(*sequence, FrontendOptions{}, cache_dir);
  if (!built.ok()) return built.status();
  std::vector<double> load_s;
  for (int i = 0; i < 3; ++i) {
    StatusOr<FrontendLoad> load = LoadOrBuildFrontend(*sequence, FrontendOptions{}, cache_dir);
    if (!load.ok()) return load.status();
    load_s.push_back(load->seconds);
  }
  return json{{"frontend_build_s", built->from_cache ? json(nullptr) : json(built->seconds)},
              {"cache_mb", fs::file_size(TrackCachePath(cache_dir, *sequence, FrontendOptions{})) / 1e6},
              {"cache_load_s", Median(load_s)}};
}

// One evaluation with stock parameters as a fresh worker runs it (a `galimo evaluate` process:
// cache load, backend, metrics), median wall time and the largest peak RSS of `opt.runs`.
StatusOr<json> MeasureEvaluation(const LengthOptions& opt, const std::string& name, const fs::path& cache_dir) {
  std::vector<double> wall_s;
  double rss_mib = 0.0;
  json first;
  for (int run = 0; run < opt.runs; ++run) {
    StatusOr<report::ChildResult> e = RunSelf({"evaluate", "--dataset", opt.data_dir, "--sequences", name,
                                               "--cache-dir", cache_dir.string(), "--json"});
    if (!e.ok()) return e.status();
    wall_s.push_back(e->wall_s);
    rss_mib = std::max(rss_mib, e->peak_rss_mib);
    if (run == 0) first = json::parse(e->out)["sequences"][0];
  }
  return json{{"evaluation_s", Median(wall_s)}, {"evaluation_peak_rss_mb", rss_mib},
              {"backend_s", first["backend_s"]}, {"t_err_pct", first["t_err_pct"]},
              {"status", first["status"]}};
}

StatusOr<json> MeasureLength(const LengthOptions& opt, int frames) {
  StatusOr<double> generated_s = EnsureSequence(opt, frames);
  if (!generated_s.ok()) return generated_s.status();
  const std::string name = LengthSequence(frames);
  const fs::path cache_dir = fs::path(opt.data_dir) / "cache";
  StatusOr<json> cache = MeasureCache(opt, name, cache_dir);
  if (!cache.ok()) return cache.status();
  StatusOr<json> evaluation = MeasureEvaluation(opt, name, cache_dir);
  if (!evaluation.ok()) return evaluation.status();
  json row = {{"frames", frames}, {"sequence", name},
              {"generate_s", *generated_s > 0 ? json(*generated_s) : json(nullptr)}};
  row.update(*cache);
  row.update(*evaluation);
  return row;
}

int RunLength(const LengthOptions& opt) {
  json rows = json::array();
  for (int frames : opt.lengths) {
    StatusOr<json> row = MeasureLength(opt, frames);
    if (!row.ok()) return Fail("bench scaling length", row.message());
    rows.push_back(*row);
    std::cerr << "bench scaling: " << frames << " frames measured\n";
  }
  if (opt.json) {
    PrintJson({{"scenario", opt.scenario}, {"seed", opt.seed}, {"runs", opt.runs}, {"lengths", rows}});
    return kExitOk;
  }
  std::printf("%s, seed %llu: one evaluation (a `galimo evaluate` process, stock parameters)\n",
              opt.scenario.c_str(), static_cast<unsigned long long>(opt.seed));
  std::printf("%7s %12s %12s %10s %12s %12s %12s\n", "frames", "eval wall s", "eval RSS MB",
              "backend s", "cache MB", "cache load s", "frontend s");
  for (const json& r : rows) {
    std::printf("%7d %12.2f %12.1f %10.2f %12.1f %12.3f %12s\n", r["frames"].get<int>(),
                r["evaluation_s"].get<double>(), r["evaluation_peak_rss_mb"].get<double>(),
                r["backend_s"].get<double>(), r["cache_mb"].get<double>(), r["cache_load_s"].get<double>(),
                r["frontend_build_s"].is_null() ? "(cached)"
                                                : std::to_string(r["frontend_build_s"].get<double>()).c_str());
  }
  return kExitOk;
}

// ---- coordinator -----------------------------------------------------------------------------

struct CoordinatorOptions {
  std::vector<int> populations = {50, 500, 5000};
  std::vector<int> workers = {1, 8, 64};
  int generations = 4;  // the first (with the start-up) is not counted
  int sequences = 2;    // tasks per chromosome, as the paper's 01 + 04
  bool curve = false;
  bool json = false;
};

// Per generation from 1 on: its seconds (between the coordinator's own generation-finished
// stamps) and the tasks it evaluated (cache hits, e.g. the elite, are not tasks).
struct GenerationCost {
  std::vector<double> seconds, tasks_per_s;
  std::vector<double> tasks;
};

GenerationCost GenerationCosts(const json& results) {
  std::map<int, double> finished_s, tasks;
  for (const json& g : results["generation_details"]) {
    if (!g["finished_unix_s"].is_null()) finished_s[g["generation"].get<int>()] = g["finished_unix_s"].get<double>();
  }
  for (const json& e : results["all_evaluations"]) {
    if (e["source"] == "evaluated") ++tasks[e["generation"].get<int>()];
  }
  GenerationCost cost;
  for (const auto& [g, t] : finished_s) {
    if (!finished_s.count(g - 1)) continue;
    const double seconds = t - finished_s[g - 1];
    cost.seconds.push_back(seconds);
    cost.tasks.push_back(tasks[g]);
    cost.tasks_per_s.push_back(seconds > 0 ? tasks[g] / seconds : 0.0);
  }
  return cost;
}

StatusOr<json> MeasureCoordinator(const CoordinatorOptions& opt, int population, int workers) {
  BenchClusterOptions options;
  options.curve = opt.curve;
  options.analytic_threads = workers;
  options.analytic_dataset = VirtualDataset(opt.sequences);
  BenchCluster cluster(options);
  if (!cluster.started() || !cluster.WaitWorkers(workers, 30.0)) {
    return Status::Error("the coordinator or its " + std::to_string(workers) + " workers did not start");
  }
  const double cpu_before_s = cluster.CpuSeconds();
  StatusOr<BenchJobRun> run = RunBenchJob(cluster, BenchJobYaml(population, opt.generations, opt.sequences), 20);
  if (!run.ok()) return run.status();
  const double cpu_s = cluster.CpuSeconds() - cpu_before_s;
  wire::ControlRequest request;
  request.mutable_results()->set_job_id(run->job);
  request.mutable_results()->set_with_evaluations(true);
  StatusOr<json> results = cluster.Call(request, 60000);
  if (!results.ok()) return results.status();
  const GenerationCost cost = GenerationCosts(*results);
  return json{{"population", population}, {"workers", workers},
              {"tasks_per_generation", Median(cost.tasks)}, {"generation_s", Median(cost.seconds)},
              {"tasks_per_s", Median(cost.tasks_per_s)}, {"generations_timed", cost.seconds.size()},
              {"coordinator_cpu_s_per_generation", cpu_s / opt.generations},
              {"coordinator_peak_rss_mb", cluster.PeakRssMb()}};
}

int RunCoordinator(const CoordinatorOptions& opt) {
  spdlog::set_level(spdlog::level::warn);  // the worker threads' own logs
  json rows = json::array();
  for (int workers : opt.workers) {
    for (int population : opt.populations) {
      StatusOr<json> row = MeasureCoordinator(opt, population, workers);
      if (!row.ok()) return Fail("bench scaling coordinator", row.message());
      rows.push_back(*row);
    }
  }
  if (opt.json) {
    PrintJson({{"authentication", opt.curve ? "curve" : "none"}, {"sequences", opt.sequences}, {"runs", rows}});
    return kExitOk;
  }
  std::printf("coordinator, analytic zero-cost workers, %d sequences per chromosome, %s\n",
              opt.sequences, opt.curve ? "CURVE" : "no keys (loopback)");
  std::printf("%8s %11s %7s %13s %11s %11s %8s\n", "workers", "population", "tasks", "generation s",
              "tasks/s", "CPU s/gen", "RSS MB");
  for (const json& r : rows) {
    std::printf("%8d %11d %7.0f %13.4f %11.0f %11.4f %8.1f\n", r["workers"].get<int>(),
                r["population"].get<int>(), r["tasks_per_generation"].get<double>(),
                r["generation_s"].get<double>(), r["tasks_per_s"].get<double>(),
                r["coordinator_cpu_s_per_generation"].get<double>(), r["coordinator_peak_rss_mb"].get<double>());
  }
  return kExitOk;
}

// ---- cluster ---------------------------------------------------------------------------------

struct ClusterOptions {
  std::string job;                    // job YAML file
  std::vector<std::string> datasets;  // NAME=DIR for the workers
  std::string cache_dir = "galimo-cache";
  int workers = 2;
  std::string evaluator = "limo";     // the workers' --evaluator
  bool json = false;
};

// Evaluations per hour and each worker's busy time (the sum of its evaluations' wall times).
json ClusterFigures(const json& results, double elapsed_s, int workers) {
  std::map<std::string, double> busy_s;
  int evaluated = 0;
  for (const json& e : results["all_evaluations"]) {
    if (e["source"] != "evaluated") continue;
    ++evaluated;
    busy_s[e["worker"].get<std::string>()] += e["total_s"].get<double>();
  }
  json per_worker = json::array();
  double total_busy_s = 0.0;
  for (const auto& [worker, busy] : busy_s) {
    per_worker.push_back({{"worker", worker}, {"busy_s", busy}, {"utilisation", busy / elapsed_s}});
    total_busy_s += busy;
  }
  return {{"evaluations", evaluated}, {"elapsed_s", elapsed_s},
          {"evaluations_per_hour", evaluated / elapsed_s * 3600.0}, {"workers", workers},
          {"utilisation", total_busy_s / (workers * elapsed_s)}, {"per_worker", per_worker}};
}

int RunCluster(const ClusterOptions& opt) {
  std::ifstream in(opt.job);
  if (!in) return Fail("bench scaling cluster", "cannot read the job file " + opt.job, kExitUsage);
  std::stringstream yaml;
  yaml << in.rdbuf();
  BenchClusterOptions options;
  options.worker_processes = opt.workers;
  options.worker_args = {"--evaluator", opt.evaluator, "--cache-dir", fs::absolute(opt.cache_dir).string()};
  for (const std::string& d : opt.datasets) options.worker_args.insert(options.worker_args.end(), {"--dataset", d});
  BenchCluster cluster(options);
  if (!cluster.started() || !cluster.WaitWorkers(opt.workers, 60.0)) {
    return Fail("bench scaling cluster", "the coordinator or its workers did not start (logs in " +
                                             cluster.dir().string() + ")");
  }
  std::cerr << "bench scaling: running " << opt.job << " on " << opt.workers << " " << opt.evaluator
            << " workers\n";
  std::string last;
  StatusOr<BenchJobRun> run = RunBenchJob(cluster, yaml.str(), 500, [&last](const json& status) {
    const std::string line = "generation " + std::to_string(status["generation"].get<int>()) + "/" +
                             std::to_string(status["generations"].get<int>()) + " (" +
                             status["phase"].get<std::string>() + ") " + status["message"].get<std::string>();
    if (line != last) std::cerr << "bench scaling: " << (last = line) << "\n";
  });
  if (!run.ok()) return Fail("bench scaling cluster", run.message());
  wire::ControlRequest request;
  request.mutable_results()->set_job_id(run->job);
  request.mutable_results()->set_with_evaluations(true);
  StatusOr<json> results = cluster.Call(request, 60000);
  if (!results.ok()) return Fail("bench scaling cluster", results.message());
  json figures = ClusterFigures(*results, run->elapsed_s, opt.workers);
  figures["job"] = opt.job;
  figures["evaluator"] = opt.evaluator;
  if (opt.json) {
    PrintJson(figures);
    return kExitOk;
  }
  std::printf("%s on %d %s workers: %d evaluations in %.1f s = %.0f evaluations/h, utilisation %.1f %%\n",
              opt.job.c_str(), opt.workers, opt.evaluator.c_str(), figures["evaluations"].get<int>(), run->elapsed_s,
              figures["evaluations_per_hour"].get<double>(), 100.0 * figures["utilisation"].get<double>());
  for (const json& w : figures["per_worker"]) {
    std::printf("  %s: busy %.1f s, %.1f %%\n", w["worker"].get<std::string>().c_str(),
                w["busy_s"].get<double>(), 100.0 * w["utilisation"].get<double>());
  }
  return kExitOk;
}

void AddLength(CLI::App& scaling, int& exit_code) {
  auto opt = std::make_shared<LengthOptions>();
  CLI::App* cmd = scaling.add_subcommand(
      "length", "One evaluation's wall time and peak RSS, the frontend cache's size and load time, "
                "against the sequence length (generated sequences, kept in --data-dir)");
  cmd->add_option("--scenario", opt->scenario, "urban | highway | suburban")
      ->check(CLI::IsMember({"urban", "highway", "suburban"}))->capture_default_str();
  cmd->add_option("--lengths", opt->lengths, "sequence lengths [frames]")->delimiter(',')->capture_default_str();
  cmd->add_option("--seed", opt->seed, "world and drive seed")->capture_default_str();
  cmd->add_option("--data-dir", opt->data_dir, "where the sequences and caches are made and kept")
      ->capture_default_str();
  cmd->add_option("--runs", opt->runs, "evaluations per length (median wall time)")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->callback([opt, &exit_code] { exit_code = RunLength(*opt); });
}

void AddCoordinator(CLI::App& scaling, int& exit_code) {
  auto opt = std::make_shared<CoordinatorOptions>();
  CLI::App* cmd = scaling.add_subcommand(
      "coordinator", "The coordinator's time per generation, CPU and peak RSS against the "
                     "population and the number of analytic zero-cost workers");
  cmd->add_option("--populations", opt->populations, "GA populations")->delimiter(',')->capture_default_str();
  cmd->add_option("--workers", opt->workers, "worker counts (threads, own DEALER each)")
      ->delimiter(',')->capture_default_str();
  cmd->add_option("--generations", opt->generations, "generations per job (the first is not timed), >= 2")
      ->check(CLI::Range(2, 1000))->capture_default_str();
  cmd->add_option("--sequences", opt->sequences, "tasks per chromosome")->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_flag("--curve", opt->curve, "CURVE keys on both sockets");
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->footer("Generation time: between the coordinator's own generation-finished stamps, median "
              "over the generations after the first; tasks: those it evaluated (medians).");
  cmd->callback([opt, &exit_code] { exit_code = RunCoordinator(*opt); });
}

void AddCluster(CLI::App& scaling, int& exit_code) {
  auto opt = std::make_shared<ClusterOptions>();
  CLI::App* cmd = scaling.add_subcommand(
      "cluster", "A real job on a local coordinator and LIMO worker processes: evaluations per "
                 "hour and worker utilisation (busy time over wall time)");
  cmd->add_option("--job", opt->job, "job YAML, e.g. configs/jobs/demo.yaml")->required();
  cmd->add_option("--dataset", opt->datasets, "NAME=DIR offered by the workers (repeatable)")->required();
  cmd->add_option("--cache-dir", opt->cache_dir, "the workers' frontend cache directory")->capture_default_str();
  cmd->add_option("--workers", opt->workers, "worker processes")->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_option("--evaluator", opt->evaluator, "the workers' evaluator: limo, or analytic[:DELAY_MS] to try the bench quickly")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->footer("Wall time: submit -> done. A worker's busy time: the sum of its evaluations' wall "
              "times as it reported them (cache loads included).");
  cmd->callback([opt, &exit_code] { exit_code = RunCluster(*opt); });
}

}  // namespace

void AddScalingBench(CLI::App& bench, int& exit_code) {
  CLI::App* scaling = bench.add_subcommand("scaling", "How the cost grows: with sequence length, "
                                                      "population and workers, on a real cluster run");
  scaling->require_subcommand(1);
  AddLength(*scaling, exit_code);
  AddCoordinator(*scaling, exit_code);
  AddCluster(*scaling, exit_code);
}

}  // namespace galimo::cli
