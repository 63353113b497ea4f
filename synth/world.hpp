#pragma once
// A synthetic street world (pure): a road network, static objects along it, vehicles that drive
// on their own and a sun; plus the ray caster the camera and the LIDAR share.
//
// Ground: the road at z = 0 (or z = H(x, y) in a world laid out around given poses,
// height_field.hpp); beyond the asphalt edge the curb stones, sidewalk and what lies beyond are
// raised by the curb height of profile 0, and the curb face is the step between them. Each road
// segment names its cross-section (RoadSegment::profile): width, sidewalk and markings.
// Acceleration: static primitives sit in a bounding volume hierarchy (bvh.hpp), traversed nearest
// first; the road plane bounds every downward ray before the traversal starts. Shadow rays, all
// parallel to the sun, look their primitives up in a grid across the sun (parallel_ray_grid.hpp). Moving vehicles
// are posed per time into a SceneSnapshot, culled to the sensor's surroundings.

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/enum_names.hpp"
#include "synth/bvh.hpp"
#include "synth/height_field.hpp"
#include "synth/parallel_ray_grid.hpp"
#include "synth/road_network.hpp"
#include "synth/scene.hpp"
#include "synth/textures.hpp"
#include "synth/trajectory.hpp"

namespace galimo::synth {

enum class Scenario { kUrban, kHighway, kSuburban };

inline constexpr EnumName<Scenario> kScenarioNames[] = {
    {Scenario::kUrban, "urban"}, {Scenario::kHighway, "highway"}, {Scenario::kSuburban, "suburban"}};
int DefaultFrames(Scenario scenario);
// The road cross-section and the drive of a scenario's streets.
RoadProfile ScenarioProfile(Scenario scenario);
MotionOptions ScenarioMotion(Scenario scenario);

struct RouteLayout;  // route_layout.hpp

// A vehicle driving along the route on its own.
struct Mover {
  double s0_m = 0.0;          // route arc length at t = 0 (or gap to the ego car if follows_ego)
  double speed_mps = 0.0;     // along the route; negative = oncoming
  double lane_offset_m = 0.0; // lateral offset, left positive
  bool follows_ego = false;   // lead car: s = s_ego(t) + s0 + gap_amp sin(...)
  double gap_amp_m = 0.0;
  double gap_phase = 0.0;
  std::vector<Primitive> parts;  // in the mover frame: x forward, y left, z up from the road
};

// Vehicles posed at one instant, culled to the surroundings of a sensor.
struct SceneSnapshot {
  double time_s = 0.0;                  // also drives vegetation sway
  std::vector<Primitive> dynamic;       // world frame
  std::vector<Eigen::Vector4d> bounds;  // bounding sphere (centre, radius) per dynamic primitive
  // Per vehicle: a sphere around the spheres of its parts, which are dynamic[part_begin[k],
  // part_begin[k + 1]) (a ray that misses it skips them all).
  std::vector<Eigen::Vector4d> vehicle_bounds;
  std::vector<std::uint32_t> part_begin{0};
  std::vector<Eigen::Vector3d> sway;    // offset of every swaying static primitive (by sway_slot)
};

// The first thing a ray meets.
struct RayHit {
  double t = kNoHit;                                 // ray distance [m]; kNoHit = sky
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // world
  std::uint8_t label = kLabelSky;
  SurfacePoint point;
  bool sky() const { return t == kNoHit; }
};

// What the previous ray of a sweep (an image row, a LIDAR ring) met. Neighbouring rays mostly meet
// the same object, and testing it first bounds the traversal at once. Results do not depend on the
// hints (but for exact ties between two surfaces); start new hints for every row or ring anyway, so
// not even a tie depends on how rows are dealt to threads.
struct RayHints {
  static constexpr std::uint32_t kNone = ~0u;
  std::uint32_t nearest = kNone;   // static primitive of the previous nearest hit
  std::uint32_t occluder = kNone;  // static primitive that blocked the previous shadow ray
};

// A static primitive to test, with a lower bound of its distance from the ray origin [m].
struct RayCandidate {
  std::uint32_t id = 0;
  float near_m = 0.0f;
};

class World {
 public:
  // Builds a world for `scenario` from `seed`, long enough for route_length_m of driving.
  static std::unique_ptr<World> Build(Scenario scenario, std::uint64_t seed, double route_length_m);
  // Builds a world along a laid-out route (route_layout.hpp): each stretch that is not a revisit is
  // populated as its scenario's streets, objects keep off each other and off the ego's track.
  static std::unique_ptr<World> BuildAlongRoute(const RouteLayout& layout, std::uint64_t seed);

  const RoadNetwork& roads() const { return roads_; }
  const RoadProfile& profile() const { return profiles_.front(); }
  const RoadProfile& profile(int index) const { return profiles_[index]; }  // RoadSegment::profile
  const HeightField& ground() const { return ground_; }
  const MotionOptions& motion() const { return motion_; }
  const Eigen::Vector3d& sun_dir() const { return sun_dir_; }  // unit, towards the sun
  size_t num_static() const { return statics_.size(); }
  size_t num_movers() const { return movers_.size(); }

