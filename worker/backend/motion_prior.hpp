#pragma once
// The per-frame motion prior (pure, internal): the paper's PnP + epipolar estimator initialised by
// RANSAC PnP, with the 5-point essential-matrix and constant-velocity fallbacks
// (docs/design.md, "Motion prior").

#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "common/sensors.hpp"
#include "worker/backend/backend.hpp"
#include "worker/backend/backend_options.hpp"
#include "worker/backend/optimization.hpp"

namespace galimo::backend {

struct MotionPriorContext {
  Eigen::Isometry3d last_motion = Eigen::Isometry3d::Identity();  // T_prev_prevprev (constant velocity)
  double dt_s = 0.1;                        // time from the previous to the current frame [s]
  std::optional<double> keyframe_speed_mps;  // speed between the two newest KFs, once they exist
  // A PnP or 5-point motion longer than this is implausible and falls through to the next
  // estimator (BackendOptions::max_speed_mps x dt): one bad RANSAC must not end the run [m].
  double max_translation_m = std::numeric_limits<double>::infinity();
  // The same for the rotation angle (BackendOptions::max_rotation_rate_radps x dt) [rad].
  double max_rotation_rad = std::numeric_limits<double>::infinity();
};

struct MotionPriorResult {
  PriorKind kind = PriorKind::kConstantVelocity;
  Eigen::Isometry3d T_cur_prev = Eigen::Isometry3d::Identity();
  int pnp_inliers = 0;
};

// Motion of the camera from the previous to the current frame. Deterministic: the PnP RANSAC draws
// from options.ransac_seed on every call, and OpenCV's 5-point RANSAC starts its own generator
// from a fixed state on every call.
MotionPriorResult EstimateMotionPrior(const std::vector<PriorCorrespondence>& correspondences,
                                      const CameraIntrinsics& intrinsics,
                                      const MotionPriorOptions& options,
                                      const MotionPriorContext& context);

}  // namespace galimo::backend
