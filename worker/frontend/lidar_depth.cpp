#include "worker/frontend/lidar_depth.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include <Eigen/Eigenvalues>

#include "common/random.hpp"

namespace galimo {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Least-squares plane (weighted centroid, normal = smallest eigenvector of the weighted scatter).
// `flatness` receives sqrt(middle / largest eigenvalue): near 0 when the points lie on a line.
Plane FitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<double>& weights,
               double* flatness) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double weight_sum = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    centroid += weights[i] * points[i];
    weight_sum += weights[i];
  }
  centroid /= weight_sum;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d d = points[i] - centroid;
    scatter += weights[i] * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);  // ascending eigenvalues
  if (flatness != nullptr) {
    const double largest = std::max(solver.eigenvalues()(2), 1e-300);
    *flatness = std::sqrt(std::max(solver.eigenvalues()(1), 0.0) / largest);
  }
  return Plane(solver.eigenvectors().col(0).normalized(), centroid);  // offset -n . centroid
}

// Plane through three points, empty when they are (nearly) collinear.
std::optional<Plane> PlaneThrough(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double norm = n.norm();
  if (!(norm > 1e-12)) return std::nullopt;
  return Plane(Eigen::Vector3d(n / norm), a);
}

// Least-squares plane of the points within `threshold` of `plane`, from running sums (no copy).
Plane FitInliers(const std::vector<Eigen::Vector3d>& points, const Plane& plane, double threshold) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
  double n = 0;
  for (const Eigen::Vector3d& p : points) {
    if (std::abs(plane.signedDistance(p)) > threshold) continue;
    sum += p;
    sum_outer += p * p.transpose();
    n += 1;
  }
  const Eigen::Vector3d centroid = sum / n;
  const Eigen::Matrix3d scatter = sum_outer / n - centroid * centroid.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  return Plane(solver.eigenvectors().col(0).normalized(), centroid);
}

int CountInliers(const std::vector<Eigen::Vector3d>& points, const Plane& plane, double threshold) {
  int count = 0;
  for (const Eigen::Vector3d& p : points) count += std::abs(plane.signedDistance(p)) <= threshold;
  return count;
}

// std::lround (half away from zero) without the library call; exact for |x| < 2^52.
long RoundHalfAway(double x) {
  long rounded = static_cast<long>(x);  // towards zero
  const double fraction = x - static_cast<double>(rounded);
  if (fraction >= 0.5) ++rounded;
  if (fraction <= -0.5) --rounded;
  return rounded;
}

// Iterations for probability `p` of drawing one all-inlier triple at inlier ratio w.
int RequiredIterations(double w, double p, int cap) {
  const double all_inlier = w * w * w;
  if (all_inlier >= 1.0) return 1;
  if (all_inlier <= 0.0) return cap;
  const double n = std::ceil(std::log(1.0 - p) / std::log(1.0 - all_inlier));
  return static_cast<int>(std::min<double>(cap, std::max(1.0, n)));
}

}  // namespace

std::optional<Plane> EstimateGroundPlane(const std::vector<Eigen::Vector3d>& points_velo,
                                         const DepthOptions& options, std::uint64_t seed) {
  std::vector<Eigen::Vector3d> band;
  for (const Eigen::Vector3d& p : points_velo) {
    if (p.z() >= options.ground_min_z_m && p.z() <= options.ground_max_z_m) band.push_back(p);
  }
  return FitGroundPlaneRansac(band, options, seed);
}

