#include "worker/limo/frontend.hpp"

#include <chrono>
#include <cstdio>
#include <utility>

#include <spdlog/spdlog.h>

#include "common/hash.hpp"
#include "worker/frontend/frontend_pipeline.hpp"
#include "worker/limo/track_cache.hpp"

namespace galimo {
StatusOr<FrontendSequence> RunFrontend(const KittiSequence& sequence, const FrontendOptions& options,
                                       const std::function<void(int, int)>& progress) {
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("frontend options: " + why);
  FrontendPipeline pipeline(options, sequence.calibration().intrinsics(),
                            sequence.calibration().T_cam0_velo);
  const int num_frames = sequence.num_frames();
  for (int k = 0; k < num_frames; ++k) {
    StatusOr<cv::Mat> image = sequence.LoadImage(k);
    if (!image.ok()) return image.status();
    StatusOr<LidarScan> scan = sequence.LoadScan(k);
    if (!scan.ok()) return scan.status();
    cv::Mat labels;
    if (sequence.has_labels()) {
      StatusOr<cv::Mat> loaded = sequence.LoadLabels(k);
      if (!loaded.ok()) return loaded.status();
      labels = std::move(*loaded);
    }
    pipeline.AddFrame(*image, *scan, labels, sequence.times()[k]);
    if (progress) progress(k, num_frames);
  }
  FrontendSequence result = pipeline.TakeResult();
  result.sequence = sequence.name();
  result.dataset_fingerprint = sequence.fingerprint();
  result.has_labels = sequence.has_labels();
  return result;
}

std::filesystem::path TrackCachePath(const std::filesystem::path& cache_dir,
                                     const KittiSequence& sequence, const FrontendOptions& options) {
  const std::string key = sequence.fingerprint() + "/" + FrontendOptionsFingerprint(options);
  return cache_dir / (sequence.name() + "_" + Fnv1aHex(key) + ".tracks");
}

StatusOr<FrontendLoad> LoadOrBuildFrontend(const KittiSequence& sequence,
                                           const FrontendOptions& options,
                                           const std::filesystem::path& cache_dir) {
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const std::string options_fingerprint = FrontendOptionsFingerprint(options);
  const std::filesystem::path file = TrackCachePath(cache_dir, sequence, options);
  FrontendLoad load;
  if (std::filesystem::exists(file)) {
    StatusOr<FrontendSequence> cached = ReadTrackCache(file, sequence.fingerprint(), options_fingerprint);
    if (cached.ok()) {
      load.tracks = std::move(*cached);
      load.from_cache = true;
      load.seconds = elapsed();
      return load;
    }
    spdlog::warn("frontend cache rejected, rebuilding: {}", cached.message());
  }
  StatusOr<FrontendSequence> built = RunFrontend(sequence, options);
  if (!built.ok()) return built.status();
  if (Status written = WriteTrackCache(file, *built, options_fingerprint); !written.ok()) {
    return written;
  }
  load.tracks = std::move(*built);
  load.seconds = elapsed();
  return load;
}

}  // namespace galimo
