#pragma once
// Height of the ground of a synthetic world (pure): z = H(x, y), bilinear on a regular grid, or
// z = 0 everywhere (the flat default of the scenario worlds, which keeps their exact plane code).
//
// Built from heights sampled along a drive (docs/design.md, "Routes from real poses"): the samples
// are averaged per cell, the empty cells take the height of the nearest filled one, and repeated
// box blurs (about a Gaussian) smooth the field; the residual at the samples is fed back so the
// ground under the drive keeps its sampled height to millimetres.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/options.hpp"
#include "synth/scene.hpp"

namespace galimo::synth {

struct HeightFieldOptions {
  double cell_m = 2.0;       // grid spacing [m], > 0
  double margin_m = 300.0;   // extent beyond the samples' bounding box (clamped beyond) [m], >= 0
  double blur_m = 6.0;       // half width of each of the three box blurs [m], >= 0
  int corrections = 4;       // residual feedback passes, [0, 20]

  static constexpr auto Fields() {
    using O = HeightFieldOptions;
    using options::Field;
    return std::tuple{
        Field{"cell_m", &O::cell_m, options::Above(0)},
        Field{"margin_m", &O::margin_m, options::AtLeast(0)},
        Field{"blur_m", &O::blur_m, options::AtLeast(0)},
        Field{"corrections", &O::corrections, options::Closed(0, 20)},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

class HeightField {
 public:
  HeightField() = default;  // flat: H = 0
  // samples: (x, y, ground z) [m], at least one. Precondition: options.IsValid().
  HeightField(const std::vector<Eigen::Vector3d>& samples, const HeightFieldOptions& options);

  bool flat() const { return heights_.empty(); }
  double Height(const Eigen::Vector2d& xy) const;
  // Height and its gradient (dH/dx, dH/dy).
  double Height(const Eigen::Vector2d& xy, Eigen::Vector2d* gradient) const;
  // Upward unit normal of the ground at xy.
  Eigen::Vector3d Normal(const Eigen::Vector2d& xy) const;
  // The field at one point: its height and gradient.
  struct Point {
    double height = 0.0;
    Eigen::Vector2d gradient = Eigen::Vector2d::Zero();
  };
  Point PointAt(const Eigen::Vector2d& xy) const {
    Point p;
    p.height = Height(xy, &p.gradient);
    return p;
  }
  // Ray distance to the surface z = H + offset_m, or kNoHit, given under = PointAt(the ray's origin),
  // which a caller solving for several offsets computes once. Flat: PlaneDistance(ray, offset_m).
  // Otherwise Newton steps on z_ray(t) - H(xy(t)) - offset from the tangent plane below the
  // origin (the field is smooth); a ray that does not converge in front counts as a miss.
  double RayDistance(const Ray& ray, double offset_m, const Point& under) const {
    return flat() ? PlaneDistance(ray, offset_m) : FieldDistance(ray, offset_m, under);
  }

 private:
  double FieldDistance(const Ray& ray, double offset_m, const Point& under) const;
  float& At(int x, int y) { return heights_[static_cast<size_t>(y) * nx_ + x]; }
  float At(int x, int y) const { return heights_[static_cast<size_t>(y) * nx_ + x]; }
  std::vector<float> Rasterize(const std::vector<Eigen::Vector3d>& samples,
                               const std::vector<double>& values) const;
  void Blur(std::vector<float>* grid, int radius) const;

  Eigen::Vector2d origin_ = Eigen::Vector2d::Zero();  // centre of cell (0, 0)
  double cell_m_ = 1.0;
  int nx_ = 0, ny_ = 0;
  std::vector<float> heights_;
};

}  // namespace galimo::synth
