#pragma once
// Monocular feature tracking on image_0 (pure: cv::Mat in, plain values out).
//
// The original uses libviso2's flow matcher (docs/design.md, "Tracking"); our design
// allows pyramidal Lucas-Kanade instead. What we keep from the original: corners spread over the
// image by a grid with non-maximum suppression, a forward-backward (circular) check, flow
// consistency over Delaunay neighbours (an edge supports both ends when their flows differ by
// < 4 px in L1), stable increasing track ids, a track dies at its first miss, replenishment in
// empty cells, no motion prior. Where we differ (measured below): a match needs 1 support, not the
// original's 4, and LK runs on 5 pyramid levels.
//
// Sub-pixel accuracy over a track's life: frame-to-frame LK alone lets the position error add up
// from step to step (a random walk: the patch deforms, scales and is resampled between frames),
// so every match is refined by an affine warp of the track's first appearance (Shi & Tomasi,
// "Good Features to Track", CVPR 1994, sec. 4) with gain and offset projected out (Baker &
// Matthews, "Lucas-Kanade 20 Years On", IJCV 2004, inverse compositional algorithm, and its part 3
// for the project-out of appearance). The error then stays that of one match.
//
// Near-field features, the ones with LIDAR depth: at highway speed (2.2 m per frame) the road and
// rails within the 30 m depth range move 10-50 px per frame and grow by up to 25 %, and the flow
// changes steeply from one feature to the next. So:
// - LK runs on 5 levels (reach about 4.5 x 16 px; 3 levels lost them), the circular check allows
//   1 px and the affine refinement, which models the growth that translational LK cannot, may
//   move the LK match by up to 3 px (the refinement, not LK, gives the sub-pixel position);
// - one agreeing Delaunay neighbour is enough. Requiring 4 removed most features whose
//   neighbours lie at other depths (their flows differ by more than 4 px there): on the highway it
//   left 7 static features with depth per frame instead of 78. The vote still removes a match
//   that no neighbour agrees with.
// - 15 px detection cells (12 before) keep the KITTI fixture at about 2900 tracks per frame in
//   the benchmark (played back and forth) and the frontend above 20 frames/s per core.
// Measured with `galimo evaluate` (stock parameters, online poses) on generated sequences
// (synth seed 1): urban 04 (271 frames) 1.06 % -> 0.84 %, 0.0047 -> 0.0022 deg/m; highway 01
// (600 frames) 40 % -> 1.6 % (seed 2: 1.3 %), with the motion prior's rotation limit. Before:
// 3 levels, 0.5 px circular closure, 1 px refinement shift, 4 supports.
//
// Pixel convention: pixel centres at integer coordinates (u = column, v = row).

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include "common/options.hpp"

namespace galimo {

struct TrackerOptions {
  int grid_cell_px = 15;               // side of a square detection cell [px], 4..200
  int border_px = 10;                  // no feature closer than this to the image border [px], 1..100
  double min_corner_response = 3e-4;   // Shi-Tomasi min eigenvalue, OpenCV-normalised, > 0
  int corner_block_size = 3;           // Shi-Tomasi averaging window [px], odd, 3..7
  int lk_window_px = 9;                // Lucas-Kanade window side [px], odd, 5..41
  int lk_pyramid_levels = 5;           // pyramid levels incl. full resolution, 1..6
  int lk_max_iterations = 10;          // LK iterations per level, 1..100
  double lk_epsilon_px = 0.03;         // LK convergence step [px], > 0
  double lk_min_eigen = 1e-4;          // LK rejects windows whose min eigenvalue is below, >= 0
  double fb_max_error_px = 1.0;        // forward-backward closure (circular match) [px], > 0
  double flow_tolerance_l1_px = 4.0;   // Delaunay edge support when |du|+|dv| < this [px], > 0
  int min_flow_supports = 1;           // supports a match needs to survive, 0..20 (original 4)
  int max_track_length = 100;          // history cap of a track [observations], >= 2 (see tracks.hpp)
  int refine_window_px = 15;           // side of the first-appearance template [px], odd, 5..41
  int refine_max_iterations = 10;      // affine refinement iterations per match, 1..100
  double refine_epsilon_px = 0.03;     // refinement converged when its step is below [px], > 0
  double refine_max_shift_px = 3.0;    // a refinement moving the LK match farther fails [px], > 0

