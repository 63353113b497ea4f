#include "worker/frontend/feature_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace galimo {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

bool IsOdd(int n) { return n % 2 == 1; }

// 3x3 non-maximum suppression on the response image (u, v at least 1 px inside it).
bool IsLocalMaximum(const cv::Mat& response, int u, int v) {
  const float* up = response.ptr<float>(v - 1);
  const float* mid = response.ptr<float>(v);
  const float* down = response.ptr<float>(v + 1);
  const float m = std::max({up[u - 1], up[u], up[u + 1], mid[u - 1], mid[u + 1], down[u - 1],
                            down[u], down[u + 1]});
  return mid[u] >= m;
}

// Indices of the points inside the rectangle, in a serpentine order over 32 px bands: Subdiv2D
// locates each new point by walking from the previous one, so spatial coherence makes it faster.
std::vector<int> InsertionOrder(const std::vector<cv::Point2f>& points, int width, int height) {
  std::vector<int> order;
  order.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const cv::Point2f& p = points[i];
    if (p.x >= 0 && p.y >= 0 && p.x < width && p.y < height) order.push_back(static_cast<int>(i));
  }
  constexpr int kBand = 32;
  std::stable_sort(order.begin(), order.end(), [&points](int a, int b) {
    const int band_a = static_cast<int>(points[a].y) / kBand;
    const int band_b = static_cast<int>(points[b].y) / kBand;
    if (band_a != band_b) return band_a < band_b;
    return band_a % 2 == 0 ? points[a].x < points[b].x : points[a].x > points[b].x;
  });
  return order;
}