std::optional<Plane> FitGroundPlaneRansac(const std::vector<Eigen::Vector3d>& band,
                                          const DepthOptions& options, std::uint64_t seed) {
  if (band.size() < 3) return std::nullopt;
  const double min_normal_z = std::cos(options.ground_max_tilt_deg * kPi / 180.0);
  Rng rng(seed);
  std::optional<Plane> best;
  int best_count = 0;
  int needed = options.ground_ransac_max_iterations;
  for (int iteration = 0; iteration < needed; ++iteration) {
    const std::uint64_t i = rng.UniformIndex(band.size());
    const std::uint64_t j = rng.UniformIndex(band.size());
    const std::uint64_t k = rng.UniformIndex(band.size());
    if (i == j || j == k || i == k) continue;
    const std::optional<Plane> plane = PlaneThrough(band[i], band[j], band[k]);
    if (!plane || std::abs(plane->normal().z()) < min_normal_z) continue;
    const int count = CountInliers(band, *plane, options.ground_ransac_threshold_m);
    if (count <= best_count) continue;
    best = plane;
    best_count = count;
    needed = RequiredIterations(double(count) / band.size(), options.ground_ransac_probability,
                                options.ground_ransac_max_iterations);
  }
  if (!best) return std::nullopt;
  // Least-squares refinement on the inliers (the original's ransac_plane_use_refinement).
  Plane refined = FitInliers(band, *best, options.ground_ransac_threshold_m);
  if (refined.normal().z() < 0) refined = Plane(-refined.normal(), -refined.offset());
  if (refined.normal().z() < min_normal_z) return best;
  return refined;
}

LidarDepthEstimator::LidarDepthEstimator(const DepthOptions& options,
                                         const Eigen::Isometry3d& T_cam0_velo,
                                         const CameraIntrinsics& intrinsics, int width, int height)
    : options_(options), T_cam0_velo_(T_cam0_velo), intrinsics_(intrinsics), width_(width),
      height_(height), pixel_point_(static_cast<std::size_t>(width) * height, -1) {}

LidarDepthEstimator::LidarDepthEstimator(const DepthOptions& options, const LidarScan& scan,
                                         const Eigen::Isometry3d& T_cam0_velo,
                                         const CameraIntrinsics& intrinsics, int width, int height)
    : LidarDepthEstimator(options, T_cam0_velo, intrinsics, width, height) {
  SetScan(scan);
}

void LidarDepthEstimator::SetScan(const LidarScan& scan) {
  Project(scan);
  ground_plane_velo_.reset();
  if (!options_.use_ground_fallback) return;
  band_velo_.clear();
  for (const LidarPoint& p : scan) {
    if (p.z >= options_.ground_min_z_m && p.z <= options_.ground_max_z_m) band_velo_.emplace_back(p.x, p.y, p.z);
  }
  ground_plane_velo_ = FitGroundPlaneRansac(band_velo_, options_, options_.ground_ransac_seed);
  if (ground_plane_velo_) {
    // n_velo . R^T (p_cam - t) + d = (R n_velo) . p_cam - (R n_velo) . t + d.
    const Eigen::Vector3d normal_cam = T_cam0_velo_.linear() * ground_plane_velo_->normal();
    ground_plane_cam_ = Plane(normal_cam, ground_plane_velo_->offset() -
                                              normal_cam.dot(T_cam0_velo_.translation()));
  }
}

// The per-pixel table keeps the first point (cloud order) that lands in each pixel.
void LidarDepthEstimator::Project(const LidarScan& scan) {
  for (const std::int32_t pixel : point_pixel_) pixel_point_[pixel] = -1;
  points_cam_.clear();
  points_velo_.clear();
  point_pixel_.clear();
  for (const LidarPoint& p : scan) {
    const Eigen::Vector3d p_velo(p.x, p.y, p.z);
    const Eigen::Vector3d p_cam = T_cam0_velo_ * p_velo;
    if (!(p_cam.z() > 0.0)) continue;
    const Eigen::Vector2d uv = intrinsics_.Project(p_cam);
    // Exactly the points whose std::lround pixel lies in the image.
    if (!(uv.x() > -0.5 && uv.x() < width_ - 0.5 && uv.y() > -0.5 && uv.y() < height_ - 0.5)) continue;
    const long col = RoundHalfAway(uv.x());
    const long row = RoundHalfAway(uv.y());
    const std::int32_t pixel = static_cast<std::int32_t>(row * width_ + col);
    if (pixel_point_[pixel] >= 0) continue;
    pixel_point_[pixel] = static_cast<std::int32_t>(points_cam_.size());
    point_pixel_.push_back(pixel);
    points_cam_.push_back(p_cam);
    points_velo_.push_back(p_velo);
  }
}

DepthEstimate LidarDepthEstimator::Estimate(float u, float v, Scratch* scratch) const {
  if (const std::optional<double> depth = ObjectDepth(u, v, scratch)) {
    return {static_cast<float>(*depth), DepthKind::kObjectPlane};
  }
  if (ground_plane_velo_) {
    if (const std::optional<double> depth = GroundDepth(u, v, scratch)) {
      return {static_cast<float>(*depth), DepthKind::kGround};
    }
  }
  return {};
}

