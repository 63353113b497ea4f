#pragma once
// Options of the LIMO backend stages (pure). Defaults are the original's 2018 launch values
// (docs/design.md, "Launch values") and its hard-coded constants; the five tuned
// values are NOT here: they come only from galimo::LimoParams (common/params/limo_params.hpp).
//
// Frames: everything is expressed in camera-0 coordinates (x right, y down, z forward). The
// original worked in a vehicle frame (x forward, z up) 0.31 m above the road; where a constant
// of the original refers to an axis of that frame, the comment says which camera axis we use.

#include <cstdint>
#include <string>

#include "common/enum_names.hpp"
#include "common/options.hpp"

namespace galimo {

// The paper's frame-to-frame motion estimator (docs/design.md, "Motion prior").
struct MotionPriorOptions {
  int min_pnp_points = 8;              // features with depth needed to try PnP, [4, inf)
  int min_pnp_inliers = 6;             // RANSAC PnP inliers needed to accept it, [4, inf)
  double pnp_ransac_threshold_px = 2.0;  // RANSAC inlier threshold [px], (0, inf)
  // RANSAC iteration cap (no time limit), [1, inf). RANSAC stops adaptively at the confidence
  // below, so the cap only binds at low inlier ratios, as on the highway (1/3 inliers: 5-point
  // samples would need ~1680 draws at 0.999); OpenCV's default of 100 often gave a wrong motion.
  int pnp_ransac_iterations = 1000;
  double pnp_ransac_confidence = 0.999;  // RANSAC confidence, (0, 1)
  double reprojection_loss_px = 1.6;   // Cauchy scale of reprojection errors [px] (paper eq. 1-2; the BA's value)
  double epipolar_loss_px = 1.6;       // Cauchy scale of Sampson epipolar errors [px] (paper eq. 3)
  double epipolar_weight = 1.0;        // loss weight of each epipolar residual, [0, inf)
  int max_epipolar_points = 1000;      // cap on epipolar residuals per frame (evenly strided), [0, inf)
  int max_iterations = 20;             // LM iterations of the refinement (Ceres counts), [1, inf)
  int min_refine_depth_points = 3;     // 5-point fallback: length from, and refinement with, this many depth features, [1, inf)
  int min_essential_points = 8;        // correspondences needed for the 5-point fallback, [5, inf)
  // Below this mean flow the 5-point fallback gives zero motion, as the original (docs/design.md,
  // "Motion prior") [px].
  double essential_min_flow_px = 5.0;
  double essential_threshold_px = 2.0;   // RANSAC threshold of findEssentialMat [px] (original)
  double essential_confidence = 0.999;   // RANSAC confidence of findEssentialMat (original)
  double prior_speed_mps = 5.0;        // speed of the 5-point fallback before two keyframes exist [m/s] (launch 5)
  std::uint64_t ransac_seed = 0x5eed;  // seed of the PnP RANSAC's samples, the same on every call

