// The ground of a World (pure). The road surface is z = H(x, y) (height_field.hpp; H = 0 in the
// scenario worlds, where every ground distance is the exact plane distance). Beyond the asphalt
// edge, i.e. farther than road_half_width_m from the nearest road centre line, the curb stones, the
// sidewalk and what lies beyond are raised by curb_height_m; the curb face is the vertical step
// along the edge. Distances to the nearest centre line are 1-Lipschitz in the horizontal position,
// which bounds how far a ray must be followed between the two heights.

#include <algorithm>
#include <cmath>
#include <optional>

#include "synth/world.hpp"

namespace galimo::synth {

RayHit World::ObjectOrGround(const Ray& ray, double t_max, const HeightField::Point& under, double t_road, bool found,
                             const RayHit& best) const {
  // No ground lies above the raised height: an object hit before it is the answer as it stands.
  // The distance to that height is solved once per ray (a Newton solve on a height field).
  std::optional<double> t_top;
  if (found) {
    t_top = ground_.RayDistance(ray, profile().curb_height_m, under);
    if (best.t <= *t_top) return best;
  }
  const RayHit ground = GroundHit(ray, found ? best.t : t_max, under, t_road, t_top);
  return found && ground.sky() ? best : ground;
}

RayHit World::GroundSurface(const Eigen::Vector3d& p, const RoadProjection& proj, double t) const {
  RayHit g;
  g.t = t;
  g.normal = ground_.flat() ? Eigen::Vector3d::UnitZ() : ground_.Normal(p.head<2>());
  g.point.local = p;
  g.point.seed = seed_;
  g.point.face = 4;
  g.point.uv = proj.segment >= 0 ? Eigen::Vector2d(proj.s_m, proj.d_m) : Eigen::Vector2d(p.x(), p.y());
  const RoadProfile& profile = ProfileOf(proj);
  g.point.profile = static_cast<std::uint8_t>(proj.segment >= 0 ? roads_.segments()[proj.segment].profile : 0);
  const double d = proj.distance_m, w = profile.road_half_width_m;
  if (d < w) {
    g.label = kLabelRoad;
    g.point.material = Material::kAsphalt;
    g.point.tone = asphalt_tone_;
  } else if (d < w + std::min(profile.curb_width_m, profile.sidewalk_width_m)) {
    g.label = kLabelSidewalk;  // the curb belongs to the sidewalk, as in Cityscapes
    g.point.material = Material::kCurb;
    g.point.tone = kCurbTone;
  } else if (d < w + profile.sidewalk_width_m) {
    g.label = kLabelSidewalk;
    g.point.material = Material::kSidewalk;
    g.point.tone = 0.42f;
  } else {
    g.label = profile.beyond_label;
    g.point.material = profile.beyond_material;
    g.point.tone = profile.beyond_material == Material::kGrass ? 0.24f : 0.4f;
  }
  return g;
}

RayHit World::GroundHit(const Ray& ray, double t_max, const HeightField::Point& under, double t_road,
                        std::optional<double> known_t_top) const {
  const double h = profile().curb_height_m;
  if (t_road == kNoHit) return RayHit{};
  auto at = [&](double t) { return Eigen::Vector3d(ray.origin + t * ray.dir); };
  auto road_surface = [&](const RoadProjection& proj) {
    return t_road < t_max ? GroundSurface(at(t_road), proj, t_road) : RayHit{};
  };
  if (h <= 0.0 || ray.origin.z() - under.height <= h) {
    return road_surface(roads_.Nearest(at(t_road).head<2>()));
  }
  const double t_top = known_t_top ? *known_t_top : ground_.RayDistance(ray, h, under);
  if (t_top >= t_max) return RayHit{};
  const RoadProjection road = roads_.Nearest(at(t_road).head<2>());
  // Between the two heights the ray moves `run` metres horizontally; no nearer edge, no curb.
  const double run = (t_road - t_top) * ray.dir.head<2>().norm();
  const double w = ProfileOf(road).road_half_width_m;
  if (road.distance_m + run < w) return road_surface(road);
  const RoadProjection top = roads_.Nearest(at(t_top).head<2>());
  if (top.distance_m >= ProfileOf(top).road_half_width_m) return GroundSurface(at(t_top), top, t_top);
  // Over the road at the raised height; if it also lands on the road, it may have passed over a
  // raised corner in between, which is not followed (less than the curb height from the ray).
  if (road.distance_m < w) return road_surface(road);
  return CurbFace(ray, t_top, t_road, road);
}

// The ray crosses the asphalt edge between t_top (over the road at the raised height) and t_road
// (beyond the edge at z = 0): it meets the curb face there. Regula falsi with the Illinois step on
// the distance to the edge, which is linear along the ray beside a straight road (one step).
RayHit World::CurbFace(const Ray& ray, double t_top, double t_road, const RoadProjection& road) const {
  auto edge_offset = [&](double t, RoadProjection* proj) {
    *proj = roads_.Nearest((ray.origin + t * ray.dir).head<2>());
    return proj->distance_m - ProfileOf(*proj).road_half_width_m;
  };
  RoadProjection proj = road, top;
  double t_lo = t_top, f_lo = edge_offset(t_top, &top), t_hi = t_road;
  double f_hi = road.distance_m - ProfileOf(road).road_half_width_m;
  double t = t_hi;
  int last_side = 0;
  for (int i = 0; i < 40 && t_hi - t_lo > 1e-9; ++i) {
    t = (t_lo * f_hi - t_hi * f_lo) / (f_hi - f_lo);
    const double f = edge_offset(t, &proj);
    if (std::abs(f) < 1e-6) break;
    if (f < 0.0) {
      t_lo = t, f_lo = f;
      if (last_side < 0) f_hi *= 0.5;
      last_side = -1;
    } else {
      t_hi = t, f_hi = f;
      if (last_side > 0) f_lo *= 0.5;
      last_side = 1;
    }
  }
  RayHit g;
  g.t = t;
  const Eigen::Vector3d p = ray.origin + t * ray.dir;
  // The face looks towards the nearest point of the centre line.
  Eigen::Vector2d towards_road = -ray.dir.head<2>();
  if (proj.segment >= 0) {
    const RoadSegment& seg = roads_.segments()[proj.segment];
    const Eigen::Vector2d centre = SegmentPointAt(seg, proj.s_m - seg.s0_m).position - p.head<2>();
    if (centre.squaredNorm() > 1e-12) towards_road = centre;
  }
  g.normal = Eigen::Vector3d(towards_road.x(), towards_road.y(), 0.0).normalized();
  if (g.normal.dot(ray.dir) > 0.0) g.normal = -g.normal;
  g.label = kLabelSidewalk;
  g.point.material = Material::kCurb;
  g.point.tone = kCurbTone;
  g.point.seed = seed_;
  g.point.face = 0;
  g.point.uv = Eigen::Vector2d(proj.s_m, p.z() - ground_.Height(p.head<2>()));  // along the road, height above it
  g.point.local = p;
  return g;
}

}  // namespace galimo::synth