void LidarDepthEstimator::PointsInBox(float u, float v, double width_px, double height_px,
                                      std::vector<int>* points) const {
  const int col_lo = std::max(0, static_cast<int>(std::ceil(u - width_px / 2)));
  const int col_hi = std::min(width_ - 1, static_cast<int>(std::floor(u + width_px / 2)));
  const int row_lo = std::max(0, static_cast<int>(std::ceil(v - height_px / 2)));
  const int row_hi = std::min(height_ - 1, static_cast<int>(std::floor(v + height_px / 2)));
  points->clear();
  for (int row = row_lo; row <= row_hi; ++row) {
    const std::int32_t* line = pixel_point_.data() + static_cast<std::size_t>(row) * width_;
    for (int col = col_lo; col <= col_hi; ++col) {
      if (line[col] >= 0) points->push_back(line[col]);
    }
  }
}

namespace {

// Foreground of a box: the points in the first local maximum of the camera-z histogram
// (HistogramPointDepth::FilterPointsMinDistBlob). Scanning bins from near to far, the peak moves
// on while the count rises strictly and the scan stops at the first bin below the running maximum
// (an empty bin always stops it). `buffer` holds the bins.
void ForegroundPoints(const std::vector<Eigen::Vector3d>& points_cam, const std::vector<int>& box,
                      double bin_m, int min_count, std::vector<std::pair<long, int>>* buffer,
                      std::vector<int>* foreground) {
  std::vector<std::pair<long, int>>& bins = *buffer;  // (bin, point), sorted by bin
  bins.clear();
  for (const int i : box) bins.emplace_back(static_cast<long>(std::floor(points_cam[i].z() / bin_m)), i);
  std::sort(bins.begin(), bins.end());
  long peak_bin = bins.front().first;
  int peak_count = 0;
  std::size_t at = 0;
  long bin = bins.front().first;
  while (at < bins.size() && bins[at].first == bin) {
    std::size_t end = at;
    while (end < bins.size() && bins[end].first == bin) ++end;
    const int count = static_cast<int>(end - at);
    if (count < peak_count) break;
    if (count > peak_count) {
      peak_bin = bin;
      peak_count = count;
    }
    at = end;
    ++bin;
  }
  foreground->clear();
  if (peak_count < min_count) return;
  for (const auto& [b, i] : bins) {
    if (b == peak_bin) foreground->push_back(i);
  }
}

// Max-spanning triangle: the two points farthest apart, then the point maximising the sum of
// squared distances to both (PlaneEstimationCalcMaxSpanningTriangle; we do not skip the last point).
std::array<int, 3> MaxSpanningTriangle(const std::vector<Eigen::Vector3d>& points_cam,
                                       const std::vector<int>& set) {
  std::array<int, 3> corner = {set[0], set[1], set[2]};
  double best = -1.0;
  for (std::size_t a = 0; a < set.size(); ++a) {
    for (std::size_t b = a + 1; b < set.size(); ++b) {
      const double d = (points_cam[set[a]] - points_cam[set[b]]).squaredNorm();
      if (d > best) {
        best = d;
        corner[0] = set[a];
        corner[1] = set[b];
      }
    }
  }
  best = -1.0;
  for (const int c : set) {
    if (c == corner[0] || c == corner[1]) continue;
    const double d = (points_cam[c] - points_cam[corner[0]]).squaredNorm() +
                     (points_cam[c] - points_cam[corner[1]]).squaredNorm();
    if (d > best) {
      best = d;
      corner[2] = c;
    }
  }
  return corner;
}

// PlaneEstimationCheckPlanar: every pair of normalised edges must have a cross norm >= threshold.
bool IsWellShaped(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  double threshold) {
  const Eigen::Vector3d e1 = (b - a).normalized();
  const Eigen::Vector3d e2 = (c - b).normalized();
  const Eigen::Vector3d e3 = (a - c).normalized();
  return e1.cross(e2).norm() >= threshold && e2.cross(e3).norm() >= threshold &&
         e3.cross(e1).norm() >= threshold;
}

}  // namespace

