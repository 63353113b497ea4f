// The backend driver: per frame prior -> keyframe decision -> landmark creation -> (timed) window
// solve -> output (docs/design.md, "The pipeline, stage by stage").
//
// Where the original is silent or we deviate on purpose (docs/design.md, "The pipeline, stage by
// stage") (each is also commented at its code):
//  - Everything lives in camera-0 coordinates; the ground plane is n . p_cam + d with n up (-y),
//    d starting at the KITTI camera height 1.65 m, and a new KF inherits the newest KF's plane.
//  - Prior: the paper's estimator between consecutive frames (not vs the last KF); RANSAC PnP
//    (EPnP kernel, 2 px) gives the inliers whose reprojection errors enter the refinement;
//    epipolar errors are Sampson distances in px (capped at 1000 evenly strided features);
//    semantic outliers are left out; there is no pose-only BA (that was the public Limo2 prior).
//  - Window solve: triggered as in the original (> 2 KFs and 0.98 x 0.3 s since the last solve);
//    the newest (min_window - 1) KFs always stay active; a landmark with one active view and no
//    depth is left out of the problem (unconstrained along its ray).
//  - Triangulation also needs 0.002 rad of parallax and the point in front of every ray.
//  - Voxel representative = the oldest id; it is binned near / middle by its own distance to the
//    KF path; the [-20, 100] m window applies to the height (-y) in the newest KF.
//  - Stop rule: function tolerance 1e-4 and iteration caps, no wall-clock limit.
//  - A frame with no track in common with the last KF is not "standstill" (it may become a KF).
//  - Divergence: a non-finite pose, a motion above 80 m/s, or more than 30 constant-velocity
//    priors in a row.

#include "worker/backend/backend.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "worker/backend/landmark_selection.hpp"
#include "worker/backend/motion_prior.hpp"
#include "worker/backend/optimization.hpp"
#include "worker/backend/window_state.hpp"

namespace galimo {


LimoParams ClampLikeLimo(const LimoParams& params, const BackendOptions& options) {
  if (!options.apply_rosif_clamps) return params;
  LimoParams clamped = params;
  clamped.outlier_rejection_quantile = std::clamp(params.outlier_rejection_quantile, 0.01, 1.0);
  for (int* bin : {&clamped.max_number_landmarks_near_bin, &clamped.max_number_landmarks_middle_bin,
                   &clamped.max_number_landmarks_far_bin}) {
    *bin = std::clamp(*bin, 10, 5000);
  }
  clamped.shrubbery_weight = std::clamp(params.shrubbery_weight, 0.0, 1.0);
  return clamped;
}

namespace backend {
namespace {

Status ValidateInput(const FrontendSequence& tracks) {
  if (tracks.frames.empty()) return Status::Error("sequence " + tracks.sequence + " has no frames");
  const CameraIntrinsics& k = tracks.intrinsics;
  if (!(k.fx > 0 && k.fy > 0 && std::isfinite(k.cx) && std::isfinite(k.cy))) {
    return Status::Error("sequence " + tracks.sequence + ": invalid intrinsics (fx, fy must be > 0)");
  }
  for (std::size_t f = 0; f < tracks.frames.size(); ++f) {
    const auto& obs = tracks.frames[f].observations;
    const std::string where = "sequence " + tracks.sequence + " frame " + std::to_string(f);
    if (f > 0 && !(tracks.frames[f].time_s > tracks.frames[f - 1].time_s)) {
      return Status::Error(where + ": time_s does not increase");
    }
    for (std::size_t i = 0; i < obs.size(); ++i) {
      if (i > 0 && obs[i].track_id <= obs[i - 1].track_id) {
        return Status::Error(where + ": observations not sorted by unique track_id");
      }
      if (!std::isfinite(obs[i].u) || !std::isfinite(obs[i].v) || !std::isfinite(obs[i].depth_m) ||
          obs[i].depth_m < 0.0f) {
        return Status::Error(where + ": non-finite u/v or invalid depth_m of track " +
                             std::to_string(obs[i].track_id));
      }
    }
  }
  return Status::Ok();
}

// Calls f(a, b) for every track present in both sorted observation lists.
template <class F>
void ForCommonTracks(const std::vector<TrackObservation>& a, const std::vector<TrackObservation>& b,
                     F&& f) {
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (i->track_id < j->track_id) {
      ++i;
    } else if (j->track_id < i->track_id) {
      ++j;
    } else {
      f(*i++, *j++);
    }
  }
}

double RotationAngle(const Eigen::Isometry3d& T) {
  return Eigen::AngleAxisd(T.linear()).angle();
}

class BackendRun {
 public:
  BackendRun(const FrontendSequence& tracks, const LimoParams& params, const BackendOptions& options)
      : tracks_(tracks), params_(ClampLikeLimo(params, options)), options_(options) {}

