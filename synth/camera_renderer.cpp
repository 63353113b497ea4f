#include "synth/camera_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include "synth/parallel.hpp"

namespace galimo::synth {
namespace {

double Smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

// Light on a surface facing it, relative to white at nominal exposure: the sun, the sky's diffuse
// light, and the sky's own radiance (times its shape in SkyRadiance). Sunlit surfaces get up to 4x
// the light of shaded ones and the sky near the horizon is brighter than sunlit white, so with the
// auto-exposure metering the road (camera_sensor.hpp) the sky there and sunlit bright facades
// saturate and shadows are deep, as in KITTI (docs/design.md, "Camera model").
constexpr double kSunIrradiance = 1.0;
constexpr double kSkyLight = 0.3;
constexpr double kSkyGain = 1.7;

constexpr int kTilePx = 8;
// Near clipping plane of the binning [m]: a surface nearer than 1 cm to the lens is not rendered.
constexpr double kNearZ = 0.01;

// Image rectangle (inclusive pixel bounds, may exceed the image) holding every pixel whose ray can
// meet the part of `box` in front of the near plane; false if the box lies behind it. The vertices
// of that part are the corners in front and the points where box edges cross the near plane.
bool ImageRect(const Aabb& box, const Eigen::Isometry3d& T_cam_world, const PinholeCamera& cam,
               Eigen::AlignedBox2d* rect) {
  Eigen::Vector3d corner[8];
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d w((k & 1) ? box.hi.x() : box.lo.x(), (k & 2) ? box.hi.y() : box.lo.y(),
                            (k & 4) ? box.hi.z() : box.lo.z());
    corner[k] = T_cam_world * w;
  }
  auto add = [&](const Eigen::Vector3d& p) {
    rect->extend(cam.k.Project(p));
  };
  rect->setEmpty();
  for (int k = 0; k < 8; ++k) {
    if (corner[k].z() >= kNearZ) add(corner[k]);
    for (int bit : {1, 2, 4}) {  // the edges from corner k to its neighbours with a higher index
      if (k & bit) continue;
      const Eigen::Vector3d& a = corner[k];
      const Eigen::Vector3d& b = corner[k | bit];
      if ((a.z() < kNearZ) != (b.z() < kNearZ)) add(a + (kNearZ - a.z()) / (b.z() - a.z()) * (b - a));
    }
  }
  return !rect->isEmpty();
}

}  // namespace

// Static primitives by image tile, nearest first, and the vehicles of the snapshot by image tile
// (compressed rows: tile k holds items[begin[k], begin[k + 1]) and
// vehicles[vehicle_begin[k], vehicle_begin[k + 1])).
struct CameraRenderer::ImageTiles {
  int tiles_x = 0;
  std::vector<std::uint32_t> begin;
  std::vector<RayCandidate> items;
  std::vector<std::uint32_t> vehicle_begin;
  std::vector<std::uint32_t> vehicles;

  int Tile(int u, int v) const { return (v / kTilePx) * tiles_x + u / kTilePx; }
  std::span<const RayCandidate> At(int k) const { return {items.data() + begin[k], items.data() + begin[k + 1]}; }
  std::span<const std::uint32_t> VehiclesAt(int k) const {
    return {vehicles.data() + vehicle_begin[k], vehicles.data() + vehicle_begin[k + 1]};
  }
};

