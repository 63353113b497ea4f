#pragma once
// What the LIMO frontend hands to the backend: per frame, every live feature track's newest
// observation with its LIDAR depth and semantic label. This is exactly the content of the
// per-sequence frontend cache (worker/limo/track_cache.hpp). Plain values only.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/sensors.hpp"

namespace galimo {

// How an observation's depth was found (docs/design.md, "Depth").
enum class DepthKind : std::uint8_t {
  kNone = 0,         // no usable LIDAR depth
  kObjectPlane = 1,  // local plane through the max-spanning triangle of the foreground points
  kGround = 2,       // ground fallback on the RANSAC ground plane
};

// Label value of an observation when the sequence has no labels_0/ images: an ordinary landmark
// (weight 1, not an outlier). Cityscapes ids are 0..33, so this never collides.
inline constexpr std::uint8_t kNoLabel = 255;

struct TrackObservation {
  std::uint64_t track_id = 0;  // stable over the track's life, increasing with creation
  float u = 0.0f;              // image_0 column [px], pixel centres at integers
  float v = 0.0f;              // image_0 row [px]
  float depth_m = 0.0f;        // camera-0 z of the point [m]; 0 when depth_kind == kNone
  DepthKind depth_kind = DepthKind::kNone;
  std::uint8_t label = kNoLabel;  // Cityscapes label id (3x3 majority vote at this observation)
};

struct FrameTracks {
  double time_s = 0.0;                         // from times.txt
  std::vector<TrackObservation> observations;  // sorted by track_id
};

// One sequence after the frontend. Frame 0 has no tracks yet in the original's sense, but holds
// the first observation of every track born between frames 0 and 1.
struct FrontendSequence {
  std::string sequence;              // e.g. "04"
  std::string dataset_fingerprint;   // KittiSequence::fingerprint() of the inputs
  CameraIntrinsics intrinsics;       // camera 0
  Eigen::Isometry3d T_cam0_velo = Eigen::Isometry3d::Identity();
  int image_width = 0;
  int image_height = 0;
  bool has_labels = false;
  // The original caps the observation history of a track at this many newest observations while
  // the track (and its id) lives on (max_track_length; docs/design.md, "Tracking"). A consumer that
  // rebuilds histories from the frames keeps only the newest max_track_length of them.
  int max_track_length = 100;
  std::vector<FrameTracks> frames;  // one per input frame
};

}  // namespace galimo
