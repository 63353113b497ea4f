#pragma once
// The LIMO frontend over a whole KITTI sequence (glue: reads the frames, runs the pure stages,
// caches the result). See frontend_options.hpp for the knobs and tracks.hpp for the output.

#include <filesystem>
#include <functional>
#include <string>

#include "common/kitti/kitti_dataset.hpp"
#include "common/status.hpp"
#include "worker/frontend/frontend_options.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo {

// Runs tracking + labels + depth over the whole sequence. Every observation of frame k gets its
// depth from scan k and its label from labels_0 image k (the original's "newest observation from
// the current scan, the first observation of a newborn track from the previous scan" is the same
// thing). Frame k holds every track seen in image k, ascending id. Deterministic: the same inputs
// and options give the same result whatever cv::getNumThreads() is. `progress` is called after
// each frame with (frame, num_frames). Errors name the frame file at fault.
StatusOr<FrontendSequence> RunFrontend(
    const KittiSequence& sequence, const FrontendOptions& options,
    const std::function<void(int frame, int num_frames)>& progress = {});

struct FrontendLoad {
  FrontendSequence tracks;
  bool from_cache = false;  // true when a valid cache file was read
  double seconds = 0;       // wall time of the load or the build (including writing the cache)
};

// Cache file of a sequence and options: <cache_dir>/<sequence>_<16 hex digits>.tracks, the digits
// from the dataset and options fingerprints.
std::filesystem::path TrackCachePath(const std::filesystem::path& cache_dir,
                                     const KittiSequence& sequence, const FrontendOptions& options);

// Loads the cache if it is valid; otherwise runs the frontend and writes the cache (a stale or
// corrupt cache is rebuilt, and the rebuild logged with the reason). Creates cache_dir.
StatusOr<FrontendLoad> LoadOrBuildFrontend(const KittiSequence& sequence,
                                           const FrontendOptions& options,
                                           const std::filesystem::path& cache_dir);

}  // namespace galimo
