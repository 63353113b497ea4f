#include "synth/world.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

// Bound of Sway() along x and y [m].
constexpr double kMaxSwayM = 0.05;

// True if the ray passes through the box before t_max (slab test); inv_dir: 1 / ray.dir per axis.
bool Enters(const Aabb& box, const Ray& ray, const Eigen::Vector3d& inv_dir, double t_max) {
  double t0 = 0.0, t1 = t_max;
  for (int i = 0; i < 3; ++i) {
    // An axis-parallel ray gives +-inf (NaN on a slab plane, which max and min ignore).
    const double inv = inv_dir[i];
    double a = (box.lo[i] - ray.origin[i]) * inv, b = (box.hi[i] - ray.origin[i]) * inv;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1;
}

// Cheap rejection against a bounding sphere before the exact test.
bool MissesSphere(const Ray& ray, const Eigen::Vector4d& sphere, double t_max) {
  const Eigen::Vector3d oc = sphere.head<3>() - ray.origin;
  const double tc = oc.dot(ray.dir), r = sphere.w();
  if (tc < -r || tc - r > t_max) return true;
  return oc.squaredNorm() - tc * tc > r * r;
}

}  // namespace

int DefaultFrames(Scenario scenario) {
  switch (scenario) {
    case Scenario::kUrban: return 271;      // like KITTI 04
    case Scenario::kHighway: return 1101;   // like KITTI 01
    case Scenario::kSuburban: return 1000;  // a part of KITTI 00
  }
  return 0;
}

World::World(RoadNetwork roads, RoadProfile profile, MotionOptions motion, std::uint64_t seed)
    : World(std::move(roads), std::vector<RoadProfile>{std::move(profile)}, HeightField(), std::move(motion), seed) {}

World::World(RoadNetwork roads, std::vector<RoadProfile> profiles, HeightField ground, MotionOptions motion,
             std::uint64_t seed)
    : roads_(std::move(roads)), profiles_(std::move(profiles)), ground_(std::move(ground)),
      motion_(std::move(motion)), seed_(static_cast<std::uint32_t>(seed ^ (seed >> 32))) {
  asphalt_tone_ = static_cast<float>(0.18 + 0.06 * Hash01(seed_, 11, 3));
}

void World::Finalize() {
  swaying_.clear();
  static_bounds_.clear();
  for (size_t i = 0; i < statics_.size(); ++i) {
    Primitive& p = statics_[i];
    if (p.sways) {
      p.sway_slot = static_cast<std::uint32_t>(swaying_.size());
      swaying_.push_back(static_cast<std::uint32_t>(i));
    }
    static_bounds_.push_back(BoundingBox(p, p.sways ? kMaxSwayM : 0.0));
  }
  bvh_ = Bvh(static_bounds_);
  sun_grid_ = ParallelRayGrid(static_bounds_, sun_dir_);
}

Eigen::Vector3d World::Sway(const Primitive& p, double t) const {
  // Crowns and bushes sway a few centimetres at about 0.5 Hz (wind), each with its own phase.
  const double amp = 0.015 + 0.03 * Hash01(p.seed, 1, 5);
  const double f = 0.35 + 0.4 * Hash01(p.seed, 2, 5);
  const double phase = 6.2832 * Hash01(p.seed, 3, 5);
  return {amp * std::sin(6.2832 * f * t + phase), amp * std::sin(6.2832 * 1.37 * f * t + 2.0 * phase), 0.0};
}

SceneSnapshot World::Snapshot(double t_s, double ego_s_m, const Eigen::Vector3d& center,
                              double radius_m) const {
  SceneSnapshot snap;
  snap.time_s = t_s;
  snap.sway.reserve(swaying_.size());
  for (std::uint32_t id : swaying_) snap.sway.push_back(Sway(statics_[id], t_s));
  for (const Mover& m : movers_) {
    const double s = m.follows_ego
                         ? ego_s_m + m.s0_m + m.gap_amp_m * std::sin(0.9 * t_s / 6.2832 * 2.0 + m.gap_phase)
                         : m.s0_m + m.speed_mps * t_s;
    const RoadPose road = roads_.RoutePose(s);
    const Eigen::Vector2d left(-std::sin(road.heading_rad), std::cos(road.heading_rad));
    const Eigen::Vector2d xy = road.position + m.lane_offset_m * left;
    const double distance = (xy - center.head<2>()).norm();
    if (distance > radius_m + 8.0) continue;
    if (traffic_profile_ >= 0 &&
        (distance < kEgoClearM || roads_.segments()[roads_.RouteSegmentAt(s)].profile != traffic_profile_)) {
      continue;
    }
    AddVehicle(m, xy, road.heading_rad + (m.speed_mps < 0.0 ? M_PI : 0.0), &snap);
  }
  return snap;
}

void World::AddVehicle(const Mover& m, const Eigen::Vector2d& xy, double heading, SceneSnapshot* snap) const {
  const size_t first = snap->dynamic.size();
  const double ground = ground_.Height(xy);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Primitive& part : m.parts) {
    snap->dynamic.push_back(part.Placed(xy, heading));
    snap->dynamic.back().center.z() += ground;
    const Primitive& p = snap->dynamic.back();
    snap->bounds.emplace_back(p.center.x(), p.center.y(), p.center.z(), p.half.norm());
    sum += p.center;
  }
  const Eigen::Vector3d center = sum / std::max<size_t>(1, m.parts.size());
  double radius = 0.0;
  for (size_t i = first; i < snap->bounds.size(); ++i) {
    radius = std::max(radius, (snap->bounds[i].head<3>() - center).norm() + snap->bounds[i].w());
  }
  // A millimetre more, so rounding never lets the outer sphere cut a part's sphere.
  snap->vehicle_bounds.emplace_back(center.x(), center.y(), center.z(), radius + 1e-3);
  snap->part_begin.push_back(static_cast<std::uint32_t>(snap->dynamic.size()));
}

