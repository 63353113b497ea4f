#include "worker/backend/backend_options.hpp"

#include <cstdio>
#include <initializer_list>

namespace galimo {
namespace {

// Sets *why to "<field> ..." and returns false when the condition does not hold.
bool Check(bool condition, const char* message, std::string* why) {
  if (!condition && why) *why = message;
  return condition;
}

}  // namespace

bool MotionPriorOptions::IsValid(std::string* why) const {
  return Check(min_pnp_points >= 4, "prior.min_pnp_points must be >= 4", why) &&
         Check(min_pnp_inliers >= 4, "prior.min_pnp_inliers must be >= 4", why) &&
         Check(pnp_ransac_threshold_px > 0, "prior.pnp_ransac_threshold_px must be > 0", why) &&
         Check(pnp_ransac_iterations >= 1, "prior.pnp_ransac_iterations must be >= 1", why) &&
         Check(pnp_ransac_confidence > 0 && pnp_ransac_confidence < 1,
               "prior.pnp_ransac_confidence must be in (0, 1)", why) &&
         Check(reprojection_loss_px > 0, "prior.reprojection_loss_px must be > 0", why) &&
         Check(epipolar_loss_px > 0, "prior.epipolar_loss_px must be > 0", why) &&
         Check(epipolar_weight >= 0, "prior.epipolar_weight must be >= 0", why) &&
         Check(max_epipolar_points >= 0, "prior.max_epipolar_points must be >= 0", why) &&
         Check(max_iterations >= 1, "prior.max_iterations must be >= 1", why) &&
         Check(min_refine_depth_points >= 1, "prior.min_refine_depth_points must be >= 1", why) &&
         Check(min_essential_points >= 5, "prior.min_essential_points must be >= 5", why) &&
         Check(essential_min_flow_px >= 0, "prior.essential_min_flow_px must be >= 0", why) &&
         Check(essential_threshold_px > 0, "prior.essential_threshold_px must be > 0", why) &&
         Check(essential_confidence > 0 && essential_confidence < 1,
               "prior.essential_confidence must be in (0, 1)", why) &&
         Check(prior_speed_mps >= 0, "prior.prior_speed_mps must be >= 0", why);
}

bool KeyframeOptions::IsValid(std::string* why) const {
  return Check(min_mean_flow_px >= 0, "keyframes.min_mean_flow_px must be >= 0", why) &&
         Check(critical_rotation_rad > 0, "keyframes.critical_rotation_rad must be > 0", why) &&
         Check(time_between_keyframes_s > 0, "keyframes.time_between_keyframes_s must be > 0", why) &&
         Check(max_window_size >= 3, "keyframes.max_window_size must be >= 3", why) &&
         Check(min_window_size >= 2 && min_window_size <= max_window_size,
               "keyframes.min_window_size must be in [2, max_window_size]", why) &&
         Check(min_connecting_landmarks >= 0, "keyframes.min_connecting_landmarks must be >= 0", why);
}

bool LandmarkOptions::IsValid(std::string* why) const {
  return Check(forced_ground_per_keyframe >= 0, "landmarks.forced_ground_per_keyframe must be >= 0", why) &&
         Check(voxel_x_m > 0 && voxel_y_m > 0 && voxel_z_m > 0, "landmarks.voxel_*_m must be > 0", why) &&
         Check(near_max_m > 0 && far_min_m >= near_max_m,
               "landmarks.near_max_m must be > 0 and <= far_min_m", why) &&
         Check(min_height_m < max_height_m, "landmarks.min_height_m must be < max_height_m", why) &&
         Check(min_triangulation_rays >= 2, "landmarks.min_triangulation_rays must be >= 2", why) &&
         Check(min_triangulation_angle_rad >= 0, "landmarks.min_triangulation_angle_rad must be >= 0", why) &&
         Check(min_cheirality_z_m >= 0.01, "landmarks.min_cheirality_z_m must be >= 0.01", why);
}

bool BundleAdjustmentOptions::IsValid(std::string* why) const {
  return Check(reprojection_loss_px > 0, "ba.reprojection_loss_px must be > 0", why) &&
         Check(depth_loss_m > 0, "ba.depth_loss_m must be > 0", why) &&
         Check(ground_huber_m > 0, "ba.ground_huber_m must be > 0", why) &&
         Check(ground_weight >= 0, "ba.ground_weight must be >= 0", why) &&
         Check(ground_range_m > 0, "ba.ground_range_m must be > 0", why) &&
         Check(camera_height_m > 0, "ba.camera_height_m must be > 0", why) &&
         Check(scale_weight >= 0, "ba.scale_weight must be >= 0", why) &&
         Check(plane_regularization_weight >= 0, "ba.plane_regularization_weight must be >= 0", why) &&
         Check(trimming_rounds >= 0 && trimming_rounds <= 10, "ba.trimming_rounds must be in [0, 10]", why) &&
         Check(trimming_iterations >= 1 && trimming_retry_iterations >= 1,
               "ba.trimming_iterations and ba.trimming_retry_iterations must be >= 1", why) &&
         Check(min_groups_for_trimming >= 1, "ba.min_groups_for_trimming must be >= 1", why) &&
         Check(max_iterations >= 1, "ba.max_iterations must be >= 1", why) &&
         Check(function_tolerance > 0, "ba.function_tolerance must be > 0", why) &&
         Check(num_threads >= 1, "ba.num_threads must be >= 1", why);
}

bool BackendOptions::IsValid(std::string* why) const {
  return prior.IsValid(why) && keyframes.IsValid(why) && landmarks.IsValid(why) &&
         ba.IsValid(why) && Check(max_speed_mps > 0, "max_speed_mps must be > 0", why) &&
         Check(max_rotation_rate_radps > 0, "max_rotation_rate_radps must be > 0", why) &&
         Check(max_constant_velocity_frames >= 1, "max_constant_velocity_frames must be >= 1", why);
}

namespace {

std::string Join(std::initializer_list<double> values) {
  std::string out;
  char buffer[32];
  for (double v : values) {
    std::snprintf(buffer, sizeof buffer, "%.17g,", v);
    out += buffer;
  }
  return out;
}

}  // namespace

std::string BackendOptionsFingerprint(const BackendOptions& o) {
  const MotionPriorOptions& p = o.prior;
  const KeyframeOptions& k = o.keyframes;
  const LandmarkOptions& l = o.landmarks;
  const BundleAdjustmentOptions& b = o.ba;
  return "prior:" +
         Join({double(p.min_pnp_points), double(p.min_pnp_inliers), p.pnp_ransac_threshold_px,
               double(p.pnp_ransac_iterations), p.pnp_ransac_confidence, p.reprojection_loss_px,
               p.epipolar_loss_px, p.epipolar_weight, double(p.max_epipolar_points),
               double(p.max_iterations), double(p.min_refine_depth_points), double(p.min_essential_points), p.essential_min_flow_px,
               p.essential_threshold_px, p.essential_confidence, p.prior_speed_mps,
               double(p.ransac_seed)}) +
         "kf:" +
         Join({k.min_mean_flow_px, k.critical_rotation_rad, k.time_between_keyframes_s,
               double(k.max_window_size), double(k.min_window_size),
               double(k.min_connecting_landmarks)}) +
         "lm:" +
         Join({double(l.forced_ground_per_keyframe), l.voxel_x_m, l.voxel_y_m, l.voxel_z_m,
               l.near_max_m, l.far_min_m, l.min_height_m, l.max_height_m,
               double(l.min_triangulation_rays), l.min_triangulation_angle_rad,
               l.min_cheirality_z_m, double(l.middle_bin_seed)}) +
         "ba:" +
         Join({b.reprojection_loss_px, b.depth_loss_m, b.ground_huber_m, b.ground_weight,
               b.ground_range_m, b.camera_height_m, b.scale_weight, double(b.scale_observed_count),
               double(b.ground_count_no_scale), b.plane_regularization_weight,
               double(b.min_depth_for_free_plane), double(b.trimming_rounds),
               double(b.trimming_iterations), double(b.trimming_retry_iterations),
               double(b.min_landmarks_for_trimming), double(b.min_groups_for_trimming),
               double(b.max_iterations), b.function_tolerance, double(b.num_threads)}) +
         "run:" +
         Join({double(o.apply_rosif_clamps), o.max_speed_mps, double(o.max_constant_velocity_frames),
               o.max_rotation_rate_radps});
}

}  // namespace galimo
