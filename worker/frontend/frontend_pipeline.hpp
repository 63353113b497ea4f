#pragma once
// The frontend as a pure per-frame pipeline: images, scans and label images in (as values),
// the FrontendSequence out. RunFrontend (frontend.hpp) feeds it from a KITTI sequence; the
// benchmark feeds it from memory.

#include <memory>

#include <opencv2/core/mat.hpp>

#include "common/sensors.hpp"
#include "worker/frontend/frontend_options.hpp"
#include "worker/frontend/tracks.hpp"

namespace galimo {

class FrontendPipeline {
 public:
  // Preconditions: options.IsValid(); every frame's image has the same size.
  FrontendPipeline(const FrontendOptions& options, const CameraIntrinsics& intrinsics,
                   const Eigen::Isometry3d& T_cam0_velo);
  ~FrontendPipeline();

  // Tracks `image` (8-bit grey), gives every observation of this frame its depth from `scan`
  // and, when `labels` is not empty (8-bit ids, image size), its dilated-label vote. The first
  // observations of tracks born now belong to the previous frame and take its scan and labels.
  void AddFrame(const cv::Mat& image, const LidarScan& scan, const cv::Mat& labels, double time_s);

  // Frames so far; intrinsics, T_cam0_velo, image size, max_track_length and has_labels filled
  // in (sequence and dataset_fingerprint are left to the caller).
  FrontendSequence TakeResult();

 private:
  // One frame's depth estimator and dilated label image (empty without labels); two of them
  // alternate (current / previous) so their buffers are reused.
  struct FrameContext;
  void Append(const std::vector<TrackedPoint>& points, const FrameContext& context,
              FrameTracks* frame) const;

  FrontendOptions options_;
  CameraIntrinsics intrinsics_;
  Eigen::Isometry3d T_cam0_velo_;
  FeatureTracker tracker_;
  std::unique_ptr<FrameContext> contexts_[2];
  int current_ = 0;  // index of the newest frame's context
  FrontendSequence result_;
};

}  // namespace galimo
