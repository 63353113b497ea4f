#include "worker/frontend/frontend_stats.hpp"

#include <algorithm>
#include <unordered_map>

namespace galimo {
namespace {

constexpr int kLengthBuckets[] = {2, 3, 6, 11, 21, 51, 101};

int Bucket(int length) {
  int bucket = 1;
  for (const int lower : kLengthBuckets) {
    if (length >= lower) bucket = lower;
  }
  return bucket;
}

void AddTrackLengths(const FrontendSequence& sequence, FrontendStats* stats) {
  std::unordered_map<std::uint64_t, int> length;
  for (const FrameTracks& frame : sequence.frames) {
    for (const TrackObservation& o : frame.observations) ++length[o.track_id];
  }
  std::vector<int> lengths;
  lengths.reserve(length.size());
  for (const auto& [id, n] : length) lengths.push_back(n);
  std::sort(lengths.begin(), lengths.end());
  stats->tracks = static_cast<std::int64_t>(lengths.size());
  if (lengths.empty()) return;
  double sum = 0;
  for (const int n : lengths) {
    sum += n;
    ++stats->length_histogram[Bucket(n)];
  }
  stats->length_mean = sum / lengths.size();
  stats->length_median = lengths[lengths.size() / 2];
  stats->length_max = lengths.back();
}

}  // namespace

FrontendStats ComputeFrontendStats(const FrontendSequence& sequence) {
  FrontendStats stats;
  stats.frames = static_cast<int>(sequence.frames.size());
  std::int64_t object = 0, ground = 0, counted = 0;
  stats.tracks_min = sequence.frames.size() > 1 ? INT32_MAX : 0;
  for (std::size_t k = 0; k < sequence.frames.size(); ++k) {
    const auto& observations = sequence.frames[k].observations;
    for (const TrackObservation& o : observations) {
      object += o.depth_kind == DepthKind::kObjectPlane;
      ground += o.depth_kind == DepthKind::kGround;
      ++stats.label_counts[o.label];
    }
    stats.observations += static_cast<std::int64_t>(observations.size());
    if (k == 0) continue;
    const int n = static_cast<int>(observations.size());
    counted += n;
    stats.tracks_min = std::min(stats.tracks_min, n);
    stats.tracks_max = std::max(stats.tracks_max, n);
  }
  if (sequence.frames.size() > 1) stats.tracks_mean = double(counted) / (sequence.frames.size() - 1);
  if (stats.observations > 0) {
    stats.share_depth_object = double(object) / stats.observations;
    stats.share_depth_ground = double(ground) / stats.observations;
  }
  AddTrackLengths(sequence, &stats);
  return stats;
}

}  // namespace galimo
