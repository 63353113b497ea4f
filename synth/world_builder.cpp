// Scenario builders of World::Build: routes, road cross-sections and the objects along them.
// Shapes follow the KITTI sequences the seed paper uses: urban ~ 04 (street canyon), highway ~ 01,
// suburban ~ 00 (houses, gardens, intersections with turns, stop and go).

#include <algorithm>
#include <cmath>

#include "common/random.hpp"
#include "synth/textures.hpp"
#include "synth/occupancy_grid.hpp"
#include "synth/route_layout.hpp"
#include "synth/world.hpp"

namespace galimo::synth {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kEgoStartS = 120.0;  // world behind the start, for the 360 deg LIDAR
constexpr double kRouteObjectReachM = 250.0;  // farthest object from a route (highway buildings)
constexpr double kEgoKeepOutM = 1.2;          // no object this close to the ego's track (the car's
                                              // half width and a margin; the grid adds < 0.36 m) [m]

Eigen::Vector2d LeftOf(double heading) { return {-std::sin(heading), std::cos(heading)}; }

struct RouteDraft {
  std::vector<RoadSegment> segments;
  std::vector<StopPoint> stops;
  double length = 0.0;
  int last_route = -1;  // index of the last route (road 0) segment
};

void Append(RouteDraft* r, double length, double curvature) {
  RoadSegment seg;
  if (r->last_route < 0) {
    seg.start = Eigen::Vector2d::Zero();
  } else {
    const RoadSegment& last = r->segments[r->last_route];
    const RoadPose end = SegmentPointAt(last, last.length_m);
    seg.start = end.position;
    seg.heading_rad = end.heading_rad;
  }
  seg.length_m = length;
  seg.curvature_per_m = curvature;
  seg.s0_m = r->length;
  r->length += length;
  r->last_route = static_cast<int>(r->segments.size());
  r->segments.push_back(seg);
}

// A side street leaving `at` in direction `heading` (drawn as its own road).
RoadSegment SideStreet(const Eigen::Vector2d& at, double heading, double length, int road) {
  RoadSegment seg;
  seg.start = at;
  seg.heading_rad = heading;
  seg.length_m = length;
  seg.road = road;
  return seg;
}

RouteDraft UrbanRoute(Rng& rng, double needed) {
  RouteDraft r;
  int road = 1;
  while (r.length < needed) {
    Append(&r, rng.Uniform(150.0, 260.0), 0.0);
    const RoadSegment straight = r.segments.back();
    const double s_cross = rng.Uniform(40.0, straight.length_m - 40.0);
    const RoadPose cross = SegmentPointAt(straight, s_cross);
    const double side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    r.segments.push_back(SideStreet(cross.position, cross.heading_rad + side * 90.0 * kDeg, 70.0, road++));
    const double radius = rng.Uniform(150.0, 400.0), angle = rng.Uniform(8.0, 20.0) * kDeg;
    Append(&r, radius * angle, (rng.Bernoulli(0.5) ? 1.0 : -1.0) / radius);
  }
  return r;
}

RouteDraft HighwayRoute(Rng& rng, double needed) {
  RouteDraft r;
  while (r.length < needed) {
    Append(&r, rng.Uniform(200.0, 500.0), 0.0);
    const double radius = rng.Uniform(600.0, 1500.0), angle = rng.Uniform(5.0, 20.0) * kDeg;
    Append(&r, radius * angle, (rng.Bernoulli(0.5) ? 1.0 : -1.0) / radius);
  }
  return r;
}

// Blocks joined by 90 deg turns at four-way intersections; the car stops at some of them.
RouteDraft SuburbanRoute(Rng& rng, double needed) {
  RouteDraft r;
  int road = 1;
  Append(&r, kEgoStartS + rng.Uniform(60.0, 120.0), 0.0);
  while (r.length < needed) {
    const RoadSegment before = r.segments[r.last_route];
    const RoadPose corner = SegmentPointAt(before, before.length_m);
    const double radius = 11.0, sign = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    if (rng.Bernoulli(0.6)) r.stops.push_back({r.length - 6.0, rng.Uniform(1.0, 3.5)});
    Append(&r, radius * 90.0 * kDeg, sign / radius);
    const RoadPose out = SegmentPointAt(r.segments[r.last_route], r.segments[r.last_route].length_m);
    r.segments.push_back(SideStreet(corner.position, corner.heading_rad, 60.0, road++));
    r.segments.push_back(SideStreet(out.position, out.heading_rad + M_PI, 60.0, road++));
    Append(&r, rng.Uniform(90.0, 200.0), 0.0);
  }
  return r;
}

RoadProfile ProfileFor(Scenario scenario) {
  RoadProfile p;
  if (scenario == Scenario::kUrban) {
    p.road_half_width_m = 5.5;  // two lanes of 3.5 m plus a 2 m parking strip each side
    p.curb_height_m = 0.14;
    p.sidewalk_width_m = 3.5;
    p.beyond_material = Material::kSidewalk;
    p.beyond_label = kLabelSidewalk;
    p.lines = {{0.0, 0.12, 3.0, 9.0}, {3.55, 0.12, 0.0, 9.0}, {-3.55, 0.12, 0.0, 9.0}};
  } else if (scenario == Scenario::kHighway) {
    p.road_half_width_m = 13.0;  // median, three lanes and a shoulder each way
    p.sidewalk_width_m = 0.0;
    p.lines = {{1.2, 0.15, 0.0, 1.0},  {-1.2, 0.15, 0.0, 1.0},  {4.6, 0.15, 6.0, 18.0},
               {-4.6, 0.15, 6.0, 18.0}, {8.1, 0.15, 6.0, 18.0}, {-8.1, 0.15, 6.0, 18.0},
               {11.6, 0.25, 0.0, 1.0}, {-11.6, 0.25, 0.0, 1.0}};
  } else {
    p.road_half_width_m = 5.6;  // two lanes of 3.6 m plus a 2 m parking strip each side
    p.curb_height_m = 0.12;
    p.sidewalk_width_m = 2.2;
    p.lines = {{0.0, 0.1, 3.0, 9.0}};
  }
  return p;
}

MotionOptions MotionFor(Scenario scenario) {
  MotionOptions m;
  m.start_s_m = kEgoStartS;
  if (scenario == Scenario::kUrban) {
    m.cruise_min_mps = 10.0, m.cruise_max_mps = 14.0, m.initial_speed_mps = 11.0;
    m.lane_offset_m = -1.75;
  } else if (scenario == Scenario::kHighway) {
    m.cruise_min_mps = 20.0, m.cruise_max_mps = 25.0, m.initial_speed_mps = 22.0;
    m.lane_offset_m = -6.35;
  } else {
    m.cruise_min_mps = 7.0, m.cruise_max_mps = 11.0, m.initial_speed_mps = 6.0;
    m.lane_offset_m = -1.8;
    m.max_lateral_accel_mps2 = 2.0;
  }
  return m;
}

// Places objects of one world with the shared random stream.
class Builder {
 public:
  Builder(World* world, Rng* rng, OccupancyGrid* grid)
      : w_(world), rng_(rng), profile_(world->profile()), grid_(grid) {}

