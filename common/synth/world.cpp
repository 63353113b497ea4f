#include "common/synth/world.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

// Clips the parametric interval [t0, t1] of o + t d to the slab [0, n] (grid units).
bool ClipSlab(double o, double d, int n, double* t0, double* t1) {
  if (std::abs(d) < 1e-15) return o >= 0.0 && o <= n;
  double a = (0.0 - o) / d, b = (n - o) / d;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a);
  *t1 = std::min(*t1, b);
  return *t0 < *t1;
}

// Cheap rejection against a bounding sphere before the exact test.
bool MissesSphere(const Ray& ray, const Eigen::Vector4d& sphere, double t_max) {
  const Eigen::Vector3d oc = sphere.head<3>() - ray.origin;
  const double tc = oc.dot(ray.dir), r = sphere.w();
  if (tc < -r || tc - r > t_max) return true;
  return oc.squaredNorm() - tc * tc > r * r;
}

}  // namespace

bool ParseScenario(const std::string& name, Scenario* scenario) {
  if (name == "urban") *scenario = Scenario::kUrban;
  else if (name == "highway") *scenario = Scenario::kHighway;
  else if (name == "suburban") *scenario = Scenario::kSuburban;
  else return false;
  return true;
}

std::string ScenarioName(Scenario scenario) {
  switch (scenario) {
    case Scenario::kUrban: return "urban";
    case Scenario::kHighway: return "highway";
    case Scenario::kSuburban: return "suburban";
  }
  return "?";
}

int DefaultFrames(Scenario scenario) {
  switch (scenario) {
    case Scenario::kUrban: return 271;      // like KITTI 04
    case Scenario::kHighway: return 1101;   // like KITTI 01
    case Scenario::kSuburban: return 1000;  // a part of KITTI 00
  }
  return 0;
}

World::World(RoadNetwork roads, RoadProfile profile, MotionOptions motion, std::uint64_t seed)
    : roads_(std::move(roads)), profile_(std::move(profile)), motion_(std::move(motion)),
      seed_(static_cast<std::uint32_t>(seed ^ (seed >> 32))) {
  asphalt_tone_ = static_cast<float>(0.24 + 0.08 * Hash01(seed_, 11, 3));
}

void World::Finalize() {
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  z_max_ = 0.0;
  swaying_.clear();
  for (size_t i = 0; i < statics_.size(); ++i) {
    Primitive& p = statics_[i];
    if (p.sways) {
      p.sway_slot = static_cast<std::uint32_t>(swaying_.size());
      swaying_.push_back(static_cast<std::uint32_t>(i));
    }
    const double r = p.BoundingRadiusXY() + (p.sways ? 0.1 : 0.0);
    lo = lo.cwiseMin(p.center.head<2>() - Eigen::Vector2d::Constant(r));
    hi = hi.cwiseMax(p.center.head<2>() + Eigen::Vector2d::Constant(r));
    z_max_ = std::max(z_max_, p.center.z() + p.half.z() + 0.1);
  }
  if (statics_.empty()) lo = hi = Eigen::Vector2d::Zero();
  grid_min_ = lo - Eigen::Vector2d::Constant(1.0);
  nx_ = static_cast<int>((hi.x() - grid_min_.x()) / kCellM) + 2;
  ny_ = static_cast<int>((hi.y() - grid_min_.y()) / kCellM) + 2;
  std::vector<std::vector<std::uint32_t>> cells(static_cast<size_t>(nx_) * ny_);
  cell_z_max_.assign(cells.size(), -1e9f);
  for (size_t i = 0; i < statics_.size(); ++i) {
    const Primitive& p = statics_[i];
    const double r = p.BoundingRadiusXY() + (p.sways ? 0.1 : 0.0);
    const int x0 = static_cast<int>((p.center.x() - r - grid_min_.x()) / kCellM);
    const int x1 = static_cast<int>((p.center.x() + r - grid_min_.x()) / kCellM);
    const int y0 = static_cast<int>((p.center.y() - r - grid_min_.y()) / kCellM);
    const int y1 = static_cast<int>((p.center.y() + r - grid_min_.y()) / kCellM);
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const size_t c = static_cast<size_t>(y) * nx_ + x;
        cells[c].push_back(static_cast<std::uint32_t>(i));
        cell_z_max_[c] = std::max(cell_z_max_[c], static_cast<float>(p.center.z() + p.half.z() + 0.1));
      }
    }
  }
  cell_begin_.assign(1, 0);
  for (const auto& cell : cells) {
    for (std::uint32_t id : cell) {
      const Primitive& p = statics_[id];
      const float radius = static_cast<float>(p.half.norm() + (p.sways ? 0.1 : 0.0) + 0.01);
      cell_items_.push_back({static_cast<float>(p.center.x()), static_cast<float>(p.center.y()),
                             static_cast<float>(p.center.z()), radius, id});
    }
    cell_begin_.push_back(static_cast<std::uint32_t>(cell_items_.size()));
  }
}

