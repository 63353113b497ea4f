#include "worker/frontend/frontend_pipeline.hpp"

#include <utility>

namespace galimo {

struct FrontendPipeline::FrameContext {
  LidarDepthEstimator depth;
  cv::Mat labels;
};

FrontendPipeline::FrontendPipeline(const FrontendOptions& options,
                                   const CameraIntrinsics& intrinsics,
                                   const Eigen::Isometry3d& T_cam0_velo)
    : options_(options), intrinsics_(intrinsics), T_cam0_velo_(T_cam0_velo),
      tracker_(options.tracker) {
  result_.intrinsics = intrinsics;
  result_.T_cam0_velo = T_cam0_velo;
  result_.max_track_length = options.tracker.max_track_length;
}

FrontendPipeline::~FrontendPipeline() = default;

void FrontendPipeline::AddFrame(const cv::Mat& image, const LidarScan& scan, const cv::Mat& labels,
                                double time_s) {
  const bool has_previous = !result_.frames.empty();
  current_ = 1 - current_;
  std::unique_ptr<FrameContext>& current = contexts_[current_];
  if (!current) {
    current = std::make_unique<FrameContext>(FrameContext{
        LidarDepthEstimator(options_.depth, T_cam0_velo_, intrinsics_, image.cols, image.rows), {}});
  }
  current->depth.SetScan(scan);
  current->labels = labels.empty() ? cv::Mat() : DilateLabels(labels, options_.labels);
  const TrackerStep step = tracker_.Track(image);
  if (has_previous) Append(step.newborn_previous, *contexts_[1 - current_], &result_.frames.back());
  result_.frames.push_back(FrameTracks{time_s, {}});
  Append(step.current, *current, &result_.frames.back());
  result_.image_width = image.cols;
  result_.image_height = image.rows;
  result_.has_labels = !labels.empty();
}

void FrontendPipeline::Append(const std::vector<TrackedPoint>& points, const FrameContext& context,
                              FrameTracks* frame) const {
  frame->observations.reserve(frame->observations.size() + points.size());
  LidarDepthEstimator::Scratch scratch;
  for (const TrackedPoint& p : points) {
    TrackObservation o;
    o.track_id = p.track_id;
    o.u = p.u;
    o.v = p.v;
    const DepthEstimate depth = context.depth.Estimate(p.u, p.v, &scratch);
    o.depth_m = depth.depth_m;
    o.depth_kind = depth.kind;
    if (!context.labels.empty()) {
      o.label = VoteLabel(context.labels, p.u, p.v, options_.labels.vote_window_px);
    }
    frame->observations.push_back(o);
  }
}

FrontendSequence FrontendPipeline::TakeResult() { return std::move(result_); }

}  // namespace galimo
