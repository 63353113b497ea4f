// `galimo bench frontend`: frontend frames/s on one core at KITTI size, cache load time of a
// sequence-sized cache, peak memory.

#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <system_error>

#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/hash.hpp"
#include "common/random.hpp"
#include "worker/frontend/frontend_pipeline.hpp"
#include "worker/frontend/frontend_stats.hpp"
#include "worker/limo/track_cache.hpp"

namespace galimo::cli {
namespace {

struct BenchOptions {
  std::string dataset = GALIMO_DEFAULT_BENCH_DATASET;
  std::string sequence = "00";
  int frames = 200;
  int max_distinct_frames = 50;
  int cache_frames = 1101;
  int cache_tracks = 2000;
  bool json = false;
};

struct Frame {
  cv::Mat image;
  LidarScan scan;
  cv::Mat labels;
};

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// CPU time of this process [s]: the per-core figure, robust against other load on the machine.
double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// A label image with road, vegetation, car and sky regions: exercises the dilation and vote at
// the cost of real labels when the dataset has none.
cv::Mat SyntheticLabels(cv::Size size) {
  cv::Mat labels(size, CV_8U, cv::Scalar(7));
  labels.rowRange(0, size.height / 3).setTo(23);
  for (int x = 0; x + 80 <= size.width; x += 160) {
    labels(cv::Rect(x, size.height / 3, 80, size.height / 3)).setTo(x % 320 == 0 ? 26 : 21);
  }
  return labels;
}

StatusOr<std::vector<Frame>> LoadFrames(const KittiSequence& sequence, int max_frames) {
  std::vector<Frame> frames;
  for (int k = 0; k < std::min(max_frames, sequence.num_frames()); ++k) {
    Frame frame;
    StatusOr<cv::Mat> image = sequence.LoadImage(k);
    if (!image.ok()) return image.status();
    StatusOr<LidarScan> scan = sequence.LoadScan(k);
    if (!scan.ok()) return scan.status();
    frame.image = *image;
    frame.scan = std::move(*scan);
    if (sequence.has_labels()) {
      StatusOr<cv::Mat> labels = sequence.LoadLabels(k);
      if (!labels.ok()) return labels.status();
      frame.labels = *labels;
    } else {
      frame.labels = SyntheticLabels(frame.image.size());
    }
    frames.push_back(std::move(frame));
  }
  if (frames.size() < 2) return Status::Error("bench frontend: the sequence needs >= 2 frames");
  return frames;
}

// FNV-1a over every observation's bytes: equal digests mean bit-identical tracks.
std::string TracksDigest(const FrontendSequence& tracks) {
  Fnv1a64 digest;
  for (const FrameTracks& frame : tracks.frames) {
    for (const TrackObservation& o : frame.observations) {
      const float values[3] = {o.u, o.v, o.depth_m};
      digest.Add({reinterpret_cast<const char*>(&o.track_id), sizeof o.track_id})
          .Add({reinterpret_cast<const char*>(values), sizeof values})
          .Add({reinterpret_cast<const char*>(&o.depth_kind), 1})
          .Add({reinterpret_cast<const char*>(&o.label), 1});
    }
  }
  return digest.Hex();
}

// 0, 1, .., n-1, n-2, .., 1, 0, 1, ..: a continuous image stream from a short sequence.
int PingPong(int i, int n) {
  const int period = 2 * (n - 1);
  const int r = i % period;
  return r < n ? r : period - r;
}

nlohmann::json BenchPipeline(const KittiSequence& sequence, const std::vector<Frame>& frames, int n) {
  FrontendPipeline pipeline(FrontendOptions{}, sequence.calibration().intrinsics(),
                            sequence.calibration().T_cam0_velo);
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  for (int i = 0; i < n; ++i) {
    const Frame& f = frames[PingPong(i, static_cast<int>(frames.size()))];
    pipeline.AddFrame(f.image, f.scan, f.labels, 0.1 * i);
  }
  const double seconds = Seconds(start);
  const double cpu_seconds = CpuSeconds() - cpu_start;
  const FrontendSequence result = pipeline.TakeResult();
  const FrontendStats stats = ComputeFrontendStats(result);
  return {{"frames", n},
          {"wall_seconds", seconds},
          {"cpu_seconds", cpu_seconds},
          {"frames_per_second", n / cpu_seconds},
          {"frames_per_second_wall", n / seconds},
          {"ms_per_frame", 1000 * cpu_seconds / n},
          {"tracks_per_frame", double(stats.observations) / n},
          {"share_depth", stats.share_depth_object + stats.share_depth_ground},
          {"share_depth_object", stats.share_depth_object},
          {"share_depth_ground", stats.share_depth_ground},
          {"track_length_mean", stats.length_mean},
          {"track_length_median", stats.length_median},
          {"tracks_digest", TracksDigest(result)}};
}

FrontendSequence SyntheticCache(int num_frames, int tracks_per_frame) {
  Rng rng(7);
  FrontendSequence t;
  t.sequence = "bench";
  t.dataset_fingerprint = "0123456789abcdef";
  t.intrinsics = {718.856, 718.856, 607.1928, 185.2157};
  t.image_width = 1241;
  t.image_height = 376;
  t.frames.resize(num_frames);
  std::uint64_t next_id = 0;
  std::vector<std::uint64_t> live;
  for (int k = 0; k < num_frames; ++k) {
    std::vector<std::uint64_t> next;
    for (const std::uint64_t id : live) {
      if (rng.Bernoulli(0.9)) next.push_back(id);  // ~10 frames mean track length
    }
    while (static_cast<int>(next.size()) < tracks_per_frame) next.push_back(next_id++);
    live = next;
    t.frames[k].time_s = 0.1 * k;
    for (const std::uint64_t id : live) {
      const auto kind = static_cast<DepthKind>(rng.UniformIndex(3));
      t.frames[k].observations.push_back(
          {id, float(rng.Uniform(0, 1241)), float(rng.Uniform(0, 376)),
           kind == DepthKind::kNone ? 0.0f : float(rng.Uniform(1, 30)), kind,
           static_cast<std::uint8_t>(rng.UniformIndex(34))});
    }
  }
  return t;
}

StatusOr<nlohmann::json> BenchCache(int num_frames, int tracks_per_frame) {
  const FrontendSequence tracks = SyntheticCache(num_frames, tracks_per_frame);
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("galimo-bench-" + std::to_string(::getpid()) + ".tracks");
  auto start = std::chrono::steady_clock::now();
  if (Status s = WriteTrackCache(file, tracks, "options"); !s.ok()) return s;
  const double write_s = Seconds(start);
  double best_s = 1e9, worst_s = 0;
  for (int run = 0; run < 3; ++run) {
    start = std::chrono::steady_clock::now();
    StatusOr<FrontendSequence> read = ReadTrackCache(file, tracks.dataset_fingerprint, "options");
    const double s = Seconds(start);
    if (!read.ok()) return read.status();
    best_s = std::min(best_s, s);
    worst_s = std::max(worst_s, s);
  }
  std::error_code error;
  const double megabytes = std::filesystem::file_size(file, error) / 1e6;
  std::filesystem::remove(file, error);
  return nlohmann::json{{"frames", num_frames}, {"tracks_per_frame", tracks_per_frame},
                        {"megabytes", megabytes}, {"write_seconds", write_s},
                        {"load_seconds_best", best_s}, {"load_seconds_worst", worst_s}};
}

int RunBench(const BenchOptions& opt) {
  if (opt.frames < 1 || opt.max_distinct_frames < 2 || opt.cache_frames < 1 || opt.cache_tracks < 1) {
    return Fail("bench frontend", "--frames, --cache-frames, --cache-tracks must be >= 1", kExitUsage);
  }
  cv::setNumThreads(1);  // the figure is per core
  StatusOr<KittiSequence> sequence = KittiSequence::Open(opt.dataset, opt.sequence);
  if (!sequence.ok()) return Fail("bench frontend", sequence.message());
  StatusOr<std::vector<Frame>> frames = LoadFrames(*sequence, opt.max_distinct_frames);
  if (!frames.ok()) return Fail("bench frontend", frames.message());
  nlohmann::json out;
  out["dataset"] = opt.dataset;
  out["sequence"] = opt.sequence;
  out["image"] = {{"width", (*frames)[0].image.cols}, {"height", (*frames)[0].image.rows}};
  out["labels"] = sequence->has_labels() ? "dataset" : "synthetic";
  out["opencv_threads"] = cv::getNumThreads();
  out["pipeline"] = BenchPipeline(*sequence, *frames, opt.frames);
  StatusOr<nlohmann::json> cache = BenchCache(opt.cache_frames, opt.cache_tracks);
  if (!cache.ok()) return Fail("bench frontend", cache.message());
  out["cache"] = *cache;
  out["peak_rss_mb"] = PeakRssMiB();
  if (opt.json) {
    PrintJson(out);
    return kExitOk;
  }
  const auto& p = out["pipeline"];
  std::printf("frontend (tracking + labels + depth), 1 thread, %dx%d, labels %s\n",
              out["image"]["width"].get<int>(), out["image"]["height"].get<int>(),
              out["labels"].get<std::string>().c_str());
  std::printf("  %d frames in %.3f s CPU (%.3f s wall): %.1f frames/s per core (%.2f ms/frame), "
              "%.0f tracks/frame, %.1f %% with depth, track length mean %.2f median %d "
              "(digest %s)\n",
              p["frames"].get<int>(), p["cpu_seconds"].get<double>(), p["wall_seconds"].get<double>(),
              p["frames_per_second"].get<double>(), p["ms_per_frame"].get<double>(),
              p["tracks_per_frame"].get<double>(), 100 * p["share_depth"].get<double>(),
              p["track_length_mean"].get<double>(), p["track_length_median"].get<int>(),
              p["tracks_digest"].get<std::string>().c_str());
  const auto& c = out["cache"];
  std::printf("cache %d frames x %d tracks (%.1f MB): write %.3f s, load %.3f s (worst of 3: %.3f s)\n",
              c["frames"].get<int>(), c["tracks_per_frame"].get<int>(), c["megabytes"].get<double>(),
              c["write_seconds"].get<double>(), c["load_seconds_best"].get<double>(),
              c["load_seconds_worst"].get<double>());
  std::printf("peak RSS %.1f MB\n", out["peak_rss_mb"].get<double>());
  return kExitOk;
}

}  // namespace

void AddFrontendBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<BenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "frontend",
      "Frontend speed on one core (tracking + labels + depth, frames preloaded into memory, so "
      "file decoding is not counted), cache load time of a sequence-sized cache, peak memory");
  cmd->add_option("--dataset", opt->dataset, "KITTI dataset root")->capture_default_str();
  cmd->add_option("--sequence", opt->sequence, "sequence name")->capture_default_str();
  cmd->add_option("--frames", opt->frames,
                  "frames to process; a short sequence is played forwards and backwards")
      ->capture_default_str();
  cmd->add_option("--max-distinct-frames", opt->max_distinct_frames,
                  "frames of the sequence held in memory (>= 2)")
      ->capture_default_str();
  cmd->add_option("--cache-frames", opt->cache_frames, "frames of the synthetic cache")
      ->capture_default_str();
  cmd->add_option("--cache-tracks", opt->cache_tracks, "tracks per frame of the synthetic cache")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json, "print JSON (pipeline, cache, peak_rss_mb)");
  cmd->callback([opt, &exit_code] { exit_code = RunBench(*opt); });
}

}  // namespace galimo::cli