  BackendResult Run(const std::function<bool(int frame)>& keep_going) {
    const int n = static_cast<int>(tracks_.frames.size());
    T_cam_world_.assign(n, Eigen::Isometry3d::Identity());
    PushKeyframe(0);
    for (int k = 1; k < n && result_.status == BackendStatus::kOk; ++k) {
      if (keep_going && !keep_going(k)) {
        result_.status = BackendStatus::kStopped;
        result_.message = "before frame " + std::to_string(k) + " of " + std::to_string(n);
        return std::move(result_);
      }
      ProcessFrame(k);
    }
    FinishPoses();
    return std::move(result_);
  }

 private:
  // One frame: the algorithm of docs/design.md, "Keyframes and the window".
  void ProcessFrame(int k) {
    const MotionPriorResult prior = EstimatePrior(k);
    ++result_.prior_kinds[static_cast<int>(prior.kind)];
    T_cur_lastkf_ = prior.T_cur_prev * T_cur_lastkf_;
    T_cam_world_[k] = T_cur_lastkf_ * keyframes_.back().T_cam_world();
    if (!CheckPlausible(k, prior.kind)) return;
    if (IsKeyframe(k)) PushKeyframe(k);
    if (keyframes_.size() > 2 && tracks_.frames[k].time_s - last_solve_time_s_ >
                                     0.98 * options_.keyframes.time_between_keyframes_s) {
      SolveWindow(k);
    }
    // Non-KF frames are their prior re-chained on the (possibly just optimised) newest KF.
    T_cam_world_[k] = T_cur_lastkf_ * keyframes_.back().T_cam_world();
    if (!T_cam_world_[k].matrix().allFinite()) Diverge(k, "non-finite pose after the window solve");
    last_motion_ = T_cam_world_[k] * T_cam_world_[k - 1].inverse();
  }

  MotionPriorResult EstimatePrior(int k) const {
    std::vector<PriorCorrespondence> correspondences;
    // Semantic outliers (moving classes, sky) carry no ego-motion (the original's prior excludes
    // 23..26; docs/design.md, "Motion prior").
    ForCommonTracks(tracks_.frames[k - 1].observations, tracks_.frames[k].observations,
                    [&](const TrackObservation& prev, const TrackObservation& cur) {
                      if (IsOutlierLabel(cur.label)) return;
                      const double depth = prev.depth_kind == DepthKind::kNone ? 0.0 : prev.depth_m;
                      correspondences.push_back({{prev.u, prev.v}, {cur.u, cur.v}, depth});
                    });
    MotionPriorContext context;
    context.last_motion = last_motion_;
    context.dt_s = tracks_.frames[k].time_s - tracks_.frames[k - 1].time_s;
    context.keyframe_speed_mps = KeyframeSpeed();
    context.max_translation_m = options_.max_speed_mps * context.dt_s;
    context.max_rotation_rad = options_.max_rotation_rate_radps * context.dt_s;
    return EstimateMotionPrior(correspondences, tracks_.intrinsics, options_.prior, context);
  }

  std::optional<double> KeyframeSpeed() const {
    if (keyframes_.size() < 2) return std::nullopt;
    const Keyframe& a = keyframes_[keyframes_.size() - 2];
    const Keyframe& b = keyframes_.back();
    return (b.position_world() - a.position_world()).norm() / (b.time_s - a.time_s);
  }