namespace {

// Tile range of a box on the image (inclusive), or false if no pixel ray can meet it; a one-pixel
// margin covers rounding.
struct TileRange {
  int x0, x1, y0, y1;
};

bool BoxTiles(const Aabb& box, const Eigen::Isometry3d& T_cam_world, const PinholeCamera& camera, int tiles_x,
              int tiles_y, TileRange* range) {
  Eigen::AlignedBox2d rect;
  if (!ImageRect(box, T_cam_world, camera, &rect)) return false;
  const Eigen::Vector2d lo = rect.min().array() - 1.0, hi = rect.max().array() + 1.0;
  if (hi.x() < 0.0 || hi.y() < 0.0 || lo.x() > camera.width - 1 || lo.y() > camera.height - 1) return false;
  auto tile = [](double px, int count) { return std::clamp(static_cast<int>(px) / kTilePx, 0, count - 1); };
  *range = {tile(std::max(lo.x(), 0.0), tiles_x), tile(std::min(hi.x(), camera.width - 1.0), tiles_x),
            tile(std::max(lo.y(), 0.0), tiles_y), tile(std::min(hi.y(), camera.height - 1.0), tiles_y)};
  return true;
}

// Fills a compressed-row list: items[i] goes to every tile of ranges[i], in the order given.
template <class Item>
void FillTiles(const std::vector<Item>& items, const std::vector<TileRange>& ranges, int tiles_x, int num_tiles,
               std::vector<std::uint32_t>* begin, std::vector<Item>* out) {
  auto for_each_tile = [&](const TileRange& r, auto&& fn) {
    for (int y = r.y0; y <= r.y1; ++y) {
      for (int x = r.x0; x <= r.x1; ++x) fn(y * tiles_x + x);
    }
  };
  // Two passes: count per tile, then fill in order (so every tile's list keeps the given order).
  begin->assign(static_cast<size_t>(num_tiles) + 1, 0);
  for (const TileRange& r : ranges) for_each_tile(r, [&](int k) { ++(*begin)[k + 1]; });
  for (size_t k = 1; k < begin->size(); ++k) (*begin)[k] += (*begin)[k - 1];
  out->resize(begin->back());
  std::vector<std::uint32_t> fill(begin->begin(), begin->end() - 1);
  for (size_t i = 0; i < items.size(); ++i) for_each_tile(ranges[i], [&](int k) { (*out)[fill[k]++] = items[i]; });
}

}  // namespace

CameraRenderer::ImageTiles CameraRenderer::BinPrimitives(const Eigen::Isometry3d& T_world_cam,
                                                          const SceneSnapshot& snapshot) const {
  ImageTiles tiles;
  tiles.tiles_x = (camera_.width + kTilePx - 1) / kTilePx;
  const int tiles_y = (camera_.height + kTilePx - 1) / kTilePx;
  const int num_tiles = tiles.tiles_x * tiles_y;
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  const Eigen::Vector3d origin = T_world_cam.translation();
  // Static candidates nearest first, each with its tile range.
  struct Binned {
    RayCandidate candidate;
    TileRange range;
  };
  std::vector<Binned> binned;
  const std::vector<Aabb>& bounds = world_->static_bounds();
  for (std::uint32_t id = 0; id < bounds.size(); ++id) {
    const Aabb& box = bounds[id];
    const double near_m = (origin - origin.cwiseMax(box.lo).cwiseMin(box.hi)).norm();
    TileRange range;
    if (near_m >= options_.max_range_m || !BoxTiles(box, T_cam_world, camera_, tiles.tiles_x, tiles_y, &range)) continue;
    binned.push_back({{id, static_cast<float>(near_m)}, range});
  }
  std::sort(binned.begin(), binned.end(), [](const Binned& a, const Binned& b) {
    return a.candidate.near_m != b.candidate.near_m ? a.candidate.near_m < b.candidate.near_m
                                                    : a.candidate.id < b.candidate.id;
  });
  std::vector<RayCandidate> candidates;
  std::vector<TileRange> ranges;
  for (const Binned& b : binned) candidates.push_back(b.candidate), ranges.push_back(b.range);
  FillTiles(candidates, ranges, tiles.tiles_x, num_tiles, &tiles.begin, &tiles.items);
  // Vehicles by the box around their bounding sphere, in snapshot order (every part of a vehicle
  // lies inside its sphere, so a ray outside the box cannot hit it).
  std::vector<std::uint32_t> vehicles;
  ranges.clear();
  for (std::uint32_t k = 0; k < snapshot.vehicle_bounds.size(); ++k) {
    const Eigen::Vector4d& sphere = snapshot.vehicle_bounds[k];
    Aabb box;
    box.lo = sphere.head<3>().array() - sphere.w();
    box.hi = sphere.head<3>().array() + sphere.w();
    TileRange range;
    if (!BoxTiles(box, T_cam_world, camera_, tiles.tiles_x, tiles_y, &range)) continue;
    vehicles.push_back(k);
    ranges.push_back(range);
  }
  FillTiles(vehicles, ranges, tiles.tiles_x, num_tiles, &tiles.vehicle_begin, &tiles.vehicles);
  return tiles;
}

CameraRenderer::CameraRenderer(const World& world, const PinholeCamera& camera,
                               const CameraOptions& options)
    : world_(&world), camera_(camera), options_(options), sensor_(options.sensor, camera.width, camera.height) {}

Eigen::Vector3d CameraRenderer::PixelRay(double u, double v) const {
  return camera_.k.Ray(u, v).normalized();
}

