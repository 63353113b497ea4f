#include "common/synth/camera_renderer.hpp"

#include <algorithm>
#include <cmath>

#include "common/random.hpp"
#include "common/synth/parallel.hpp"

namespace galimo::synth {
namespace {

double Smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

constexpr double kSunIrradiance = 0.7;

}  // namespace

bool CameraOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* message) {
    if (why) *why = message;
    return false;
  };
  if (!(fog_start_m > 0.0)) return fail("fog_start_m must be > 0");
  if (!(max_range_m > fog_start_m && max_range_m <= 255.0)) return fail("max_range_m not in (fog_start_m, 255]");
  if (!(vignetting >= 0.0 && vignetting <= 0.8)) return fail("vignetting not in [0, 0.8]");
  if (!(read_noise_dn >= 0.0 && read_noise_dn <= 10.0)) return fail("read_noise_dn not in [0, 10]");
  if (!(shot_noise >= 0.0 && shot_noise <= 0.2)) return fail("shot_noise not in [0, 0.2]");
  if (!(blur >= 0.0 && blur <= 1.0)) return fail("blur not in [0, 1]");
  return true;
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
  return Eigen::Vector3d((u - camera_.cx) / camera_.fx, (v - camera_.cy) / camera_.fy, 1.0).normalized();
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
  const double footprint = hit.t / camera_.fx / std::sqrt(cos_incidence);
  const ShadeSample shade = Shade(hit.point, world_->profile(), footprint, snapshot.time_s);
  const double sun_cos = hit.normal.dot(world_->sun_dir());
  double sun = 0.0;
  if (sun_cos > 0.0) {
    sun = kSunIrradiance * sun_cos;
    if (options_.shadows && hit.t < options_.fog_start_m) {  // farther shadows drown in the haze
      Ray shadow;
      shadow.origin = ray.origin + hit.t * ray.dir + 0.03 * hit.normal;
      shadow.dir = world_->sun_dir();
      if (world_->Occluded(shadow, 120.0, snapshot, hints)) sun = 0.0;
    }
  }
  const double sky_light = 0.6 + 0.1 * hit.normal.z();
  const double radiance = shade.albedo * (sky_light + sun);
  const double fog = Smoothstep(options_.fog_start_m, options_.max_range_m, hit.t);
  return radiance + (SkyRadiance(ray.dir) - radiance) * fog;
}

void CameraRenderer::RenderRow(int row, const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                               std::vector<float>* radiance, CameraFrame* frame) const {
  RayHints hints;
  Ray ray;
  ray.origin = T_world_cam.translation();
  const Eigen::Matrix3d R = T_world_cam.linear();
  for (int u = 0; u < camera_.width; ++u) {
    const size_t i = static_cast<size_t>(row) * camera_.width + u;
    const Eigen::Vector3d dir_cam = PixelRay(u, row);
    ray.dir = (R * dir_cam).normalized();
    const RayHit hit = world_->Raycast(ray, options_.max_range_m, snapshot, &hints);
    if (hit.sky() || hit.t >= options_.max_range_m) {
      frame->labels[i] = kLabelSky;
      frame->depth[i] = 0;
      (*radiance)[i] = static_cast<float>(SkyRadiance(ray.dir));
      continue;
    }
    frame->labels[i] = hit.label;
    const double z = hit.t * dir_cam.z();
    frame->depth[i] = static_cast<std::uint16_t>(std::clamp(std::lround(z * 256.0), 1L, 65535L));
    (*radiance)[i] = static_cast<float>(PixelRadiance(hit, ray, snapshot, &hints));
  }
}

void CameraRenderer::FinishRow(int row, const std::vector<float>& radiance, double exposure,
                               std::uint64_t noise_seed, CameraFrame* frame) const {
  const int w = camera_.width, h = camera_.height;
  Rng rng(Rng::DeriveSeed(noise_seed, static_cast<std::uint64_t>(row)));
  const double half_diag2 = 0.25 * (w * w + h * h);
  const double k = options_.blur;
  auto at = [&](int x, int y) {
    return radiance[static_cast<size_t>(std::clamp(y, 0, h - 1)) * w + std::clamp(x, 0, w - 1)];
  };
  for (int x = 0; x < w; ++x) {
    double blurred = 0.0;
    static constexpr double kWeights[3] = {0.25, 0.5, 0.25};
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) blurred += kWeights[dx + 1] * kWeights[dy + 1] * at(x + dx, row + dy);
    }
    const double value = (1.0 - k) * at(x, row) + k * blurred;
    const double r2 = ((x - 0.5 * w) * (x - 0.5 * w) + (row - 0.5 * h) * (row - 0.5 * h)) / half_diag2;
    const double linear = std::max(0.0, value * exposure * (1.0 - options_.vignetting * r2));
    double dn = Response(linear);
    dn += std::sqrt(options_.read_noise_dn * options_.read_noise_dn + options_.shot_noise * dn) * rng.Normal();
    frame->image[static_cast<size_t>(row) * w + x] = static_cast<std::uint8_t>(std::clamp(std::lround(dn), 0L, 255L));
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
  ParallelFor(camera_.height, threads, 4, [&](int row) {
    RenderRow(row, T_world_cam, snapshot, &radiance, &frame);
  });
  ParallelFor(camera_.height, threads, 16, [&](int row) {
    FinishRow(row, radiance, exposure, noise_seed, &frame);
  });
  return frame;
}

}  // namespace galimo::synth
