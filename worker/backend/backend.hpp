#pragma once
// The LIMO backend (pure): per frame a motion prior (the paper's PnP + epipolar estimator), then
// keyframe selection, landmark selection and a trimmed window bundle adjustment, driven by the
// five tuned parameters. FrontendSequence in, one pose per frame out. No files, clocks or logging.
//
// Poses are KITTI poses T_cam0_cami (common/geometry.hpp), frame 0 = identity.

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "common/enum_names.hpp"
#include "common/geometry.hpp"
#include "common/params/limo_params.hpp"
#include "worker/backend/backend_options.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo {

enum class BackendStatus {
  kOk,
  kDiverged,    // non-finite or implausible pose; the remaining frames repeat the last good pose
  kBadInput,    // empty sequence, invalid options or parameters (no poses)
  kStopped,     // the caller asked it to stop (keep_going returned false); poses are incomplete
};

inline constexpr EnumName<BackendStatus> kBackendStatusNames[] = {
    {BackendStatus::kOk, "ok"}, {BackendStatus::kDiverged, "diverged"},
    {BackendStatus::kBadInput, "bad_input"}, {BackendStatus::kStopped, "stopped"}};
inline std::string_view ToString(BackendStatus status) { return NameOf(kBackendStatusNames, status); }

// Which estimator produced a frame's motion prior.
enum class PriorKind : int {
  kPnpEpipolar = 0,     // RANSAC PnP, refined with reprojection + epipolar errors (normal case)
  kEssential = 1,       // fallback 1: 5-point essential matrix, length from depth features or the KF speed
  kConstantVelocity = 2,  // fallback 2: the previous frame's motion repeated
};
inline constexpr int kNumPriorKinds = 3;

struct BackendResult {
  BackendStatus status = BackendStatus::kBadInput;
  std::string message;           // empty when kOk; else names the frame and the cause
  Trajectory online_poses;       // one per frame (see PoseOutput::kOnline)
  Trajectory refined_poses;      // one per frame (see PoseOutput::kRefined)
  std::vector<int> keyframes;    // frame index of every keyframe, ascending
  int bundle_adjustments = 0;    // full window solves
  long ba_iterations = 0;        // LM iterations of the final solves (Ceres's count), summed
  long selected_landmarks = 0;   // landmarks selected, summed over the solves
  long trimmed_landmarks = 0;    // landmarks trimmed, summed over the solves
  std::array<int, kNumPriorKinds> prior_kinds{};  // frames per PriorKind (frame 0 not counted)

  int prior_fallbacks() const { return prior_kinds[1] + prior_kinds[2]; }
  const Trajectory& poses(PoseOutput output) const {
    return output == PoseOutput::kOnline ? online_poses : refined_poses;
  }
};

// The tuned values after LIMO's own clamps (BackendOptions::apply_rosif_clamps).
LimoParams ClampLikeLimo(const LimoParams& params, const BackendOptions& options);

// Runs the backend over the whole sequence. Deterministic: same inputs give bit-identical poses.
// Never throws; bad input comes back as kBadInput with a message. `keep_going(frame)`, when given,
// is asked before each frame; false ends the run as kStopped (a caller's time limit).
BackendResult RunBackend(const FrontendSequence& tracks, const LimoParams& params,
                         const BackendOptions& options = {},
                         const std::function<bool(int frame)>& keep_going = {});

}  // namespace galimo
