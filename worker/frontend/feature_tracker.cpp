#include "worker/frontend/feature_tracker.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace galimo {
namespace {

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

// out[r * out_width + c] = the sum of values over rows r .. r + block - 1 and columns
// c .. c + block - 1 (values is out_width + block - 1 wide); `column` holds one row of column sums.
void BoxSums(const std::int32_t* values, int out_width, int out_height, int block,
             std::int32_t* column, std::int32_t* out) {
  const int width = out_width + block - 1;
  for (int r = 0; r < out_height; ++r) {
    const std::int32_t* first = values + static_cast<std::size_t>(r) * width;
    std::copy(first, first + width, column);
    for (int j = 1; j < block; ++j) {
      const std::int32_t* row = first + static_cast<std::size_t>(j) * width;
      for (int c = 0; c < width; ++c) column[c] += row[c];
    }
    std::int32_t* sums = out + static_cast<std::size_t>(r) * out_width;
    std::copy(column, column + out_width, sums);
    for (int j = 1; j < block; ++j) {
      for (int c = 0; c < out_width; ++c) sums[c] += column[c + j];
    }
  }
}

// Shi-Tomasi response (the smaller eigenvalue of the gradient structure tensor; Shi & Tomasi,
// CVPR 1994, sec. 4) at the pixels of `rect` (image coordinates), written into `response`. The
// scaling is OpenCV's cornerMinEigenVal (3x3 Sobel, block x block unweighted sums, gradients
// scaled by 1 / (4 block 255)), but the sums are integers: exact, so a pixel's response is the
// same whichever rectangle it is computed in. `padded` is the image with a border of block / 2 + 1
// px (`pad`).
void ShiTomasiResponse(const cv::Mat& padded, int pad, int block, const cv::Rect& rect,
                       std::vector<std::int32_t>* scratch, cv::Mat* response) {
  const int half = block / 2;
  const int gw = rect.width + 2 * half, gh = rect.height + 2 * half;  // gradient window
  const std::size_t n = static_cast<std::size_t>(gw) * gh;
  const std::size_t m = static_cast<std::size_t>(rect.width) * rect.height;
  // The three gradient products over the window, one row of column sums, the three block sums.
  scratch->resize(3 * n + gw + 3 * m);
  std::int32_t* xx = scratch->data();
  std::int32_t* xy = xx + n;
  std::int32_t* yy = xy + n;
  for (int r = 0; r < gh; ++r) {
    const int v = rect.y - half + r + pad, u_start = rect.x - half + pad;
    const std::uint8_t* up = padded.ptr<std::uint8_t>(v - 1) + u_start;
    const std::uint8_t* mid = padded.ptr<std::uint8_t>(v) + u_start;
    const std::uint8_t* down = padded.ptr<std::uint8_t>(v + 1) + u_start;
    for (int c = 0, k = r * gw; c < gw; ++c, ++k) {
      const int gx = (up[c + 1] - up[c - 1]) + 2 * (mid[c + 1] - mid[c - 1]) + (down[c + 1] - down[c - 1]);
      const int gy = (down[c - 1] - up[c - 1]) + 2 * (down[c] - up[c]) + (down[c + 1] - up[c + 1]);
      xx[k] = gx * gx;
      xy[k] = gx * gy;
      yy[k] = gy * gy;
    }
  }
  std::int32_t* column = scratch->data() + 3 * n;
  std::int32_t* sums[3] = {column + gw, column + gw + m, column + gw + 2 * m};
  for (int channel = 0; channel < 3; ++channel) {
    BoxSums(xx + channel * n, rect.width, rect.height, block, column, sums[channel]);
  }
  const double scale = 1.0 / (4.0 * block * 255.0);
  for (int r = 0, k = 0; r < rect.height; ++r) {
    float* out = response->ptr<float>(rect.y + r) + rect.x;
    for (int c = 0; c < rect.width; ++c, ++k) {
      const double a = 0.5 * sums[0][k], b = sums[1][k], d = 0.5 * sums[2][k];
      // The smaller eigenvalue of [[2a, b], [b, 2d]].
      out[c] = static_cast<float>(((a + d) - std::sqrt((a - d) * (a - d) + b * b)) * scale * scale);
    }
  }
}

// The strongest pixel of `rect` whose response is >= min_response and a 3x3 local maximum, the
// first in row-major order on ties of the maximum; (-1, -1) when none.
cv::Point BestLocalMaximum(const cv::Mat& response, const cv::Rect& rect, float min_response) {
  float best = min_response;
  cv::Point best_pixel(-1, -1);
  for (int v = rect.y; v < rect.br().y; ++v) {
    const float* r = response.ptr<float>(v);
    for (int u = rect.x; u < rect.br().x; ++u) {
      if (r[u] >= best && IsLocalMaximum(response, u, v)) {
        best = r[u];
        best_pixel = cv::Point(u, v);
      }
    }
  }
  return best_pixel;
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
// vertex (vertex_of_point; -1 for a point that is not in the triangulation: outside the
// rectangle, or one OpenCV's point location gives up on in a numerically degenerate
// configuration, which it reports by throwing).
std::vector<std::pair<int, int>> DelaunayEdges(const std::vector<cv::Point2f>& points, int width,
                                               int height, std::vector<int>* vertex_of_point,
                                               std::vector<int>* point_of_vertex) {
  cv::Subdiv2D subdiv(cv::Rect(0, 0, width, height));
  vertex_of_point->assign(points.size(), -1);
  for (const int i : InsertionOrder(points, width, height)) {
    int vertex = -1;
    try {
      vertex = subdiv.insert(points[i]);
    } catch (const cv::Exception&) {
      continue;
    }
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

// True when every sample of the warped window has its 2x2 bilinear neighbourhood in the image.
bool WindowInside(const cv::Mat& image, const AffineWarp& w, int half_px) {
  const float reach_u = (std::abs(w(0, 0)) + std::abs(w(0, 1))) * half_px;
  const float reach_v = (std::abs(w(1, 0)) + std::abs(w(1, 1))) * half_px;
  return w(0, 2) - reach_u >= 0.0f && w(1, 2) - reach_v >= 0.0f &&
         w(0, 2) + reach_u < static_cast<float>(image.cols - 1) &&
         w(1, 2) + reach_v < static_cast<float>(image.rows - 1);
}

// Four lanes of floats / ints (GCC and Clang vector extensions: element-wise IEEE operations,
// so a lane computes exactly what the scalar code computes).
using Float4 = float __attribute__((vector_size(16)));
using Float2 = float __attribute__((vector_size(8)));
using Int4 = std::int32_t __attribute__((vector_size(16)));
constexpr int kLanes = 4;

// The refinement runs four warps at once, one per lane: each lane performs the operations of a
// refinement on its own in the same order, so its result does not depend on its neighbours.
// The templates of the warps in the lanes: element k of every lane in one vector, the value and
// the two gradients of an element side by side.
struct LaneTemplates {
  struct Element {
    Float4 value, grad_u, grad_v;
  };
  std::vector<Element> elements;

  explicit LaneTemplates(int half_px)
      : elements(static_cast<std::size_t>(2 * half_px + 1) * (2 * half_px + 1)) {}
  void Load(int lane, const PatchTemplate& patch) {
    for (std::size_t k = 0; k < elements.size(); ++k) {
      elements[k].value[lane] = patch.values[k];
      elements[k].grad_u[lane] = patch.grad_u[k];
      elements[k].grad_v[lane] = patch.grad_v[k];
    }
  }
};

// The warps of the lanes and the range each lane's sample positions are clamped to: the image
// for a window that reaches outside it, (-inf, inf) (no clamping) otherwise.
struct LaneWarps {
  Float4 w00, w01, w02, w10, w11, w12;
  Float4 lo_u, hi_u, lo_v, hi_v;

  void Set(int lane, const AffineWarp& w, bool clamp, const cv::Mat& image) {
    constexpr float kInf = std::numeric_limits<float>::infinity();
    w00[lane] = w(0, 0), w01[lane] = w(0, 1), w02[lane] = w(0, 2);
    w10[lane] = w(1, 0), w11[lane] = w(1, 1), w12[lane] = w(1, 2);
    lo_u[lane] = clamp ? 0.0f : -kInf;
    lo_v[lane] = clamp ? 0.0f : -kInf;
    hi_u[lane] = clamp ? static_cast<float>(image.cols) - 1.001f : kInf;
    hi_v[lane] = clamp ? static_cast<float>(image.rows) - 1.001f : kInf;
  }
};

// std::clamp(x, lo, hi) lane by lane.
Float4 Clamp(Float4 x, Float4 lo, Float4 hi) { return x < lo ? lo : (hi < x ? hi : x); }

// Bilinear intensities of a float image at four positions whose 2x2 neighbourhoods lie inside.
Float4 Bilinear(const cv::Mat& image, Float4 u, Float4 v) {
  const Int4 u0 = __builtin_convertvector(u, Int4);  // truncation, as static_cast<int>
  const Int4 v0 = __builtin_convertvector(v, Int4);
  const Float4 a = u - __builtin_convertvector(u0, Float4);
  const Float4 b = v - __builtin_convertvector(v0, Float4);
  // Each lane's two horizontal neighbours are adjacent: one 8-byte load per image row.
  Float2 top[kLanes], bottom[kLanes];
  for (int k = 0; k < kLanes; ++k) {
    const float* p = image.ptr<float>(v0[k]) + u0[k];
    std::memcpy(&top[k], p, sizeof(Float2));
    std::memcpy(&bottom[k], reinterpret_cast<const std::uint8_t*>(p) + image.step[0], sizeof(Float2));
  }
  const Float4 top01 = __builtin_shufflevector(top[0], top[1], 0, 1, 2, 3);
  const Float4 top23 = __builtin_shufflevector(top[2], top[3], 0, 1, 2, 3);
  const Float4 bottom01 = __builtin_shufflevector(bottom[0], bottom[1], 0, 1, 2, 3);
  const Float4 bottom23 = __builtin_shufflevector(bottom[2], bottom[3], 0, 1, 2, 3);
  const Float4 top0 = __builtin_shufflevector(top01, top23, 0, 2, 4, 6);
  const Float4 top1 = __builtin_shufflevector(top01, top23, 1, 3, 5, 7);
  const Float4 bottom0 = __builtin_shufflevector(bottom01, bottom23, 0, 2, 4, 6);
  const Float4 bottom1 = __builtin_shufflevector(bottom01, bottom23, 1, 3, 5, 7);
  const Float4 upper = top0 + a * (top1 - top0);
  const Float4 lower = bottom0 + a * (bottom1 - bottom0);
  return upper + b * (lower - upper);
}

// For e(x) = image(W(x)) - template(x), per lane: SD^T e (Baker & Matthews eq. 34), the sum of e
// and the sum of template(x) e, accumulated in row-major order over the window.
struct ResidualSums {
  Float4 b[6] = {};
  Float4 sum_e = {}, sum_template_e = {};
};

ResidualSums AccumulateResiduals(const cv::Mat& image, const LaneTemplates& patch, int half_px,
                                 const LaneWarps& w) {
  const int h = half_px;
  ResidualSums s;
  for (int dv = -h, k = 0; dv <= h; ++dv) {
    const Float4 u = w.w02 + w.w01 * static_cast<float>(dv) - w.w00 * static_cast<float>(h);
    const Float4 v = w.w12 + w.w11 * static_cast<float>(dv) - w.w10 * static_cast<float>(h);
    Float4 row_eu = {}, row_ev = {}, row_du_eu = {}, row_du_ev = {};
    for (int i = 0; i < 2 * h + 1; ++i, ++k) {
      const float index = static_cast<float>(i);
      const Float4 e = Bilinear(image, Clamp(u + w.w00 * index, w.lo_u, w.hi_u),
                                Clamp(v + w.w10 * index, w.lo_v, w.hi_v)) -
                       patch.elements[k].value;
      const Float4 eu = patch.elements[k].grad_u * e, ev = patch.elements[k].grad_v * e;
      const float du = static_cast<float>(i - h);
      row_du_eu += du * eu;
      row_du_ev += du * ev;
      row_eu += eu;
      row_ev += ev;
      s.sum_e += e;
      s.sum_template_e += patch.elements[k].value * e;
    }
    s.b[0] += row_du_eu;
    s.b[1] += row_du_ev;
    s.b[2] += static_cast<float>(dv) * row_eu;
    s.b[3] += static_cast<float>(dv) * row_ev;
    s.b[4] += row_eu;
    s.b[5] += row_ev;
  }
  return s;
}

// One lane's SD^T e minus its part along the appearance basis {1 / sqrt(n), a2}: the
// steepest-descent images projected out.
cv::Vec<float, 6> ProjectedResidual(const ResidualSums& s, int lane, const PatchTemplate& patch) {
  const cv::Vec<float, 6> b(s.b[0][lane], s.b[1][lane], s.b[2][lane], s.b[3][lane], s.b[4][lane],
                            s.b[5][lane]);
  const float sum_e = s.sum_e[lane], sum_template_e = s.sum_template_e[lane];
  const float constant = 1.0f / static_cast<float>(2 * patch.half_px + 1);  // 1 / sqrt(n)
  const cv::Vec2f appearance(sum_e * constant, (sum_template_e - patch.mean * sum_e) * patch.inverse_norm);
  return b - patch.sd_dot_appearance * appearance;
}

// warp o increment^-1 for the affine increment dp of Baker & Matthews eq. (26):
// W(x; dp) = ((1 + dp0) x + dp2 y + dp4, dp1 x + (1 + dp3) y + dp5).
AffineWarp ComposeWithInverse(const AffineWarp& warp, const cv::Vec<float, 6>& dp) {
  const cv::Matx33f increment(1.0f + dp[0], dp[2], dp[4], dp[1], 1.0f + dp[3], dp[5], 0.0f, 0.0f, 1.0f);
  const cv::Matx33f full(warp(0, 0), warp(0, 1), warp(0, 2), warp(1, 0), warp(1, 1), warp(1, 2), 0.0f,
                         0.0f, 1.0f);
  return (full * increment.inv()).get_minor<2, 3>(0, 0);
}

// A usable warp: finite, orientation kept, area changed by at most 10x either way.
bool IsPlausibleWarp(const AffineWarp& warp) {
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(warp.val[k])) return false;
  }
  const float area = warp(0, 0) * warp(1, 1) - warp(0, 1) * warp(1, 0);
  return area > 0.1f && area < 10.0f;
}

}  // namespace

bool MakePatchTemplate(const cv::Mat& image, cv::Point center, int half_px, PatchTemplate* patch) {
  if (center.x - half_px < 1 || center.y - half_px < 1 || center.x + half_px > image.cols - 2 ||
      center.y + half_px > image.rows - 2) {
    return false;
  }
  const int side = 2 * half_px + 1;
  const int n = side * side;
  patch->half_px = half_px;
  patch->values.resize(n);
  patch->grad_u.resize(n);
  patch->grad_v.resize(n);
  double sum = 0.0;
  for (int dv = -half_px, k = 0; dv <= half_px; ++dv) {
    const std::uint8_t* row = image.ptr<std::uint8_t>(center.y + dv) + center.x;
    const std::uint8_t* up = image.ptr<std::uint8_t>(center.y + dv - 1) + center.x;
    const std::uint8_t* down = image.ptr<std::uint8_t>(center.y + dv + 1) + center.x;
    for (int du = -half_px; du <= half_px; ++du, ++k) {
      patch->values[k] = row[du];
      patch->grad_u[k] = 0.5f * (static_cast<float>(row[du + 1]) - row[du - 1]);
      patch->grad_v[k] = 0.5f * (static_cast<float>(down[du]) - up[du]);
      sum += row[du];
    }
  }
  patch->mean = static_cast<float>(sum / n);
  double squares = 0.0;
  for (const float value : patch->values) squares += (value - patch->mean) * (value - patch->mean);
  if (squares < 1e-6) return false;
  patch->inverse_norm = static_cast<float>(1.0 / std::sqrt(squares));
  // Hessian of the steepest-descent images with the appearance basis projected out:
  // H* = SD^T SD - (SD^T A)(SD^T A)^T for the orthonormal basis A = [1 / sqrt(n), a2].
  cv::Matx<double, 6, 6> hessian = cv::Matx<double, 6, 6>::zeros();
  cv::Matx<double, 6, 2> sd_dot_appearance = cv::Matx<double, 6, 2>::zeros();
  const double constant = 1.0 / side;  // 1 / sqrt(n)
  for (int dv = -half_px, k = 0; dv <= half_px; ++dv) {
    for (int du = -half_px; du <= half_px; ++du, ++k) {
      const double gu = patch->grad_u[k], gv = patch->grad_v[k];
      const double sd[6] = {du * gu, du * gv, dv * gu, dv * gv, gu, gv};
      const double zero_mean = (patch->values[k] - patch->mean) * patch->inverse_norm;
      for (int j = 0; j < 6; ++j) {
        for (int i = 0; i <= j; ++i) hessian(j, i) += sd[j] * sd[i];
        sd_dot_appearance(j, 0) += sd[j] * constant;
        sd_dot_appearance(j, 1) += sd[j] * zero_mean;
      }
    }
  }
  hessian -= sd_dot_appearance * sd_dot_appearance.t();
  for (int j = 0; j < 6; ++j) {
    for (int i = j + 1; i < 6; ++i) hessian(j, i) = hessian(i, j);
  }
  cv::Matx<double, 6, 6> inverse;
  if (!cv::invert(hessian, inverse, cv::DECOMP_CHOLESKY)) return false;
  patch->inverse_hessian = inverse;
  patch->sd_dot_appearance = sd_dot_appearance;
  return true;
}

std::vector<bool> RefineAffineWarps(const cv::Mat& image, const std::vector<const PatchTemplate*>& patches,
                                    int max_iterations, double epsilon_px,
                                    std::vector<AffineWarp>* warps) {
  std::vector<bool> plausible(patches.size(), true);
  if (patches.empty() || max_iterations < 1) return plausible;  // no iteration: warps as given
  const int half = patches.front()->half_px;
  LaneTemplates templates(half);
  std::array<int, kLanes> job, iteration;  // job -1: the lane is idle
  int next_job = 0;
  const auto start_next = [&](int lane) {
    job[lane] = next_job < static_cast<int>(patches.size()) ? next_job++ : -1;
    iteration[lane] = 0;
    if (job[lane] >= 0) templates.Load(lane, *patches[job[lane]]);
  };
  for (int lane = 0; lane < kLanes; ++lane) start_next(lane);
  LaneWarps lane_warps;
  while (std::any_of(job.begin(), job.end(), [](int j) { return j >= 0; })) {
    for (int lane = 0; lane < kLanes; ++lane) {
      // An idle lane samples an identity warp at the origin, clamped: inside the image.
      const AffineWarp w = job[lane] >= 0 ? (*warps)[job[lane]] : AffineWarp(1, 0, 0, 0, 1, 0);
      lane_warps.Set(lane, w, job[lane] < 0 || !WindowInside(image, w, half), image);
    }
    const ResidualSums sums = AccumulateResiduals(image, templates, half, lane_warps);
    for (int lane = 0; lane < kLanes; ++lane) {
      if (job[lane] < 0) continue;
      const PatchTemplate& patch = *patches[job[lane]];
      AffineWarp& w = (*warps)[job[lane]];
      const cv::Vec<float, 6> dp = patch.inverse_hessian * ProjectedResidual(sums, lane, patch);
      const AffineWarp next = ComposeWithInverse(w, dp);
      if (!IsPlausibleWarp(next)) {
        plausible[job[lane]] = false;
        start_next(lane);
        continue;
      }
      const float step = std::hypot(next(0, 2) - w(0, 2), next(1, 2) - w(1, 2));
      w = next;
      if (step < epsilon_px || ++iteration[lane] == max_iterations) start_next(lane);
    }
  }
  return plausible;
}

void TrackerOptions::CheckRelations(options::Check& check) const {
  check.Require(IsOdd(corner_block_size), "corner_block_size", "must be odd")
      .Require(IsOdd(lk_window_px), "lk_window_px", "must be odd")
      .Require(IsOdd(refine_window_px), "refine_window_px", "must be odd")
      // The template (and its gradients) of a corner border_px inside must lie inside the image.
      .Require(refine_window_px / 2 + 1 <= border_px, "refine_window_px", "must be < 2 border_px");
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

// Circular match, its affine refinement, then the Delaunay flow-consistency vote.
std::vector<bool> FeatureTracker::MatchFeatures(const std::vector<cv::Mat>& pyramid,
                                                std::vector<cv::Point2f>* matched) {
  std::vector<cv::Point2f> prev(features_.size());
  for (std::size_t i = 0; i < features_.size(); ++i) prev[i] = features_[i].point;
  pyramid[0].convertTo(image_float_, CV_32F);
  const std::vector<int> candidates =
      RefineMatches(image_float_, CircularMatches(pyramid, prev, matched), matched);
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
// fb_max_error_px (the circular check) and that stay border_px inside the image. Only the forward
// matches that succeed inside are tracked back (LK treats every point on its own, so the others
// would be computed only to be dropped).
std::vector<int> FeatureTracker::CircularMatches(const std::vector<cv::Mat>& pyramid,
                                                 const std::vector<cv::Point2f>& prev,
                                                 std::vector<cv::Point2f>* matched) const {
  const cv::Size window(options_.lk_window_px, options_.lk_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  options_.lk_max_iterations, options_.lk_epsilon_px);
  const int max_level = options_.lk_pyramid_levels - 1;
  // No error output: OpenCV then skips a last pass over every window at level 0, whose only other
  // effect, failing points that end more than a window outside the image, the border and closure
  // checks below have anyway.
  std::vector<uchar> status;
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, prev, *matched, status, cv::noArray(),
                           window, max_level, criteria, 0, options_.lk_min_eigen);
  const cv::Size size = pyramid[0].size();
  const float lo = static_cast<float>(options_.border_px);
  const float hi_u = static_cast<float>(size.width - 1 - options_.border_px);
  const float hi_v = static_cast<float>(size.height - 1 - options_.border_px);
  std::vector<int> forward;
  std::vector<cv::Point2f> forward_points, back;
  for (std::size_t i = 0; i < prev.size(); ++i) {
    const cv::Point2f& p = (*matched)[i];
    if (status[i] && p.x >= lo && p.y >= lo && p.x <= hi_u && p.y <= hi_v) {
      forward.push_back(static_cast<int>(i));
      forward_points.push_back(p);
    }
  }
  if (forward.empty()) return forward;
  cv::calcOpticalFlowPyrLK(pyramid, previous_pyramid_, forward_points, back, status, cv::noArray(),
                           window, max_level, criteria, 0, options_.lk_min_eigen);
  std::vector<int> candidates;
  for (std::size_t k = 0; k < forward.size(); ++k) {
    if (status[k] && cv::norm(back[k] - prev[forward[k]]) <= options_.fb_max_error_px) {
      candidates.push_back(forward[k]);
    }
  }
  return candidates;
}

// Refines each circular match against its feature's first appearance (a candidate's comes from
// the previous image, where it was detected). Returns the matches whose refinement kept a
// plausible warp (converged or not within refine_max_iterations) ending within
// refine_max_shift_px of the LK match and border_px inside the image.
std::vector<int> FeatureTracker::RefineMatches(const cv::Mat& image, const std::vector<int>& candidates,
                                               std::vector<cv::Point2f>* matched) {
  const int half = options_.refine_window_px / 2;
  std::vector<int> jobs;  // the candidates with a template, in candidate order
  std::vector<const PatchTemplate*> patches;
  std::vector<AffineWarp> warps;
  for (const int i : candidates) {
    Feature& feature = features_[i];
    if (!feature.is_track) {
      const cv::Point corner(cvRound(feature.point.x), cvRound(feature.point.y));
      if (!MakePatchTemplate(previous_pyramid_[0], corner, half, &feature.patch)) continue;
      feature.warp = AffineWarp(1, 0, feature.point.x, 0, 1, feature.point.y);
    }
    AffineWarp warp = feature.warp;
    warp(0, 2) = (*matched)[i].x;
    warp(1, 2) = (*matched)[i].y;
    jobs.push_back(i);
    patches.push_back(&feature.patch);
    warps.push_back(warp);
  }
  const std::vector<bool> plausible = RefineAffineWarps(
      image, patches, options_.refine_max_iterations, options_.refine_epsilon_px, &warps);
  const float lo = static_cast<float>(options_.border_px);
  const float hi_u = static_cast<float>(image.cols - 1 - options_.border_px);
  const float hi_v = static_cast<float>(image.rows - 1 - options_.border_px);
  std::vector<int> refined;
  refined.reserve(jobs.size());
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    const cv::Point2f p(warps[k](0, 2), warps[k](1, 2));
    const bool inside = p.x >= lo && p.y >= lo && p.x <= hi_u && p.y <= hi_v;
    const cv::Point2f lk = (*matched)[jobs[k]];
    if (!plausible[k] || !inside || cv::norm(p - lk) > options_.refine_max_shift_px) continue;
    features_[jobs[k]].warp = warps[k];
    (*matched)[jobs[k]] = p;
    refined.push_back(jobs[k]);
  }
  return refined;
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
    Feature feature = std::move(features_[i]);
    if (!feature.is_track) {
      feature.is_track = true;
      feature.track_id = next_track_id_++;
      step.newborn_previous.push_back({feature.track_id, feature.point.x, feature.point.y});
    }
    feature.point = matched[i];
    step.current.push_back({feature.track_id, feature.point.x, feature.point.y});
    next.push_back(std::move(feature));
  }
  features_ = std::move(next);
  return step;
}