void World::SetHit(const Primitive& p, const SurfaceHit& hit, RayHit* best) const {
  best->t = hit.t;
  best->normal = hit.normal;
  best->label = p.label;
  best->point.material = p.material;
  best->point.seed = p.seed;
  best->point.tone = p.tone;
  best->point.face = hit.face;
  best->point.uv = hit.uv;
  best->point.extent = hit.extent;
  best->point.local = hit.local;
}

bool World::TestVehicle(const Ray& ray, const SceneSnapshot& snap, size_t k, bool any_hit, RayHit* best) const {
  if (MissesSphere(ray, snap.vehicle_bounds[k], best->t)) return false;
  bool found = false;
  SurfaceHit hit;
  for (size_t i = snap.part_begin[k]; i < snap.part_begin[k + 1]; ++i) {
    if (MissesSphere(ray, snap.bounds[i], best->t)) continue;
    if (IntersectPrimitive(snap.dynamic[i], Eigen::Vector3d::Zero(), ray, best->t, &hit)) {
      SetHit(snap.dynamic[i], hit, best);
      found = true;
      if (any_hit) return true;
    }
  }
  return found;
}

bool World::TestDynamic(const Ray& ray, const SceneSnapshot& snap, bool any_hit, RayHit* best) const {
  bool found = false;
  for (size_t k = 0; k < snap.vehicle_bounds.size(); ++k) {
    if (TestVehicle(ray, snap, k, any_hit, best)) {
      found = true;
      if (any_hit) return true;
    }
  }
  return found;
}

std::uint32_t World::TestStatic(const Ray& ray, const SceneSnapshot& snap, std::uint32_t hint,
                               RayHit* best) const {
  std::uint32_t found = RayHints::kNone;
  SurfaceHit hit;
  double t_max = best->t;
  auto test = [&](std::uint32_t id, double* t) {
    const Primitive& p = statics_[id];
    const Eigen::Vector3d offset = p.sways ? snap.sway[p.sway_slot] : Eigen::Vector3d::Zero();
    if (!IntersectPrimitive(p, offset, ray, *t, &hit)) return false;
    SetHit(p, hit, best);
    *t = hit.t;
    found = id;
    return false;
  };
  if (hint != RayHints::kNone) test(hint, &t_max);
  bvh_.Traverse(ray, &t_max, test);
  return found;
}

bool World::StaticBlocks(std::uint32_t id, const Ray& ray, double t_max, const SceneSnapshot& snap) const {
  const Primitive& p = statics_[id];
  const Eigen::Vector3d offset = p.sways ? snap.sway[p.sway_slot] : Eigen::Vector3d::Zero();
  SurfaceHit hit;
  return IntersectPrimitive(p, offset, ray, t_max, &hit);
}

RayHit World::Raycast(const Ray& ray, double t_max, const SceneSnapshot& snap, RayHints* hints) const {
  RayHit best;
  const HeightField::Point under = ground_.PointAt(ray.origin.head<2>());
  const double t_road = ground_.RayDistance(ray, 0.0, under);
  best.t = std::min(t_max, t_road);
  bool found = TestDynamic(ray, snap, false, &best);
  const std::uint32_t nearest = TestStatic(ray, snap, hints->nearest, &best);
  if (nearest != RayHints::kNone) hints->nearest = nearest;
  found = found || nearest != RayHints::kNone;
  return ObjectOrGround(ray, t_max, under, t_road, found, best);
}

RayHit World::Raycast(const Ray& ray, double t_max, const SceneSnapshot& snap,
                      std::span<const RayCandidate> candidates, std::span<const std::uint32_t> vehicles) const {
  RayHit best;
  const HeightField::Point under = ground_.PointAt(ray.origin.head<2>());
  const double t_road = ground_.RayDistance(ray, 0.0, under);
  best.t = std::min(t_max, t_road);
  bool found = false;
  for (std::uint32_t k : vehicles) found = TestVehicle(ray, snap, k, false, &best) || found;
  SurfaceHit hit;
  const Eigen::Vector3d inv_dir = ray.dir.cwiseInverse();
  for (const RayCandidate& c : candidates) {
    if (c.near_m >= best.t) break;
    if (!Enters(static_bounds_[c.id], ray, inv_dir, best.t)) continue;
    const Primitive& p = statics_[c.id];
    const Eigen::Vector3d offset = p.sways ? snap.sway[p.sway_slot] : Eigen::Vector3d::Zero();
    if (IntersectPrimitive(p, offset, ray, best.t, &hit)) {
      SetHit(p, hit, &best);
      found = true;
    }
  }
  return ObjectOrGround(ray, t_max, under, t_road, found, best);
}

bool World::SunOccluded(const Eigen::Vector3d& origin, double t_max, const SceneSnapshot& snap,
                        RayHints* hints) const {
  Ray ray;
  ray.origin = origin;
  ray.dir = sun_dir_;
  RayHit best;
  best.t = t_max;
  if (TestDynamic(ray, snap, true, &best)) return true;
  if (hints->occluder != RayHints::kNone && StaticBlocks(hints->occluder, ray, t_max, snap)) return true;
  return sun_grid_.AnyOf(origin, t_max, [&](std::uint32_t id) {
    if (!StaticBlocks(id, ray, t_max, snap)) return false;
    hints->occluder = id;
    return true;
  });
}

}  // namespace galimo::synth
