// `galimo synth` and `galimo bench synth`.


#include <malloc.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numeric>
#include <optional>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "synth/io/synth_writer.hpp"

namespace galimo::cli {
namespace {

namespace fs = std::filesystem;
using synth::Scenario;

// The signal (SIGINT or SIGTERM) that asked a run to stop, 0 while none did. A handler may only
// touch lock-free atomics; the writer polls this before each frame.
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void RequestStop(int signal_number) { g_stop_signal.store(signal_number); }

// While alive, SIGINT and SIGTERM ask the run to stop (it then removes its temporary files)
// instead of killing the process; a second signal kills as usual (SA_RESETHAND).
class StopOnSignals {
 public:
  StopOnSignals() {
    struct sigaction action {};
    action.sa_handler = RequestStop;
    action.sa_flags = SA_RESETHAND | SA_RESTART;  // file writes in flight are not cut short
    sigemptyset(&action.sa_mask);
    for (int k = 0; k < 2; ++k) sigaction(kSignals[k], &action, &previous_[k]);
  }
  ~StopOnSignals() {
    for (int k = 0; k < 2; ++k) sigaction(kSignals[k], &previous_[k], nullptr);
  }
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;

  static bool Requested() { return g_stop_signal.load() != 0; }
  // The shell's convention for a process ended by a signal: 128 + its number (130, 143).
  static int ExitCode() { return 128 + g_stop_signal.load(); }
  static std::string Name() { return g_stop_signal.load() == SIGINT ? "SIGINT" : "SIGTERM"; }