  bool CheckPlausible(int k, PriorKind kind) {
    consecutive_constant_velocity_ = kind == PriorKind::kConstantVelocity ? consecutive_constant_velocity_ + 1 : 0;
    const double dt = tracks_.frames[k].time_s - tracks_.frames[k - 1].time_s;
    const Eigen::Isometry3d motion = T_cam_world_[k] * T_cam_world_[k - 1].inverse();
    if (!T_cam_world_[k].matrix().allFinite()) return Diverge(k, "non-finite motion prior");
    if (motion.translation().norm() > options_.max_speed_mps * dt) {
      return Diverge(k, "motion faster than max_speed_mps");
    }
    if (consecutive_constant_velocity_ > options_.max_constant_velocity_frames) {
      return Diverge(k, "tracking lost (too many constant-velocity priors in a row)");
    }
    return true;
  }

  bool Diverge(int k, const std::string& why) {
    result_.status = BackendStatus::kDiverged;
    result_.message = "sequence " + tracks_.sequence + " frame " + std::to_string(k) + ": " + why;
    diverged_at_ = k;
    return false;
  }

  // KF <=> not rejected (mean flow > 5 px vs the last KF) and (rotation > 0.03 rad or dt > 0.3 s).
  bool IsKeyframe(int k) const {
    const Keyframe& last = keyframes_.back();
    double flow = 0.0;
    int common = 0;
    ForCommonTracks(last.observations, tracks_.frames[k].observations,
                    [&](const TrackObservation& a, const TrackObservation& b) {
                      flow += std::hypot(a.u - b.u, a.v - b.v);
                      ++common;
                    });
    // No common track at all: the scene was replaced, which is anything but standstill.
    if (common > 0 && flow / common <= options_.keyframes.min_mean_flow_px) return false;
    const double rotation = RotationAngle(T_cam_world_[k] * last.T_cam_world().inverse());
    const double dt = tracks_.frames[k].time_s - last.time_s;
    return rotation > options_.keyframes.critical_rotation_rad ||
           dt > options_.keyframes.time_between_keyframes_s;
  }

  void PushKeyframe(int k) {
    Keyframe kf;
    kf.frame = k;
    kf.time_s = tracks_.frames[k].time_s;
    kf.SetPose(T_cam_world_[k]);
    // Our choice: a new KF starts from the newest KF's plane (the original restarts every KF at
    // height_over_ground); the first KF starts at the camera height.
    kf.plane_distance = options_.ba.camera_height_m;
    if (!keyframes_.empty()) {
      kf.plane_normal = keyframes_.back().plane_normal;
      kf.plane_distance = keyframes_.back().plane_distance;
    }
    kf.observations = tracks_.frames[k].observations;
    keyframes_.push_back(std::move(kf));
    active_.push_back(static_cast<int>(keyframes_.size()) - 1);
    result_.keyframes.push_back(k);
    T_cur_lastkf_ = Eigen::Isometry3d::Identity();
    AddLandmarks(static_cast<int>(keyframes_.size()) - 1);
  }

  // Original push(): existing landmarks get the new measurement; new ones come from this KF's
  // depth, else from triangulation over the active KFs.
  void AddLandmarks(int kf_index) {
    const Keyframe& kf = keyframes_[kf_index];
    const Eigen::Isometry3d T_world_cam = kf.T_cam_world().inverse();
    const CameraIntrinsics& c = tracks_.intrinsics;
    for (const TrackObservation& obs : kf.observations) {
      auto it = landmarks_.find(obs.track_id);
      if (it != landmarks_.end()) {
        it->second.keyframes.push_back(kf_index);
        continue;
      }
      Eigen::Vector3d p_world;
      if (obs.depth_kind != DepthKind::kNone && obs.depth_m > 0.0f) {
        p_world = T_world_cam * c.BackProject(obs.u, obs.v, obs.depth_m);
      } else if (!Triangulate(obs.track_id, &p_world)) {
        continue;
      }
      Landmark l;
      l.id = obs.track_id;
      l.p_world = {p_world.x(), p_world.y(), p_world.z()};
      for (int a : active_) {
        if (keyframes_[a].Find(obs.track_id)) l.keyframes.push_back(a);
      }
      landmarks_.emplace(l.id, std::move(l));
    }
  }