  std::uint32_t NextSeed() { return static_cast<std::uint32_t>(rng_->NextU64()); }

  Primitive Make(Shape shape, Material material, std::uint8_t label, const Eigen::Vector3d& center,
                 const Eigen::Vector3d& half, double yaw, double tone) {
    Primitive p;
    p.shape = shape, p.material = material, p.label = label, p.center = center, p.half = half;
    p.SetYaw(yaw);
    p.seed = NextSeed();
    p.tone = static_cast<float>(tone);
    return p;
  }

  // Footprint (centre, heading, half length, half width) keeps min_dist from every road centre.
  bool Clear(const Eigen::Vector2d& c, double heading, double hl, double hw, double min_dist) const {
    const Eigen::Vector2d f(std::cos(heading), std::sin(heading)), l = LeftOf(heading);
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        const RoadProjection p = w_->roads().Nearest(c + i * hl * f + j * hw * l);
        if (p.segment >= 0 && p.distance_m < min_dist) return false;
      }
    }
    return true;
  }

  // True where another road than `road` passes within `dist` (intersections).
  bool NearOtherRoad(const Eigen::Vector2d& p, int road, double dist) const {
    for (const RoadSegment& seg : w_->roads().segments()) {
      if (seg.road != road && ProjectOntoSegment(seg, p).distance_m < dist) return true;
    }
    return false;
  }

  void Building(const Eigen::Vector2d& c, double heading, double width, double depth, double height,
                bool brick, double tone) {
    AddBuilding(c, heading, width, depth, height, brick, tone);
    Commit();
  }

  Primitive AddBuilding(const Eigen::Vector2d& c, double heading, double width, double depth, double height,
                        bool brick, double tone) {
    const Primitive p = Make(Shape::kBox, brick ? Material::kBrick : Material::kPlaster, kLabelBuilding,
                             {c.x(), c.y(), 0.5 * height}, {0.5 * depth, 0.5 * width, 0.5 * height}, heading, tone);
    Add(p);
    return p;
  }

  // A street-canyon building whose facade (the face at local x = -toward * depth / 2 of a box
  // turned by `yaw`) faces the street: a shop front or a door on its ground floor, and on some
  // buildings balconies under a few of the window columns, aligned with the facade's window
  // grid (docs/design.md, "Scene content").
  void UrbanBuilding(const Eigen::Vector2d& c, double yaw, double width, double depth, double toward) {
    const double height = rng_->Uniform(9.0, 24.0);
    const bool brick = rng_->Bernoulli(0.4);
    const double tone = brick ? rng_->Uniform(0.3, 0.45) : rng_->Uniform(0.45, 0.85);
    const Primitive house = AddBuilding(c, yaw, width, depth, height, brick, tone);
    const FacadeLayout layout = FacadeLayoutOf(house.seed, width, height);
    const double front_x = -toward * 0.5 * depth;  // facade plane, local x
    const bool shop = rng_->Bernoulli(0.55);
    const double shop_w = shop ? width - 2.0 * rng_->Uniform(0.3, 1.0) : 1.6;
    const double shop_h = shop ? layout.floor_h_m - 0.25 : 2.6;
    const double shop_y = shop ? 0.0 : layout.ColumnCenter(static_cast<int>(rng_->UniformIndex(std::max(1, layout.columns))), width);
    const double proud = shop ? rng_->Uniform(0.15, 0.4) : 0.15;  // how far it stands out [m]
    const double shop_tone = rng_->Uniform(0.15, 0.6);
    AddOnFacade(house, Shape::kBox, Material::kShopFront, {front_x - toward * 0.5 * (proud - 0.1), shop_y, 0.5 * shop_h},
                {0.5 * (proud + 0.1), 0.5 * shop_w, 0.5 * shop_h}, shop_tone);
    if (rng_->Bernoulli(0.45)) Balconies(house, layout, width, front_x, toward);
    Commit();
  }

  // Balconies (a slab and a parapet) on every upper floor of about a third of the window columns.
  void Balconies(const Primitive& house, const FacadeLayout& layout, double width, double front_x, double toward) {
    const double out = rng_->Uniform(0.9, 1.4), half_w = 0.5 * std::min(layout.spacing_m - 0.3, layout.window_w_m + 1.2);
    const bool metal = rng_->Bernoulli(0.5);
    const double tone = rng_->Uniform(0.3, 0.7);
    for (int k = 0; k < layout.columns; ++k) {
      if (!rng_->Bernoulli(0.35)) continue;
      const double y = layout.ColumnCenter(k, width);
      for (int floor = 1; floor < layout.floors; ++floor) {
        const double z = floor * layout.floor_h_m;
        AddOnFacade(house, Shape::kBox, Material::kConcrete, {front_x - toward * 0.5 * out, y, z - 0.08},
                    {0.5 * out, half_w, 0.08}, tone);
        AddOnFacade(house, Shape::kBox, metal ? Material::kMetal : Material::kConcrete,
                    {front_x - toward * (out - 0.03), y, z + 0.5}, {0.03, half_w, 0.5}, tone);
      }
    }
  }

  // Adds a building part given in the frame of `house`'s box (z from its bottom).
  void AddOnFacade(const Primitive& house, Shape shape, Material material, const Eigen::Vector3d& local,
                   const Eigen::Vector3d& half, double tone) {
    const Eigen::Vector3d from_bottom(local.x(), local.y(), house.center.z() - house.half.z() + local.z());
    const Primitive part = Make(shape, material, kLabelBuilding, from_bottom, half, 0.0, tone);
    Add(part.Placed(house.center.head<2>(), std::atan2(house.sin_yaw, house.cos_yaw)));
  }

  // A trunk under a crown of 5-9 leafy lobes packed inside the crown's ellipsoid: an irregular
  // outline with sky between the lobes, where a single ellipsoid gave a smooth blob with few
  // corners against the sky (docs/design.md, "Scene content"). Every draw is its own statement:
  // the order in which a call's arguments are evaluated is unspecified.
  void Tree(const Eigen::Vector2d& c, double scale) {
    const double trunk_h = rng_->Uniform(1.8, 3.2) * scale;
    const double r = rng_->Uniform(0.12, 0.22) * scale;
    const double bark = rng_->Uniform(0.12, 0.25);
    Add(Make(Shape::kCylinder, Material::kBark, kLabelVegetation, {c.x(), c.y(), 0.5 * trunk_h},
             {r, r, 0.5 * trunk_h}, 0.0, bark));
    const double crown_r = rng_->Uniform(1.6, 2.6) * scale;
    const double crown_h = rng_->Uniform(1.4, 2.3) * scale;
    const double tone = rng_->Uniform(0.16, 0.3);
    const int lobes = 5 + static_cast<int>(rng_->UniformIndex(5));
    for (int i = 0; i < lobes; ++i) {
      const double lobe = rng_->Uniform(0.4, 0.65) * crown_r;
      const double angle = rng_->Uniform(0.0, 2.0 * M_PI);
      const double radial = std::sqrt(rng_->Uniform());
      const double dz = rng_->Uniform(-0.8, 1.0);
      const Eigen::Vector3d center(c.x() + (crown_r - lobe) * radial * std::cos(angle),
                                   c.y() + (crown_r - lobe) * radial * std::sin(angle),
                                   trunk_h + crown_h + std::max(0.0, crown_h - 0.8 * lobe) * dz);
      const double rx = lobe * rng_->Uniform(0.8, 1.2);
      const double ry = lobe * rng_->Uniform(0.8, 1.2);
      const double rz = lobe * rng_->Uniform(0.7, 1.0);
      const double yaw = rng_->Uniform(0.0, M_PI);
      const double lobe_tone = tone * rng_->Uniform(0.85, 1.15);
      Primitive crown = Make(Shape::kEllipsoid, Material::kFoliage, kLabelVegetation, center, {rx, ry, rz}, yaw, lobe_tone);
      crown.sways = true;
      Add(crown);
    }
    Commit();
  }

  void Bush(const Eigen::Vector2d& c, double size) {
    const double r = rng_->Uniform(0.5, 1.0) * size;
    const double rx = r * rng_->Uniform(1.0, 1.8);
    const double rz = r * rng_->Uniform(0.6, 0.9);
    const double yaw = rng_->Uniform(0.0, M_PI);
    const double tone = rng_->Uniform(0.15, 0.28);
    Primitive bush = Make(Shape::kEllipsoid, Material::kFoliage, kLabelVegetation, {c.x(), c.y(), 0.55 * r}, {rx, r, rz}, yaw, tone);
    bush.sways = true;
    Add(bush);
    Commit();
  }

  // The parts of a car (4.0-4.8 x 1.7-1.85 x 1.4-1.5 m) or, one in five, a van (4.8-5.5 x 1.9-2.0
  // x 1.9-2.3 m) in the vehicle frame (x forward, y left, z up from the road); the parts share
  // the vehicle's seed. Lower body: a box with ellipsoid nose (and tail), bumpers, four wheel
  // discs; above it a glass cabin narrower than the body (docs/design.md,
  // "Scene content").
  std::vector<Primitive> VehicleParts() {
    static const double kTones[] = {0.04, 0.07, 0.12, 0.25, 0.5, 0.7, 0.85};
    const bool van = rng_->Bernoulli(0.2);
    Vehicle v;
    v.tone = kTones[rng_->UniformIndex(7)];
    v.hl = 0.5 * (van ? rng_->Uniform(4.8, 5.5) : rng_->Uniform(4.0, 4.8));
    v.hw = 0.5 * (van ? rng_->Uniform(1.9, 2.0) : rng_->Uniform(1.7, 1.85));
    v.height = van ? rng_->Uniform(1.9, 2.3) : rng_->Uniform(1.4, 1.5);
    v.belt = van ? 1.05 : v.height - 0.55;
    v.bottom = van ? 0.35 : 0.3;
    std::vector<Primitive> parts = LowerBody(v, van);
    for (const Primitive& p : van ? VanCabin(v) : CarCabin(v)) parts.push_back(p);
    const std::uint32_t seed = parts.front().seed;
    for (Primitive& p : parts) p.seed = seed;
    return parts;
  }

  struct Vehicle {
    double hl = 2.2, hw = 0.9, height = 1.45, belt = 0.9, bottom = 0.3;  // [m]
    double tone = 0.5;
  };

  Primitive Part(Shape shape, Material material, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                 double yaw, double tone) {
    return Make(shape, material, kLabelCar, center, half, yaw, tone);
  }

  std::vector<Primitive> LowerBody(const Vehicle& v, bool van) {
    const double rear = van ? v.hl : v.hl - 0.3, front = v.hl - 0.3;  // box ends behind and ahead
    const double mid_z = 0.5 * (v.bottom + v.belt), half_z = 0.5 * (v.belt - v.bottom);
    std::vector<Primitive> parts;
    parts.push_back(Part(Shape::kBox, Material::kCarBody, {0.5 * (front - rear), 0.0, mid_z},
                         {0.5 * (front + rear), v.hw, half_z}, 0.0, v.tone));
    const Eigen::Vector3d end_half(0.55, v.hw, half_z + 0.02);
    parts.push_back(Part(Shape::kEllipsoid, Material::kCarBody, {v.hl - 0.55, 0.0, mid_z}, end_half, 0.0, v.tone));
    if (!van) parts.push_back(Part(Shape::kEllipsoid, Material::kCarBody, {0.55 - v.hl, 0.0, mid_z}, end_half, M_PI, v.tone));
    for (double end : {1.0, -1.0}) {
      parts.push_back(Part(Shape::kBox, Material::kCarBody, {end * (v.hl - 0.12), 0.0, 0.4},
                           {0.13, v.hw - 0.04, 0.14}, end > 0 ? 0.0 : M_PI, v.tone));
    }
    const double r = van ? 0.34 : 0.31, axle = v.hl - (van ? 0.9 : 0.85);
    for (double x : {axle, -axle}) {
      for (double y : {v.hw - 0.06, 0.06 - v.hw}) {
        parts.push_back(Part(Shape::kEllipsoid, Material::kTyre, {x, y, r}, {r, 0.12, r}, 0.0, 0.45));
      }
    }
    return parts;
  }

  // A glass cabin: the upper half of an ellipsoid narrower than the body (its windows and
  // pillars are painted, textures.cpp) under a flat roof panel.
  std::vector<Primitive> CarCabin(const Vehicle& v) {
    const double hw = v.hw - 0.12, hz = v.height - v.belt, rx = 0.62 * v.hl, x = -0.12 * v.hl;
    std::vector<Primitive> parts;
    parts.push_back(Part(Shape::kEllipsoid, Material::kCarCabin, {x, 0.0, v.belt}, {rx, hw, hz - 0.02}, 0.0, v.tone));
    parts.push_back(Part(Shape::kBox, Material::kCarBody, {x - 0.05 * rx, 0.0, v.height - 0.04},
                         {0.42 * rx, 0.5 * hw, 0.04}, 0.0, v.tone));
    return parts;
  }

  // A closed cargo box behind a glazed cab, a raked wind screen over a short bonnet: the screen is
  // the front of an ellipsoid centred inside the box, its A-pillar at the box's front face.
  std::vector<Primitive> VanCabin(const Vehicle& v) {
    const double hz = v.height - v.belt, cab = v.hl - 1.4;
    std::vector<Primitive> parts;
    parts.push_back(Part(Shape::kBox, Material::kCarBody, {0.5 * (cab - v.hl), 0.0, v.belt + 0.5 * hz},
                         {0.5 * (cab + v.hl), v.hw - 0.03, 0.5 * hz}, 0.0, v.tone));
    parts.push_back(Part(Shape::kBox, Material::kCarGlass, {cab - 0.45, 0.0, v.belt + 0.5 * hz - 0.04},
                         {0.45, v.hw - 0.02, 0.5 * hz - 0.04}, 0.0, v.tone));
    parts.push_back(Part(Shape::kEllipsoid, Material::kCarCabin, {cab - 1.0, 0.0, v.belt}, {1.9, v.hw - 0.05, hz}, 0.0, v.tone));
    return parts;
  }

  void ParkedVehicle(const std::vector<Primitive>& parts, const Eigen::Vector2d& c, double heading) {
    for (const Primitive& part : parts) Add(part.Placed(c, heading));
    Commit();
  }

  void StreetLight(const Eigen::Vector2d& c, double toward_road) {
    const double h = rng_->Uniform(6.0, 8.0);
    Add(Make(Shape::kCylinder, Material::kMetal, kLabelPole, {c.x(), c.y(), 0.5 * h}, {0.09, 0.09, 0.5 * h}, 0.0, 0.45));
    const Eigen::Vector2d arm = c + 0.8 * Eigen::Vector2d(std::cos(toward_road), std::sin(toward_road));
    Add(Make(Shape::kBox, Material::kMetal, kLabelPole, {arm.x(), arm.y(), h - 0.1}, {0.8, 0.12, 0.08}, toward_road, 0.5));
    Commit();
  }

  // A sign pole (2.3-2.8 m) with a plate of 0.6-0.75 m whose face (+x) looks along `facing`, and
  // one time in three a smaller plate under it.
  void TrafficSign(const Eigen::Vector2d& c, double facing) {
    const double top = rng_->Uniform(2.3, 2.8);
    const double size = rng_->Uniform(0.6, 0.75);
    const bool wide = rng_->Bernoulli(0.25);
    const bool extra = rng_->Bernoulli(0.33);
    const double half_w = wide ? 0.5 * size + 0.15 : 0.5 * size;
    Add(Make(Shape::kCylinder, Material::kMetal, kLabelPole, {c.x(), c.y(), 0.5 * top}, {0.035, 0.035, 0.5 * top}, 0.0, 0.5));
    const Eigen::Vector2d front = c + 0.05 * Eigen::Vector2d(std::cos(facing), std::sin(facing));
    Add(Make(Shape::kBox, Material::kSign, kLabelTrafficSign, {front.x(), front.y(), top - 0.5 * size},
             {0.015, half_w, 0.5 * size}, facing, 0.8));
    if (extra) {
      Add(Make(Shape::kBox, Material::kSign, kLabelTrafficSign, {front.x(), front.y(), top - size - 0.2},
               {0.015, 0.3, 0.12}, facing, 0.8));
    }
    Commit();
  }

  // A row of bollards (0.9-1.1 m posts) from c along `heading`, `count` of them `step` apart.
  void Bollards(const Eigen::Vector2d& c, double heading, int count, double step) {
    const double h = rng_->Uniform(0.9, 1.1);
    const double r = rng_->Uniform(0.06, 0.1);
    const double tone = rng_->Bernoulli(0.5) ? 0.25 : 0.6;
    const Eigen::Vector2d f(std::cos(heading), std::sin(heading));
    for (int i = 0; i < count; ++i) {
      const Eigen::Vector2d p = c + i * step * f;
      Add(Make(Shape::kCylinder, Material::kMetal, kLabelPole, {p.x(), p.y(), 0.5 * h}, {r, r, 0.5 * h}, 0.0, tone));
      Commit();
    }
  }

  void Person(const Eigen::Vector2d& c) {
    Add(Make(Shape::kCylinder, Material::kCloth, kLabelPerson, {c.x(), c.y(), 0.78}, {0.2, 0.2, 0.78}, 0.0, rng_->Uniform(0.08, 0.5)));
    Add(Make(Shape::kEllipsoid, Material::kCloth, kLabelPerson, {c.x(), c.y(), 1.67}, {0.11, 0.11, 0.13}, 0.0, 0.35));
    Commit();
  }

  // A straight run of boxes along a segment at lateral offset d (fences, walls, hedges, rails).
  void Run(const RoadSegment& seg, double s0, double s1, double d, double chunk, Material m,
           std::uint8_t label, double half_w, double z0, double z1, double tone) {
    for (double s = s0; s + 0.5 < s1; s += chunk) {
      const double len = std::min(chunk, s1 - s);
      const RoadPose pose = SegmentPointAt(seg, s + 0.5 * len);
      const Eigen::Vector2d c = pose.position + d * LeftOf(pose.heading_rad);
      if (NearOtherRoad(c, seg.road, profile_.road_half_width_m + 1.0)) continue;
      Add(Make(Shape::kBox, m, label, {c.x(), c.y(), 0.5 * (z0 + z1)},
               {0.5 * len + 0.01, half_w, 0.5 * (z1 - z0)}, pose.heading_rad, tone));
      Commit();
    }
  }

  // An object's primitives, held until Commit().
  void Add(const Primitive& p) { pending_.push_back(p); }
  // Adds the held object if its footprint is free in the placement grid, standing on the ground
  // at the lowest height under the parts it stands on.
  void Commit() {
    if (grid_->Free(pending_)) {
      grid_->Occupy(pending_);
      const double base = BaseHeight(pending_);
      for (Primitive& p : pending_) {
        p.center.z() += base;
        w_->AddStatic(p);
      }
    }
    pending_.clear();
  }

  // The lowest ground under the footprints of the parts that reach down to the ground (a tree's
  // trunk, not its crowns), or of all parts if none does.
  double BaseHeight(const std::vector<Primitive>& parts) const {
    const HeightField& ground = w_->ground();
    auto grounded = [](const Primitive& p) { return p.center.z() - p.half.z() < 0.3; };
    const bool any_grounded = std::any_of(parts.begin(), parts.end(), grounded);
    double base = 1e18;
    for (const Primitive& p : parts) {
      if (any_grounded && !grounded(p)) continue;
      const Eigen::Vector2d u = p.half.x() * Eigen::Vector2d(p.cos_yaw, p.sin_yaw);
      const Eigen::Vector2d v = p.half.y() * Eigen::Vector2d(-p.sin_yaw, p.cos_yaw);
      for (int i = -1; i <= 1; ++i) {
        for (int j = -1; j <= 1; ++j) base = std::min(base, ground.Height(p.center.head<2>() + i * u + j * v));
      }
    }
    return parts.empty() ? 0.0 : base;
  }

  World* w_;
  Rng* rng_;
  RoadProfile profile_;
  OccupancyGrid* grid_;  // where objects stand
  std::vector<Primitive> pending_;
};

