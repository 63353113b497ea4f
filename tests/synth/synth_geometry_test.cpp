// Pure building blocks of the generator: ray/primitive intersections, road projections, filtered
// patterns, ring elevations, the drive.

#include <algorithm>
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "common/random.hpp"
#include "synth/bvh.hpp"
#include "synth/lidar_scanner.hpp"
#include "synth/road_network.hpp"
#include "synth/scene.hpp"
#include "synth/textures.hpp"
#include "synth/trajectory.hpp"
#include "synth/world.hpp"
#include "tests/synth/footprint.hpp"

namespace galimo::synth {
namespace {

Ray MakeRay(Eigen::Vector3d origin, Eigen::Vector3d dir) {
  Ray r;
  r.origin = origin;
  r.dir = dir.normalized();
  return r;
}

TEST(Intersect, RotatedBoxGivesDistanceNormalAndFaceCoordinates) {
  Primitive box;
  box.shape = Shape::kBox;
  box.center = {10.0, 0.0, 1.0};
  box.half = {1.0, 2.0, 1.0};
  box.SetYaw(M_PI / 2);  // local x along world y: along world x the box extends half.y = 2
  SurfaceHit hit;
  ASSERT_TRUE(IntersectPrimitive(box, Eigen::Vector3d::Zero(), MakeRay({0, 0, 1.5}, {1, 0, 0}), 100.0, &hit));
  EXPECT_NEAR(hit.t, 10.0 - 2.0, 1e-9);
  EXPECT_NEAR(hit.normal.x(), -1.0, 1e-9);
  EXPECT_NEAR(hit.uv.y(), 1.5, 1e-9);  // height above the box bottom
  EXPECT_FALSE(IntersectPrimitive(box, Eigen::Vector3d::Zero(), MakeRay({0, 0, 1.5}, {1, 0, 0}), 7.5, &hit));
  EXPECT_FALSE(IntersectPrimitive(box, Eigen::Vector3d::Zero(), MakeRay({0, 0, 1.5}, {-1, 0, 0}), 100.0, &hit));
}

TEST(Intersect, CylinderSideAndTopAndEllipsoid) {
  Primitive pole;
  pole.shape = Shape::kCylinder;
  pole.center = {5.0, 0.0, 2.0};
  pole.half = {0.5, 0.5, 2.0};
  SurfaceHit hit;
  ASSERT_TRUE(IntersectPrimitive(pole, Eigen::Vector3d::Zero(), MakeRay({0, 0, 1}, {1, 0, 0}), 100.0, &hit));
  EXPECT_NEAR(hit.t, 4.5, 1e-9);
  EXPECT_EQ(hit.face, 0);
  ASSERT_TRUE(IntersectPrimitive(pole, Eigen::Vector3d::Zero(), MakeRay({5, 0, 10}, {0, 0, -1}), 100.0, &hit));
  EXPECT_NEAR(hit.t, 6.0, 1e-9);
  EXPECT_EQ(hit.face, 4);
  Primitive crown;
  crown.shape = Shape::kEllipsoid;
  crown.center = {0.0, 8.0, 3.0};
  crown.half = {2.0, 1.0, 1.5};
  ASSERT_TRUE(IntersectPrimitive(crown, Eigen::Vector3d::Zero(), MakeRay({0, 0, 3}, {0, 1, 0}), 100.0, &hit));
  EXPECT_NEAR(hit.t, 7.0, 1e-9);
  // Displaced by a sway offset, the surface moves with it.
  ASSERT_TRUE(IntersectPrimitive(crown, Eigen::Vector3d(0, 0.05, 0), MakeRay({0, 0, 3}, {0, 1, 0}), 100.0, &hit));
  EXPECT_NEAR(hit.t, 7.05, 1e-9);
}

// A random street-sized scene of boxes, cylinders and ellipsoids with random yaws, 1 km from the
// origin (where float slab tests lose precision).
std::vector<Primitive> RandomPrimitives(Rng& rng, int n) {
  std::vector<Primitive> primitives(n);
  for (Primitive& p : primitives) {
    p.shape = static_cast<Shape>(rng.UniformIndex(3));
    p.center = {1000.0 + rng.Uniform(-40.0, 40.0), rng.Uniform(-40.0, 40.0), rng.Uniform(0.0, 10.0)};
    p.half = {rng.Uniform(0.05, 4.0), rng.Uniform(0.05, 4.0), rng.Uniform(0.05, 5.0)};
    if (p.shape == Shape::kCylinder) p.half.y() = p.half.x();
    p.SetYaw(rng.Uniform(-M_PI, M_PI));
  }
  return primitives;
}

TEST(Bvh, FindsTheSameNearestAndAnyHitAsTestingEveryPrimitive) {
  Rng rng(11);
  const std::vector<Primitive> primitives = RandomPrimitives(rng, 300);
  std::vector<Aabb> boxes;
  for (const Primitive& p : primitives) boxes.push_back(BoundingBox(p, 0.0));
  const Bvh bvh(boxes);
  EXPECT_LT(bvh.num_nodes(), 2 * primitives.size());
  int hits = 0;
  for (int k = 0; k < 3000; ++k) {
    Ray ray;
    ray.origin = {1000.0 + rng.Uniform(-50.0, 50.0), rng.Uniform(-50.0, 50.0), rng.Uniform(0.0, 12.0)};
    ray.dir = Eigen::Vector3d(rng.Normal(), rng.Normal(), 0.3 * rng.Normal()).normalized();
    if (k % 10 == 0) ray.dir = Eigen::Vector3d(1.0, 0.0, 0.0);  // axis-parallel rays too
    double brute_t = kNoHit;
    SurfaceHit hit;
    for (const Primitive& p : primitives) {
      if (IntersectPrimitive(p, Eigen::Vector3d::Zero(), ray, brute_t, &hit)) brute_t = hit.t;
    }
    double bvh_t = kNoHit;
    bvh.Traverse(ray, &bvh_t, [&](std::uint32_t id, double* t) {
      if (IntersectPrimitive(primitives[id], Eigen::Vector3d::Zero(), ray, *t, &hit)) *t = hit.t;
      return false;
    });
    ASSERT_EQ(bvh_t, brute_t) << "ray " << k;
    bool any = false;
    double t_any = 30.0;
    bvh.Traverse(ray, &t_any, [&](std::uint32_t id, double* t) {
      return any = IntersectPrimitive(primitives[id], Eigen::Vector3d::Zero(), ray, *t, &hit);
    });
    ASSERT_EQ(any, brute_t < 30.0) << "ray " << k;
    hits += brute_t < kNoHit;
  }
  EXPECT_GT(hits, 1000);  // the test sees hits and misses
  EXPECT_LT(hits, 2900);
}

TEST(World, RaycastDoesNotDependOnTheHints) {
  const auto world = World::Build(Scenario::kUrban, 3, 300.0);
  const SceneSnapshot snap = world->Snapshot(1.0, 130.0, Eigen::Vector3d(130, 0, 0), 250.0);
  Rng rng(5);
  RayHints carried;
  for (int k = 0; k < 2000; ++k) {
    Ray ray;
    ray.origin = {rng.Uniform(100.0, 200.0), rng.Uniform(-3.0, 3.0), 1.65};
    ray.dir = Eigen::Vector3d(rng.Normal(), rng.Normal(), 0.3 * rng.Normal()).normalized();
    RayHints fresh;
    const RayHit a = world->Raycast(ray, 250.0, snap, &carried), b = world->Raycast(ray, 250.0, snap, &fresh);
    ASSERT_EQ(a.t, b.t) << "ray " << k;
    ASSERT_EQ(a.label, b.label) << "ray " << k;
    ASSERT_EQ(world->SunOccluded(ray.origin, 120.0, snap, &carried), world->SunOccluded(ray.origin, 120.0, snap, &fresh))
        << "ray " << k;
  }
}

// Shadow rays start just off the surfaces that camera rays hit; the sun grid must find a blocker
// exactly when the BVH ray cast along the sun does (upward rays never meet the ground).
TEST(World, SunOcclusionAgreesWithTheRayCastTowardsTheSun) {
  const auto world = World::Build(Scenario::kUrban, 3, 300.0);
  const SceneSnapshot snap = world->Snapshot(1.0, 130.0, Eigen::Vector3d(130, 0, 0), 250.0);
  Rng rng(7);
  RayHints hints, shadow_hints;
  int tested = 0, occluded = 0;
  for (int k = 0; k < 4000; ++k) {
    Ray ray;
    ray.origin = {rng.Uniform(100.0, 200.0), rng.Uniform(-3.0, 3.0), 1.65};
    ray.dir = Eigen::Vector3d(rng.Normal(), rng.Normal(), 0.5 * rng.Normal()).normalized();
    const RayHit hit = world->Raycast(ray, 250.0, snap, &hints);
    if (hit.sky()) continue;
    Ray shadow;
    shadow.origin = ray.origin + hit.t * ray.dir + 0.03 * hit.normal;
    shadow.dir = world->sun_dir();
    RayHints fresh;
    const bool expected = !world->Raycast(shadow, 120.0, snap, &fresh).sky();
    ASSERT_EQ(world->SunOccluded(shadow.origin, 120.0, snap, &shadow_hints), expected) << "ray " << k;
    ++tested;
    occluded += expected;
  }
  EXPECT_GT(tested, 3000);
  EXPECT_GT(occluded, tested / 20);  // both outcomes are seen
  EXPECT_LT(occluded, tested - tested / 20);
}

// The first hit of a ray from 1.65 m above the centre line of a straight road (along x) aimed at
// `target`.
RayHit CastAt(const World& world, const Eigen::Vector3d& target) {
  Ray ray;
  ray.origin = {0.0, 0.0, 1.65};
  ray.dir = (target - ray.origin).normalized();
  RayHints hints;
  return world.Raycast(ray, 100.0, SceneSnapshot{}, &hints);
}

TEST(World, CurbIsARaisedStepBetweenRoadAndSidewalkWithItsFaceTowardsTheRoad) {
  RoadSegment road;
  road.length_m = 200.0;
  RoadProfile profile;
  profile.road_half_width_m = 4.0;
  profile.curb_height_m = 0.14;
  profile.sidewalk_width_m = 3.0;
  World world(RoadNetwork({road}, 60.0), profile, MotionOptions{}, 1);
  world.Finalize();
  auto hit_point = [](const Eigen::Vector3d& target, const RayHit& hit) {
    const Eigen::Vector3d origin(0.0, 0.0, 1.65);
    return Eigen::Vector3d(origin + hit.t * (target - origin).normalized());
  };
  for (double side : {1.0, -1.0}) {
    const Eigen::Vector3d face(10.0, side * 4.0, 0.07), road_point(10.0, side * 3.9, 0.0),
        top(10.0, side * 4.5, 0.14), under_top(10.0, side * 4.05, 0.0);
    const RayHit on_face = CastAt(world, face);
    EXPECT_EQ(on_face.label, kLabelSidewalk);
    EXPECT_EQ(on_face.point.material, Material::kCurb);
    EXPECT_NEAR((hit_point(face, on_face) - face).norm(), 0.0, 1e-5);
    EXPECT_NEAR(on_face.normal.y(), -side, 1e-9);  // faces the road
    EXPECT_EQ(CastAt(world, road_point).label, kLabelRoad);
    EXPECT_NEAR(hit_point(road_point, CastAt(world, road_point)).z(), 0.0, 1e-9);
    const RayHit on_top = CastAt(world, top);
    EXPECT_EQ(on_top.label, kLabelSidewalk);
    EXPECT_NEAR(hit_point(top, on_top).z(), 0.14, 1e-9);
    EXPECT_NEAR(on_top.normal.z(), 1.0, 1e-12);
    // Aimed at the road plane just beyond the edge, the ray stops at the face, below the top.
    const RayHit blocked = CastAt(world, under_top);
    EXPECT_EQ(blocked.point.material, Material::kCurb);
    EXPECT_NEAR(std::abs(hit_point(under_top, blocked).y()), 4.0, 1e-5);
    EXPECT_GT(hit_point(under_top, blocked).z(), 0.0);
  }
  // Without a curb height the ground is flat.
  profile.curb_height_m = 0.0;
  World flat(RoadNetwork({road}, 60.0), profile, MotionOptions{}, 1);
  flat.Finalize();
  const Eigen::Vector3d under_top(10.0, 4.05, 0.0);
  EXPECT_NEAR((hit_point(under_top, CastAt(flat, under_top)) - under_top).norm(), 0.0, 1e-9);
}

TEST(RoadNetwork, ProjectionInvertsPointAtOnLinesAndArcs) {
  RoadSegment straight;
  straight.length_m = 50.0;
  RoadSegment arc;
  arc.start = {50.0, 0.0};
  arc.length_m = 30.0;
  arc.curvature_per_m = -1.0 / 40.0;
  arc.s0_m = 50.0;
  RoadNetwork roads({straight, arc}, 30.0);
  EXPECT_DOUBLE_EQ(roads.route_length_m(), 80.0);
  for (double s : {3.0, 49.0, 52.0, 70.0, 79.0}) {
    for (double d : {-6.0, -1.0, 2.5, 9.0}) {
      const RoadPose pose = roads.RoutePose(s);
      const Eigen::Vector2d p = pose.position + d * Eigen::Vector2d(-std::sin(pose.heading_rad), std::cos(pose.heading_rad));
      const RoadProjection proj = roads.Nearest(p);
      ASSERT_GE(proj.segment, 0);
      EXPECT_NEAR(proj.s_m, s, 1e-6) << "s " << s << " d " << d;
      EXPECT_NEAR(proj.d_m, d, 1e-6) << "s " << s << " d " << d;
    }
  }
  EXPECT_LT(roads.RoutePose(80.0).heading_rad, -0.7);  // turned right by 30/40 rad
  EXPECT_EQ(roads.Nearest({0.0, 500.0}).segment, -1);   // beyond reach
}

TEST(Textures, FilteredPatternsAverageToTheirDutyAndAreExactWhenSharp) {
  EXPECT_EQ(FilteredPulse(0.1, 1.0, 0.25, 0.0), 1.0);
  EXPECT_EQ(FilteredPulse(0.3, 1.0, 0.25, 0.0), 0.0);
  EXPECT_NEAR(FilteredPulse(0.37, 1.0, 0.25, 1.0), 0.25, 1e-12);  // a whole period: the mean
  EXPECT_NEAR(FilteredPulse(0.37, 1.0, 0.25, 7.0), 0.25, 1e-12);
  EXPECT_NEAR(FilteredPulse(0.25, 1.0, 0.25, 0.1), 0.5, 1e-12);   // straddling an edge
  EXPECT_NEAR(FilteredBox(1.0, 0.0, 1.0, 0.5), 0.5, 1e-12);
  for (double x : {0.3, 7.7, -3.2}) {
    const double n = ValueNoise2(x, 2 * x, 5);
    EXPECT_GE(n, 0.0);
    EXPECT_LE(n, 1.0);
    EXPECT_EQ(n, ValueNoise2(x, 2 * x, 5));
    EXPECT_NE(n, ValueNoise2(x, 2 * x, 6));
  }
}

TEST(Textures, DistantTextureFadesToItsMeanInsteadOfAliasing) {
  // Far away (footprint 2 m) neighbouring samples of an asphalt road give nearly the same albedo;
  // close up (1 cm) they vary: the filter removes detail the pixel cannot resolve.
  RoadProfile profile;
  SurfacePoint p;
  p.material = Material::kAsphalt;
  p.tone = 0.3f;
  double near_spread = 0.0, far_spread = 0.0;
  double prev_near = -1, prev_far = -1;
  for (int i = 0; i < 200; ++i) {
    p.local = {0.37 * i, 0.11 * i, 0.0};
    p.uv = {0.37 * i, 1.0};
    const double a_near = Shade(p, profile, 0.01, 0.0).albedo, a_far = Shade(p, profile, 2.0, 0.0).albedo;
    if (prev_near >= 0) {
      near_spread += std::abs(a_near - prev_near);
      far_spread += std::abs(a_far - prev_far);
    }
    prev_near = a_near, prev_far = a_far;
  }
  EXPECT_GT(near_spread, 5.0 * far_spread);
}

TEST(Lidar, RingElevationsFollowTheHdl64eLayout) {
  const auto e = HdlRingElevationsDeg();
  EXPECT_DOUBLE_EQ(e[0], 2.0);
  for (int k = 1; k < 32; ++k) EXPECT_NEAR(e[k - 1] - e[k], 1.0 / 3.0, 1e-12);
  for (int k = 33; k < 64; ++k) EXPECT_NEAR(e[k - 1] - e[k], 0.5, 0.03);
  EXPECT_NEAR(e[63], -24.9, 1e-9);
  EXPECT_GT(e[31] - e[32], 0.3);
}

TEST(Trajectory, UrbanDriveKeepsToItsSpeedRangeWithSmallPitchAndRoll) {
  const auto world = World::Build(Scenario::kUrban, 3, 420.0);
  const VehicleMotion motion(world->roads(), world->motion(), 9, 30.0);
  Eigen::Isometry3d prev = motion.T_world_velo(0.0);
  for (double t = 0.1; t <= 28.0; t += 0.1) {
    const Eigen::Isometry3d T = motion.T_world_velo(t);
    const double v = motion.Speed(t);
    if (t > 5.0) {
      EXPECT_GT(v, 9.0) << t;
      EXPECT_LT(v, 15.0) << t;
    }
    const Eigen::Vector3d z = T.linear().col(2);
    EXPECT_GT(z.z(), std::cos(2.0 * M_PI / 180.0)) << "tilt at t " << t;
    EXPECT_NEAR(T.translation().z(), 1.73, 0.02);
    const double step_rad = Eigen::AngleAxisd((prev.linear().transpose() * T.linear())).angle();
    EXPECT_LT(step_rad, 1.5 * M_PI / 180.0) << t;
    prev = T;
  }
}

TEST(Trajectory, SuburbanDriveStopsAtSomeIntersections) {
  const auto world = World::Build(Scenario::kSuburban, 4, 1100.0);
  ASSERT_FALSE(world->motion().stops.empty());
  const VehicleMotion motion(world->roads(), world->motion(), 9, 100.0);
  double min_speed = 1e9, max_speed = 0.0;
  for (double t = 0.0; t < 100.0; t += 0.1) {
    min_speed = std::min(min_speed, motion.Speed(t));
    max_speed = std::max(max_speed, motion.Speed(t));
  }
  EXPECT_LT(min_speed, 0.1);
  EXPECT_GT(max_speed, 7.0);
}

TEST(World, DifferentSeedsBuildDifferentWorlds) {
  const auto a = World::Build(Scenario::kUrban, 1, 300.0);
  const auto b = World::Build(Scenario::kUrban, 1, 300.0);
  const auto c = World::Build(Scenario::kUrban, 2, 300.0);
  EXPECT_EQ(a->num_static(), b->num_static());
  EXPECT_NE(a->num_static(), c->num_static());
  EXPECT_NE(a->roads().segments()[0].length_m, c->roads().segments()[0].length_m);
}

// A vehicle's parts (they share its seed) measured along its heading (the yaw of its first part).
struct VehicleSize {
  double length = 0.0, width = 0.0, height = 0.0;
  int wheels = 0;
};

VehicleSize MeasureVehicle(const std::vector<Primitive>& parts) {
  const Eigen::Vector2d f(parts.front().cos_yaw, parts.front().sin_yaw), l(-f.y(), f.x());
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  VehicleSize size;
  for (const Primitive& p : parts) {
    EXPECT_EQ(p.label, kLabelCar);
    EXPECT_NEAR(std::abs(f.dot(Eigen::Vector2d(p.cos_yaw, p.sin_yaw))), 1.0, 1e-9);  // yaw 0 or pi
    x0 = std::min(x0, p.center.head<2>().dot(f) - p.half.x()), x1 = std::max(x1, p.center.head<2>().dot(f) + p.half.x());
    y0 = std::min(y0, p.center.head<2>().dot(l) - p.half.y()), y1 = std::max(y1, p.center.head<2>().dot(l) + p.half.y());
    size.height = std::max(size.height, p.center.z() + p.half.z());
    size.wheels += p.material == Material::kTyre;
  }
  size.length = x1 - x0, size.width = y1 - y0;
  return size;
}

TEST(World, UrbanStreetsHoldCarsAndVansOfRealSizes) {
  const auto world = World::Build(Scenario::kUrban, 1, 600.0);
  std::map<std::uint32_t, std::vector<Primitive>> vehicles;
  for (const Primitive& p : world->statics()) {
    if (p.label == kLabelCar) vehicles[p.seed].push_back(p);
  }
  ASSERT_GT(vehicles.size(), 50u);
  int vans = 0;
  for (const auto& [seed, parts] : vehicles) {
    const VehicleSize v = MeasureVehicle(parts);
    EXPECT_EQ(v.wheels, 4) << seed;
    const bool van = v.height > 1.6;
    vans += van;
    // Wheels stand 6 cm proud of the body, bumpers 1 cm beyond the nose.
    EXPECT_GE(v.length, van ? 4.8 : 4.0) << seed;
    EXPECT_LE(v.length, (van ? 5.5 : 4.8) + 0.03) << seed;
    EXPECT_GE(v.width, van ? 1.9 : 1.7) << seed;
    EXPECT_LE(v.width, (van ? 2.0 : 1.85) + 0.13) << seed;
    EXPECT_GE(v.height, van ? 1.9 : 1.4) << seed;
    EXPECT_LE(v.height, van ? 2.3 : 1.5) << seed;
  }
  EXPECT_GT(vans, 0.08 * vehicles.size());
  EXPECT_LT(vans, 0.35 * vehicles.size());
}

TEST(World, UrbanFacadesHaveSetbacksBalconiesShopFrontsAndSignsStandOnPoles) {
  const auto world = World::Build(Scenario::kUrban, 1, 600.0);
  const RoadNetwork& roads = world->roads();
  const double facade_d = world->profile().road_half_width_m + world->profile().sidewalk_width_m;
  double least = 1e9, most = 0.0;
  int balconies = 0, shops = 0, signs = 0, bollards = 0;
  std::vector<const Primitive*> poles;
  for (const Primitive& p : world->statics()) {
    if (p.label != kLabelPole || p.shape != Shape::kCylinder) continue;
    poles.push_back(&p);
    bollards += p.half.z() < 0.6;
  }
  for (const Primitive& p : world->statics()) {
    if (p.material == Material::kPlaster || p.material == Material::kBrick) {
      const RoadProjection r = roads.Nearest(p.center.head<2>());
      if (r.distance_m > 40.0) continue;
      const double setback = r.distance_m - p.half.x() - facade_d;  // half.x: half depth
      least = std::min(least, setback), most = std::max(most, setback);
    }
    balconies += p.label == kLabelBuilding && p.material == Material::kConcrete && p.center.z() > 2.0;
    shops += p.material == Material::kShopFront && p.half.y() > 1.5;
    if (p.label != kLabelTrafficSign) continue;
    ++signs;
    EXPECT_EQ(p.material, Material::kSign);
    const bool on_pole = std::any_of(poles.begin(), poles.end(), [&](const Primitive* q) {
      return (q->center - p.center).head<2>().norm() < 0.1 && q->center.z() + q->half.z() > p.center.z();
    });
    EXPECT_TRUE(on_pole) << "sign at " << p.center.transpose();
  }
  EXPECT_LT(least, 0.5);
  EXPECT_GT(most, 2.0);
  EXPECT_LE(most, 3.0 + 1e-6);
  EXPECT_GT(balconies, 50);
  EXPECT_GT(shops, 10);
  EXPECT_GT(signs, 10);
  EXPECT_GT(bollards, 20);
}

// Oncoming and overtaking cars, and the car ahead, drive clear of what stands along the street:
// no part of a moving vehicle has its centre inside the footprint of a static primitive lower than
// a car (parked cars, poles, trunks, hedges), at any second of a 60 s drive.
TEST(World, TrafficDrivesClearOfParkedCarsAndStreetFurniture) {
  for (Scenario scenario : {Scenario::kUrban, Scenario::kSuburban, Scenario::kHighway}) {
    const auto world = World::Build(scenario, 1, 600.0);
    ASSERT_GT(world->num_movers(), 3u);
    std::vector<Primitive> low;
    for (const Primitive& q : world->statics()) {
      if (q.center.z() - q.half.z() < 1.5) low.push_back(q);
    }
    int vehicles = 0, collisions = 0;
    for (double t = 0.0; t <= 60.0; t += 1.0) {
      const double ego_s = world->motion().start_s_m + 8.0 * t;
      const SceneSnapshot snap = world->Snapshot(t, ego_s, Eigen::Vector3d::Zero(), 1e6);
      vehicles += static_cast<int>(snap.vehicle_bounds.size());
      for (const Primitive& part : snap.dynamic) {
        const Eigen::Vector2d c = part.center.head<2>();
        for (const Primitive& q : low) {
          if ((q.center.head<2>() - c).norm() > q.BoundingRadiusXY() || FootprintDistance(q, c) > 0.0) continue;
          if (collisions++ < 5) {
            ADD_FAILURE() << "scenario " << int(scenario) << ", t " << t << " s: a vehicle part at " << c.transpose()
                          << " inside a static primitive of label " << int(q.label) << " at " << q.center.transpose();
          }
        }
      }
    }
    EXPECT_GT(vehicles, 61 * 3) << int(scenario);
    EXPECT_EQ(collisions, 0) << int(scenario);
  }
}

TEST(World, VegetationSwaysByCentimetresBetweenFrames) {
  const auto world = World::Build(Scenario::kUrban, 5, 300.0);
  const SceneSnapshot s0 = world->Snapshot(0.0, 120.0, Eigen::Vector3d(0, 0, 0), 100.0);
  const SceneSnapshot s1 = world->Snapshot(0.1037, 121.0, Eigen::Vector3d(0, 0, 0), 100.0);
  ASSERT_GT(s0.sway.size(), 10u);
  double moved = 0.0, largest = 0.0;
  for (size_t i = 0; i < s0.sway.size(); ++i) {
    const double d = (s1.sway[i] - s0.sway[i]).norm();
    moved += d;
    largest = std::max(largest, s0.sway[i].norm());
  }
  EXPECT_GT(moved / s0.sway.size(), 0.002);  // moves from frame to frame...
  EXPECT_LT(largest, 0.06);                  // ...by a few centimetres at most
}

}  // namespace
}  // namespace galimo::synth
