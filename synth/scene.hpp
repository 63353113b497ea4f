#pragma once
// Analytic scene primitives of the synthetic KITTI world and their ray intersections (pure).
//
// World frame W: x, y horizontal, z up, the road surface is z = 0. Every primitive is placed by a
// centre and a yaw about z; its local frame is the world frame rotated by that yaw. A hit reports
// surface coordinates (u, v) in metres fixed on the surface, so a texture corner is a fixed 3D point.

#include <cstdint>
#include <limits>

#include <Eigen/Core>

namespace galimo::synth {

// Cityscapes label ids (the subset this world contains).
enum Label : std::uint8_t {
  kLabelUnlabeled = 0,
  kLabelRoad = 7,
  kLabelSidewalk = 8,
  kLabelBuilding = 11,
  kLabelWall = 12,
  kLabelFence = 13,
  kLabelGuardRail = 14,
  kLabelPole = 17,
  kLabelTrafficSign = 20,
  kLabelVegetation = 21,
  kLabelTerrain = 22,
  kLabelSky = 23,
  kLabelPerson = 24,
  kLabelCar = 26,
};

// What a surface looks like (texture and LIDAR reflectance), see textures.hpp.
enum class Material : std::uint8_t {
  kSky,
  kAsphalt,
  kSidewalk,
  kCurb,
  kGrass,
  kPlaster,   // facade with windows, plaster
  kBrick,     // facade with windows, brick
  kRoof,
  kConcrete,  // walls, median barriers
  kMetal,     // poles, guard rails
  kSign,
  kFoliage,
  kBark,
  kCarBody,
  kCarGlass,
  kCarCabin,   // a car's glass cabin (ellipsoid, forward +x): windows, pillars
  kTyre,       // wheel disc (ellipsoid standing on edge): rubber and rim
  kCloth,
  kWood,       // fences
  kShopFront,  // ground floor shop front or door in front of a facade (box, facing +-x)
};

enum class Shape : std::uint8_t { kBox, kCylinder, kEllipsoid };

struct Primitive {
  Shape shape = Shape::kBox;
  Material material = Material::kConcrete;
  std::uint8_t label = kLabelUnlabeled;
  bool sways = false;                                   // vegetation: moves slightly with time
  std::uint32_t sway_slot = 0;                          // index of its offset in a SceneSnapshot
  Eigen::Vector3d center = Eigen::Vector3d::Zero();     // world [m]
  Eigen::Vector3d half = Eigen::Vector3d::Ones();       // box half extents; cylinder (r, r, half
                                                        // height); ellipsoid radii [m]
  double cos_yaw = 1.0;                                 // rotation about z, local -> world
  double sin_yaw = 0.0;
  std::uint32_t seed = 0;                               // texture variation of this object
  float tone = 0.5f;                                    // base albedo of the object, [0, 1]

  void SetYaw(double yaw_rad);
  // This part of an object given in the object's frame, placed with the object's origin at `xy`
  // (z unchanged) and its x axis at `heading` [rad] (a vehicle's parts, parked or moving).
  Primitive Placed(const Eigen::Vector2d& xy, double heading) const;
  // Horizontal radius that bounds the primitive around its centre [m].
  double BoundingRadiusXY() const;
};

struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d dir = Eigen::Vector3d::UnitX();  // unit length
};

constexpr double kNoHit = std::numeric_limits<double>::infinity();

// Ray distance down to the horizontal plane z = z_m, or kNoHit for a ray that does not descend.
inline double PlaneDistance(const Ray& ray, double z_m) {
  return ray.dir.z() < -1e-12 ? (z_m - ray.origin.z()) / ray.dir.z() : kNoHit;
}

// The first surface a ray meets.
struct SurfaceHit {
  double t = kNoHit;                                   // ray distance [m]
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // world unit normal, facing the ray
  Eigen::Vector3d local = Eigen::Vector3d::Zero();     // hit point in the primitive frame [m]
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();        // surface coordinates [m]
  Eigen::Vector2d extent = Eigen::Vector2d::Zero();    // face size along u and v [m]
  int face = 0;  // box: 0/1 +-x, 2/3 +-y, 4/5 +-z; cylinder: 0 side, 4 top; ellipsoid: 0
  bool hit() const { return t < kNoHit; }
};

// Intersects `ray` with `primitive` displaced by `offset` (vegetation sway) for t in (0, t_max).
// Fills `hit` and returns true on a nearer hit; a ray starting inside reports nothing.
bool IntersectPrimitive(const Primitive& primitive, const Eigen::Vector3d& offset, const Ray& ray,
                        double t_max, SurfaceHit* hit);

}  // namespace galimo::synth
