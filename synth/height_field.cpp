#include "synth/height_field.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

namespace galimo::synth {

HeightField::HeightField(const std::vector<Eigen::Vector3d>& samples, const HeightFieldOptions& options)
    : cell_m_(options.cell_m) {
  Eigen::Vector2d lo = samples.front().head<2>(), hi = lo;
  for (const Eigen::Vector3d& p : samples) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  origin_ = lo - Eigen::Vector2d::Constant(options.margin_m);
  nx_ = static_cast<int>(std::ceil((hi.x() - lo.x() + 2.0 * options.margin_m) / cell_m_)) + 2;
  ny_ = static_cast<int>(std::ceil((hi.y() - lo.y() + 2.0 * options.margin_m) / cell_m_)) + 2;
  const int radius = std::max(1, static_cast<int>(std::lround(options.blur_m / cell_m_)));
  std::vector<double> values(samples.size());
  for (size_t k = 0; k < samples.size(); ++k) values[k] = samples[k].z();
  heights_ = Rasterize(samples, values);
  Blur(&heights_, radius);
  // Blurring bends the field where the drive's slope changes; feed the residual back.
  for (int pass = 0; pass < options.corrections; ++pass) {
    for (size_t k = 0; k < samples.size(); ++k) values[k] = samples[k].z() - Height(samples[k].head<2>());
    std::vector<float> residual = Rasterize(samples, values);
    Blur(&residual, 1);
    for (size_t i = 0; i < heights_.size(); ++i) heights_[i] += residual[i];
  }
}

// Mean of the values per cell, then every empty cell the value of the nearest filled one
// (breadth-first from all filled cells at once, 4-neighbours: deterministic).
std::vector<float> HeightField::Rasterize(const std::vector<Eigen::Vector3d>& samples,
                                          const std::vector<double>& values) const {
  const size_t n = static_cast<size_t>(nx_) * ny_;
  std::vector<double> sum(n, 0.0);
  std::vector<int> count(n, 0);
  for (size_t k = 0; k < samples.size(); ++k) {
    const int x = std::clamp(static_cast<int>(std::lround((samples[k].x() - origin_.x()) / cell_m_)), 0, nx_ - 1);
    const int y = std::clamp(static_cast<int>(std::lround((samples[k].y() - origin_.y()) / cell_m_)), 0, ny_ - 1);
    sum[static_cast<size_t>(y) * nx_ + x] += values[k];
    ++count[static_cast<size_t>(y) * nx_ + x];
  }
  std::vector<float> grid(n, 0.0f);
  std::deque<size_t> queue;
  for (size_t i = 0; i < n; ++i) {
    if (count[i] == 0) continue;
    grid[i] = static_cast<float>(sum[i] / count[i]);
    queue.push_back(i);
  }
  while (!queue.empty()) {
    const size_t i = queue.front();
    queue.pop_front();
    const int x = static_cast<int>(i % nx_), y = static_cast<int>(i / nx_);
    const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
    for (const auto& q : nb) {
      if (q[0] < 0 || q[1] < 0 || q[0] >= nx_ || q[1] >= ny_) continue;
      const size_t j = static_cast<size_t>(q[1]) * nx_ + q[0];
      if (count[j] != 0) continue;
      count[j] = -1;
      grid[j] = grid[i];
      queue.push_back(j);
    }
  }
  return grid;
}

// Three box blurs of half width `radius` cells along x, then along y (edges clamped).
void HeightField::Blur(std::vector<float>* grid, int radius) const {
  auto pass = [&](int len, int lines, auto index) {
    std::vector<double> line(len);
    for (int l = 0; l < lines; ++l) {
      for (int i = 0; i < len; ++i) line[i] = (*grid)[index(i, l)];
      double acc = 0.0;
      for (int i = -radius - 1; i < radius; ++i) acc += line[std::clamp(i, 0, len - 1)];
      for (int i = 0; i < len; ++i) {
        acc += line[std::min(i + radius, len - 1)] - line[std::max(i - radius - 1, 0)];
        (*grid)[index(i, l)] = static_cast<float>(acc / (2 * radius + 1));
      }
    }
  };
  for (int k = 0; k < 3; ++k) {
    pass(nx_, ny_, [&](int i, int l) { return static_cast<size_t>(l) * nx_ + i; });
    pass(ny_, nx_, [&](int i, int l) { return static_cast<size_t>(i) * nx_ + l; });
  }
}

double HeightField::Height(const Eigen::Vector2d& xy) const {
  if (flat()) return 0.0;
  Eigen::Vector2d unused;
  return Height(xy, &unused);
}

double HeightField::Height(const Eigen::Vector2d& xy, Eigen::Vector2d* gradient) const {
  if (flat()) {
    gradient->setZero();
    return 0.0;
  }
  const double fx = (xy.x() - origin_.x()) / cell_m_, fy = (xy.y() - origin_.y()) / cell_m_;
  const int x = std::clamp(static_cast<int>(std::floor(fx)), 0, nx_ - 2);
  const int y = std::clamp(static_cast<int>(std::floor(fy)), 0, ny_ - 2);
  const double u = std::clamp(fx - x, 0.0, 1.0), v = std::clamp(fy - y, 0.0, 1.0);
  const double h00 = At(x, y), h10 = At(x + 1, y), h01 = At(x, y + 1), h11 = At(x + 1, y + 1);
  const double bottom = h00 + u * (h10 - h00), top = h01 + u * (h11 - h01);
  *gradient = Eigen::Vector2d((1.0 - v) * (h10 - h00) + v * (h11 - h01), top - bottom) / cell_m_;
  return bottom + v * (top - bottom);
}

Eigen::Vector3d HeightField::Normal(const Eigen::Vector2d& xy) const {
  Eigen::Vector2d g;
  Height(xy, &g);
  return Eigen::Vector3d(-g.x(), -g.y(), 1.0).normalized();
}

double HeightField::FieldDistance(const Ray& ray, double offset_m, const Point& under) const {
  Eigen::Vector2d g = under.gradient;
  double t = 0.0;
  double above = ray.origin.z() - under.height - offset_m;
  if (above <= 0.0) return kNoHit;
  for (int i = 0; i < 12; ++i) {
    const double rate = ray.dir.z() - g.dot(ray.dir.head<2>());  // d(above)/dt
    if (rate >= -1e-12) return kNoHit;
    t -= above / rate;
    if (t <= 0.0) return kNoHit;
    const Eigen::Vector3d p = ray.origin + t * ray.dir;
    above = p.z() - Height(p.head<2>(), &g) - offset_m;
    if (std::abs(above) < 1e-5) return t;  // 10 um: far below the range noise and depth steps
  }
  return kNoHit;
}

}  // namespace galimo::synth