double CameraRenderer::SkyRadiance(const Eigen::Vector3d& dir) const {
  // Bright haze at the horizon, a deeper blue (darker in grey) overhead, a glow around the sun.
  const double elevation = std::asin(std::clamp(dir.z(), -1.0, 1.0));
  const double sun = std::max(0.0, dir.dot(world_->sun_dir()));
  const double sun2 = sun * sun, sun4 = sun2 * sun2;
  return kSkyGain * (1.02 - 0.5 * Smoothstep(0.0, 0.3, elevation) + 0.15 * sun4 * sun4);
}

double CameraRenderer::PixelRadiance(const RayHit& hit, const Ray& ray, const SceneSnapshot& snapshot,
                                     RayHints* hints) const {
  const double cos_incidence = std::max(std::abs(hit.normal.dot(ray.dir)), 0.02);
  // Footprint of the pixel on the surface: distance x pixel angle, widened by the obliquity
  // (geometric mean of the two footprint axes).
  const double footprint = hit.t / camera_.k.fx / std::sqrt(cos_incidence);
  const double albedo = ShadeAlbedo(hit.point, world_->profile(hit.point.profile), footprint, snapshot.time_s);
  const double sun_cos = hit.normal.dot(world_->sun_dir());
  double sun = 0.0;
  if (sun_cos > 0.0) {
    sun = kSunIrradiance * sun_cos;
    if (options_.shadows && hit.t < options_.fog_start_m) {  // farther shadows drown in the haze
      const Eigen::Vector3d shadow_origin = ray.origin + hit.t * ray.dir + 0.03 * hit.normal;
      if (world_->SunOccluded(shadow_origin, 120.0, snapshot, hints)) sun = 0.0;
    }
  }
  const double sky_light = kSkyLight + 0.1 * hit.normal.z();
  const double radiance = albedo * (sky_light + sun);
  if (hit.t <= options_.fog_start_m) return radiance;  // no fog (Smoothstep 0), no sky term to mix in
  const double fog = Smoothstep(options_.fog_start_m, options_.max_range_m, hit.t);
  return radiance + (SkyRadiance(ray.dir) - radiance) * fog;
}

void CameraRenderer::RenderRow(int row, const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                               const ImageTiles& tiles, std::vector<float>* radiance, CameraFrame* frame) const {
  RayHints hints;
  Ray ray;
  ray.origin = T_world_cam.translation();
  const Eigen::Matrix3d R = T_world_cam.linear();
  for (int u = 0; u < camera_.width; ++u) {
    const size_t i = static_cast<size_t>(row) * camera_.width + u;
    const Eigen::Vector3d dir_cam = PixelRay(u, row);
    ray.dir = (R * dir_cam).normalized();
    const int tile = tiles.Tile(u, row);
    const RayHit hit = world_->Raycast(ray, options_.max_range_m, snapshot, tiles.At(tile), tiles.VehiclesAt(tile));
    if (hit.sky() || hit.t >= options_.max_range_m) {
      frame->labels[i] = kLabelSky;
      frame->depth[i] = 0;
      (*radiance)[i] = static_cast<float>(SkyRadiance(ray.dir));
      continue;
    }
    frame->labels[i] = hit.label;
    const double z = hit.t * dir_cam.z();
    frame->depth[i] = static_cast<std::uint16_t>(std::clamp(z * 256.0, 1.0, 65535.0) + 0.5);  // rounded
    (*radiance)[i] = static_cast<float>(PixelRadiance(hit, ray, snapshot, &hints));
  }
}

CameraFrame CameraRenderer::Render(const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                                   double exposure_error, std::uint64_t noise_seed, int threads) const {
  CameraFrame frame;
  frame.width = camera_.width;
  frame.height = camera_.height;
  const size_t n = static_cast<size_t>(frame.width) * frame.height;
  frame.image.resize(n);
  frame.labels.resize(n);
  frame.depth.resize(n);
  std::vector<float> radiance(n);
  const ImageTiles tiles = BinPrimitives(T_world_cam, snapshot);
  ParallelFor(camera_.height, threads, 4, [&](int row) {
    RenderRow(row, T_world_cam, snapshot, tiles, &radiance, &frame);
  });
  const double exposure = sensor_.AutoExposure(radiance) * exposure_error;
  ParallelFor(camera_.height, threads, 16, [&](int row) {
    sensor_.DevelopRow(radiance, row, exposure, noise_seed,
                       std::span(frame.image).subspan(static_cast<size_t>(row) * frame.width, frame.width));
  });
  return frame;
}

}  // namespace galimo::synth