  // Linear ray intersection sum(I - r r^T) p = sum(I - r r^T) c over the active KFs (original
  // triangulator.hpp), plus our guards: enough parallax and in front of every ray's camera.
  bool Triangulate(std::uint64_t id, Eigen::Vector3d* p_world) const {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> rays;  // (center, direction)
    const CameraIntrinsics& c = tracks_.intrinsics;
    for (int a : active_) {
      const TrackObservation* obs = keyframes_[a].Find(id);
      if (!obs) continue;
      const Eigen::Isometry3d T_world_cam = keyframes_[a].T_cam_world().inverse();
      const Eigen::Vector3d r = (T_world_cam.linear() * c.Ray(obs->u, obs->v)).normalized();
      const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - r * r.transpose();
      A += P;
      b += P * T_world_cam.translation();
      rays.emplace_back(T_world_cam.translation(), r);
    }
    if (static_cast<int>(rays.size()) < options_.landmarks.min_triangulation_rays) return false;
    const double cos_max = std::cos(options_.landmarks.min_triangulation_angle_rad);
    if (rays.front().second.dot(rays.back().second) > cos_max) return false;
    *p_world = A.ldlt().solve(b);
    if (!p_world->allFinite()) return false;
    for (const auto& [center, direction] : rays) {
      if ((*p_world - center).dot(direction) <= options_.landmarks.min_cheirality_z_m) return false;
    }
    return true;
  }

  // docs/design.md, "Keyframes and the window": deactivate, update labels, select, solve.
  void SolveWindow(int k) {
    last_solve_time_s_ = tracks_.frames[k].time_s;
    UpdateWindow();
    UpdateLabels(k);
    BinLimits limits{params_.max_number_landmarks_near_bin, params_.max_number_landmarks_middle_bin,
                     params_.max_number_landmarks_far_bin};
    WindowInput input;
    input.active = active_;
    input.selected = SelectLandmarks(keyframes_, active_, landmarks_, limits, options_.landmarks,
                                     active_.back());
    input.shrubbery_weight = params_.shrubbery_weight;
    input.quantile = params_.outlier_rejection_quantile;
    input.intrinsics = tracks_.intrinsics;
    const WindowSummary summary = backend::SolveWindow(input, options_.ba, keyframes_, landmarks_);
    ++result_.bundle_adjustments;
    result_.ba_iterations += summary.iterations;
    result_.selected_landmarks += static_cast<long>(input.selected.size());
    result_.trimmed_landmarks += summary.trimmed_landmarks;
  }

  // Original deactivateKeyframes(18, 3, 12): walking from the newest KF (index 0), index >= 12
  // is inactive, index < min_window - 1 active, otherwise active iff it shares > 18 landmarks
  // with the newest KF. Inactive KFs never come back; landmarks seen by no active KF are dropped.
  void UpdateWindow() {
    const Keyframe& newest = keyframes_[active_.back()];
    std::vector<int> still_active;
    const int size = static_cast<int>(active_.size());
    for (int index = 0; index < size; ++index) {
      const int kf = active_[size - 1 - index];
      if (index >= options_.keyframes.max_window_size) continue;
      int shared = 0;
      if (index >= options_.keyframes.min_window_size - 1) {
        ForCommonTracks(keyframes_[kf].observations, newest.observations,
                        [&](const TrackObservation& a, const TrackObservation&) {
                          shared += landmarks_.count(a.track_id) > 0;
                        });
      }
      if (index < options_.keyframes.min_window_size - 1 ||
          shared > options_.keyframes.min_connecting_landmarks) {
        still_active.push_back(kf);
      }
    }
    std::reverse(still_active.begin(), still_active.end());
    for (int kf : active_) {
      if (!std::binary_search(still_active.begin(), still_active.end(), kf)) keyframes_[kf].active = false;
    }
    active_ = std::move(still_active);
    DropUnobservedLandmarks();
  }