std::optional<double> LidarDepthEstimator::ObjectDepth(float u, float v, Scratch* scratch) const {
  const std::vector<int>& box = scratch->box;
  PointsInBox(u, v, options_.roi_width_px, options_.roi_height_px, &scratch->box);
  if (static_cast<int>(box.size()) < options_.min_points) return std::nullopt;
  const std::vector<int>& foreground = scratch->foreground;
  ForegroundPoints(points_cam_, box, options_.histogram_bin_m, options_.histogram_min_count,
                   &scratch->bins, &scratch->foreground);
  if (foreground.size() < 3) return std::nullopt;
  const std::array<int, 3> corner = MaxSpanningTriangle(points_cam_, foreground);
  const Eigen::Vector3d& a = points_cam_[corner[0]];
  const Eigen::Vector3d& b = points_cam_[corner[1]];
  const Eigen::Vector3d& c = points_cam_[corner[2]];
  if (!IsWellShaped(a, b, c, options_.min_triangle_cross_norm)) return std::nullopt;
  const std::optional<Plane> plane = PlaneThrough(a, b, c);
  if (!plane) return std::nullopt;
  const Eigen::Vector3d ray = intrinsics_.Ray(u, v);
  const double n_dot_ray = plane->normal().dot(ray);
  if (std::abs(n_dot_ray) < options_.min_ray_plane_cos * ray.norm()) return std::nullopt;
  // Point on the ray: t * ray with ray.z = 1, so t is the camera z (the depth).
  const double depth_m = -plane->offset() / n_dot_ray;
  if (!PassesDepthChecks(depth_m, foreground)) return std::nullopt;
  return depth_m;
}

std::optional<double> LidarDepthEstimator::GroundDepth(float u, float v, Scratch* scratch) const {
  const std::vector<int>& box = scratch->box;
  PointsInBox(u, v, options_.roi_width_px * options_.ground_roi_width_scale,
              options_.roi_height_px * options_.ground_roi_height_scale, &scratch->box);
  if (static_cast<int>(box.size()) < options_.min_points) return std::nullopt;
  std::vector<Eigen::Vector3d>& points = scratch->points;
  std::vector<double>& weights = scratch->weights;
  points.clear();
  weights.clear();
  for (const int i : box) {
    const double distance = std::abs(ground_plane_velo_->signedDistance(points_velo_[i]));
    if (distance > options_.ground_neighbour_distance_m) return std::nullopt;
    points.push_back(points_cam_[i]);
    weights.push_back(1.0 / std::max(distance, 1e-3));
  }
  // The M-estimator plane of the original. When the box holds (nearly) one scan line its tilt is
  // undetermined: the plane is then the RANSAC plane raised to the median height of the box's
  // points above it (a sidewalk or verge stands a curb above the road the RANSAC plane lies on).
  double flatness = 0.0;
  Plane plane = FitPlane(points, weights, &flatness);
  if (flatness < 0.1) {
    std::vector<double>& heights = scratch->heights;
    heights.clear();
    for (const Eigen::Vector3d& p : points) heights.push_back(ground_plane_cam_.signedDistance(p));
    std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
    plane = ground_plane_cam_;
    plane.offset() -= heights[heights.size() / 2];
  }
  const Eigen::Vector3d ray = intrinsics_.Ray(u, v);
  const double n_dot_ray = plane.normal().dot(ray);
  if (std::abs(n_dot_ray) < 1e-9) return std::nullopt;
  const double depth_m = -plane.offset() / n_dot_ray;
  if (!PassesDepthChecks(depth_m, box)) return std::nullopt;
  return depth_m;
}

bool LidarDepthEstimator::PassesDepthChecks(double depth_m, const std::vector<int>& points) const {
  if (!std::isfinite(depth_m) || depth_m < options_.min_depth_m || depth_m > options_.max_depth_m) {
    return false;
  }
  double z_min = points_cam_[points.front()].z();
  double z_max = z_min;
  for (const int i : points) {
    z_min = std::min(z_min, points_cam_[i].z());
    z_max = std::max(z_max, points_cam_[i].z());
  }
  const double margin = options_.local_band_fraction * (z_max - z_min);
  return depth_m >= z_min - margin && depth_m <= z_max + margin;
}

}  // namespace galimo