RayScratch World::MakeScratch() const {
  RayScratch scratch;
  scratch.stamp.assign(statics_.size(), 0);
  return scratch;
}

Eigen::Vector3d World::Sway(const Primitive& p, double t) const {
  // Crowns and bushes sway a few centimetres at about 0.5 Hz (wind), each with its own phase.
  const double amp = 0.015 + 0.03 * Hash01(p.seed, 1, 5);
  const double f = 0.35 + 0.4 * Hash01(p.seed, 2, 5);
  const double phase = 6.2832 * Hash01(p.seed, 3, 5);
  return {amp * std::sin(6.2832 * f * t + phase), amp * std::sin(6.2832 * 1.37 * f * t + 2.0 * phase), 0.0};
}

Primitive World::PoseMoverPart(const Primitive& part, const Eigen::Vector2d& xy, double heading) const {
  Primitive p = part;
  const double c = std::cos(heading), s = std::sin(heading);
  p.center = Eigen::Vector3d(xy.x() + c * part.center.x() - s * part.center.y(),
                             xy.y() + s * part.center.x() + c * part.center.y(), part.center.z());
  p.SetYaw(heading + std::atan2(part.sin_yaw, part.cos_yaw));
  return p;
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
    if ((xy - center.head<2>()).norm() > radius_m + 8.0) continue;
    const double heading = road.heading_rad + (m.speed_mps < 0.0 ? M_PI : 0.0);
    for (const Primitive& part : m.parts) {
      snap.dynamic.push_back(PoseMoverPart(part, xy, heading));
      const Primitive& p = snap.dynamic.back();
      snap.bounds.emplace_back(p.center.x(), p.center.y(), p.center.z(), p.half.norm());
    }
  }
  return snap;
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

bool World::TestDynamic(const Ray& ray, const SceneSnapshot& snap, bool any_hit, RayHit* best) const {
  bool found = false;
  SurfaceHit hit;
  for (size_t i = 0; i < snap.dynamic.size(); ++i) {
    if (MissesSphere(ray, snap.bounds[i], best->t)) continue;
    if (IntersectPrimitive(snap.dynamic[i], Eigen::Vector3d::Zero(), ray, best->t, &hit)) {
      SetHit(snap.dynamic[i], hit, best);
      found = true;
      if (any_hit) return true;
    }
  }
  return found;
}

bool World::TestCell(int cell, const Ray& ray, const SceneSnapshot& snap, RayScratch* scratch,
                     bool any_hit, RayHit* best) const {
  bool found = false;
  SurfaceHit hit;
  for (std::uint32_t k = cell_begin_[cell]; k < cell_begin_[cell + 1]; ++k) {
    // Mailbox first: an object met in an earlier cell was tested (or rejected) for good, since
    // best->t only shrinks.
    const CellItem& item = cell_items_[k];
    const std::uint32_t id = item.id;
    if (scratch->stamp[id] == scratch->ray_id) continue;
    scratch->stamp[id] = scratch->ray_id;
    if (MissesSphere(ray, Eigen::Vector4d(item.x, item.y, item.z, item.radius), best->t)) continue;
    const Primitive& p = statics_[id];
    const Eigen::Vector3d offset = p.sways ? snap.sway[p.sway_slot] : Eigen::Vector3d::Zero();
    if (IntersectPrimitive(p, offset, ray, best->t, &hit)) {
      SetHit(p, hit, best);
      found = true;
      if (any_hit) return true;
    }
  }
  return found;
}

