#include "synth/lidar_scanner.hpp"

#include <algorithm>
#include <cmath>

#include "common/random.hpp"
#include "synth/parallel.hpp"

namespace galimo::synth {

std::array<double, 64> HdlRingElevationsDeg() {
  std::array<double, 64> e{};
  for (int k = 0; k < 32; ++k) e[k] = 2.0 - k / 3.0;
  for (int k = 0; k < 32; ++k) e[32 + k] = -8.85 - k * (24.9 - 8.85) / 31.0;
  return e;
}

LidarScanner::LidarScanner(const World& world, const LidarOptions& options)
    : world_(&world), options_(options) {
  const std::array<double, 64> deg = HdlRingElevationsDeg();
  for (int k = 0; k < 64; ++k) elevations_rad_[k] = deg[k] * M_PI / 180.0;
  // Firing a starts behind the car (azimuth +pi) and turns clockwise (decreasing azimuth).
  for (int a = 0; a < options_.azimuth_steps; ++a) {
    const double phi = M_PI - 2.0 * M_PI * (a + 0.5) / options_.azimuth_steps;
    azimuth_cos_sin_.emplace_back(std::cos(phi), std::sin(phi));
  }
}

void LidarScanner::ScanRing(int ring, const std::vector<Eigen::Isometry3d>& poses,
                            const std::vector<SceneSnapshot>& snapshots, std::uint64_t noise_seed,
                            LidarSweep* out) const {
  RayHints hints;
  Rng rng(Rng::DeriveSeed(noise_seed, 5000 + ring));
  const double ce = std::cos(elevations_rad_[ring]), se = std::sin(elevations_rad_[ring]);
  const int n = options_.azimuth_steps;
  out->points.reserve(n);  // at most one point per firing: no reallocation while the ring fills
  out->labels.reserve(n);
  out->rings.reserve(n);
  for (int a = 0; a < n; ++a) {
    const Eigen::Isometry3d& T = poses[options_.skew ? a : 0];
    const SceneSnapshot& snap = snapshots[options_.skew ? (a * snapshots.size()) / n : 0];
    const Eigen::Vector3d dir_velo(ce * azimuth_cos_sin_[a].x(), ce * azimuth_cos_sin_[a].y(), se);
    Ray ray;
    ray.origin = T.translation();
    ray.dir = T.linear() * dir_velo;
    const RayHit hit = world_->Raycast(ray, options_.max_range_m, snap, &hints);
    const double noise = rng.Normal(), lost = rng.Uniform();
    if (hit.sky() || hit.t < options_.min_range_m || hit.t >= options_.max_range_m) continue;
    // p_lost below is at least the dropout: such a return is lost whatever its shade.
    if (lost < options_.dropout) continue;
    const double cos_incidence = std::max(std::abs(hit.normal.dot(ray.dir)), 0.05);
    // Reflectance needs no fine texture detail: shade with a footprint of at least 5 cm.
    const double footprint = std::max(0.05, 0.002 * hit.t / std::sqrt(cos_incidence));
    const ShadeSample shade = Shade(hit.point, world_->profile(hit.point.profile), footprint, snap.time_s);
    // Weak, far, grazing returns get lost more often.
    const double p_lost = options_.dropout + 0.15 * std::clamp((hit.t - 50.0) / 70.0, 0.0, 1.0) * (1.0 - shade.reflectance);
    if (lost < p_lost) continue;
    const double range = hit.t + options_.range_sigma_m * noise;
    const Eigen::Vector3d p = range * dir_velo;
    const float reflectance = static_cast<float>(std::round(100.0 * shade.reflectance) / 100.0);
    out->points.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()), reflectance);
    out->labels.push_back(hit.label);
    out->rings.push_back(static_cast<std::uint8_t>(ring));
  }
}

LidarSweep LidarScanner::Scan(const EgoMotion& motion, double t_s, std::uint64_t noise_seed,
                              int threads) const {
  const int n = options_.azimuth_steps;
  std::vector<Eigen::Isometry3d> poses;
  std::vector<SceneSnapshot> snapshots;
  const Eigen::Vector3d center = motion.T_world_velo(t_s).translation();
  // Firing a happens at t + (a + 0.5) / n - 1/2 of the period: forward (a = n/2) at t.
  auto firing_time = [&](double a) { return t_s + ((a + 0.5) / n - 0.5) * options_.period_s; };
  if (options_.skew) {
    poses.reserve(n);
    for (int a = 0; a < n; ++a) poses.push_back(motion.T_world_velo(firing_time(a)));
    for (int k = 0; k < options_.snapshots; ++k) {
      const double t = firing_time((k + 0.5) * n / options_.snapshots - 0.5);
      snapshots.push_back(world_->Snapshot(t, motion.RouteS(t), center, options_.max_range_m));
    }
  } else {
    poses.push_back(motion.T_world_velo(t_s));
    snapshots.push_back(world_->Snapshot(t_s, motion.RouteS(t_s), center, options_.max_range_m));
  }
  std::vector<LidarSweep> rings(64);
  ParallelFor(64, threads, 1, [&](int ring) {
    ScanRing(ring, poses, snapshots, noise_seed, &rings[ring]);
  });
  LidarSweep sweep;
  size_t total = 0;
  for (const LidarSweep& r : rings) total += r.points.size();
  sweep.points.reserve(total);
  sweep.labels.reserve(total);
  sweep.rings.reserve(total);
  for (const LidarSweep& r : rings) {
    sweep.points.insert(sweep.points.end(), r.points.begin(), r.points.end());
    sweep.labels.insert(sweep.labels.end(), r.labels.begin(), r.labels.end());
    sweep.rings.insert(sweep.rings.end(), r.rings.begin(), r.rings.end());
  }
  return sweep;
}

}  // namespace galimo::synth
