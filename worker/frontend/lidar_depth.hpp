#pragma once
// LIDAR depth of an image feature (pure: a scan and calibration in, depths out).
// Follows the original's monolidar_fusion DepthEstimator as configured for KITTI
// with our changes (docs/design.md, "Depth"):
//   1. scan -> camera 0 (T_cam0_velo), pinhole projection, keep z > 0 inside the image; a per-pixel
//      table keeps the first point (cloud order) of each pixel;
//   2. object branch: points in a 6 x 9 px box around the feature (>= 3), foreground = the first
//      local maximum of a 0.3 m histogram of camera z, plane through the max-spanning triangle of
//      the foreground, rejected when any pair of normalised edges has a cross norm < 0.1, viewing
//      ray / plane intersection rejected when |n . r| < 0.1 (grazing), depth kept when in
//      [min_depth_m, max_depth_m] (paper: 30 m) and in the local band z_min - 0.5 (z_max - z_min)
//      .. z_max + 0.5 (z_max - z_min) of the foreground;
//   3. ground fallback: a RANSAC ground plane per scan over every point in the LIDAR z band
//      [-3.5, -1.0] m (seeded; the original subsampled 6000 points unseeded), 0.2 m threshold,
//      normal within 10 deg of LIDAR z, least-squares refinement on its inliers; a 12 x 13.5 px box
//      (>= 3 points), every point within 0.2 m of the plane, a weighted plane fit (weights
//      1 / distance to the RANSAC plane, both in the LIDAR frame: the original mixed frames here;
//      when the box holds one scan line, the RANSAC plane raised to the box's median height),
//      ray intersection, the same depth checks.
// Depth is the camera-0 z of the intersection point [m]. Pixel centres at integers.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/options.hpp"
#include "common/sensors.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo {

struct DepthOptions {
  double roi_width_px = 6.0;                // object box width [px] (half to each side), (0, 100]
  double roi_height_px = 9.0;               // object box height [px], (0, 100]
  int min_points = 3;                       // points a box needs, >= 3
  double histogram_bin_m = 0.3;             // foreground histogram bin width [m], > 0
  int histogram_min_count = 1;              // points the foreground bin needs, >= 1
  double min_triangle_cross_norm = 0.1;     // planarity check on the triangle, [0, 1)
  double min_ray_plane_cos = 0.1;           // grazing check |n . r| >= this, [0, 1)
  double local_band_fraction = 0.5;         // local band half-extension (x z range), >= 0
  double min_depth_m = 0.0;                 // global depth range [m], >= 0
  double max_depth_m = 30.0;                // (paper: 30 m; the released code used 100 m), > min
  bool use_ground_fallback = true;          // try the ground plane when the object branch fails
  double ground_min_z_m = -3.5;             // LIDAR z band of the RANSAC ground points [m]
  double ground_max_z_m = -1.0;             // (> ground_min_z_m)
  double ground_ransac_threshold_m = 0.2;   // RANSAC inlier distance [m], > 0
  int ground_ransac_max_iterations = 600;   // RANSAC iteration cap, >= 1
  double ground_ransac_probability = 0.99;  // adaptive stop: P(one all-inlier sample), (0, 1)
  double ground_max_tilt_deg = 10.0;        // ground normal within this of LIDAR z [deg], (0, 90)
  std::uint64_t ground_ransac_seed = 20180927;  // seed of the galimo::Rng of every scan's RANSAC
  double ground_roi_width_scale = 2.0;      // ground box = object box x these, >= 1
  double ground_roi_height_scale = 1.5;     //
  double ground_neighbour_distance_m = 0.2; // every ground-box point within this of the plane [m]

