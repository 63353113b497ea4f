#include "worker/backend/landmark_selection.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "common/random.hpp"

namespace galimo::backend {
namespace {

bool IsActiveIn(int kf, const std::vector<int>& active) {
  return std::binary_search(active.begin(), active.end(), kf);
}

// Active landmarks (measured in an active KF), ascending ids; one map lookup per landmark (the
// lookups were the selection's main cost).
std::vector<const Landmark*> ActiveLandmarks(const std::vector<Keyframe>& keyframes,
                                             const std::vector<int>& active,
                                             const LandmarkMap& landmarks) {
  std::vector<std::uint64_t> ids;
  for (int a : active) {
    for (const TrackObservation& obs : keyframes[a].observations) ids.push_back(obs.track_id);
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  std::vector<const Landmark*> found;
  for (std::uint64_t id : ids) {
    if (auto it = landmarks.find(id); it != landmarks.end()) found.push_back(&it->second);
  }
  return found;
}

// Original cheirality scheme: in front of every active KF that observes it. `T_cam_world[i]` is
// the pose of active[i].
bool InFrontOfAll(const Landmark& landmark, const std::vector<int>& active,
                  const std::vector<Eigen::Isometry3d>& T_cam_world, double min_z_m) {
  const Eigen::Vector3d p = landmark.position();
  for (int kf : landmark.keyframes) {
    const auto it = std::lower_bound(active.begin(), active.end(), kf);
    if (it == active.end() || *it != kf) continue;
    if ((T_cam_world[it - active.begin()] * p).z() < min_z_m) return false;
  }
  return true;
}

// Original AddDepth scheme: per active KF the n ground landmarks it observes nearest to it.
std::vector<std::uint64_t> ForcedGround(const std::vector<Keyframe>& keyframes,
                                        const std::vector<int>& active,
                                        const std::vector<const Landmark*>& candidates, int per_kf) {
  std::vector<const Landmark*> ground;
  for (const Landmark* l : candidates) {
    if (l->ground) ground.push_back(l);
  }
  std::vector<std::uint64_t> forced;
  for (int a : active) {
    const Eigen::Vector3d center = keyframes[a].position_world();
    std::vector<std::pair<double, std::uint64_t>> seen;
    for (const Landmark* l : ground) {
      if (keyframes[a].Find(l->id)) seen.emplace_back((l->position() - center).norm(), l->id);
    }
    const std::size_t n = std::min<std::size_t>(per_kf, seen.size());
    std::partial_sort(seen.begin(), seen.begin() + n, seen.end());
    for (std::size_t i = 0; i < n; ++i) forced.push_back(seen[i].second);
  }
  std::sort(forced.begin(), forced.end());
  forced.erase(std::unique(forced.begin(), forced.end()), forced.end());
  return forced;
}

// The first n of `ranked` by (score descending, id ascending).
std::vector<std::uint64_t> TopByScore(std::vector<std::pair<double, std::uint64_t>> ranked, int n) {
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<std::uint64_t> kept;
  for (int i = 0; i < n && i < static_cast<int>(ranked.size()); ++i) kept.push_back(ranked[i].second);
  return kept;
}

// A seeded uniform subset of n (partial Fisher-Yates over the ascending ids).
std::vector<std::uint64_t> RandomSubset(std::vector<std::uint64_t> ids, int n, Rng& rng) {
  const std::size_t keep = std::min<std::size_t>(std::max(n, 0), ids.size());
  for (std::size_t i = 0; i < keep; ++i) {
    const std::size_t j = i + rng.UniformIndex(ids.size() - i);
    std::swap(ids[i], ids[j]);
  }
  ids.resize(keep);
  return ids;
}

struct BinCandidates {
  std::vector<std::uint64_t> middle;
  std::vector<const Landmark*> near, far;
};

// Far by path distance, then one representative per voxel (the oldest landmark id, as PCL >= 1.8
// with unique ids gives), near or middle by the representative's own path distance.
BinCandidates SplitIntoBins(const std::vector<Keyframe>& keyframes, const std::vector<int>& active,
                            const std::vector<const Landmark*>& candidates,
                            const LandmarkOptions& options) {
  const Eigen::Isometry3d T_newest_world = keyframes[active.back()].T_cam_world();
  std::vector<Eigen::Vector3d> path;
  for (int a : active) path.push_back(keyframes[a].position_world());
  BinCandidates bins;
  std::map<std::tuple<long, long, long>, std::pair<const Landmark*, double>> voxels;
  for (const Landmark* l : candidates) {  // ascending: the first id in a voxel is the oldest
    const Eigen::Vector3d p_world = l->position();
    const Eigen::Vector3d p = T_newest_world * p_world;
    if (-p.y() < options.min_height_m || -p.y() > options.max_height_m) continue;
    const double distance_m = DistanceToPolyline(p_world, path);
    if (distance_m > options.far_min_m) {
      bins.far.push_back(l);
      continue;
    }
    const auto key = std::make_tuple(static_cast<long>(std::floor(p.x() / options.voxel_x_m)),
                                     static_cast<long>(std::floor(p.y() / options.voxel_y_m)),
                                     static_cast<long>(std::floor(p.z() / options.voxel_z_m)));
    voxels.try_emplace(key, l, distance_m);
  }
  for (const auto& [key, representative] : voxels) {
    if (representative.second <= options.near_max_m) {
      bins.near.push_back(representative.first);
    } else {
      bins.middle.push_back(representative.first->id);
    }
  }
  const auto by_id = [](const Landmark* a, const Landmark* b) { return a->id < b->id; };
  std::sort(bins.near.begin(), bins.near.end(), by_id);
  std::sort(bins.middle.begin(), bins.middle.end());
  return bins;
}

}  // namespace

double DistanceToPolyline(const Eigen::Vector3d& point, const std::vector<Eigen::Vector3d>& path) {
  double best = (point - path.front()).norm();
  for (std::size_t i = 1; i < path.size(); ++i) {
    const Eigen::Vector3d segment = path[i] - path[i - 1];
    const double length2 = segment.squaredNorm();
    const double s = length2 > 0.0 ? std::clamp((point - path[i - 1]).dot(segment) / length2, 0.0, 1.0) : 0.0;
    best = std::min(best, (point - (path[i - 1] + s * segment)).norm());
  }
  return best;
}

double AccumulatedFlow(const Landmark& landmark, const std::vector<Keyframe>& keyframes,
                       const std::vector<int>& active) {
  double flow = 0.0;
  const TrackObservation* previous = nullptr;
  for (int kf : landmark.keyframes) {
    if (!IsActiveIn(kf, active)) continue;
    const TrackObservation* obs = keyframes[kf].Find(landmark.id);
    if (previous) flow += std::hypot(obs->u - previous->u, obs->v - previous->v);
    previous = obs;
  }
  return flow;
}

std::vector<std::uint64_t> SelectLandmarks(const std::vector<Keyframe>& keyframes,
                                           const std::vector<int>& active,
                                           const LandmarkMap& landmarks, const BinLimits& limits,
                                           const LandmarkOptions& options, int draw_index,
                                           SelectionCounts* counts) {
  std::vector<Eigen::Isometry3d> T_cam_world;
  for (int a : active) T_cam_world.push_back(keyframes[a].T_cam_world());
  std::vector<const Landmark*> candidates;
  for (const Landmark* l : ActiveLandmarks(keyframes, active, landmarks)) {
    if (!l->outlier && InFrontOfAll(*l, active, T_cam_world, options.min_cheirality_z_m)) {
      candidates.push_back(l);
    }
  }
  const std::vector<std::uint64_t> forced =
      ForcedGround(keyframes, active, candidates, options.forced_ground_per_keyframe);
  const BinCandidates bins = SplitIntoBins(keyframes, active, candidates, options);
  std::vector<std::pair<double, std::uint64_t>> by_flow, by_length;
  for (const Landmark* l : bins.near) by_flow.emplace_back(AccumulatedFlow(*l, keyframes, active), l->id);
  for (const Landmark* l : bins.far) by_length.emplace_back(double(l->keyframes.size()), l->id);
  Rng rng(Rng::DeriveSeed(options.middle_bin_seed, static_cast<std::uint64_t>(draw_index)));
  const std::vector<std::uint64_t> near = TopByScore(std::move(by_flow), limits.near);
  const std::vector<std::uint64_t> middle = RandomSubset(bins.middle, limits.middle, rng);
  const std::vector<std::uint64_t> far = TopByScore(std::move(by_length), limits.far);
  std::vector<std::uint64_t> selected = forced;
  for (const auto* bin : {&near, &middle, &far}) selected.insert(selected.end(), bin->begin(), bin->end());
  std::sort(selected.begin(), selected.end());
  selected.erase(std::unique(selected.begin(), selected.end()), selected.end());
  if (counts) *counts = {int(candidates.size()), int(forced.size()), int(near.size()), int(middle.size()), int(far.size())};
  return selected;
}

}  // namespace galimo::backend
