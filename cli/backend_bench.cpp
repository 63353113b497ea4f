// `galimo bench backend`: backend frames/s per core with stock parameters on a cached sequence,
// the wall time of one evaluation, peak RSS, and the projected wall time of the seed paper's
// full experiment (50 x 50 evaluations on sequences 01 + 04) on one 16-core machine.

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "worker/limo/limo_evaluator.hpp"
#include "worker/limo/frontend.hpp"

namespace galimo::cli {
namespace {

struct BenchOptions {
  std::string dataset;
  std::string sequence;
  std::string cache_dir = "frontend-cache";
  int runs = 3;
  bool json = false;
};

constexpr int kPaperEvaluations = 50 * 50;       // the paper's "50 * 50" (its code ran 550)
constexpr int kPaperFrames = 1101 + 271;         // sequences 01 + 04
constexpr int kMachineCores = 16;

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// CPU time of the calling thread [s]: the per-core cost, unaffected by other load on the machine.
double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// The medians of `opt.runs` evaluations of a cached sequence, after a first one as a fresh worker
// does it (cache load + backend + metrics).
struct BackendTimes {
  int frames = 0;
  EvaluationResult first;
  double first_evaluation_s = 0.0;
  double backend_s = 0.0;     // wall
  double cpu_s = 0.0;         // thread CPU of a whole evaluation
  double evaluation_s = 0.0;  // wall of a whole evaluation
};

StatusOr<BackendTimes> MeasureBackend(const BenchOptions& opt) {
  StatusOr<KittiSequence> sequence = KittiSequence::Open(opt.dataset, opt.sequence);
  if (!sequence.ok()) return sequence.status();
  // Make sure the cache exists, so the evaluations below measure a cached sequence.
  StatusOr<FrontendLoad> load = LoadOrBuildFrontend(*sequence, FrontendOptions{}, opt.cache_dir);
  if (!load.ok()) return load.status();
  BackendTimes times;
  times.frames = static_cast<int>(load->tracks.frames.size());
  LimoEvaluatorOptions evaluator_options;
  evaluator_options.cache_dir = opt.cache_dir;
  LimoEvaluator evaluator(evaluator_options);
  const EvaluationRequest request{"", opt.dataset, opt.sequence, LimoParams{}};
  auto start = std::chrono::steady_clock::now();
  times.first = evaluator.EvaluateDetailed(request, {}).result;
  times.first_evaluation_s = Seconds(start);
  std::vector<double> evaluation_s, backend_s, cpu_s;
  for (int run = 0; run < opt.runs; ++run) {  // later tasks on the same sequence (in memory)
    start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    const LimoEvaluation e = evaluator.EvaluateDetailed(request, {});
    cpu_s.push_back(ThreadCpuSeconds() - cpu_start);
    evaluation_s.push_back(Seconds(start));
    backend_s.push_back(e.result.backend_s);
  }
  times.backend_s = Median(backend_s);
  times.cpu_s = Median(cpu_s);
  times.evaluation_s = Median(evaluation_s);
  return times;
}

nlohmann::json BenchJson(const BenchOptions& opt, const BackendTimes& t) {
  const double cpu_fps = t.frames / t.cpu_s;
  // Projected from the CPU time per evaluation (one evaluation per core, 16 at a time).
  const double per_evaluation_s = kPaperFrames / cpu_fps;
  nlohmann::json out;
  out["sequence"] = opt.sequence;
  out["frames"] = t.frames;
  out["status"] = t.first.status == EvaluationStatus::kOk ? "ok" : "failed";
  out["message"] = t.first.message;
  out["t_err_pct"] = t.first.t_err_pct ? nlohmann::json(*t.first.t_err_pct) : nlohmann::json(nullptr);
  out["runs"] = opt.runs;
  out["backend_s"] = t.backend_s;
  out["backend_fps_wall"] = t.frames / t.backend_s;
  out["evaluation_cpu_s"] = t.cpu_s;
  out["evaluation_fps_per_core"] = cpu_fps;
  out["first_evaluation_s"] = t.first_evaluation_s;
  out["evaluation_s"] = t.evaluation_s;
  out["evaluation_s_per_271_frames"] = t.evaluation_s * 271.0 / t.frames;
  out["peak_rss_mb"] = PeakRssMiB();
  out["paper_experiment_evaluations"] = kPaperEvaluations;
  out["paper_experiment_frames_per_evaluation"] = kPaperFrames;
  out["paper_experiment_cores"] = kMachineCores;
  out["paper_experiment_projected_hours"] =
      kPaperEvaluations * per_evaluation_s / kMachineCores / 3600.0;
  return out;
}

void PrintBench(const nlohmann::json& out) {
  const std::string t_err =
      out["t_err_pct"].is_null() ? "-" : std::to_string(out["t_err_pct"].get<double>());
  std::printf("sequence %s, %d frames, stock parameters (%s, t_err %s %%)\n",
              out["sequence"].get<std::string>().c_str(), out["frames"].get<int>(),
              out["status"].get<std::string>().c_str(), t_err.c_str());
  std::printf("backend             %.3f s wall (%.1f frames/s, median of %d)\n",
              out["backend_s"].get<double>(), out["backend_fps_wall"].get<double>(),
              out["runs"].get<int>());
  std::printf("evaluation CPU      %.3f s  (%.1f frames/s per core: backend + metrics)\n",
              out["evaluation_cpu_s"].get<double>(), out["evaluation_fps_per_core"].get<double>());
  std::printf("evaluation          %.3f s  (%.3f s per 271 frames; first, with cache load: %.3f s)\n",
              out["evaluation_s"].get<double>(), out["evaluation_s_per_271_frames"].get<double>(),
              out["first_evaluation_s"].get<double>());
  std::printf("peak RSS            %.1f MB\n", out["peak_rss_mb"].get<double>());
  std::printf("paper experiment    %d evaluations x %d frames on %d cores: %.2f h projected\n",
              kPaperEvaluations, kPaperFrames, kMachineCores,
              out["paper_experiment_projected_hours"].get<double>());
}

int RunBench(const BenchOptions& opt) {
  if (opt.dataset.empty() || opt.sequence.empty()) {
    return Fail("bench backend", "give --dataset and --sequence (e.g. one made by galimo synth)",
                kExitUsage);
  }
  const StatusOr<BackendTimes> times = MeasureBackend(opt);
  if (!times.ok()) return Fail("bench backend", times.message());
  const nlohmann::json out = BenchJson(opt, *times);
  if (opt.json) {
    PrintJson(out);
  } else {
    PrintBench(out);
  }
  return kExitOk;
}

}  // namespace

void AddBackendBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "backend",
      "LIMO backend speed with stock parameters on a cached sequence: frames/s per core (one "
      "Ceres thread), one evaluation's wall time, peak RSS, and the projected wall time of the "
      "paper's 50 x 50 experiment on sequences 01 + 04 (1372 frames) on 16 cores");
  cmd->add_option("--dataset", opt->dataset, "KITTI odometry root");
  cmd->add_option("--sequence", opt->sequence, "sequence name, e.g. 04");
  cmd->add_option("--cache-dir", opt->cache_dir, "frontend track cache directory (built when missing)");
  cmd->add_option("--runs", opt->runs, "timed evaluations after the first (median reported)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--json", opt->json, "print JSON");
  cmd->callback([opt, &exit_code] { exit_code = RunBench(*opt); });
}

}  // namespace galimo::cli