  static constexpr auto Fields() {
    using O = DepthOptions;
    using options::Field;
    return std::tuple{
        Field{"roi_width_px", &O::roi_width_px, options::LeftOpen(0, 100)},
        Field{"roi_height_px", &O::roi_height_px, options::LeftOpen(0, 100)},
        Field{"min_points", &O::min_points, options::AtLeast(3)},
        Field{"histogram_bin_m", &O::histogram_bin_m, options::Above(0)},
        Field{"histogram_min_count", &O::histogram_min_count, options::AtLeast(1)},
        Field{"min_triangle_cross_norm", &O::min_triangle_cross_norm, options::RightOpen(0, 1)},
        Field{"min_ray_plane_cos", &O::min_ray_plane_cos, options::RightOpen(0, 1)},
        Field{"local_band_fraction", &O::local_band_fraction, options::AtLeast(0)},
        Field{"min_depth_m", &O::min_depth_m, options::AtLeast(0)},
        Field{"max_depth_m", &O::max_depth_m},
        Field{"use_ground_fallback", &O::use_ground_fallback},
        Field{"ground_min_z_m", &O::ground_min_z_m},
        Field{"ground_max_z_m", &O::ground_max_z_m},
        Field{"ground_ransac_threshold_m", &O::ground_ransac_threshold_m, options::Above(0)},
        Field{"ground_ransac_max_iterations", &O::ground_ransac_max_iterations, options::AtLeast(1)},
        Field{"ground_ransac_probability", &O::ground_ransac_probability, options::Open(0, 1)},
        Field{"ground_max_tilt_deg", &O::ground_max_tilt_deg, options::Open(0, 90)},
        Field{"ground_ransac_seed", &O::ground_ransac_seed},
        Field{"ground_roi_width_scale", &O::ground_roi_width_scale, options::AtLeast(1)},
        Field{"ground_roi_height_scale", &O::ground_roi_height_scale, options::AtLeast(1)},
        Field{"ground_neighbour_distance_m", &O::ground_neighbour_distance_m, options::Above(0)},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(max_depth_m > min_depth_m, "max_depth_m", "must be > min_depth_m")
        .Require(ground_max_z_m > ground_min_z_m, "ground_max_z_m", "must be > ground_min_z_m");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// A plane n . p + d = 0 with |n| = 1 (normal(), offset(), signedDistance(p)).
using Plane = Eigen::Hyperplane<double, 3>;

// RANSAC ground plane in the LIDAR frame over every point in the z band, seeded by `seed`.
// Empty when fewer than 3 band points or no sample meets the tilt limit.
std::optional<Plane> EstimateGroundPlane(const std::vector<Eigen::Vector3d>& points_velo,
                                         const DepthOptions& options, std::uint64_t seed);
// The same on points already restricted to the band.
std::optional<Plane> FitGroundPlaneRansac(const std::vector<Eigen::Vector3d>& band_velo,
                                          const DepthOptions& options, std::uint64_t seed);

struct DepthEstimate {
  float depth_m = 0.0f;
  DepthKind kind = DepthKind::kNone;
};

// Depths for the features of one image from the scan of the same frame. SetScan projects the
// scan and fits the ground plane once; Estimate is then cheap, const and thread-safe. An
// estimator can be reused for the next scan (its buffers are kept).
class LidarDepthEstimator {
 public:
  // Preconditions: options.IsValid(), width, height > 0. No scan yet (no depths).
  LidarDepthEstimator(const DepthOptions& options, const Eigen::Isometry3d& T_cam0_velo,
                      const CameraIntrinsics& intrinsics, int width, int height);
  LidarDepthEstimator(const DepthOptions& options, const LidarScan& scan,
                      const Eigen::Isometry3d& T_cam0_velo, const CameraIntrinsics& intrinsics,
                      int width, int height);

  // Replaces the scan (LIDAR frame).
  void SetScan(const LidarScan& scan);

  // Buffers of one estimate; one of them reused over many estimates saves their allocations.
  struct Scratch {
    std::vector<int> box;                         // points in the feature's box
    std::vector<std::pair<long, int>> bins;       // (histogram bin, point) of the box
    std::vector<int> foreground;                  // points in the foreground bin
    std::vector<Eigen::Vector3d> points;          // ground box points, camera-0 frame
    std::vector<double> weights, heights;         // of the ground box points
  };

  DepthEstimate Estimate(float u, float v) const {
    Scratch scratch;
    return Estimate(u, v, &scratch);
  }
  // The same, with the buffers in *scratch (owned by the caller; not shared between threads).
  DepthEstimate Estimate(float u, float v, Scratch* scratch) const;

  const std::optional<Plane>& ground_plane_velo() const { return ground_plane_velo_; }
  int num_projected_points() const { return static_cast<int>(points_cam_.size()); }

 private:
  void Project(const LidarScan& scan);
  void PointsInBox(float u, float v, double width_px, double height_px, std::vector<int>* points) const;
  std::optional<double> ObjectDepth(float u, float v, Scratch* scratch) const;
  std::optional<double> GroundDepth(float u, float v, Scratch* scratch) const;
  bool PassesDepthChecks(double depth_m, const std::vector<int>& points) const;

  DepthOptions options_;
  Eigen::Isometry3d T_cam0_velo_;
  CameraIntrinsics intrinsics_;
  int width_ = 0;
  int height_ = 0;
  std::vector<Eigen::Vector3d> points_cam_;   // projected points, camera-0 frame
  std::vector<Eigen::Vector3d> points_velo_;  // the same points, LIDAR frame
  std::vector<std::int32_t> pixel_point_;     // per pixel (row-major): first point index or -1
  std::vector<std::int32_t> point_pixel_;     // pixel of each projected point (to reset the table)
  std::vector<Eigen::Vector3d> band_velo_;    // scan points in the ground z band
  std::optional<Plane> ground_plane_velo_;
  Plane ground_plane_cam_{Eigen::Vector3d::UnitZ(), 0.0};  // the same plane in the camera-0 frame (valid with ground_plane_velo_)
};

}  // namespace galimo