  SceneSnapshot Snapshot(double t_s, double ego_s_m, const Eigen::Vector3d& center,
                         double radius_m) const;
  // Nearest hit for t in (0, t_max); the ground (z = 0) is hit if nothing is nearer.
  RayHit Raycast(const Ray& ray, double t_max, const SceneSnapshot& snapshot, RayHints* hints) const;
  // The same for a ray that can only hit the static primitives in `candidates`, which are sorted by
  // near_m, and the vehicles in `vehicles` (indices into snapshot.vehicle_bounds, ascending): the
  // caller culled the others, e.g. by their image rectangles; no BVH traversal.
  RayHit Raycast(const Ray& ray, double t_max, const SceneSnapshot& snapshot,
                 std::span<const RayCandidate> candidates, std::span<const std::uint32_t> vehicles) const;
  const std::vector<Primitive>& statics() const { return statics_; }  // by id
  // Bounding box of each static primitive (sway included), by id.
  const std::vector<Aabb>& static_bounds() const { return static_bounds_; }
  // True if anything blocks the ray from `origin` towards the sun before t_max (shadow rays; the
  // ground does not count, it lies below every such ray). The static primitives come from a grid
  // on the plane perpendicular to the sun (parallel_ray_grid.hpp), no BVH traversal.
  bool SunOccluded(const Eigen::Vector3d& origin, double t_max, const SceneSnapshot& snapshot,
                   RayHints* hints) const;

  // Construction (used by the scenario builders).
  World(RoadNetwork roads, RoadProfile profile, MotionOptions motion, std::uint64_t seed);
  // Several cross-sections (the curb height of the first holds for all) and a height field.
  World(RoadNetwork roads, std::vector<RoadProfile> profiles, HeightField ground, MotionOptions motion,
        std::uint64_t seed);
  void AddStatic(const Primitive& primitive) { statics_.push_back(primitive); }
  void AddMover(Mover mover) { movers_.push_back(std::move(mover)); }
  void Finalize();  // builds the BVH; call once after the last AddStatic

 private:
  bool TestDynamic(const Ray& ray, const SceneSnapshot& snapshot, bool any_hit, RayHit* best) const;
  // Tests the parts of vehicle k (an index into snapshot.vehicle_bounds).
  bool TestVehicle(const Ray& ray, const SceneSnapshot& snapshot, size_t k, bool any_hit, RayHit* best) const;
  // Tests `hint` (a static primitive or RayHints::kNone) first; returns the nearest primitive hit
  // or kNone.
  std::uint32_t TestStatic(const Ray& ray, const SceneSnapshot& snapshot, std::uint32_t hint,
                           RayHit* best) const;
  // True if static primitive `id` (swayed as in the snapshot) meets the ray before t_max.
  bool StaticBlocks(std::uint32_t id, const Ray& ray, double t_max, const SceneSnapshot& snapshot) const;
  void SetHit(const Primitive& p, const SurfaceHit& hit, RayHit* best) const;
  // The object hit `best` (if found) or the ground, whichever is nearer (world_ground.cpp).
  // under: ground_.PointAt(the ray's origin); t_road: ground_.RayDistance(ray, 0, under), which the
  // caller has at hand.
  RayHit ObjectOrGround(const Ray& ray, double t_max, const HeightField::Point& under, double t_road, bool found,
                        const RayHit& best) const;
  // The first ground surface the ray meets before t_max (road, curb face, sidewalk or beyond), or
  // a sky hit if none. known_t_top: ground_.RayDistance(ray, curb height, under) if the caller has
  // it.
  RayHit GroundHit(const Ray& ray, double t_max, const HeightField::Point& under, double t_road,
                   std::optional<double> known_t_top) const;
  RayHit GroundSurface(const Eigen::Vector3d& p, const RoadProjection& projection, double t) const;
  RayHit CurbFace(const Ray& ray, double t_top, double t_road, const RoadProjection& road) const;
  Eigen::Vector3d Sway(const Primitive& p, double time_s) const;
  // Appends the parts of one vehicle posed at (xy, heading) to the snapshot.
  void AddVehicle(const Mover& mover, const Eigen::Vector2d& xy, double heading, SceneSnapshot* snap) const;

  static constexpr float kCurbTone = 0.55f;  // base albedo of the curb stones

  RoadNetwork roads_;
  const RoadProfile& ProfileOf(const RoadProjection& projection) const {
    return profiles_[projection.segment >= 0 ? roads_.segments()[projection.segment].profile : 0];
  }

  std::vector<RoadProfile> profiles_;
  HeightField ground_;
  MotionOptions motion_;
  std::uint32_t seed_ = 0;
  float asphalt_tone_ = 0.3f;
  Eigen::Vector3d sun_dir_ = Eigen::Vector3d(0.3, 0.3, 0.9).normalized();
  std::vector<Primitive> statics_;
  std::vector<std::uint32_t> swaying_;  // indices of swaying statics, by sway_slot
  std::vector<Mover> movers_;
  // Route worlds: vehicles drive only where the route has this profile (their lanes are that
  // scenario's) and none within kEgoClearM of the sensor (another pass of the route may cross the
  // ego's lane; 4 m: a van's half length, 2.75 m, and the ego's half width with a margin); -1:
  // scenario worlds, everywhere.
  int traffic_profile_ = -1;
  static constexpr double kEgoClearM = 4.0;
  std::vector<Aabb> static_bounds_;
  Bvh bvh_;
  ParallelRayGrid sun_grid_;
};

}  // namespace galimo::synth