// New candidates, one per empty cell (BestCornersInEmptyCells), follow the cell order.
void FeatureTracker::Replenish(const cv::Mat& image) {
  for (const cv::Point& corner : BestCornersInEmptyCells(image)) {
    Feature candidate;
    candidate.point = cv::Point2f(corner);
    features_.push_back(std::move(candidate));
  }
}

// The search rectangles of the empty cells, a cell row's consecutive ones merged (they share one
// response computation); border cells whose rectangle is empty are left out.
std::vector<FeatureTracker::CellRun> FeatureTracker::EmptyCellRuns(cv::Size size) const {
  const int cell = options_.grid_cell_px;
  const int cols = (size.width + cell - 1) / cell;
  const int rows = (size.height + cell - 1) / cell;
  std::vector<bool> occupied(static_cast<std::size_t>(cols) * rows, false);
  for (const Feature& f : features_) {
    occupied[static_cast<int>(f.point.y) / cell * cols + static_cast<int>(f.point.x) / cell] = true;
  }
  const int lo = options_.border_px;
  const int hi_u = size.width - 1 - options_.border_px;
  const int hi_v = size.height - 1 - options_.border_px;
  std::vector<CellRun> runs;
  for (int row = 0; row < rows; ++row) {
    const int v0 = std::max(lo, row * cell), v1 = std::min(hi_v, row * cell + cell - 1);
    for (int col = 0; col < cols; ++col) {
      const int u0 = std::max(lo, col * cell), u1 = std::min(hi_u, col * cell + cell - 1);
      if (occupied[row * cols + col] || u0 > u1 || v0 > v1) continue;
      const bool extends = !runs.empty() && runs.back().last_col == col - 1 && runs.back().row == row;
      if (!extends) runs.push_back({row, col, col, cv::Rect(u0, v0, 0, v1 - v0 + 1)});
      runs.back().last_col = col;
      runs.back().rect.width = u1 - runs.back().rect.x + 1;
    }
  }
  return runs;
}

