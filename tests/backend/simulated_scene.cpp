#include "tests/backend/simulated_scene.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/random.hpp"

namespace galimo::testing {
namespace {

constexpr double kCameraHeightM = 1.65;  // KITTI camera 0 over the road (world y is down)
constexpr int kWidth = 1241;
constexpr int kHeight = 376;
constexpr std::uint8_t kRoad = 7, kBuilding = 11, kVegetation = 21, kCar = 26;

struct PathSample {
  Eigen::Vector3d position;
  double yaw;
};

// The path by arc length in steps of 0.1 m; heading = A sin(2 pi s / P).
std::vector<PathSample> BuildPath(const SceneOptions& o, double length_m) {
  std::vector<PathSample> path;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  const double ds = 0.1;
  for (double s = 0.0; s <= length_m; s += ds) {
    const double yaw = o.yaw_amplitude_rad * std::sin(2.0 * M_PI * s / o.yaw_period_m);
    path.push_back({p, yaw});
    p += ds * Eigen::Vector3d(std::sin(yaw), 0.0, std::cos(yaw));
  }
  return path;
}

const PathSample& At(const std::vector<PathSample>& path, double s) {
  const auto i = static_cast<std::size_t>(std::clamp(s / 0.1, 0.0, double(path.size() - 1)));
  return path[i];
}

Eigen::Isometry3d PoseAt(const PathSample& sample) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(sample.yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = sample.position;
  return T;
}

struct ScenePoint {
  Eigen::Vector3d p_world;
  std::uint8_t label;
  int car = -1;  // moving car index, -1 static
};

Eigen::Vector3d Lateral(const PathSample& s) { return {std::cos(s.yaw), 0.0, -std::sin(s.yaw)}; }

std::vector<ScenePoint> StaticPoints(const SceneOptions& o, const std::vector<PathSample>& path,
                                     double length_m, Rng& rng) {
  std::vector<ScenePoint> points;
  for (double s = 0.0; s < length_m; s += 1.0 / o.points_per_m) {
    const PathSample& base = At(path, s);
    const double kind = rng.Uniform();
    const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    const bool vegetation_zone = std::sin(s / 30.0) > 0.2;
    Eigen::Vector3d offset;
    std::uint8_t label = kBuilding;
    if (kind < 0.35) {  // road
      offset = Lateral(base) * rng.Uniform(-7.0, 7.0) +
               Eigen::Vector3d(0.0, kCameraHeightM + 0.02 * rng.Normal(), 0.0);
      label = kRoad;
    } else if (kind < 0.85) {  // walls / vegetation beside the road
      offset = Lateral(base) * side * rng.Uniform(8.0, 22.0) +
               Eigen::Vector3d(0.0, kCameraHeightM - rng.Uniform(0.0, 9.0), 0.0);
      label = vegetation_zone && rng.Bernoulli(0.6) ? kVegetation : kBuilding;
    } else {  // far structure
      offset = Lateral(base) * side * rng.Uniform(30.0, 90.0) +
               Eigen::Vector3d(0.0, kCameraHeightM - rng.Uniform(0.0, 20.0), 0.0);
    }
    points.push_back({base.position + offset, label, -1});
  }
  return points;
}

std::vector<ScenePoint> CarPoints(const SceneOptions& o, Rng& rng) {
  std::vector<ScenePoint> points;
  for (int car = 0; car < o.moving_cars; ++car) {
    for (int i = 0; i < 40; ++i) {  // body points relative to the car centre (lateral, y, along)
      const Eigen::Vector3d body(rng.Uniform(-0.9, 0.9), kCameraHeightM - rng.Uniform(0.2, 1.5),
                                 rng.Uniform(-2.0, 2.0));
      points.push_back({body, kCar, car});
    }
  }
  return points;
}

// Moving cars drive in the next lane, 3.5 m to the left, faster than the ego vehicle.
Eigen::Vector3d CarPointAt(const ScenePoint& point, const SceneOptions& o,
                           const std::vector<PathSample>& path, double t) {
  const double s = 12.0 + 25.0 * point.car + (o.speed_mps + 3.0) * t;
  const PathSample& base = At(path, s);
  return base.position + Lateral(base) * (-3.5 + point.p_world.x()) +
         Eigen::Vector3d(0.0, point.p_world.y(), 0.0) +
         Eigen::Vector3d(std::sin(base.yaw), 0.0, std::cos(base.yaw)) * point.p_world.z();
}

struct TrackState {
  std::uint64_t id = 0;  // 0 = untracked
  int length = 0;
};

}  // namespace

SimulatedScene SimulateScene(const SceneOptions& o) {
  Rng rng(o.seed);
  const double length_m = o.speed_mps * o.dt_s * o.frames + 200.0;
  const std::vector<PathSample> path = BuildPath(o, length_m);
  std::vector<ScenePoint> points = StaticPoints(o, path, length_m, rng);
  const std::vector<ScenePoint> cars = CarPoints(o, rng);
  points.insert(points.end(), cars.begin(), cars.end());
  SimulatedScene scene;
  FrontendSequence& seq = scene.tracks;
  seq.sequence = "sim";
  seq.intrinsics = {718.856, 718.856, 607.1928, 185.2157};
  seq.image_width = kWidth;
  seq.image_height = kHeight;
  seq.has_labels = o.labels;
  std::vector<TrackState> state(points.size());
  std::uint64_t next_id = 1;
  for (int k = 0; k < o.frames; ++k) {
    const double t = k * o.dt_s;
    const Eigen::Isometry3d T_world_cam = PoseAt(At(path, o.speed_mps * t));
    scene.ground_truth.push_back(T_world_cam);  // world = camera 0 at frame 0 (path starts at 0)
    const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
    FrameTracks frame;
    frame.time_s = t;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const ScenePoint& point = points[i];
      const Eigen::Vector3d p_world = point.car < 0 ? point.p_world : CarPointAt(point, o, path, t);
      const Eigen::Vector3d p = T_cam_world * p_world;
      TrackState& track = state[i];
      const bool vegetation = point.label == kVegetation;
      const double noise_px = vegetation ? o.vegetation_pixel_noise_px : o.pixel_noise_px;
      const double u = seq.intrinsics.fx * p.x() / p.z() + seq.intrinsics.cx + noise_px * rng.Normal();
      const double v = seq.intrinsics.fy * p.y() / p.z() + seq.intrinsics.cy + noise_px * rng.Normal();
      const bool visible = p.z() > 1.0 && p.z() < 90.0 && u >= 0 && u < kWidth && v >= 0 && v < kHeight;
      if (!visible || (track.id != 0 && (rng.Bernoulli(o.death_rate) || track.length >= 100))) {
        track = {};
        if (!visible) continue;
      }
      if (track.id == 0) {
        if (!rng.Bernoulli(o.birth_rate)) continue;
        track = {next_id++, 0};
      }
      ++track.length;
      TrackObservation obs;
      obs.track_id = track.id;
      obs.u = static_cast<float>(u);
      obs.v = static_cast<float>(v);
      obs.label = o.labels ? point.label : kNoLabel;
      const bool ground = point.label == kRoad;
      if (p.z() < o.max_depth_m && (ground || rng.Bernoulli(o.depth_rate))) {
        double depth = p.z() + (vegetation ? o.vegetation_depth_noise_m : o.depth_noise_m) * rng.Normal();
        if (rng.Bernoulli(o.depth_outlier_rate)) depth += rng.Uniform(3.0, 8.0);
        obs.depth_m = static_cast<float>(depth);
        obs.depth_kind = ground ? DepthKind::kGround : DepthKind::kObjectPlane;
      }
      frame.observations.push_back(obs);
    }
    std::sort(frame.observations.begin(), frame.observations.end(),
              [](const TrackObservation& a, const TrackObservation& b) { return a.track_id < b.track_id; });
    seq.frames.push_back(std::move(frame));
  }
  return scene;
}

double SegmentDriftPct(const Trajectory& gt, const Trajectory& est, double length_m) {
  std::vector<double> distance(gt.size(), 0.0);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    distance[i] = distance[i - 1] + (gt[i].translation() - gt[i - 1].translation()).norm();
  }
  double sum = 0.0;
  int segments = 0;
  for (std::size_t first = 0; first < gt.size(); first += 5) {
    std::size_t last = first;
    while (last < gt.size() && distance[last] - distance[first] < length_m) ++last;
    if (last == gt.size()) break;
    const Eigen::Isometry3d delta_gt = gt[first].inverse() * gt[last];
    const Eigen::Isometry3d delta_est = est[first].inverse() * est[last];
    sum += (delta_est.inverse() * delta_gt).translation().norm() / length_m;
    ++segments;
  }
  return segments > 0 ? 100.0 * sum / segments : 0.0;
}

}  // namespace galimo::testing