  static constexpr auto Fields() {
    using O = MotionPriorOptions;
    using options::Field;
    return std::tuple{
        Field{"min_pnp_points", &O::min_pnp_points, options::AtLeast(4)},
        Field{"min_pnp_inliers", &O::min_pnp_inliers, options::AtLeast(4)},
        Field{"pnp_ransac_threshold_px", &O::pnp_ransac_threshold_px, options::Above(0)},
        Field{"pnp_ransac_iterations", &O::pnp_ransac_iterations, options::AtLeast(1)},
        Field{"pnp_ransac_confidence", &O::pnp_ransac_confidence, options::Open(0, 1)},
        Field{"reprojection_loss_px", &O::reprojection_loss_px, options::Above(0)},
        Field{"epipolar_loss_px", &O::epipolar_loss_px, options::Above(0)},
        Field{"epipolar_weight", &O::epipolar_weight, options::AtLeast(0)},
        Field{"max_epipolar_points", &O::max_epipolar_points, options::AtLeast(0)},
        Field{"max_iterations", &O::max_iterations, options::AtLeast(1)},
        Field{"min_refine_depth_points", &O::min_refine_depth_points, options::AtLeast(1)},
        Field{"min_essential_points", &O::min_essential_points, options::AtLeast(5)},
        Field{"essential_min_flow_px", &O::essential_min_flow_px, options::AtLeast(0)},
        Field{"essential_threshold_px", &O::essential_threshold_px, options::Above(0)},
        Field{"essential_confidence", &O::essential_confidence, options::Open(0, 1)},
        Field{"prior_speed_mps", &O::prior_speed_mps, options::AtLeast(0)},
        Field{"ransac_seed", &O::ransac_seed},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// Keyframe selection and the sliding window (docs/design.md, "Keyframes and the window").
struct KeyframeOptions {
  double min_mean_flow_px = 5.0;             // "min_median_flow": mean flow vs the last KF must exceed this [px]
  double critical_rotation_rad = 0.03;       // rotation vs the last KF that makes a KF [rad]
  double time_between_keyframes_s = 0.3;     // time since the last KF that makes a KF [s]; BA period x 0.98
  int max_window_size = 12;                  // "max_size_optimization_window": most active KFs, [3, inf)
  int min_window_size = 3;                   // the newest (min - 1) KFs always stay active, [2, max]
  int min_connecting_landmarks = 18;         // an active KF shares MORE than this many landmarks with the newest, [0, inf)

  static constexpr auto Fields() {
    using O = KeyframeOptions;
    using options::Field;
    return std::tuple{
        Field{"min_mean_flow_px", &O::min_mean_flow_px, options::AtLeast(0)},
        Field{"critical_rotation_rad", &O::critical_rotation_rad, options::Above(0)},
        Field{"time_between_keyframes_s", &O::time_between_keyframes_s, options::Above(0)},
        Field{"max_window_size", &O::max_window_size, options::AtLeast(3)},
        Field{"min_window_size", &O::min_window_size, options::AtLeast(2)},
        Field{"min_connecting_landmarks", &O::min_connecting_landmarks, options::AtLeast(0)},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// Landmark creation and selection (docs/design.md, "Keyframes and the window" and "Landmark
// selection").
struct LandmarkOptions {
  int forced_ground_per_keyframe = 50;  // "AddDepth": nearest ground landmarks kept per active KF, [0, inf)
  double voxel_x_m = 0.5;               // voxel edge along camera x [m] (vehicle y)
  double voxel_y_m = 0.3;               // voxel edge along camera y [m] (vehicle z, vertical)
  double voxel_z_m = 0.5;               // voxel edge along camera z [m] (vehicle x)
  double near_max_m = 15.0;             // "roi_middle": near bin is <= this far from the KF path [m]
  double far_min_m = 40.0;              // "roi_far": far bin is beyond this distance from the KF path [m]
  double min_height_m = -20.0;          // candidates' height (-y in the newest KF) must be in [min, max] [m]
  double max_height_m = 100.0;
  int min_triangulation_rays = 2;       // rays (active KFs) needed to triangulate a landmark without depth, [2, inf)
  // Our guard (the original has none): the rays of the oldest and the newest active KF that see
  // the landmark must differ by more than this [rad], [0, inf).
  double min_triangulation_angle_rad = 0.002;
  double min_cheirality_z_m = 0.01;     // camera z a selected landmark needs in every active KF [m] (reprojection validity)
  std::uint64_t middle_bin_seed = 0x11110;  // seed of the middle-bin draw; mixed with the KF index

  static constexpr auto Fields() {
    using O = LandmarkOptions;
    using options::Field;
    return std::tuple{
        Field{"forced_ground_per_keyframe", &O::forced_ground_per_keyframe, options::AtLeast(0)},
        Field{"voxel_x_m", &O::voxel_x_m, options::Above(0)},
        Field{"voxel_y_m", &O::voxel_y_m, options::Above(0)},
        Field{"voxel_z_m", &O::voxel_z_m, options::Above(0)},
        Field{"near_max_m", &O::near_max_m, options::Above(0)},
        Field{"far_min_m", &O::far_min_m},
        Field{"min_height_m", &O::min_height_m},
        Field{"max_height_m", &O::max_height_m},
        Field{"min_triangulation_rays", &O::min_triangulation_rays, options::AtLeast(2)},
        Field{"min_triangulation_angle_rad", &O::min_triangulation_angle_rad, options::AtLeast(0)},
        Field{"min_cheirality_z_m", &O::min_cheirality_z_m, options::AtLeast(0.01)},
        Field{"middle_bin_seed", &O::middle_bin_seed},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// Residuals, regularisers and the solver of the window bundle adjustment (docs/design.md, "Bundle
// adjustment and trimming").
struct BundleAdjustmentOptions {
  double reprojection_loss_px = 1.6;      // "robust_loss_reprojection_thres": Cauchy scale [px]
  double depth_loss_m = 0.16;             // "robust_loss_depth_thres": Cauchy scale [m]
  double ground_huber_m = 0.1;            // Huber scale of the ground-plane height residual [m]
  double ground_weight = 10.0;            // ground residual weight at distance 0, falling linearly ...
  double ground_range_m = 25.0;           // ... to 0 at this KF distance [m]
  double camera_height_m = 1.65;          // initial plane distance of every KF (KITTI camera 0; original 0.31 for its vehicle frame)
  double scale_weight = 1000.0;           // scale term: this / (n_depth + n_gp), or this when scale is unobserved
  int scale_observed_count = 10;          // n_depth or n_gp above this means scale is observed
  int ground_count_no_scale = 30;         // with at least this many gp residuals, no scale term
  double plane_regularization_weight = 10.0;  // addGroundplaneRegularization weight (x3 normal, x1 distance, x2 motion, x1 up)
  int min_depth_for_free_plane = 10;      // fewer depth residuals: plane distances held constant
  int trimming_rounds = 1;                // "outlier_rejection_num_iterations", [0, 10]
  int trimming_iterations = 2;            // LM iterations per trimming round (6 if the cost did not drop)
  int trimming_retry_iterations = 6;
  int min_landmarks_for_trimming = 100;   // trim only if MORE landmarks are selected
  int min_groups_for_trimming = 30;       // trim a residual type only if it has at least this many landmarks
  int max_iterations = 100;               // iterations of the final solve (no time limit)
  double function_tolerance = 1e-4;       // function tolerance of every solve (our stop rule in place of the original's 0.4 s wall-clock limit; Ceres default 1e-6)

  static constexpr auto Fields() {
    using O = BundleAdjustmentOptions;
    using options::Field;
    return std::tuple{
        Field{"reprojection_loss_px", &O::reprojection_loss_px, options::Above(0)},
        Field{"depth_loss_m", &O::depth_loss_m, options::Above(0)},
        Field{"ground_huber_m", &O::ground_huber_m, options::Above(0)},
        Field{"ground_weight", &O::ground_weight, options::AtLeast(0)},
        Field{"ground_range_m", &O::ground_range_m, options::Above(0)},
        Field{"camera_height_m", &O::camera_height_m, options::Above(0)},
        Field{"scale_weight", &O::scale_weight, options::AtLeast(0)},
        Field{"scale_observed_count", &O::scale_observed_count},
        Field{"ground_count_no_scale", &O::ground_count_no_scale},
        Field{"plane_regularization_weight", &O::plane_regularization_weight, options::AtLeast(0)},
        Field{"min_depth_for_free_plane", &O::min_depth_for_free_plane},
        Field{"trimming_rounds", &O::trimming_rounds, options::Closed(0, 10)},
        Field{"trimming_iterations", &O::trimming_iterations, options::AtLeast(1)},
        Field{"trimming_retry_iterations", &O::trimming_retry_iterations, options::AtLeast(1)},
        Field{"min_landmarks_for_trimming", &O::min_landmarks_for_trimming},
        Field{"min_groups_for_trimming", &O::min_groups_for_trimming, options::AtLeast(1)},
        Field{"max_iterations", &O::max_iterations, options::AtLeast(1)},
        Field{"function_tolerance", &O::function_tolerance, options::Above(0)},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

enum class PoseOutput {
  kOnline,   // what the original wrote: each KF as optimised when newest, other frames their prior
  kRefined,  // final optimised KF poses, in-between frames re-chained on their online motion
};
inline constexpr EnumName<PoseOutput> kPoseOutputNames[] = {{PoseOutput::kOnline, "online"},
                                                           {PoseOutput::kRefined, "refined"}};

struct BackendOptions {
  MotionPriorOptions prior;
  KeyframeOptions keyframes;
  LandmarkOptions landmarks;
  BundleAdjustmentOptions ba;
  // LIMO's own clamps of the tuned values (MonoLidar.rosif, docs/design.md, "The five parameters
  // and the chromosome"): bins to [10, 5000], quantile to [0.01, 1]. The original applied them to
  // everything the GA sent, so a decoded 0 landmarks means 10 there; set false to run the raw
  // values.
  bool apply_rosif_clamps = true;
  // A frame whose motion exceeds this speed is a divergence (the run stops estimating) [m/s].
  double max_speed_mps = 80.0;
  // A PnP or 5-point motion that turns faster than this is implausible and the next estimator
  // is tried [rad/s], (0, inf). A car turns at most about 0.6 rad/s (a 90 degree corner in 2.5
  // s); 1 rad/s is 5.7 degrees per KITTI frame. On the generated highway a few wrong PnP
  // rotations of 8-180 degrees per frame got through without it (t_err 48 % instead of 1.7 %).
  double max_rotation_rate_radps = 1.0;
  // More than this many consecutive constant-velocity priors mean tracking is lost for good,
  // [1, inf).
  int max_constant_velocity_frames = 30;

  static constexpr auto Fields() {
    using O = BackendOptions;
    using options::Field;
    return std::tuple{
        Field{"prior", &O::prior},
        Field{"keyframes", &O::keyframes},
        Field{"landmarks", &O::landmarks},
        Field{"ba", &O::ba},
        Field{"apply_rosif_clamps", &O::apply_rosif_clamps},
        Field{"max_speed_mps", &O::max_speed_mps, options::Above(0)},
        Field{"max_rotation_rate_radps", &O::max_rotation_rate_radps, options::Above(0)},
        Field{"max_constant_velocity_frames", &O::max_constant_velocity_frames, options::AtLeast(1)},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// Every field of the options as text (exact values): equal strings <=> equal options.
inline std::string BackendOptionsFingerprint(const BackendOptions& options) {
  return options::Fingerprint(options);
}

}  // namespace galimo