// One corner per empty grid cell: the strongest Shi-Tomasi response that is a 3x3 local maximum
// (non-maximum suppression) and above min_corner_response, in cell order. The response is only
// computed where the search and its suppression ring read it.
std::vector<cv::Point> FeatureTracker::BestCornersInEmptyCells(const cv::Mat& image) {
  const int pad = options_.corner_block_size / 2 + 1;
  cv::copyMakeBorder(image, padded_image_, pad, pad, pad, pad, cv::BORDER_REFLECT_101);
  response_.create(image.size(), CV_32F);
  const cv::Rect whole(0, 0, image.cols, image.rows);
  const int cell = options_.grid_cell_px;
  std::vector<cv::Point> corners;
  for (const CellRun& run : EmptyCellRuns(image.size())) {
    const cv::Rect ring(run.rect.x - 1, run.rect.y - 1, run.rect.width + 2, run.rect.height + 2);
    ShiTomasiResponse(padded_image_, pad, options_.corner_block_size, ring & whole,
                      &tensor_scratch_, &response_);
    for (int col = run.first_col; col <= run.last_col; ++col) {
      const int u0 = std::max(run.rect.x, col * cell);
      const int u1 = std::min(run.rect.br().x - 1, col * cell + cell - 1);
      const cv::Point best = BestLocalMaximum(response_, cv::Rect(u0, run.rect.y, u1 - u0 + 1, run.rect.height),
                                              static_cast<float>(options_.min_corner_response));
      if (best.x >= 0) corners.push_back(best);
    }
  }
  return corners;
}

}  // namespace galimo
