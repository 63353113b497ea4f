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

// Active landmarks (measured in an active KF), ascending ids.
std::vector<std::uint64_t> ActiveLandmarks(const std::vector<Keyframe>& keyframes,
                                           const std::vector<int>& active,
                                           const LandmarkMap& landmarks) {
  std::vector<std::uint64_t> ids;
  for (int a : active) {
    for (const TrackObservation& obs : keyframes[a].observations) {
      if (landmarks.count(obs.track_id)) ids.push_back(obs.track_id);
    }
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

// Original cheirality scheme: in front of every active KF that observes it.
bool InFrontOfAll(const Landmark& landmark, const std::vector<Keyframe>& keyframes,
                  const std::vector<int>& active, double min_z_m) {
  for (int kf : landmark.keyframes) {
    if (!IsActiveIn(kf, active)) continue;
    if ((keyframes[kf].T_cam_world() * landmark.position()).z() < min_z_m) return false;
  }
  return true;
}

// Original AddDepth scheme: per active KF the n ground landmarks it observes nearest to it.
std::vector<std::uint64_t> ForcedGround(const std::vector<Keyframe>& keyframes,
                                        const std::vector<int>& active,
                                        const LandmarkMap& landmarks,
                                        const std::vector<std::uint64_t>& candidates, int per_kf) {
  std::vector<std::uint64_t> forced;
  for (int a : active) {
    const Eigen::Vector3d center = keyframes[a].position_world();
    std::vector<std::pair<double, std::uint64_t>> ground;
    for (std::uint64_t id : candidates) {
      const Landmark& l = landmarks.at(id);
      if (l.ground && keyframes[a].Find(id)) ground.emplace_back((l.position() - center).norm(), id);
    }
    const std::size_t n = std::min<std::size_t>(per_kf, ground.size());
    std::partial_sort(ground.begin(), ground.begin() + n, ground.end());
    for (std::size_t i = 0; i < n; ++i) forced.push_back(ground[i].second);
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
  std::vector<std::uint64_t> near, middle, far;
};

// Far by path distance, then one representative per voxel (the oldest landmark id, as PCL >= 1.8
// with unique ids gives), near or middle by the representative's own path distance.
BinCandidates SplitIntoBins(const std::vector<Keyframe>& keyframes, const std::vector<int>& active,
                            const LandmarkMap& landmarks,
                            const std::vector<std::uint64_t>& candidates,
                            const LandmarkOptions& options) {
  const Eigen::Isometry3d T_newest_world = keyframes[active.back()].T_cam_world();
  std::vector<Eigen::Vector3d> path;
  for (int a : active) path.push_back(keyframes[a].position_world());
  BinCandidates bins;
  std::map<std::tuple<long, long, long>, std::pair<std::uint64_t, double>> voxels;
  for (std::uint64_t id : candidates) {  // ascending: the first id in a voxel is the oldest
    const Eigen::Vector3d p_world = landmarks.at(id).position();
    const Eigen::Vector3d p = T_newest_world * p_world;
    if (-p.y() < options.min_height_m || -p.y() > options.max_height_m) continue;
    const double distance_m = DistanceToPolyline(p_world, path);
    if (distance_m > options.far_min_m) {
      bins.far.push_back(id);
      continue;
    }
    const auto key = std::make_tuple(static_cast<long>(std::floor(p.x() / options.voxel_x_m)),
                                     static_cast<long>(std::floor(p.y() / options.voxel_y_m)),
                                     static_cast<long>(std::floor(p.z() / options.voxel_z_m)));
    voxels.try_emplace(key, id, distance_m);
  }
  for (const auto& [key, representative] : voxels) {
    auto& bin = representative.second <= options.near_max_m ? bins.near : bins.middle;
    bin.push_back(representative.first);
  }
  std::sort(bins.near.begin(), bins.near.end());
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
  std::vector<std::uint64_t> candidates;
  for (std::uint64_t id : ActiveLandmarks(keyframes, active, landmarks)) {
    const Landmark& l = landmarks.at(id);
    if (!l.outlier && InFrontOfAll(l, keyframes, active, options.min_cheirality_z_m)) {
      candidates.push_back(id);
    }
  }
  const std::vector<std::uint64_t> forced =
      ForcedGround(keyframes, active, landmarks, candidates, options.forced_ground_per_keyframe);
  const BinCandidates bins = SplitIntoBins(keyframes, active, landmarks, candidates, options);
  std::vector<std::pair<double, std::uint64_t>> by_flow, by_length;
  for (std::uint64_t id : bins.near) by_flow.emplace_back(AccumulatedFlow(landmarks.at(id), keyframes, active), id);
  for (std::uint64_t id : bins.far) by_length.emplace_back(double(landmarks.at(id).keyframes.size()), id);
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