// Delaunay edges of `points` as pairs of point indices (a < b). Coincident points share one
// vertex (vertex_of_point; -1 for points outside the rectangle).
std::vector<std::pair<int, int>> DelaunayEdges(const std::vector<cv::Point2f>& points, int width,
                                               int height, std::vector<int>* vertex_of_point,
                                               std::vector<int>* point_of_vertex) {
  cv::Subdiv2D subdiv(cv::Rect(0, 0, width, height));
  vertex_of_point->assign(points.size(), -1);
  for (const int i : InsertionOrder(points, width, height)) {
    const int vertex = subdiv.insert(points[i]);
    (*vertex_of_point)[i] = vertex;
    if (vertex >= static_cast<int>(point_of_vertex->size())) point_of_vertex->resize(vertex + 1, -1);
    if ((*point_of_vertex)[vertex] < 0) (*point_of_vertex)[vertex] = static_cast<int>(i);
  }
  // OpenCV's first four vertices are a dummy and the three corners of the enclosing triangle.
  constexpr int kFirstRealVertex = 4;
  std::vector<int> leading_edges;
  subdiv.getLeadingEdgeList(leading_edges);
  std::vector<std::pair<int, int>> edges;
  edges.reserve(leading_edges.size() * 3);
  for (const int leading : leading_edges) {
    int edge = leading;
    for (int side = 0; side < 3; ++side) {
      const int a = subdiv.edgeOrg(edge);
      const int b = subdiv.edgeDst(edge);
      if (a >= kFirstRealVertex && b >= kFirstRealVertex) edges.emplace_back(std::min(a, b), std::max(a, b));
      edge = subdiv.getEdge(edge, cv::Subdiv2D::NEXT_AROUND_LEFT);
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

}  // namespace

bool TrackerOptions::IsValid(std::string* why) const {
  if (grid_cell_px < 4 || grid_cell_px > 200) return Fail(why, "grid_cell_px must be in [4, 200]");
  if (border_px < 1 || border_px > 100) return Fail(why, "border_px must be in [1, 100]");
  if (!(min_corner_response > 0.0)) return Fail(why, "min_corner_response must be > 0");
  if (!IsOdd(corner_block_size) || corner_block_size < 3 || corner_block_size > 7) {
    return Fail(why, "corner_block_size must be odd in [3, 7]");
  }
  if (!IsOdd(lk_window_px) || lk_window_px < 5 || lk_window_px > 41) {
    return Fail(why, "lk_window_px must be odd in [5, 41]");
  }
  if (lk_pyramid_levels < 1 || lk_pyramid_levels > 6) return Fail(why, "lk_pyramid_levels must be in [1, 6]");
  if (lk_max_iterations < 1 || lk_max_iterations > 100) return Fail(why, "lk_max_iterations must be in [1, 100]");
  if (!(lk_epsilon_px > 0.0)) return Fail(why, "lk_epsilon_px must be > 0");
  if (!(lk_min_eigen >= 0.0)) return Fail(why, "lk_min_eigen must be >= 0");
  if (!(fb_max_error_px > 0.0)) return Fail(why, "fb_max_error_px must be > 0");
  if (!(flow_tolerance_l1_px > 0.0)) return Fail(why, "flow_tolerance_l1_px must be > 0");
  if (min_flow_supports < 0 || min_flow_supports > 20) return Fail(why, "min_flow_supports must be in [0, 20]");
  if (max_track_length < 2) return Fail(why, "max_track_length must be >= 2");
  return true;
}

std::vector<bool> FilterByFlowConsistency(const std::vector<cv::Point2f>& prev,
                                          const std::vector<cv::Point2f>& cur, int width,
                                          int height, double tolerance_l1_px, int min_supports) {
  std::vector<int> vertex_of_point;
  std::vector<int> point_of_vertex;
  const auto edges = DelaunayEdges(cur, width, height, &vertex_of_point, &point_of_vertex);
  std::vector<int> supports(point_of_vertex.size(), 0);
  for (const auto& [a, b] : edges) {
    const cv::Point2f flow_a = cur[point_of_vertex[a]] - prev[point_of_vertex[a]];
    const cv::Point2f flow_b = cur[point_of_vertex[b]] - prev[point_of_vertex[b]];
    if (std::abs(flow_a.x - flow_b.x) + std::abs(flow_a.y - flow_b.y) < tolerance_l1_px) {
      ++supports[a];
      ++supports[b];
    }
  }
  std::vector<bool> keep(cur.size());
  for (std::size_t i = 0; i < cur.size(); ++i) {
    keep[i] = vertex_of_point[i] >= 0 && supports[vertex_of_point[i]] >= min_supports;
  }
  return keep;
}

FeatureTracker::FeatureTracker(const TrackerOptions& options) : options_(options) {}

TrackerStep FeatureTracker::Track(const cv::Mat& image) {
  BuildPyramid(image, &pyramid_);
  TrackerStep step;
  if (!previous_pyramid_.empty() && !features_.empty()) {
    std::vector<cv::Point2f> matched;
    const std::vector<bool> keep = MatchFeatures(pyramid_, &matched);
    step = Advance(keep, matched);
  } else {
    features_.clear();
  }
  Replenish(image);
  std::swap(previous_pyramid_, pyramid_);
  return step;
}

void FeatureTracker::BuildPyramid(const cv::Mat& image, std::vector<cv::Mat>* pyramid) const {
  const cv::Size window(options_.lk_window_px, options_.lk_window_px);
  cv::buildOpticalFlowPyramid(image, *pyramid, window, options_.lk_pyramid_levels - 1, true);
}

// Circular match, then the Delaunay flow-consistency vote over the circular matches.
std::vector<bool> FeatureTracker::MatchFeatures(const std::vector<cv::Mat>& pyramid,
                                                std::vector<cv::Point2f>* matched) const {
  std::vector<cv::Point2f> prev(features_.size());
  for (std::size_t i = 0; i < features_.size(); ++i) prev[i] = features_[i].point;
  const std::vector<int> candidates = CircularMatches(pyramid, prev, matched);
  const cv::Size size = pyramid[0].size();
  std::vector<cv::Point2f> prev_kept, cur_kept;
  for (const int i : candidates) {
    prev_kept.push_back(prev[i]);
    cur_kept.push_back((*matched)[i]);
  }
  const std::vector<bool> consistent =
      FilterByFlowConsistency(prev_kept, cur_kept, size.width, size.height,
                              options_.flow_tolerance_l1_px, options_.min_flow_supports);
  std::vector<bool> keep(prev.size(), false);
  for (std::size_t k = 0; k < candidates.size(); ++k) keep[candidates[k]] = consistent[k];
  return keep;
}

// Forward LK, backward LK: indices of the matches whose backward track returns within
// fb_max_error_px (the circular check) and that stay border_px inside the image.
std::vector<int> FeatureTracker::CircularMatches(const std::vector<cv::Mat>& pyramid,
                                                 const std::vector<cv::Point2f>& prev,
                                                 std::vector<cv::Point2f>* matched) const {
  const cv::Size window(options_.lk_window_px, options_.lk_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  options_.lk_max_iterations, options_.lk_epsilon_px);
  const int max_level = options_.lk_pyramid_levels - 1;
  std::vector<uchar> status_forward, status_backward;
  std::vector<float> error;
  std::vector<cv::Point2f> back;
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, prev, *matched, status_forward, error, window,
                           max_level, criteria, 0, options_.lk_min_eigen);
  cv::calcOpticalFlowPyrLK(pyramid, previous_pyramid_, *matched, back, status_backward, error, window,
                           max_level, criteria, 0, options_.lk_min_eigen);
  const cv::Size size = pyramid[0].size();
  const float lo = static_cast<float>(options_.border_px);
  const float hi_u = static_cast<float>(size.width - 1 - options_.border_px);
  const float hi_v = static_cast<float>(size.height - 1 - options_.border_px);
  std::vector<int> candidates;
  for (std::size_t i = 0; i < prev.size(); ++i) {
    const cv::Point2f& p = (*matched)[i];
    const bool inside = p.x >= lo && p.y >= lo && p.x <= hi_u && p.y <= hi_v;
    if (status_forward[i] && status_backward[i] && inside &&
        cv::norm(back[i] - prev[i]) <= options_.fb_max_error_px) {
      candidates.push_back(static_cast<int>(i));
    }
  }
  return candidates;
}

// Surviving tracks keep their ids; surviving candidates become tracks with fresh ids, in
// candidate order, so ids stay unique and increasing and `current` stays sorted.
TrackerStep FeatureTracker::Advance(const std::vector<bool>& keep,
                                    const std::vector<cv::Point2f>& matched) {
  TrackerStep step;
  std::vector<Feature> next;
  next.reserve(features_.size());
  for (std::size_t i = 0; i < features_.size(); ++i) {
    if (!keep[i]) continue;
    Feature feature = features_[i];
    if (!feature.is_track) {
      feature.is_track = true;
      feature.track_id = next_track_id_++;
      step.newborn_previous.push_back({feature.track_id, feature.point.x, feature.point.y});
    }
    feature.point = matched[i];
    step.current.push_back({feature.track_id, feature.point.x, feature.point.y});
    next.push_back(feature);
  }
  features_ = std::move(next);
  return step;
}

// One corner per empty grid cell: the strongest Shi-Tomasi response that is a 3x3 local maximum
// (non-maximum suppression) and above min_corner_response. New candidates follow the cell order.
void FeatureTracker::Replenish(const cv::Mat& image) {
  for (const cv::Point& corner : BestCornersInEmptyCells(image)) {
    features_.push_back({cv::Point2f(corner), 0, false});
  }
}

std::vector<cv::Point> FeatureTracker::BestCornersInEmptyCells(const cv::Mat& image) {
  const int cell = options_.grid_cell_px;
  const int cols = (image.cols + cell - 1) / cell;
  const int rows = (image.rows + cell - 1) / cell;
  std::vector<bool> occupied(static_cast<std::size_t>(cols) * rows, false);
  for (const Feature& f : features_) {
    occupied[static_cast<int>(f.point.y) / cell * cols + static_cast<int>(f.point.x) / cell] = true;
  }
  cv::cornerMinEigenVal(image, response_, options_.corner_block_size, 3);
  const int lo = options_.border_px;
  const int hi_u = image.cols - 1 - options_.border_px;
  const int hi_v = image.rows - 1 - options_.border_px;
  std::vector<cv::Point> corners;
  for (int cell_index = 0; cell_index < cols * rows; ++cell_index) {
    if (occupied[cell_index]) continue;
    const int u0 = std::max(lo, cell_index % cols * cell);
    const int v0 = std::max(lo, cell_index / cols * cell);
    const int u1 = std::min(hi_u, cell_index % cols * cell + cell - 1);
    const int v1 = std::min(hi_v, cell_index / cols * cell + cell - 1);
    float best = static_cast<float>(options_.min_corner_response);
    cv::Point best_pixel(-1, -1);
    for (int v = v0; v <= v1; ++v) {
      const float* r = response_.ptr<float>(v);
      for (int u = u0; u <= u1; ++u) {
        if (r[u] >= best && IsLocalMaximum(response_, u, v)) {
          best = r[u];
          best_pixel = cv::Point(u, v);
        }
      }
    }
    if (best_pixel.x >= 0) corners.push_back(best_pixel);
  }
  return corners;
}

}  // namespace galimo
