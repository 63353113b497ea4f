#include "synth/io/synth_writer.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <mutex>
#include <system_error>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <png.h>
#include <zlib.h>

#include "common/kitti/kitti_dataset.hpp"
#include "synth/io/png_file.hpp"

namespace galimo::synth {
namespace fs = std::filesystem;
namespace {

std::string FrameName(int frame, const char* ext) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.%s", frame, ext);
  return name;
}

cv::Mat ImageMat(const CameraFrame& f, const std::vector<std::uint8_t>& data) {
  return cv::Mat(f.height, f.width, CV_8UC1, const_cast<std::uint8_t*>(data.data()));
}

template <class Sample>
GreyImage Grey(const CameraFrame& f, const std::vector<Sample>& data) {
  return {f.width, f.height, 8 * static_cast<int>(sizeof(Sample)), data.data()};
}

// Row filter and zlib strategy per kind of image, the fastest that keeps the files about as small
// as libpng's per-row search over all five filters (measured on urban frames): sensor noise
// defeats string matching (Huffman coding alone, Paeth rows), label images are long runs of equal
// rows (Up), depth is smooth (Paeth). zlib level 1: level 3 costs ~1.5x the time for ~5 % smaller
// files.
constexpr PngEncoding kGreyPng{PNG_FILTER_PAETH, 1, Z_HUFFMAN_ONLY};
constexpr PngEncoding kLabelPng{PNG_FILTER_UP, 1, Z_RLE};
constexpr PngEncoding kDepthPng{PNG_FILTER_PAETH, 1, Z_DEFAULT_STRATEGY};

LidarScan ToScan(const LidarSweep& sweep) {
  LidarScan scan(sweep.points.size());
  for (size_t i = 0; i < scan.size(); ++i) {
    const Eigen::Vector4f& p = sweep.points[i];
    scan[i] = {p.x(), p.y(), p.z(), p.w()};
  }
  return scan;
}

Status WriteFrame(const fs::path& dir, int frame, const SynthFrame& f) {
  const CameraFrame& c = f.camera;
  Status s = WriteGreyPng(dir / "image_0" / FrameName(frame, "png"), Grey(c, c.image), kGreyPng);
  if (s.ok()) s = WriteGreyPng(dir / "labels_0" / FrameName(frame, "png"), Grey(c, c.labels), kLabelPng);
  if (s.ok()) s = WriteGreyPng(dir / "depth_0" / FrameName(frame, "png"), Grey(c, c.depth), kDepthPng);
  if (s.ok()) s = WriteScan(dir / "velodyne" / FrameName(frame, "bin"), ToScan(f.lidar));
  return s;
}

Status MakeDirectories(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    return Status::Error(dir.string() + ": cannot create directory: " + ec.message());
  }
  // Probe: a directory can exist and still refuse new files.
  const fs::path probe = dir / (".probe-" + std::to_string(::getpid()));
  std::FILE* file = std::fopen(probe.c_str(), "wb");
  if (!file) return Status::Error(dir.string() + ": directory is not writable");
  std::fclose(file);
  fs::remove(probe, ec);
  return Status::Ok();
}

KittiCalibration ToKitti(const SynthCalibration& c) {
  KittiCalibration k;
  k.P = c.P;
  k.T_cam0_velo = c.T_cam0_velo;
  return k;
}

Status WriteMetadata(const SequenceGenerator& g, const fs::path& dir, const fs::path& poses_tmp) {
  Status s = WriteCalibration(dir / "calib.txt", ToKitti(g.calibration()));
  if (s.ok()) s = WriteTimes(dir / "times.txt", g.times_s());
  if (s.ok()) s = WritePoses(poses_tmp, g.poses());
  return s;
}

std::vector<int> SampleFrames(int frames, int samples) {
  std::vector<int> out;
  for (int k = 0; k < std::min(samples, frames); ++k) {
    const int f = samples == 1 ? 0 : static_cast<int>(static_cast<long>(k) * (frames - 1) / (std::min(samples, frames) - 1));
    if (out.empty() || out.back() != f) out.push_back(f);
  }
  return out;
}

// What the summary needs of one frame.
struct FrameStats {
  int points = 0;
  int corners = -1;  // -1: not sampled
};

// One thread renders, measures and writes a frame, so frames in flight never wait for each other.
Status ProduceFrame(const SequenceGenerator& g, const fs::path& dir, int frame, bool count_corners,
                    FrameStats* stats) {
  const SynthFrame f = g.Render(frame, 1);
  stats->points = static_cast<int>(f.lidar.points.size());
  if (count_corners) stats->corners = CountCorners(f.camera);
  return WriteFrame(dir, frame, f);
}

