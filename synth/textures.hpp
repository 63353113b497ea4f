#pragma once
// Procedural surface textures of the synthetic world (pure).
//
// Every pattern is a function of surface coordinates in metres, so it is fixed on the surface.
// Aliasing: each pattern is evaluated with the width of the pixel's footprint on the surface
// (ray distance x pixel angle / obliquity): noise octaves finer than the footprint fade to their
// mean and stripes/boxes are box-filtered exactly over the footprint, so distant texture turns
// smoothly grey instead of shimmering from frame to frame.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "synth/scene.hpp"

namespace galimo::synth {

// A painted line along a road, at signed lateral offset d from the centre line.
struct LaneLine {
  double d_m = 0.0;       // centre of the line [m], left positive
  double width_m = 0.12;  // [m]
  double dash_m = 0.0;    // painted length of each dash [m]; 0 = solid
  double period_m = 9.0;  // dash period [m]
};

// Cross-section of every road of a world (the same for the route and its side streets).
struct RoadProfile {
  double road_half_width_m = 3.5;     // asphalt from -w to +w [m], > 0
  double curb_height_m = 0.0;         // the ground beyond the asphalt lies this much higher; the
                                      // curb face is the step [m], [0, 0.3] (0 = flat, no curb)
  double curb_width_m = 0.2;          // curb stones at the asphalt edge, part of the sidewalk [m]
  double sidewalk_width_m = 2.0;      // paved band beyond the asphalt (curb included) [m], >= 0
  Material beyond_material = Material::kGrass;  // ground beyond the sidewalk
  std::uint8_t beyond_label = kLabelTerrain;
  std::vector<LaneLine> lines;        // markings
};

// What the shader needs to know about a hit point.
struct SurfacePoint {
  Material material = Material::kConcrete;
  std::uint32_t seed = 0;
  float tone = 0.5f;
  int face = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();      // surface coordinates [m]; ground: (s, d)
  Eigen::Vector2d extent = Eigen::Vector2d::Zero();  // face size [m]
  Eigen::Vector3d local = Eigen::Vector3d::Zero();   // primitive-frame point; ground: world point
  std::uint8_t profile = 0;                          // ground: the road profile of the point
};

struct ShadeSample {
  double albedo = 0.5;       // diffuse reflectance in the camera's band, [0, 1]
  double reflectance = 0.3;  // LIDAR intensity, [0, 1]
};

// footprint_m: width of the area a pixel (or LIDAR beam) covers on the surface [m], > 0.
// time_s animates leaf flutter on foliage.
ShadeSample Shade(const SurfacePoint& point, const RoadProfile& profile, double footprint_m,
                  double time_s);
// Shade(...).albedo alone (the camera needs no LIDAR reflectance).
double ShadeAlbedo(const SurfacePoint& point, const RoadProfile& profile, double footprint_m,
                   double time_s);

// The window grid of a facade face of width x height [m] whose primitive has `seed`: the builder
// hangs balconies under its windows, the shader paints them (`Material::kPlaster`, `kBrick`).
struct FacadeLayout {
  double floor_h_m = 3.0;   // storey height
  double window_w_m = 1.2;
  double spacing_m = 2.5;   // window centre to centre
  double window_h_m = 1.4;
  double sill_m = 0.9;      // window bottom above its floor
  int columns = 0;          // windows per storey (0: none)
  int floors = 0;
  double margin_m = 0.0;    // from the face's edge to the first column's cell
  // Centre of column k from the face's centre along its width [m].
  double ColumnCenter(int k, double width_m) const {
    return margin_m + (k + 0.5) * spacing_m - 0.5 * width_m;
  }
};
FacadeLayout FacadeLayoutOf(std::uint32_t seed, double width_m, double height_m);

// Building blocks, exposed for tests.
// Value noise in [0, 1] on the integer lattice (smooth, C1).
double ValueNoise2(double x, double y, std::uint32_t seed);
double ValueNoise3(double x, double y, double z, std::uint32_t seed);
// Hash of integers to [0, 1).
double Hash01(std::int64_t x, std::int64_t y, std::uint32_t seed);
// Fraction of [x - w/2, x + w/2] covered by the pulse train that is 1 on [k p, k p + duty p).
double FilteredPulse(double x, double period, double duty, double w);
// Fraction of [x - w/2, x + w/2] inside [a, b].
double FilteredBox(double x, double a, double b, double w);

}  // namespace galimo::synth
