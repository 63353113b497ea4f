#pragma once
// Monocular feature tracking on image_0 (pure: cv::Mat in, plain values out).
//
// The original uses libviso2's flow matcher (limo-original.md 1.2); limo-decisions.md (Frontend)
// allows pyramidal Lucas-Kanade instead. What we keep from the original: corners spread over the
// image by a grid with non-maximum suppression, a forward-backward (circular) check, flow
// consistency over Delaunay neighbours (an edge supports both ends when their flows differ by
// < 4 px in L1; a match needs >= 4 supports), stable increasing track ids, a track dies at its
// first miss, replenishment in empty cells, no motion prior.
//
// Pixel convention: pixel centres at integer coordinates (u = column, v = row).

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

namespace galimo {

struct TrackerOptions {
  int grid_cell_px = 12;               // side of a square detection cell [px], 4..200
  int border_px = 10;                  // no feature closer than this to the image border [px], 1..100
  double min_corner_response = 3e-4;   // Shi-Tomasi min eigenvalue, OpenCV-normalised, > 0
  int corner_block_size = 3;           // Shi-Tomasi averaging window [px], odd, 3..7
  int lk_window_px = 9;                // Lucas-Kanade window side [px], odd, 5..41
  int lk_pyramid_levels = 3;           // pyramid levels incl. full resolution, 1..6
  int lk_max_iterations = 10;          // LK iterations per level, 1..100
  double lk_epsilon_px = 0.03;         // LK convergence step [px], > 0
  double lk_min_eigen = 1e-4;          // LK rejects windows whose min eigenvalue is below, >= 0
  double fb_max_error_px = 0.5;        // forward-backward closure (circular match) [px], > 0
  double flow_tolerance_l1_px = 4.0;   // Delaunay edge support when |du|+|dv| < this [px], > 0
  int min_flow_supports = 4;           // supports a match needs to survive, 0..20
  int max_track_length = 100;          // history cap of a track [observations], >= 2 (see tracks.hpp)

  bool IsValid(std::string* why) const;
};

struct TrackedPoint {
  std::uint64_t track_id = 0;
  float u = 0.0f;  // [px]
  float v = 0.0f;  // [px]
};

// What one call of FeatureTracker::Track yields.
struct TrackerStep {
  std::vector<TrackedPoint> current;           // every live track in this image, ascending id
  std::vector<TrackedPoint> newborn_previous;  // first observation (previous image) of the
                                               // tracks born in this step, ascending id
};

// Keeps, of the matches prev[i] -> cur[i], those whose flow agrees with >= min_supports Delaunay
// neighbours (of the current positions) within tolerance_l1_px in L1 (viso2 removeOutliers).
// Matches whose current point is not inside [0, width) x [0, height) are rejected. Returns one
// flag per match.
std::vector<bool> FilterByFlowConsistency(const std::vector<cv::Point2f>& prev,
                                          const std::vector<cv::Point2f>& cur, int width,
                                          int height, double tolerance_l1_px, int min_supports);

// The per-pixel Shi-Tomasi response is computed only in the cells that need new corners.
class FeatureTracker {
 public:
  // Precondition: options.IsValid().
  explicit FeatureTracker(const TrackerOptions& options);

  // image: 8-bit grey, the same size on every call. Deterministic.
  TrackerStep Track(const cv::Mat& image);

 private:
  struct Feature {
    cv::Point2f point;
    std::uint64_t track_id = 0;
    bool is_track = false;  // false: a corner detected in the previous image, not yet matched
  };

  std::vector<bool> MatchFeatures(const std::vector<cv::Mat>& pyramid,
                                  std::vector<cv::Point2f>* matched) const;
  std::vector<int> CircularMatches(const std::vector<cv::Mat>& pyramid,
                                   const std::vector<cv::Point2f>& prev,
                                   std::vector<cv::Point2f>* matched) const;
  TrackerStep Advance(const std::vector<bool>& keep, const std::vector<cv::Point2f>& matched);
  void Replenish(const cv::Mat& image);
  void BuildPyramid(const cv::Mat& image, std::vector<cv::Mat>* pyramid) const;
  std::vector<cv::Point> BestCornersInEmptyCells(const cv::Mat& image);

  TrackerOptions options_;
  // Buffers reused from frame to frame (no per-frame allocation of image-sized memory).
  std::vector<cv::Mat> previous_pyramid_;
  std::vector<cv::Mat> pyramid_;
  cv::Mat response_;
  std::vector<Feature> features_;  // tracks (ascending id), then candidates (cell order)
  std::uint64_t next_track_id_ = 0;
};

}  // namespace galimo
