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

int RunBench(const BenchOptions& opt) {
  if (opt.dataset.empty() || opt.sequence.empty()) {
    return Fail("bench backend", "give --dataset and --sequence (e.g. one made by galimo synth)",
                kExitUsage);
  }
  StatusOr<KittiSequence> sequence = KittiSequence::Open(opt.dataset, opt.sequence);
  if (!sequence.ok()) return Fail("bench backend", sequence.message());
  // Make sure the cache exists, so the evaluations below measure a cached sequence.
  StatusOr<FrontendLoad> load = LoadOrBuildFrontend(*sequence, FrontendOptions{}, opt.cache_dir);
  if (!load.ok()) return Fail("bench backend", load.message());
  const int frames = static_cast<int>(load->tracks.frames.size());

  // One evaluation as a fresh worker does it: cache load + backend + metrics.
  LimoEvaluatorOptions evaluator_options;
  evaluator_options.cache_dir = opt.cache_dir;
  LimoEvaluator evaluator(evaluator_options);
  const EvaluationRequest request{"", opt.dataset, opt.sequence, LimoParams{}};
  auto start = std::chrono::steady_clock::now();
  const LimoEvaluation first = evaluator.EvaluateDetailed(request, {});
  const double first_evaluation_s = Seconds(start);
  std::vector<double> evaluation_s, backend_s, cpu_s;
  for (int run = 0; run < opt.runs; ++run) {  // later tasks on the same sequence (in memory)
    start = std::chrono::steady_clock::now();
    const double cpu_start = ThreadCpuSeconds();
    const LimoEvaluation e = evaluator.EvaluateDetailed(request, {});
    cpu_s.push_back(ThreadCpuSeconds() - cpu_start);
    evaluation_s.push_back(Seconds(start));
    backend_s.push_back(e.result.backend_s);
  }
  std::sort(evaluation_s.begin(), evaluation_s.end());
  std::sort(backend_s.begin(), backend_s.end());
  std::sort(cpu_s.begin(), cpu_s.end());
  const double median_cpu_s = cpu_s[cpu_s.size() / 2];
  const double cpu_fps = frames / median_cpu_s;
  const double median_backend_s = backend_s[backend_s.size() / 2];
  const double median_evaluation_s = evaluation_s[evaluation_s.size() / 2];
  const double fps = frames / median_backend_s;
  // Projected from the CPU time per evaluation (one evaluation per core, 16 at a time).
  const double per_evaluation_s = kPaperFrames / cpu_fps;
  const double projected_h = kPaperEvaluations * per_evaluation_s / kMachineCores / 3600.0;

  nlohmann::json out;
  out["sequence"] = opt.sequence;
  out["frames"] = frames;
  out["status"] = first.result.status == EvaluationStatus::kOk ? "ok" : "failed";
  out["message"] = first.result.message;
  out["t_err_pct"] = first.result.t_err_pct ? nlohmann::json(*first.result.t_err_pct) : nlohmann::json(nullptr);
  out["runs"] = opt.runs;
  out["backend_s"] = median_backend_s;
  out["backend_fps_wall"] = fps;
  out["evaluation_cpu_s"] = median_cpu_s;
  out["evaluation_fps_per_core"] = cpu_fps;
  out["first_evaluation_s"] = first_evaluation_s;
  out["evaluation_s"] = median_evaluation_s;
  out["evaluation_s_per_271_frames"] = median_evaluation_s * 271.0 / frames;
  out["peak_rss_mb"] = PeakRssMiB();
  out["paper_experiment_evaluations"] = kPaperEvaluations;
  out["paper_experiment_frames_per_evaluation"] = kPaperFrames;
  out["paper_experiment_cores"] = kMachineCores;
  out["paper_experiment_projected_hours"] = projected_h;
  if (opt.json) {
    PrintJson(out);
    return kExitOk;
  }
  std::printf("sequence %s, %d frames, stock parameters (%s, t_err %s %%)\n", opt.sequence.c_str(),
              frames, out["status"].get<std::string>().c_str(),
              out["t_err_pct"].is_null() ? "-" : std::to_string(*first.result.t_err_pct).c_str());
  std::printf("backend             %.3f s wall (%.1f frames/s, median of %d)\n", median_backend_s,
              fps, opt.runs);
  std::printf("evaluation CPU      %.3f s  (%.1f frames/s per core: backend + metrics)\n",
              median_cpu_s, cpu_fps);
  std::printf("evaluation          %.3f s  (%.3f s per 271 frames; first, with cache load: %.3f s)\n",
              median_evaluation_s, median_evaluation_s * 271.0 / frames, first_evaluation_s);
  std::printf("peak RSS            %.1f MB\n", PeakRssMiB());
  std::printf("paper experiment    %d evaluations x %d frames on %d cores: %.2f h projected\n",
              kPaperEvaluations, kPaperFrames, kMachineCores, projected_h);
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
