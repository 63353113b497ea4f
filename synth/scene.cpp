#include "synth/scene.hpp"

#include <algorithm>
#include <cmath>

namespace galimo::synth {
namespace {

// Rotates a world vector into the primitive frame (inverse yaw).
Eigen::Vector3d ToLocal(const Primitive& p, const Eigen::Vector3d& w) {
  return {p.cos_yaw * w.x() + p.sin_yaw * w.y(), -p.sin_yaw * w.x() + p.cos_yaw * w.y(), w.z()};
}

Eigen::Vector3d ToWorld(const Primitive& p, const Eigen::Vector3d& l) {
  return {p.cos_yaw * l.x() - p.sin_yaw * l.y(), p.sin_yaw * l.x() + p.cos_yaw * l.y(), l.z()};
}

// Slab test; returns the entry distance and the entry axis, or false.
bool BoxEntry(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
              double* t_entry, int* axis) {
  double t_near = -kNoHit, t_far = kNoHit;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (std::abs(o[i]) > h[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double t0 = (-h[i] - o[i]) * inv, t1 = (h[i] - o[i]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      *axis = i;
    }
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return false;
  }
  *t_entry = t_near;
  return t_near > 0.0;
}

void BoxSurface(const Eigen::Vector3d& q, const Eigen::Vector3d& d, const Eigen::Vector3d& h,
                int axis, SurfaceHit* hit) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  n[axis] = d[axis] > 0.0 ? -1.0 : 1.0;
  hit->face = 2 * axis + (n[axis] > 0.0 ? 0 : 1);
  if (axis == 0) {
    hit->uv = {q.y(), q.z() + h.z()};
    hit->extent = {2.0 * h.y(), 2.0 * h.z()};
  } else if (axis == 1) {
    hit->uv = {q.x(), q.z() + h.z()};
    hit->extent = {2.0 * h.x(), 2.0 * h.z()};
  } else {
    hit->uv = {q.x(), q.y()};
    hit->extent = {2.0 * h.x(), 2.0 * h.y()};
  }
  hit->normal = n;  // local; rotated by the caller
}

bool IntersectBox(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                  double t_max, SurfaceHit* hit) {
  double t = 0.0;
  int axis = 0;
  if (!BoxEntry(o, d, p.half, &t, &axis) || t >= t_max) return false;
  hit->t = t;
  hit->local = o + t * d;
  BoxSurface(hit->local, d, p.half, axis, hit);
  return true;
}

bool IntersectCylinder(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                       double t_max, SurfaceHit* hit) {
  const double r = p.half.x(), hz = p.half.z();
  double t_best = kNoHit;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 1e-12) {
    const double b = o.x() * d.x() + o.y() * d.y();
    const double c = o.x() * o.x() + o.y() * o.y() - r * r;
    const double disc = b * b - a * c;
    if (disc >= 0.0 && c > 0.0) {
      const double t = (-b - std::sqrt(disc)) / a;
      if (t > 0.0 && std::abs(o.z() + t * d.z()) <= hz) t_best = t;
    }
  }
  bool top = false;
  if (d.z() < 0.0 && o.z() > hz) {
    const double t = (hz - o.z()) / d.z();
    const Eigen::Vector3d q = o + t * d;
    if (t < t_best && q.x() * q.x() + q.y() * q.y() <= r * r) {
      t_best = t;
      top = true;
    }
  }
  if (t_best >= t_max) return false;
  hit->t = t_best;
  hit->local = o + t_best * d;
  const Eigen::Vector3d& q = hit->local;
  if (top) {
    hit->normal = Eigen::Vector3d::UnitZ();
    hit->uv = {q.x(), q.y()};
    hit->face = 4;
  } else {
    hit->normal = Eigen::Vector3d(q.x(), q.y(), 0.0) / r;
    hit->uv = {std::atan2(q.y(), q.x()) * r, q.z() + hz};
    hit->face = 0;
  }
  hit->extent = {2.0 * M_PI * r, 2.0 * hz};
  return true;
}

bool IntersectEllipsoid(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                        double t_max, SurfaceHit* hit) {
  const Eigen::Vector3d os = o.cwiseQuotient(p.half), ds = d.cwiseQuotient(p.half);
  const double a = ds.squaredNorm(), b = os.dot(ds), c = os.squaredNorm() - 1.0;
  const double disc = b * b - a * c;
  if (disc < 0.0 || c <= 0.0) return false;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t <= 0.0 || t >= t_max) return false;
  hit->t = t;
  hit->local = o + t * d;
  hit->normal = hit->local.cwiseQuotient(p.half.cwiseProduct(p.half)).normalized();
  hit->uv = {std::atan2(hit->local.y(), hit->local.x()) * p.half.x(), hit->local.z() + p.half.z()};
  hit->extent = {2.0 * M_PI * p.half.x(), 2.0 * p.half.z()};
  hit->face = 0;
  return true;
}

}  // namespace

void Primitive::SetYaw(double yaw_rad) {
  cos_yaw = std::cos(yaw_rad);
  sin_yaw = std::sin(yaw_rad);
}

Primitive Primitive::Placed(const Eigen::Vector2d& xy, double heading) const {
  Primitive p = *this;
  const double c = std::cos(heading), s = std::sin(heading);
  p.center = Eigen::Vector3d(xy.x() + c * center.x() - s * center.y(),
                             xy.y() + s * center.x() + c * center.y(), center.z());
  p.SetYaw(heading + std::atan2(sin_yaw, cos_yaw));
  return p;
}

double Primitive::BoundingRadiusXY() const {
  if (shape == Shape::kBox) return std::hypot(half.x(), half.y());
  return std::max(half.x(), half.y());
}

bool IntersectPrimitive(const Primitive& primitive, const Eigen::Vector3d& offset, const Ray& ray,
                        double t_max, SurfaceHit* hit) {
  const Eigen::Vector3d o = ToLocal(primitive, ray.origin - primitive.center - offset);
  const Eigen::Vector3d d = ToLocal(primitive, ray.dir);
  // Each shape writes every field of `hit`, and none before it knows it has a hit.
  bool found = false;
  switch (primitive.shape) {
    case Shape::kBox: found = IntersectBox(primitive, o, d, t_max, hit); break;
    case Shape::kCylinder: found = IntersectCylinder(primitive, o, d, t_max, hit); break;
    case Shape::kEllipsoid: found = IntersectEllipsoid(primitive, o, d, t_max, hit); break;
  }
  if (!found) return false;
  hit->normal = ToWorld(primitive, hit->normal);
  return true;
}

}  // namespace galimo::synth
