#include "synth/camera_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <span>

#include "common/random.hpp"
#include "synth/parallel.hpp"

namespace galimo::synth {
namespace {

double Smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

constexpr double kSunIrradiance = 0.7;

// Standard normal draws, both of each point Marsaglia's polar method accepts (Rng::Normal keeps
// one and discards the other).
class NormalStream {
 public:
  explicit NormalStream(std::uint64_t seed) : rng_(seed) {}
  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2.0 * rng_.Uniform() - 1.0;
      v = 2.0 * rng_.Uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  Rng rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};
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

// Static primitives by image tile, nearest first (compressed rows: tile k holds
// items[begin[k], begin[k + 1])).
struct CameraRenderer::ImageTiles {
  int tiles_x = 0;
  std::vector<std::uint32_t> begin;
  std::vector<RayCandidate> items;

  std::span<const RayCandidate> At(int u, int v) const {
    const int k = (v / kTilePx) * tiles_x + u / kTilePx;
    return {items.data() + begin[k], items.data() + begin[k + 1]};
  }
};

CameraRenderer::ImageTiles CameraRenderer::BinStatics(const Eigen::Isometry3d& T_world_cam) const {
  ImageTiles tiles;
  tiles.tiles_x = (camera_.width + kTilePx - 1) / kTilePx;
  const int tiles_y = (camera_.height + kTilePx - 1) / kTilePx;
  const Eigen::Isometry3d T_cam_world = T_world_cam.inverse();
  const Eigen::Vector3d origin = T_world_cam.translation();
  // Candidates nearest first, each with its tile range; a one-pixel margin covers rounding.
  struct Binned {
    RayCandidate candidate;
    int x0, x1, y0, y1;
  };
  std::vector<Binned> binned;
  const std::vector<Aabb>& bounds = world_->static_bounds();
  for (std::uint32_t id = 0; id < bounds.size(); ++id) {
    const Aabb& box = bounds[id];
    const double near_m = (origin - origin.cwiseMax(box.lo).cwiseMin(box.hi)).norm();
    Eigen::AlignedBox2d rect;
    if (near_m >= options_.max_range_m || !ImageRect(box, T_cam_world, camera_, &rect)) continue;
    const Eigen::Vector2d lo = rect.min().array() - 1.0, hi = rect.max().array() + 1.0;
    if (hi.x() < 0.0 || hi.y() < 0.0 || lo.x() > camera_.width - 1 || lo.y() > camera_.height - 1) continue;
    auto tile = [](double px, int count) { return std::clamp(static_cast<int>(px) / kTilePx, 0, count - 1); };
    binned.push_back({{id, static_cast<float>(near_m)}, tile(std::max(lo.x(), 0.0), tiles.tiles_x),
                      tile(std::min(hi.x(), camera_.width - 1.0), tiles.tiles_x), tile(std::max(lo.y(), 0.0), tiles_y),
                      tile(std::min(hi.y(), camera_.height - 1.0), tiles_y)});
  }
  std::sort(binned.begin(), binned.end(), [](const Binned& a, const Binned& b) {
    return a.candidate.near_m != b.candidate.near_m ? a.candidate.near_m < b.candidate.near_m
                                                    : a.candidate.id < b.candidate.id;
  });
  // Two passes: count per tile, then fill in order (so every tile's list stays sorted).
  tiles.begin.assign(static_cast<size_t>(tiles.tiles_x) * tiles_y + 1, 0);
  auto for_each_tile = [&](const Binned& b, auto&& fn) {
    for (int y = b.y0; y <= b.y1; ++y) {
      for (int x = b.x0; x <= b.x1; ++x) fn(y * tiles.tiles_x + x);
    }
  };
  for (const Binned& b : binned) for_each_tile(b, [&](int k) { ++tiles.begin[k + 1]; });
  for (size_t k = 1; k < tiles.begin.size(); ++k) tiles.begin[k] += tiles.begin[k - 1];
  tiles.items.resize(tiles.begin.back());
  std::vector<std::uint32_t> fill(tiles.begin.begin(), tiles.begin.end() - 1);
  for (const Binned& b : binned) for_each_tile(b, [&](int k) { tiles.items[fill[k]++] = b.candidate; });
  return tiles;
}

CameraRenderer::CameraRenderer(const World& world, const PinholeCamera& camera,
                               const CameraOptions& options)
    : world_(&world), camera_(camera), options_(options) {
  response_.resize(kResponseSize + 2);
  for (int i = 0; i <= kResponseSize + 1; ++i) {
    response_[i] = 255.0 * std::pow(std::min(1.0, static_cast<double>(i) / kResponseSize), 0.8);
  }
}

// Camera response curve (gamma 0.8) from a table: radiance [0, 1] -> grey level [0, 255].
double CameraRenderer::Response(double linear) const {
  const double x = std::min(linear, 1.0) * kResponseSize;
  const int i = static_cast<int>(x);
  return response_[i] + (response_[i + 1] - response_[i]) * (x - i);
}

Eigen::Vector3d CameraRenderer::PixelRay(double u, double v) const {
  return camera_.k.Ray(u, v).normalized();
}

double CameraRenderer::SkyRadiance(const Eigen::Vector3d& dir) const {
  // Bright haze at the horizon, a deeper blue (darker in grey) overhead, a glow around the sun.
  const double elevation = std::asin(std::clamp(dir.z(), -1.0, 1.0));
  const double sun = std::max(0.0, dir.dot(world_->sun_dir()));
  const double sun2 = sun * sun, sun4 = sun2 * sun2;
  return 1.02 - 0.3 * Smoothstep(0.0, 0.7, elevation) + 0.15 * sun4 * sun4;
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
  const double sky_light = 0.6 + 0.1 * hit.normal.z();
  const double radiance = albedo * (sky_light + sun);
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
    const RayHit hit = world_->Raycast(ray, options_.max_range_m, snapshot, tiles.At(u, row));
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

void CameraRenderer::FinishRow(int row, const std::vector<float>& radiance, double exposure,
                               std::uint64_t noise_seed, CameraFrame* frame) const {
  const int w = camera_.width, h = camera_.height;
  auto row_of = [&](int y) { return radiance.data() + static_cast<size_t>(std::clamp(y, 0, h - 1)) * w; };
  const float *above = row_of(row - 1), *here = row_of(row), *below = row_of(row + 1);
  // The 3x3 binomial blur is separable: vertical pass here, horizontal below; clamped at the border.
  std::vector<double> column(w + 2);
  for (int x = 0; x < w; ++x) column[x + 1] = 0.25 * above[x] + 0.5 * here[x] + 0.25 * below[x];
  column[0] = column[1];
  column[w + 1] = column[w];
  NormalStream noise(Rng::DeriveSeed(noise_seed, static_cast<std::uint64_t>(row)));
  const double half_diag2 = 0.25 * (w * w + h * h), dy2 = (row - 0.5 * h) * (row - 0.5 * h);
  const double k = options_.blur, read2 = options_.read_noise_dn * options_.read_noise_dn;
  std::uint8_t* out = frame->image.data() + static_cast<size_t>(row) * w;
  for (int x = 0; x < w; ++x) {
    const double blurred = 0.25 * column[x] + 0.5 * column[x + 1] + 0.25 * column[x + 2];
    const double value = (1.0 - k) * here[x] + k * blurred;
    const double r2 = ((x - 0.5 * w) * (x - 0.5 * w) + dy2) / half_diag2;
    const double linear = std::max(0.0, value * exposure * (1.0 - options_.vignetting * r2));
    double dn = Response(linear);
    dn += std::sqrt(read2 + options_.shot_noise * dn) * noise.Next();
    out[x] = static_cast<std::uint8_t>(std::clamp(dn, 0.0, 255.0) + 0.5);  // rounded
  }
}

CameraFrame CameraRenderer::Render(const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                                   double exposure, std::uint64_t noise_seed, int threads) const {
  CameraFrame frame;
  frame.width = camera_.width;
  frame.height = camera_.height;
  const size_t n = static_cast<size_t>(frame.width) * frame.height;
  frame.image.resize(n);
  frame.labels.resize(n);
  frame.depth.resize(n);
  std::vector<float> radiance(n);
  const ImageTiles tiles = BinStatics(T_world_cam);
  ParallelFor(camera_.height, threads, 4, [&](int row) {
    RenderRow(row, T_world_cam, snapshot, tiles, &radiance, &frame);
  });
  ParallelFor(camera_.height, threads, 16, [&](int row) {
    FinishRow(row, radiance, exposure, noise_seed, &frame);
  });
  return frame;
}

}  // namespace galimo::synth