 private:
  static constexpr int kSignals[2] = {SIGINT, SIGTERM};
  struct sigaction previous_[2] {};
};

// A frame allocates and frees some 10 MB (radiance, images, scans, PNG buffers), each block above
// glibc's 128 KiB mmap threshold or trimmed off the top of its arena at once, so every frame
// faulted its memory back in page by page (6 % of the samples of `bench synth` in the kernel's
// page-fault path; CPU per frame 0.26 -> 0.22 s in two runs each). Freed memory now stays in the
// process for the next frame (peak RSS about 6 MiB more).
void KeepFreedMemory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
}

inline constexpr EnumName<bool> kOnOffNames[] = {{true, "on"}, {false, "off"}};

struct SynthCliOptions {
  synth::Scenario scenario = synth::Scenario::kUrban;
  std::string out;
  std::string sequence = "00";
  int frames = 0;
  std::uint64_t seed = 1;
  bool lidar_skew = true;
  int threads = 2;
  bool json = false;
  std::string route;  // KITTI poses file to clone ("" = a scenario world)
  std::string times;  // its times.txt ("" = KITTI's frame period)
};

// The drive of --route (and --times), cut to --frames; an unreadable or inconsistent file is a
// data error (exit 1) that names the file, --frames beyond the route a usage error (exit 2).
StatusOr<synth::RouteInput> ReadRoute(const SynthCliOptions& cli, int* exit_code) {
  *exit_code = kExitFailure;
  synth::RouteInput route;
  StatusOr<Trajectory> poses = ReadPoses(cli.route);
  if (!poses.ok()) return Status::Error("--route: " + poses.message());
  route.T_cam0_cami = std::move(*poses);
  if (!cli.times.empty()) {
    StatusOr<std::vector<double>> times = ReadTimes(cli.times);
    if (!times.ok()) return Status::Error("--times: " + times.message());
    route.times_s = std::move(*times);
  }
  std::string why;
  if (!route.IsValid(&why)) return Status::Error(cli.route + (cli.times.empty() ? "" : ", " + cli.times) + ": " + why);
  if (cli.frames > static_cast<int>(route.T_cam0_cami.size())) {
    *exit_code = kExitUsage;
    return Status::Error("--frames " + std::to_string(cli.frames) + ": the route " + cli.route + " has only " +
                         std::to_string(route.T_cam0_cami.size()) + " poses");
  }
  return route;
}

// Validates the command line into generator options; returns an error message or "".
std::string ToOptions(const SynthCliOptions& cli, synth::SynthOptions* out) {
  out->scenario = cli.scenario;
  if (cli.frames < 0 || cli.frames == 1) return "--frames: must be >= 2 (got " + std::to_string(cli.frames) + ")";
  out->frames = cli.frames;
  out->seed = cli.seed;
  out->lidar_skew = cli.lidar_skew;
  std::string why;
  if (!out->IsValid(&why)) return why;
  return "";
}

nlohmann::json Stats(const std::vector<int>& values) {
  nlohmann::json j;
  if (values.empty()) return j;
  j["mean"] = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  j["min"] = *std::min_element(values.begin(), values.end());
  j["max"] = *std::max_element(values.begin(), values.end());
  return j;
}

nlohmann::json SummaryJson(const synth::WriteSummary& s) {
  nlohmann::json j;
  j["frames"] = s.frames;
  j["points_per_scan"] = {{"mean", s.points_mean}, {"min", s.points_min}, {"max", s.points_max}};
  j["corners_per_image"] = Stats(s.corners);
  j["corners_per_image"]["sampled_frames"] = s.corner_frames;
  j["corners_per_image"]["counts"] = s.corners;
  j["seconds"] = s.seconds;
  j["frames_per_s"] = s.seconds > 0.0 ? s.frames / s.seconds : 0.0;
  return j;
}

std::function<void(int, int)> ProgressPrinter(bool enabled) {
  if (!enabled) return {};
  auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
  return [start](int done, int total) {
    const int step = std::max(1, total / 20);
    if (done % step != 0 && done != total) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
    std::cerr << "galimo synth: " << done << "/" << total << " frames (" << (100 * done / total)
              << " %), " << (s > 0 ? done / s : 0.0) << " frames/s\n";
  };
}

std::unique_ptr<synth::SequenceGenerator> MakeGenerator(const synth::SynthOptions& options,
                                                        const synth::RouteInput* route) {
  if (route) return std::make_unique<synth::SequenceGenerator>(options, *route);
  return std::make_unique<synth::SequenceGenerator>(options);
}

int RunSynth(const SynthCliOptions& cli) {
  synth::SynthOptions options;
  const std::string error = ToOptions(cli, &options);
  if (!error.empty()) return Fail("synth", error, kExitUsage);
  if (!cli.times.empty() && cli.route.empty()) return Fail("synth", "--times needs --route", kExitUsage);
  std::optional<synth::RouteInput> route;
  if (!cli.route.empty()) {
    int code = kExitFailure;
    StatusOr<synth::RouteInput> read = ReadRoute(cli, &code);
    if (!read.ok()) return Fail("synth", read.message(), code);
    route = std::move(*read);
  }
  const StopOnSignals stop;
  KeepFreedMemory();
  const std::unique_ptr<synth::SequenceGenerator> made = MakeGenerator(options, route ? &*route : nullptr);
  const synth::SequenceGenerator& generator = *made;
  synth::WriteOptions write;
  write.root = cli.out;
  write.sequence = cli.sequence;
  write.threads = cli.threads;
  write.progress = ProgressPrinter(generator.num_frames() >= 20);
  write.stop_requested = StopOnSignals::Requested;
  const StatusOr<synth::WriteSummary> summary = synth::WriteSequence(generator, write);
  if (!summary.ok() && StopOnSignals::Requested()) {
    return Fail("synth", "interrupted by " + StopOnSignals::Name() + " (" + summary.message() +
                             "); removed the unfinished sequence", StopOnSignals::ExitCode());
  }
  if (!summary.ok()) return Fail("synth", summary.message(), kExitFailure);
  nlohmann::json j = SummaryJson(*summary);
  if (route) {
    j["route"] = cli.route;
  } else {
    j["scenario"] = NameOf(synth::kScenarioNames, cli.scenario);
  }
  j["sequence"] = cli.sequence;
  j["root"] = cli.out;
  j["seed"] = cli.seed;
  j["lidar_skew"] = options.lidar_skew;
  if (cli.json) {
    PrintJson(j);
  } else {
    std::cout << "wrote " << (fs::path(cli.out) / "sequences" / cli.sequence).string() << ": "
              << summary->frames << " frames, " << static_cast<int>(summary->points_mean)
              << " points per scan, " << j["frames_per_s"].get<double>() << " frames/s\n";
  }
  return kExitOk;
}

const char* kSynthFooter =
    "\nWrites ROOT/sequences/NN/{image_0,velodyne,labels_0,depth_0}/%06d.{png,bin}, calib.txt,\n"
    "times.txt and ROOT/poses/NN.txt in the KITTI odometry layout (1241x376 grey, KITTI 00 calib).\n"
    "labels_0: Cityscapes label ids; depth_0: camera z in metres x 256 (uint16), 0 = sky.\n"
    "Scenarios: urban (like KITTI 04, 271 frames), highway (01, 1101), suburban (00, 1000).\n"
    "--route POSES clones a real drive: POSES is a KITTI poses file (T_cam0_cami, 12 numbers a\n"
    "line, e.g. the ground truth poses/00.txt); the world is laid out around it (roads fitted to the\n"
    "driven track, the ground following its height, streets passed twice populated once, each\n"
    "stretch highway, urban or suburban by its speed and curvature) and poses/NN.txt is POSES itself,\n"
    "exactly (where a street is passed again at another height than the poses gave it the first\n"
    "time, the sensors ride on the first pass's ground). --times TIMES gives the frame times (one a\n"
    "line, as many as poses; default KITTI's 10.37 Hz); --frames N keeps the first N poses;\n"
    "--scenario is not used. A clone of KITTI 00: --route .../poses/00.txt --sequence 00 (4541 frames).\n"
    "An unreadable --route or --times file, or one that disagrees, is exit 1 naming the file.\n"
    "Same seed and options give byte-identical files. Files are written under hidden\n"
    "sequences/.NN.partial-<pid> and renamed at the end (an existing sequence NN is replaced), so an\n"
    "interrupted run leaves no sequences/NN behind. SIGINT or SIGTERM stops the run after the frames\n"
    "in progress and removes the temporary files; those of killed runs are removed by the next run\n"
    "in the same ROOT. Exit: 0 ok, 1 I/O failure, 2 bad options, 128 + signal when interrupted.\n";

void AddCommonOptions(CLI::App* cmd, SynthCliOptions* opt) {
  cmd->add_option("--scenario", opt->scenario, "urban | highway | suburban (default urban)")
      ->transform(EnumNames(synth::kScenarioNames));
  cmd->add_option("--frames", opt->frames, "number of frames, >= 2 (default: the scenario's; with --route its first N poses, default all)");
  cmd->add_option("--seed", opt->seed, "world, drive and noise seed (default 1)");
  cmd->add_option("--threads", opt->threads, "frames rendered at once, 1..64 (default 2; output does not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--lidar-skew", opt->lidar_skew, "on | off: skew the sweep by the car's motion (default on)")
      ->transform(EnumNames(kOnOffNames));
  cmd->add_flag("--json", opt->json, "print a JSON summary on stdout");
}

struct BenchResult {
  double camera_ms = 0.0, lidar_ms = 0.0;
};

// Per-stage times of a few frames, each rendered by `threads` threads, for finding where the time goes.
BenchResult StageTimes(const synth::SequenceGenerator& g, int threads) {
  BenchResult r;
  const int n = std::min(3, g.num_frames());
  for (int i = 0; i < n; ++i) {
    auto t0 = std::chrono::steady_clock::now();
    const synth::CameraFrame camera = g.RenderCamera(i, threads);
    auto t1 = std::chrono::steady_clock::now();
    const synth::LidarSweep lidar = g.ScanLidar(i, threads);
    auto t2 = std::chrono::steady_clock::now();
    r.camera_ms += std::chrono::duration<double, std::milli>(t1 - t0).count() / n;
    r.lidar_ms += std::chrono::duration<double, std::milli>(t2 - t1).count() / n;
  }
  return r;
}

int RunBench(const SynthCliOptions& cli) {
  synth::SynthOptions options;
  const std::string error = ToOptions(cli, &options);
  if (!error.empty()) return Fail("bench synth", error, kExitUsage);
  KeepFreedMemory();
  const auto build_start = std::chrono::steady_clock::now();
  const synth::SequenceGenerator generator(options);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - build_start).count();
  const StopOnSignals stop;
  const fs::path root = fs::temp_directory_path() / ("galimo-bench-synth-" + std::to_string(::getpid()));
  synth::WriteOptions write;
  write.root = root;
  write.corner_samples = std::min(5, generator.num_frames());
  write.threads = cli.threads;
  write.stop_requested = StopOnSignals::Requested;
  const double cpu_start = synth::ProcessCpuSeconds();
  const StatusOr<synth::WriteSummary> summary = synth::WriteSequence(generator, write);
  const double cpu_s = synth::ProcessCpuSeconds() - cpu_start;
  std::error_code ec;
  fs::remove_all(root, ec);
  if (!summary.ok() && StopOnSignals::Requested()) {
    return Fail("bench synth", "interrupted by " + StopOnSignals::Name(), StopOnSignals::ExitCode());
  }
  if (!summary.ok()) return Fail("bench synth", summary.message(), kExitFailure);
  const BenchResult stages = StageTimes(generator, cli.threads);
  nlohmann::json j = SummaryJson(*summary);
  j["scenario"] = NameOf(synth::kScenarioNames, cli.scenario);
  j["threads"] = cli.threads;
  j["world_build_s"] = build_s;
  j["camera_ms_per_frame"] = stages.camera_ms;
  j["lidar_ms_per_frame"] = stages.lidar_ms;
  j["peak_rss_mib"] = PeakRssMiB();
  // CPU seconds per frame: on a shared machine wall-clock frames/s understates the speed.
  j["cpu_s_per_frame"] = summary->frames > 0 ? cpu_s / summary->frames : 0.0;
  if (cli.json) {
    PrintJson(j);
  } else {
    std::cout << "bench synth (" << NameOf(synth::kScenarioNames, cli.scenario) << ", " << summary->frames << " frames, all outputs): "
              << j["frames_per_s"].get<double>() << " frames/s, peak RSS " << j["peak_rss_mib"].get<double>()
              << " MiB, " << static_cast<int>(summary->points_mean) << " points per scan, corners per image "
              << j["corners_per_image"]["mean"].get<double>() << " (camera " << stages.camera_ms
              << " ms, lidar " << stages.lidar_ms << " ms per frame; " << j["cpu_s_per_frame"].get<double>()
              << " CPU s per frame)\n";
  }
  return kExitOk;
}

}  // namespace

void AddSynthCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<SynthCliOptions>();
  CLI::App* cmd = app.add_subcommand("synth", "Generate a KITTI-format sequence (camera, Velodyne, labels, depth, ground truth)");
  cmd->add_option("--out", opt->out, "dataset root to write into")->required();
  cmd->add_option("--sequence", opt->sequence, "sequence name, e.g. 04 (default 00)");
  cmd->add_option("--route", opt->route, "KITTI poses file of a drive to clone (T_cam0_cami)");
  cmd->add_option("--times", opt->times, "times.txt of the --route poses (default: KITTI's frame period)");
  AddCommonOptions(cmd, opt.get());
  cmd->footer(kSynthFooter);
  cmd->callback([opt, &exit_code] { exit_code = RunSynth(*opt); });
}

void AddSynthBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<SynthCliOptions>();
  opt->frames = 20;
  CLI::App* cmd = bench.add_subcommand("synth", "Frames/s of `galimo synth` with all outputs written, peak RSS, points, corners");
  AddCommonOptions(cmd, opt.get());
  cmd->footer("\nWrites into a temporary directory (removed afterwards). Default 20 urban frames.\n");
  cmd->callback([opt, &exit_code] { exit_code = RunBench(*opt); });
}

}  // namespace galimo::cli