// Frames go to `threads` workers in order as each becomes free; the first error stops the others
// from starting new frames. The files do not depend on which worker wrote them.
Status ProduceFrames(const SequenceGenerator& g, const WriteOptions& options, const fs::path& dir,
                     std::vector<FrameStats>* stats) {
  const int n = g.num_frames();
  const std::vector<int> sampled = SampleFrames(n, options.corner_samples);
  std::atomic<int> next{0};
  std::mutex mutex;  // guards status, done and the progress callback
  Status status = Status::Ok();
  int done = 0;
  auto worker = [&] {
    for (int i = next++; i < n; i = next++) {
      {
        const std::lock_guard<std::mutex> lock(mutex);
        if (status.ok() && options.stop_requested && options.stop_requested()) {
          status = Status::Error("stopped before frame " + std::to_string(i) + " of " + std::to_string(n));
        }
        if (!status.ok()) return;
      }
      const bool count_corners = std::find(sampled.begin(), sampled.end(), i) != sampled.end();
      const Status s = ProduceFrame(g, dir, i, count_corners, &(*stats)[i]);
      const std::lock_guard<std::mutex> lock(mutex);
      if (!s.ok() && status.ok()) status = s;
      if (options.progress) options.progress(++done, n);
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < std::min(options.threads, n); ++k) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  return status;
}

void Account(const std::vector<FrameStats>& stats, WriteSummary* summary) {
  for (size_t i = 0; i < stats.size(); ++i) {
    const int points = stats[i].points;
    summary->points_min = i == 0 ? points : std::min(summary->points_min, points);
    summary->points_max = std::max(summary->points_max, points);
    summary->points_mean += points;
    ++summary->frames;
    if (stats[i].corners >= 0) {
      summary->corner_frames.push_back(static_cast<int>(i));
      summary->corners.push_back(stats[i].corners);
    }
  }
}

// A zombie (killed, not yet reaped: its parent died with it and no init reaps in a container)
// counts as gone. Linux: the state is the field after the parenthesised command in /proc/PID/stat.
bool ProcessAlive(pid_t pid) {
  if (::kill(pid, 0) != 0 && errno != EPERM) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const size_t paren = line.rfind(')');
  return paren == std::string::npos || paren + 2 >= line.size() || line[paren + 2] != 'Z';
}

// Removes the temporary files and directories (".<name>.partial-<pid>") in `dir` whose process
// is gone: a killed run cannot clean up after itself.
void RemoveStalePartials(const fs::path& dir) {
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    const size_t tag = name.rfind(".partial-");
    if (name.empty() || name[0] != '.' || tag == std::string::npos) continue;
    const char* digits = name.c_str() + tag + std::strlen(".partial-");
    const char* end = name.c_str() + name.size();
    pid_t pid = 0;
    const auto [parsed, error] = std::from_chars(digits, end, pid);
    if (error != std::errc() || parsed != end || pid <= 0 || pid == ::getpid() || ProcessAlive(pid)) continue;
    fs::remove_all(entry.path(), ec);
  }
}

// Moves the finished sequence into place: poses first, so a crash in between leaves no
// sequences/NN (which the reader would take for complete).
Status Publish(const fs::path& tmp_dir, const fs::path& dir, const fs::path& poses_tmp, const fs::path& poses) {
  std::error_code ec;
  fs::remove_all(dir, ec);
  fs::rename(poses_tmp, poses, ec);
  if (ec) return Status::Error(poses.string() + ": cannot move into place: " + ec.message());
  fs::rename(tmp_dir, dir, ec);
  if (ec) return Status::Error(dir.string() + ": cannot move into place: " + ec.message());
  return Status::Ok();
}

Status WriteAll(const SequenceGenerator& g, const WriteOptions& options, const fs::path& tmp_dir,
                const fs::path& poses_tmp, WriteSummary* summary) {
  for (const char* sub : {"image_0", "velodyne", "labels_0", "depth_0"}) {
    const Status s = MakeDirectories(tmp_dir / sub);
    if (!s.ok()) return s;
  }
  Status s = WriteMetadata(g, tmp_dir, poses_tmp);
  std::vector<FrameStats> stats(g.num_frames());
  if (s.ok()) s = ProduceFrames(g, options, tmp_dir, &stats);
  if (s.ok()) Account(stats, summary);
  return s;
}

}  // namespace

int CountCorners(const CameraFrame& frame) {
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(ImageMat(frame, frame.image), corners, 0, 0.01, 5.0);
  return static_cast<int>(corners.size());
}

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& t) { return t.tv_sec + 1e-6 * t.tv_usec; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

StatusOr<WriteSummary> WriteSequence(const SequenceGenerator& g, const WriteOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (options.threads < 1 || options.threads > 64) {
    return Status::Error("threads must be in [1, 64] (got " + std::to_string(options.threads) + ")");
  }
  if (options.sequence.empty() || options.sequence.find('/') != std::string::npos || options.sequence[0] == '.') {
    return Status::Error("sequence name '" + options.sequence + "' is not a plain directory name");
  }
  const fs::path sequences = options.root / "sequences", poses_dir = options.root / "poses";
  for (const fs::path& dir : {sequences, poses_dir}) {
    const Status s = MakeDirectories(dir);
    if (!s.ok()) return s;
    RemoveStalePartials(dir);
  }
  const std::string tag = ".partial-" + std::to_string(::getpid());
  const fs::path tmp_dir = sequences / ("." + options.sequence + tag);
  const fs::path poses_tmp = poses_dir / ("." + options.sequence + ".txt" + tag);
  WriteSummary summary;
  Status s = WriteAll(g, options, tmp_dir, poses_tmp, &summary);
  if (s.ok() && options.stop_requested && options.stop_requested()) s = Status::Error("stopped before publishing");
  if (s.ok()) s = Publish(tmp_dir, sequences / options.sequence, poses_tmp, poses_dir / (options.sequence + ".txt"));
  std::error_code ec;
  if (!s.ok()) {
    fs::remove_all(tmp_dir, ec);
    fs::remove(poses_tmp, ec);
    return s;
  }
  if (summary.frames > 0) summary.points_mean /= summary.frames;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace galimo::synth