// The facing of a sign plate at the kerb of `side`: towards the traffic of that side's lane.
double SignFacing(double heading, double side) { return side < 0.0 ? heading + M_PI : heading; }

// Length of a vehicle from its parts (vehicle frame, yaw 0 or pi) [m].
double VehicleLength(const std::vector<Primitive>& parts) {
  double front = 0.0;
  for (const Primitive& p : parts) front = std::max(front, std::abs(p.center.x()) + p.half.x());
  return 2.0 * front;
}

// Signs and bollards where a kerb meets a junction (the kerb's point of `seg`'s side at lateral
// distance d comes within `near` of another road), and groups of bollards every gap_min-gap_max
// metres along it.
void KerbFurniture(Builder& b, Rng& rng, const RoadSegment& seg, double side, double d, double near,
                   double gap_min, double gap_max) {
  constexpr double kStep = 2.0;
  bool was_near = b.NearOtherRoad(SegmentPointAt(seg, 0.0).position, seg.road, near);
  for (double s = kStep; s < seg.length_m; s += kStep) {
    const RoadPose pose = SegmentPointAt(seg, s);
    const Eigen::Vector2d l = LeftOf(pose.heading_rad), f(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
    const bool is_near = b.NearOtherRoad(pose.position + side * d * l, seg.road, near);
    if (is_near != was_near) {
      const double back = is_near ? -1.0 : 1.0;  // towards the free kerb
      const Eigen::Vector2d corner = pose.position + side * d * l + back * kStep * f;
      b.TrafficSign(corner, SignFacing(pose.heading_rad, side));
      const int count = 2 + static_cast<int>(rng.UniformIndex(3));
      b.Bollards(corner + back * 1.5 * f + side * 0.2 * l, pose.heading_rad + (back < 0.0 ? M_PI : 0.0), count, 1.4);
    }
    was_near = is_near;
  }
  for (double s = rng.Uniform(0.0, gap_max); s + 8.0 < seg.length_m; s += rng.Uniform(gap_min, gap_max)) {
    const RoadPose pose = SegmentPointAt(seg, s);
    const Eigen::Vector2d c = pose.position + side * d * LeftOf(pose.heading_rad);
    const int count = 3 + static_cast<int>(rng.UniformIndex(4));
    if (b.NearOtherRoad(c, seg.road, near + 4.0)) continue;
    b.Bollards(c, pose.heading_rad, count, rng.Uniform(1.3, 2.0));
  }
}

// Parked cars and vans along the parking strip at lateral distance d, one in 0.7 of the slots,
// bumper to bumper 0.8-4.2 m apart (a slot is 5-9 m long on average, as before vans came).
void ParkedRow(Builder& b, Rng& rng, const RoadSegment& seg, double side, double d) {
  const RoadProfile& prof = b.profile_;
  for (double s = rng.Uniform(0.0, 5.0); s < seg.length_m;) {
    if (!rng.Bernoulli(0.7)) {
      s += rng.Uniform(5.0, 9.0);
      continue;
    }
    const std::vector<Primitive> parts = b.VehicleParts();
    const double length = VehicleLength(parts);
    const double yaw = rng.Uniform(-0.03, 0.03);
    const RoadPose pose = SegmentPointAt(seg, std::min(s + 0.5 * length, seg.length_m));
    const Eigen::Vector2d c = pose.position + side * d * LeftOf(pose.heading_rad);
    if (!b.NearOtherRoad(c, seg.road, prof.road_half_width_m + 3.0)) {
      b.ParkedVehicle(parts, c, pose.heading_rad + (side > 0 ? M_PI : 0.0) + yaw);
    }
    s += length + rng.Uniform(0.8, 4.2);
  }
}

// A row of canyon buildings along one side: widths 8-24 m, set back 0-3 m from the sidewalk (half
// of them within 0.5 m), with an occasional gap.
void FacadeRow(Builder& b, Rng& rng, const RoadSegment& seg, double side) {
  const RoadProfile& prof = b.profile_;
  const double facade_d = prof.road_half_width_m + prof.sidewalk_width_m;
  for (double s = 0.0; s < seg.length_m;) {
    const double width = rng.Uniform(8.0, 24.0);
    const double depth = rng.Uniform(10.0, 16.0);
    const double setback = rng.Bernoulli(0.5) ? rng.Uniform(0.0, 0.5) : rng.Uniform(0.5, 3.0);
    const RoadPose pose = SegmentPointAt(seg, std::min(s + 0.5 * width, seg.length_m));
    const Eigen::Vector2d c = pose.position + side * (facade_d + setback + 0.5 * depth) * LeftOf(pose.heading_rad);
    if (b.Clear(c, pose.heading_rad, 0.5 * width, 0.5 * depth, facade_d - 0.2)) {
      b.UrbanBuilding(c, pose.heading_rad + 0.5 * M_PI, width, depth, side);
    }
    s += width + (rng.Bernoulli(0.15) ? rng.Uniform(4.0, 8.0) : rng.Uniform(0.0, 0.4));
  }
}

// Street canyon: facades with shop fronts and balconies, trees, lights, signs and bollards on the
// sidewalks, parked cars and vans.
void PopulateUrban(Builder& b, Rng& rng, const std::vector<RoadSegment>& segments) {
  const RoadProfile& prof = b.profile_;
  for (const RoadSegment& seg : segments) {
    for (double side : {-1.0, 1.0}) {
      FacadeRow(b, rng, seg, side);
      for (double s = rng.Uniform(0.0, 10.0); s < seg.length_m; s += rng.Uniform(9.0, 16.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * (prof.road_half_width_m + 1.2) * LeftOf(pose.heading_rad);
        if (b.NearOtherRoad(c, seg.road, prof.road_half_width_m + 0.5)) continue;
        if (rng.Bernoulli(0.7)) b.Tree(c, rng.Uniform(0.8, 1.2));
        else if (rng.Bernoulli(0.3)) b.Person(c + 1.0 * LeftOf(pose.heading_rad) * side);
      }
      for (double s = rng.Uniform(0.0, 20.0); s < seg.length_m; s += rng.Uniform(25.0, 35.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * (prof.road_half_width_m + 0.4) * LeftOf(pose.heading_rad);
        if (b.NearOtherRoad(c, seg.road, prof.road_half_width_m + 0.5)) continue;
        const double toward = pose.heading_rad - side * 0.5 * M_PI;
        if (rng.Bernoulli(0.6)) b.StreetLight(c, toward);
        else b.TrafficSign(c, SignFacing(pose.heading_rad, side));
      }
      KerbFurniture(b, rng, seg, side, prof.road_half_width_m + 0.35, prof.road_half_width_m + 0.5, 40.0, 90.0);
      ParkedRow(b, rng, seg, side, prof.road_half_width_m - 1.05);
    }
  }
}

// Houses behind front gardens with hedges, fences or walls; trees and bushes; parked cars and vans
// along the parking strips.
void PopulateSuburban(Builder& b, Rng& rng, const std::vector<RoadSegment>& segments) {
  const RoadProfile& prof = b.profile_;
  const double lot_d = prof.road_half_width_m + prof.sidewalk_width_m;
  for (const RoadSegment& seg : segments) {
    for (double side : {-1.0, 1.0}) {
      for (double s = rng.Uniform(0.0, 5.0); s < seg.length_m;) {
        const double width = rng.Uniform(8.0, 14.0), depth = rng.Uniform(8.0, 12.0);
        const double setback = rng.Uniform(4.0, 10.0), lot = width + rng.Uniform(4.0, 10.0);
        const RoadPose pose = SegmentPointAt(seg, std::min(s + 0.5 * lot, seg.length_m));
        const Eigen::Vector2d l = LeftOf(pose.heading_rad);
        const Eigen::Vector2d c = pose.position + side * (lot_d + setback + 0.5 * depth) * l;
        if (b.Clear(c, pose.heading_rad, 0.5 * width, 0.5 * depth, lot_d + 1.0)) {
          const double height = rng.Uniform(6.0, 12.0);
          const bool brick = rng.Bernoulli(0.25);
          const double tone = rng.Uniform(0.5, 0.85);
          b.Building(c, pose.heading_rad + 0.5 * M_PI, width, depth, height, brick, tone);
          const double kind = rng.Uniform();
          const double d = side * (lot_d + 0.4);
          if (kind < 0.45) b.Run(seg, s, s + lot - 1.5, d, 4.0, Material::kFoliage, kLabelVegetation, 0.4, 0.0, rng.Uniform(0.8, 1.6), 0.2);
          else if (kind < 0.75) b.Run(seg, s, s + lot - 1.5, d, 4.0, Material::kWood, kLabelFence, 0.03, 0.0, 1.1, rng.Uniform(0.3, 0.6));
          else b.Run(seg, s, s + lot - 1.5, d, 4.0, Material::kConcrete, kLabelWall, 0.12, 0.0, 0.7, 0.5);
          const Eigen::Vector2d garden = pose.position + side * (lot_d + 0.5 * setback + 0.5) * l;
          if (rng.Bernoulli(0.6)) {
            const double along = rng.Uniform(-3.0, 3.0);
            const double scale = rng.Uniform(0.8, 1.3);
            b.Tree(garden + along * Eigen::Vector2d(std::cos(pose.heading_rad), std::sin(pose.heading_rad)), scale);
          }
          if (rng.Bernoulli(0.5)) b.Bush(garden + side * 1.0 * l, rng.Uniform(0.8, 1.5));
        }
        s += lot;
      }
      // Street trees on the sidewalk's outer edge, as along KITTI 00's streets.
      for (double s = rng.Uniform(0.0, 8.0); s < seg.length_m; s += rng.Uniform(8.0, 14.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * (lot_d - 0.5) * LeftOf(pose.heading_rad);
        if (!rng.Bernoulli(0.8) || b.NearOtherRoad(c, seg.road, prof.road_half_width_m + 1.0)) continue;
        b.Tree(c, rng.Uniform(1.2, 1.6));
      }
      for (double s = rng.Uniform(0.0, 30.0); s < seg.length_m; s += rng.Uniform(30.0, 50.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * (prof.road_half_width_m + 0.5) * LeftOf(pose.heading_rad);
        if (b.NearOtherRoad(c, seg.road, prof.road_half_width_m + 0.3)) continue;
        if (rng.Bernoulli(0.7)) b.StreetLight(c, pose.heading_rad - side * 0.5 * M_PI);
        else b.TrafficSign(c, SignFacing(pose.heading_rad, side));
      }
      KerbFurniture(b, rng, seg, side, prof.road_half_width_m + 0.35, prof.road_half_width_m + 0.3, 120.0, 240.0);
      ParkedRow(b, rng, seg, side, prof.road_half_width_m - 1.05);
    }
  }
}

// Open road: median barrier, guard rails, terrain with bushes and trees, little structure.
void PopulateHighway(Builder& b, Rng& rng, const std::vector<RoadSegment>& segments) {
  const RoadProfile& prof = b.profile_;
  for (const RoadSegment& seg : segments) {
    b.Run(seg, 0.0, seg.length_m, 0.0, 10.0, Material::kConcrete, kLabelWall, 0.3, 0.0, 0.9, 0.55);
    for (double side : {-1.0, 1.0}) {
      const double rail_d = side * (prof.road_half_width_m + 0.3);
      b.Run(seg, 0.0, seg.length_m, rail_d, 8.0, Material::kMetal, kLabelGuardRail, 0.05, 0.45, 0.78, 0.55);
      for (double s = 0.0; s < seg.length_m; s += 4.0) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + (rail_d + side * 0.12) * LeftOf(pose.heading_rad);
        b.Add(b.Make(Shape::kBox, Material::kMetal, kLabelGuardRail, {c.x(), c.y(), 0.37},
                     {0.05, 0.05, 0.37}, pose.heading_rad, 0.35));
        b.Commit();
      }
      for (double s = rng.Uniform(0.0, 8.0); s < seg.length_m; s += rng.Uniform(3.0, 9.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const double d = side * (prof.road_half_width_m + rng.Uniform(4.0, 45.0));
        const Eigen::Vector2d c = pose.position + d * LeftOf(pose.heading_rad);
        if (rng.Bernoulli(0.45)) b.Tree(c, rng.Uniform(0.9, 1.6));
        else b.Bush(c, rng.Uniform(1.0, 2.5));
      }
      for (double s = rng.Uniform(0.0, 200.0); s < seg.length_m; s += rng.Uniform(150.0, 400.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * rng.Uniform(60.0, 110.0) * LeftOf(pose.heading_rad);
        const double yaw = rng.Uniform(-0.3, 0.3);
        const double width = rng.Uniform(15.0, 40.0);
        const double depth = rng.Uniform(10.0, 25.0);
        const double height = rng.Uniform(5.0, 12.0);
        const double tone = rng.Uniform(0.4, 0.7);
        b.Building(c, pose.heading_rad + yaw, width, depth, height, false, tone);
      }
      for (double s = rng.Uniform(0.0, 150.0); s < seg.length_m; s += rng.Uniform(120.0, 300.0)) {
        const RoadPose pose = SegmentPointAt(seg, s);
        const Eigen::Vector2d c = pose.position + side * (prof.road_half_width_m + 1.5) * LeftOf(pose.heading_rad);
        b.TrafficSign(c, SignFacing(pose.heading_rad, side));
      }
    }
  }
}

// The lanes other traffic drives along the route, by their offset to its left [m].
struct TrafficLanes {
  std::vector<double> oncoming = {1.75};
  std::vector<double> same;  // beside the ego's lane, in its direction
};

TrafficLanes LanesFor(Scenario scenario) {
  TrafficLanes lanes;
  if (scenario == Scenario::kHighway) lanes = {{2.85, 6.35, 9.85}, {-2.85, -9.85}};
  return lanes;
}

void AddTraffic(Builder& b, Rng& rng, Scenario scenario, double route_length) {
  const MotionOptions& m = b.w_->motion();
  const TrafficLanes lanes = LanesFor(scenario);
  int count = static_cast<int>(route_length / 60.0);
  if (scenario == Scenario::kHighway) {
    count = static_cast<int>(route_length / 80.0);
  } else if (scenario == Scenario::kSuburban) {
    count = static_cast<int>(route_length / 120.0);
  }
  const double v = 0.5 * (m.cruise_min_mps + m.cruise_max_mps);
  for (int i = 0; i < count; ++i) {
    Mover car;
    car.parts = b.VehicleParts();
    car.lane_offset_m = lanes.oncoming[rng.UniformIndex(lanes.oncoming.size())];
    car.speed_mps = -rng.Uniform(0.8, 1.1) * v;
    car.s0_m = m.start_s_m + rng.Uniform(0.0, 2.0 * route_length);
    b.w_->AddMover(car);
  }
  for (double offset : lanes.same) {
    for (int i = 0; i < count / 2; ++i) {
      Mover car;
      car.parts = b.VehicleParts();
      car.lane_offset_m = offset;
      car.speed_mps = rng.Uniform(0.8, 1.25) * v;
      car.s0_m = m.start_s_m + rng.Uniform(-0.5, 1.0) * route_length;
      b.w_->AddMover(car);
    }
  }
  Mover lead;  // a car ahead in the ego lane that keeps its distance
  lead.parts = b.VehicleParts();
  lead.follows_ego = true;
  lead.lane_offset_m = m.lane_offset_m;
  lead.s0_m = rng.Uniform(25.0, 45.0);
  lead.gap_amp_m = rng.Uniform(3.0, 10.0);
  lead.gap_phase = rng.Uniform(0.0, 2.0 * M_PI);
  b.w_->AddMover(lead);
}

void Populate(Scenario scenario, Builder& b, Rng& rng, const std::vector<RoadSegment>& segments) {
  switch (scenario) {
    case Scenario::kUrban: return PopulateUrban(b, rng, segments);
    case Scenario::kHighway: return PopulateHighway(b, rng, segments);
    case Scenario::kSuburban: return PopulateSuburban(b, rng, segments);
  }
}

// The scene kind with the longest stretches in all.
Scenario MainKind(const RouteLayout& layout) {
  double length[3] = {0.0, 0.0, 0.0};
  for (size_t m = 0; m < layout.segments.size(); ++m) length[static_cast<int>(layout.kind[m])] += layout.segments[m].length_m;
  return static_cast<Scenario>(std::max_element(length, length + 3) - length);
}

// One cross-section per scenario, indexed by it; the curb height of the first holds for all.
std::vector<RoadProfile> RouteProfiles() {
  std::vector<RoadProfile> profiles;
  for (Scenario kind : {Scenario::kUrban, Scenario::kHighway, Scenario::kSuburban}) profiles.push_back(ProfileFor(kind));
  for (RoadProfile& p : profiles) p.curb_height_m = profiles.front().curb_height_m;
  return profiles;
}

// Each run of consecutive route segments of one kind, populated as its scenario's streets (in
// route order: where stretches meet, the earlier one's objects stand); revisits are not populated.
void PopulateStretches(const RouteLayout& layout, Builder& b, Rng& rng) {
  const std::vector<RoadSegment>& segments = b.w_->roads().segments();
  std::vector<RoadSegment> run;
  for (size_t m = 0; m <= segments.size(); ++m) {
    const bool ends = m == segments.size() || (!run.empty() && segments[m].profile != run.back().profile);
    if (ends && !run.empty()) {
      const Scenario kind = static_cast<Scenario>(run.front().profile);
      b.profile_ = b.w_->profile(run.front().profile);
      Populate(kind, b, rng, run);
      run.clear();
    }
    if (m < segments.size() && !layout.revisit[m]) run.push_back(segments[m]);
  }
}

RouteDraft RouteFor(Scenario scenario, Rng& rng, double needed) {
  switch (scenario) {
    case Scenario::kUrban: return UrbanRoute(rng, needed);
    case Scenario::kHighway: return HighwayRoute(rng, needed);
    case Scenario::kSuburban: return SuburbanRoute(rng, needed);
  }
  return {};
}

}  // namespace

RoadProfile ScenarioProfile(Scenario scenario) { return ProfileFor(scenario); }
MotionOptions ScenarioMotion(Scenario scenario) { return MotionFor(scenario); }

namespace {

// Points every 0.5 m from s0 to s1 along the route, `offset` to its left [m].
std::vector<Eigen::Vector2d> LaneTrack(const RoadNetwork& roads, double offset, double s0, double s1) {
  std::vector<Eigen::Vector2d> track;
  for (double s = s0; s <= s1; s += 0.5) {
    const RoadPose pose = roads.RoutePose(s);
    track.push_back(pose.position + offset * LeftOf(pose.heading_rad));
  }
  return track;
}

// Objects keep off each other, off the ego's track and off the lanes other traffic drives along
// the route from s0 to s1 (each by a car's half width and a margin), in a grid over `extent` and
// the reach of the objects around it.
OccupancyGrid KeepOutGrid(const std::vector<Eigen::Vector2d>& ego_track, const std::vector<Eigen::Vector2d>& extent,
                          const RoadNetwork& roads, const TrafficLanes& lanes, double s0, double s1) {
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  for (const Eigen::Vector2d& p : extent) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector2d margin = Eigen::Vector2d::Constant(kRouteObjectReachM);
  OccupancyGrid grid(lo - margin, hi + margin, 0.5);
  grid.KeepOut(ego_track, kEgoKeepOutM);
  for (const std::vector<double>* group : {&lanes.oncoming, &lanes.same}) {
    for (double offset : *group) grid.KeepOut(LaneTrack(roads, offset, s0, s1), kEgoKeepOutM);
  }
  return grid;
}

}  // namespace

std::unique_ptr<World> World::Build(Scenario scenario, std::uint64_t seed, double route_length_m) {
  Rng rng(Rng::DeriveSeed(seed, 0x5717));
  // Route: the drive plus the world behind the start and what the camera sees ahead at the end.
  RouteDraft route = RouteFor(scenario, rng, kEgoStartS + route_length_m + 300.0);
  MotionOptions motion = MotionFor(scenario);
  motion.stops = route.stops;
  RoadNetwork roads(std::move(route.segments), 60.0);
  auto world = std::make_unique<World>(std::move(roads), ProfileFor(scenario), motion, seed);
  const double sun_azimuth = rng.Uniform(0.0, 2.0 * M_PI), sun_elevation = rng.Uniform(30.0, 55.0) * kDeg;
  world->sun_dir_ = Eigen::Vector3d(std::cos(sun_elevation) * std::cos(sun_azimuth),
                                    std::cos(sun_elevation) * std::sin(sun_azimuth), std::sin(sun_elevation));
  // The ego drives its lane of the route from the start to the end of the drive (docs/design.md,
  // "Scene content": nothing stands in it, as in a world laid out around given poses).
  const double end_s = kEgoStartS + route_length_m + 300.0;
  const std::vector<Eigen::Vector2d> track = LaneTrack(world->roads(), motion.lane_offset_m, motion.start_s_m, end_s);
  std::vector<Eigen::Vector2d> extent = track;
  for (const RoadSegment& seg : world->roads().segments()) {
    extent.push_back(seg.start);
    extent.push_back(SegmentPointAt(seg, seg.length_m).position);
  }
  OccupancyGrid grid = KeepOutGrid(track, extent, world->roads(), LanesFor(scenario), 0.0, end_s);
  Builder builder(world.get(), &rng, &grid);
  Populate(scenario, builder, rng, world->roads().segments());
  AddTraffic(builder, rng, scenario, route_length_m);
  world->Finalize();
  return world;
}

std::unique_ptr<World> World::BuildAlongRoute(const RouteLayout& layout, std::uint64_t seed) {
  Rng rng(Rng::DeriveSeed(seed, 0x5717));
  const Scenario main = MainKind(layout);
  MotionOptions motion = MotionFor(main);
  motion.start_s_m = layout.frame_s_m.front();
  std::vector<RoadSegment> segments = layout.segments;
  for (size_t m = 0; m < segments.size(); ++m) segments[m].profile = static_cast<int>(layout.kind[m]);
  auto world = std::make_unique<World>(RoadNetwork(std::move(segments), 60.0), RouteProfiles(), layout.ground,
                                       motion, seed);
  const double sun_azimuth = rng.Uniform(0.0, 2.0 * M_PI), sun_elevation = rng.Uniform(30.0, 55.0) * kDeg;
  world->sun_dir_ = Eigen::Vector3d(std::cos(sun_elevation) * std::cos(sun_azimuth),
                                    std::cos(sun_elevation) * std::sin(sun_azimuth), std::sin(sun_elevation));
  std::vector<Eigen::Vector2d> track;
  for (const Eigen::Vector3d& p : layout.frame_ground) track.push_back(p.head<2>());
  OccupancyGrid grid = KeepOutGrid(track, track, world->roads(), LanesFor(main), 0.0, layout.frame_s_m.back());
  Builder builder(world.get(), &rng, &grid);
  world->traffic_profile_ = static_cast<int>(main);
  PopulateStretches(layout, builder, rng);
  AddTraffic(builder, rng, main, layout.frame_s_m.back() - layout.frame_s_m.front());
  world->Finalize();
  return world;
}

}  // namespace galimo::synth