// Amanatides-Woo walk through the grid cells the ray crosses, nearest first.
bool World::Walk(const Ray& ray, double t_end, const SceneSnapshot& snap, RayScratch* scratch,
                 bool any_hit, RayHit* best) const {
  if (++scratch->ray_id == 0) {
    std::fill(scratch->stamp.begin(), scratch->stamp.end(), 0);
    scratch->ray_id = 1;
  }
  const double ox = (ray.origin.x() - grid_min_.x()) / kCellM, oy = (ray.origin.y() - grid_min_.y()) / kCellM;
  const double dx = ray.dir.x() / kCellM, dy = ray.dir.y() / kCellM;
  double t0 = 0.0, t1 = t_end;
  if (!ClipSlab(ox, dx, nx_, &t0, &t1) || !ClipSlab(oy, dy, ny_, &t0, &t1)) return false;
  int cx = std::clamp(static_cast<int>(std::floor(ox + t0 * dx)), 0, nx_ - 1);
  int cy = std::clamp(static_cast<int>(std::floor(oy + t0 * dy)), 0, ny_ - 1);
  const int sx = dx > 0.0 ? 1 : -1, sy = dy > 0.0 ? 1 : -1;
  const double tdx = dx != 0.0 ? 1.0 / std::abs(dx) : kNoHit, tdy = dy != 0.0 ? 1.0 / std::abs(dy) : kNoHit;
  double tmx = dx != 0.0 ? ((cx + (dx > 0.0 ? 1 : 0)) - ox) / dx : kNoHit;
  double tmy = dy != 0.0 ? ((cy + (dy > 0.0 ? 1 : 0)) - oy) / dy : kNoHit;
  double t_cell = t0;
  bool found = false;
  while (t_cell < t1 && t_cell < best->t) {
    const int cell = cy * nx_ + cx;
    const double t_exit = std::min({tmx, tmy, t1});
    const double z_low = ray.origin.z() + ray.dir.z() * (ray.dir.z() > 0.0 ? t_cell : t_exit);
    if (z_low <= cell_z_max_[cell] && cell_begin_[cell] != cell_begin_[cell + 1]) {
      if (TestCell(cell, ray, snap, scratch, any_hit, best)) {
        found = true;
        if (any_hit) return true;
      }
    }
    if (tmx < tmy) {
      cx += sx;
      t_cell = tmx;
      tmx += tdx;
      if (cx < 0 || cx >= nx_) break;
    } else {
      cy += sy;
      t_cell = tmy;
      tmy += tdy;
      if (cy < 0 || cy >= ny_) break;
    }
  }
  return found;
}

RayHit World::GroundAt(const Eigen::Vector3d& p) const {
  RayHit g;
  g.normal = Eigen::Vector3d::UnitZ();
  g.point.local = p;
  g.point.seed = seed_;
  g.point.face = 4;
  const RoadProjection proj = roads_.Nearest(p.head<2>());
  g.point.uv = proj.segment >= 0 ? Eigen::Vector2d(proj.s_m, proj.d_m) : Eigen::Vector2d(p.x(), p.y());
  const double d = proj.segment >= 0 ? proj.distance_m : kNoHit;
  if (d < profile_.road_half_width_m) {
    g.label = kLabelRoad;
    g.point.material = Material::kAsphalt;
    g.point.tone = asphalt_tone_;
  } else if (d < profile_.road_half_width_m + profile_.sidewalk_width_m) {
    g.label = kLabelSidewalk;
    g.point.material = Material::kSidewalk;
    g.point.tone = 0.42f;
  } else {
    g.label = profile_.beyond_label;
    g.point.material = profile_.beyond_material;
    g.point.tone = profile_.beyond_material == Material::kGrass ? 0.24f : 0.4f;
  }
  return g;
}

RayHit World::Raycast(const Ray& ray, double t_max, const SceneSnapshot& snap,
                      RayScratch* scratch) const {
  const double t_ground = ray.dir.z() < -1e-12 ? -ray.origin.z() / ray.dir.z() : kNoHit;
  RayHit best;
  best.t = std::min(t_max, t_ground);
  bool found = TestDynamic(ray, snap, false, &best);
  double t_walk = best.t;
  if (ray.dir.z() > 1e-12) t_walk = std::min(t_walk, (z_max_ - ray.origin.z()) / ray.dir.z());
  found = Walk(ray, t_walk, snap, scratch, false, &best) || found;
  if (found) return best;
  if (t_ground < t_max) {
    RayHit g = GroundAt(ray.origin + t_ground * ray.dir);
    g.t = t_ground;
    return g;
  }
  return RayHit{};
}

bool World::Occluded(const Ray& ray, double t_max, const SceneSnapshot& snap,
                     RayScratch* scratch) const {
  RayHit best;
  best.t = t_max;
  if (TestDynamic(ray, snap, true, &best)) return true;
  double t_walk = t_max;
  if (ray.dir.z() > 1e-12) t_walk = std::min(t_walk, (z_max_ - ray.origin.z()) / ray.dir.z());
  return Walk(ray, t_walk, snap, scratch, true, &best);
}

}  // namespace galimo::synth