  static constexpr auto Fields() {
    using O = TrackerOptions;
    using options::Field;
    return std::tuple{
        Field{"grid_cell_px", &O::grid_cell_px, options::Closed(4, 200)},
        Field{"border_px", &O::border_px, options::Closed(1, 100)},
        Field{"min_corner_response", &O::min_corner_response, options::Above(0)},
        Field{"corner_block_size", &O::corner_block_size, options::Closed(3, 7)},
        Field{"lk_window_px", &O::lk_window_px, options::Closed(5, 41)},
        Field{"lk_pyramid_levels", &O::lk_pyramid_levels, options::Closed(1, 6)},
        Field{"lk_max_iterations", &O::lk_max_iterations, options::Closed(1, 100)},
        Field{"lk_epsilon_px", &O::lk_epsilon_px, options::Above(0)},
        Field{"lk_min_eigen", &O::lk_min_eigen, options::AtLeast(0)},
        Field{"fb_max_error_px", &O::fb_max_error_px, options::Above(0)},
        Field{"flow_tolerance_l1_px", &O::flow_tolerance_l1_px, options::Above(0)},
        Field{"min_flow_supports", &O::min_flow_supports, options::Closed(0, 20)},
        Field{"max_track_length", &O::max_track_length, options::AtLeast(2)},
        Field{"refine_window_px", &O::refine_window_px, options::Closed(5, 41)},
        Field{"refine_max_iterations", &O::refine_max_iterations, options::Closed(1, 100)},
        Field{"refine_epsilon_px", &O::refine_epsilon_px, options::Above(0)},
        Field{"refine_max_shift_px", &O::refine_max_shift_px, options::Above(0)},
    };
  }
  // Odd window sides; the refinement template of a corner border_px inside lies in the image.
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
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

// A feature's first appearance: intensities and gradients in a square window around an integer
// pixel, with what the inverse compositional affine refinement precomputes from them.
struct PatchTemplate {
  int half_px = 0;                   // window half side [px]
  std::vector<float> values;         // (2 half_px + 1)^2 intensities, row-major
  std::vector<float> grad_u, grad_v; // central differences [grey levels / px]
  float mean = 0.0f;                 // mean of values
  float inverse_norm = 0.0f;         // 1 / |values - mean|
  // Steepest-descent images (Baker & Matthews eq. 31, affine: x gu, x gv, y gu, y gv, gu, gv)
  // against the appearance basis {1 / sqrt(n), (values - mean) inverse_norm}.
  cv::Matx<float, 6, 2> sd_dot_appearance;
  cv::Matx<float, 6, 6> inverse_hessian;  // of the projected-out steepest-descent images
};

// Maps template offsets (du, dv) to image positions: warp * (du, dv, 1). The track position is
// the warp's last column.
using AffineWarp = cv::Matx<float, 2, 3>;

// The template of `image` (8-bit grey) around `center`, which is at least half_px + 1 inside.
// False when the window has no texture (singular Hessian).
bool MakePatchTemplate(const cv::Mat& image, cv::Point center, int half_px, PatchTemplate* patch);

// Inverse compositional refinement of each (*warps)[k] so that `image` (32-bit float grey) under
// the warp matches patches[k] up to gain and offset of the intensities. Each stops after
// max_iterations or when its position moves by less than epsilon_px. Per warp: false when it
// degenerates (or leaves the finite numbers), the warp then left at its last plausible value.
// Four warps are refined at once (SIMD lanes), each with the operations, in the order, of a
// refinement on its own: a warp's result does not depend on the others. Precondition: the
// templates have one half_px.
std::vector<bool> RefineAffineWarps(const cv::Mat& image, const std::vector<const PatchTemplate*>& patches,
                                    int max_iterations, double epsilon_px,
                                    std::vector<AffineWarp>* warps);

// The Shi-Tomasi response is computed, and searched for a new corner, only in the empty cells.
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
    AffineWarp warp;        // first appearance -> this image (tracks only)
    PatchTemplate patch;    // first appearance (tracks only)
  };

  std::vector<bool> MatchFeatures(const std::vector<cv::Mat>& pyramid,
                                  std::vector<cv::Point2f>* matched);
  std::vector<int> RefineMatches(const cv::Mat& image, const std::vector<int>& candidates,
                                 std::vector<cv::Point2f>* matched);
  std::vector<int> CircularMatches(const std::vector<cv::Mat>& pyramid,
                                   const std::vector<cv::Point2f>& prev,
                                   std::vector<cv::Point2f>* matched) const;
  TrackerStep Advance(const std::vector<bool>& keep, const std::vector<cv::Point2f>& matched);
  void Replenish(const cv::Mat& image);
  // Consecutive empty cells of one grid row and the union of their search rectangles.
  struct CellRun {
    int row = 0;
    int first_col = 0;
    int last_col = 0;
    cv::Rect rect;
  };
  void BuildPyramid(const cv::Mat& image, std::vector<cv::Mat>* pyramid) const;
  std::vector<CellRun> EmptyCellRuns(cv::Size size) const;
  std::vector<cv::Point> BestCornersInEmptyCells(const cv::Mat& image);

  TrackerOptions options_;
  // Buffers reused from frame to frame (no per-frame allocation of image-sized memory).
  std::vector<cv::Mat> previous_pyramid_;
  std::vector<cv::Mat> pyramid_;
  cv::Mat padded_image_;  // the image with a reflected border for the corner response
  cv::Mat response_;      // Shi-Tomasi response, valid only where this frame's search reads it
  std::vector<std::int32_t> tensor_scratch_;  // structure tensor sums of one cell run
  cv::Mat image_float_;  // the current image as float, for the affine refinement
  std::vector<Feature> features_;  // tracks (ascending id), then candidates (cell order)
  std::uint64_t next_track_id_ = 0;
};

}  // namespace galimo