  void DropUnobservedLandmarks() {
    for (auto it = landmarks_.begin(); it != landmarks_.end();) {
      auto& kfs = it->second.keyframes;
      kfs.erase(std::remove_if(kfs.begin(), kfs.end(), [&](int kf) { return !keyframes_[kf].active; }),
                kfs.end());
      it = kfs.empty() ? landmarks_.erase(it) : std::next(it);
    }
  }

  // Original updateLabels with the current frame's tracks: outlier and shrubbery flags are
  // sticky, the ground flag follows the newest label.
  void UpdateLabels(int k) {
    for (const TrackObservation& obs : tracks_.frames[k].observations) {
      auto it = landmarks_.find(obs.track_id);
      if (it == landmarks_.end()) continue;
      Landmark& l = it->second;
      l.outlier = l.outlier || IsOutlierLabel(obs.label);
      l.shrubbery = l.shrubbery || IsShrubberyLabel(obs.label);
      l.ground = IsGroundLabel(obs.label);
    }
  }

  void FinishPoses() {
    const int n = static_cast<int>(tracks_.frames.size());
    if (diverged_at_ >= 0) {
      // A diverged run still has N poses: the last good pose is repeated.
      for (int k = diverged_at_; k < n; ++k) T_cam_world_[k] = T_cam_world_[std::max(diverged_at_ - 1, 0)];
    }
    result_.online_poses.resize(n);
    for (int k = 0; k < n; ++k) result_.online_poses[k] = T_cam_world_[k].inverse();
    // Refined: final KF poses, in-between frames re-chained on their online motion from the KF.
    result_.refined_poses.resize(n);
    std::size_t kf = 0;
    for (int k = 0; k < n; ++k) {
      while (kf + 1 < keyframes_.size() && keyframes_[kf + 1].frame <= k &&
             (diverged_at_ < 0 || keyframes_[kf + 1].frame < diverged_at_)) {
        ++kf;
      }
      const Eigen::Isometry3d T_world_kf = keyframes_[kf].T_cam_world().inverse();
      const Eigen::Isometry3d T_kf_cam = T_cam_world_[keyframes_[kf].frame] * result_.online_poses[k];
      result_.refined_poses[k] = T_world_kf * T_kf_cam;
    }
  }

  const FrontendSequence& tracks_;
  const LimoParams params_;
  const BackendOptions& options_;
  BackendResult result_ = OkResult();
  static BackendResult OkResult() {
    BackendResult r;
    r.status = BackendStatus::kOk;
    return r;
  }
  std::vector<Keyframe> keyframes_;
  std::vector<int> active_;  // active KF indices, ascending (oldest first)
  LandmarkMap landmarks_;
  std::vector<Eigen::Isometry3d> T_cam_world_;  // per frame: the online estimate
  Eigen::Isometry3d T_cur_lastkf_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d last_motion_ = Eigen::Isometry3d::Identity();
  double last_solve_time_s_ = -1e300;
  int consecutive_constant_velocity_ = 0;
  int diverged_at_ = -1;
};

}  // namespace
}  // namespace backend

BackendResult RunBackend(const FrontendSequence& tracks, const LimoParams& params,
                         const BackendOptions& options,
                         const std::function<bool(int frame)>& keep_going) {
  BackendResult result;
  std::string why;
  if (!options.IsValid(&why)) {
    result.message = "invalid backend options: " + why;
    return result;
  }
  if (Status s = ValidateParams(params); !s.ok()) {
    result.message = "invalid parameters: " + s.message();
    return result;
  }
  if (Status s = backend::ValidateInput(tracks); !s.ok()) {
    result.message = s.message();
    return result;
  }
  return backend::BackendRun(tracks, params, options).Run(keep_going);
}

}  // namespace galimo
