#include "worker/backend/prior_costs.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <optional>

#include <ceres/rotation.h>

namespace galimo::backend {
namespace {

using RowMajor2x3 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;

Eigen::Matrix3d Skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

// The left Jacobian of SO(3): Exp(aa + d) = Exp(J_l(aa) d) Exp(aa) to first order,
// J_l = I + (1 - cos th) / th^2 [aa]x + (th - sin th) / th^3 [aa]x^2.
Eigen::Matrix3d LeftJacobian(const Eigen::Vector3d& aa) {
  const double theta2 = aa.squaredNorm();
  const double theta = std::sqrt(theta2);
  const Eigen::Matrix3d skew = Skew(aa);
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / theta2 * skew +
         (theta - std::sin(theta)) / (theta2 * theta) * skew * skew;
}

}  // namespace

AngleAxisRotation::AngleAxisRotation(const double* aa) : aa_{aa[0], aa[1], aa[2]} {
  const double theta2 = ceres::DotProduct(aa, aa);
  small_ = !(theta2 > std::numeric_limits<double>::epsilon());
  if (!small_) {
    const double theta = std::sqrt(theta2);
    cos_ = std::cos(theta);
    sin_ = std::sin(theta);
    const double theta_inverse = 1.0 / theta;
    for (int i = 0; i < 3; ++i) w_[i] = aa[i] * theta_inverse;
    left_jacobian_ = LeftJacobian(Eigen::Vector3d(aa[0], aa[1], aa[2]));
  }
  ceres::AngleAxisToRotationMatrix(aa, matrix_.data());
}

// ceres::AngleAxisRotatePoint with the angle's sine, cosine and axis computed once.
Eigen::Vector3d AngleAxisRotation::Rotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_aa) const {
  Eigen::Vector3d rotated;
  if (small_) {
    const double cross[3] = {aa_[1] * p[2] - aa_[2] * p[1], aa_[2] * p[0] - aa_[0] * p[2],
                             aa_[0] * p[1] - aa_[1] * p[0]};
    for (int i = 0; i < 3; ++i) rotated[i] = p[i] + cross[i];
  } else {
    const double cross[3] = {w_[1] * p[2] - w_[2] * p[1], w_[2] * p[0] - w_[0] * p[2],
                             w_[0] * p[1] - w_[1] * p[0]};
    const double tmp = (w_[0] * p[0] + w_[1] * p[1] + w_[2] * p[2]) * (1.0 - cos_);
    for (int i = 0; i < 3; ++i) rotated[i] = p[i] * cos_ + cross[i] * sin_ + w_[i] * tmp;
  }
  if (!d_aa) return rotated;
  // Above the threshold d(R p) / d aa = -[R p]x J_l(aa) (R(aa + d) = Exp(J_l d) R); below it the
  // rotation is p + aa x p, whose derivative is -[p]x.
  *d_aa = small_ ? Eigen::Matrix3d(-Skew(p)) : Eigen::Matrix3d(-Skew(rotated) * left_jacobian_);
  return rotated;
}

namespace {

std::array<double, 3> Negated(const double* aa) { return {-aa[0], -aa[1], -aa[2]}; }

// The shared rotation when it was prepared for exactly these parameters, else one made here.
const AngleAxisRotation& RotationFor(const AngleAxisRotation* shared, const double* aa,
                                     std::optional<AngleAxisRotation>& local) {
  if (shared && shared->Is(aa)) return *shared;
  return local.emplace(aa);
}

}  // namespace

PriorRotations::PriorRotations(const double* aa)
    : aa_(aa), forward_(aa), inverse_(Negated(aa).data()) {}

void PriorRotations::Prepare() {
  if (forward_.Is(aa_)) return;
  forward_ = AngleAxisRotation(aa_);
  inverse_ = AngleAxisRotation(Negated(aa_).data());
}

bool PriorReprojectionCost::Evaluate(double const* const* parameters, double* residuals,
                                     double** jacobians) const {
  const double* aa = parameters[0];
  const double* t = parameters[1];
  const bool want_aa = jacobians && jacobians[0];
  Eigen::Matrix3d d_rotated_d_aa;
  std::optional<AngleAxisRotation> local;
  const AngleAxisRotation& rotation =
      RotationFor(rotations_ ? &rotations_->forward() : nullptr, aa, local);
  Eigen::Vector3d p = rotation.Rotate(p_prev_, want_aa ? &d_rotated_d_aa : nullptr);
  for (int i = 0; i < 3; ++i) p[i] += t[i];
  const bool clamped = p.z() < 0.01;
  const double z = clamped ? 0.01 : p.z();
  residuals[0] = k_.fx * p.x() / z + k_.cx - uv_cur_.x();
  residuals[1] = k_.fy * p.y() / z + k_.cy - uv_cur_.y();
  if (!jacobians) return true;
  // d residual / d p_cur; a clamped z is a constant.
  RowMajor2x3 d_p;
  d_p << k_.fx / z, 0.0, clamped ? 0.0 : -k_.fx * p.x() / (z * z),  //
      0.0, k_.fy / z, clamped ? 0.0 : -k_.fy * p.y() / (z * z);
  if (want_aa) {
    Eigen::Map<RowMajor2x3> d_r_d_aa(jacobians[0]);
    d_r_d_aa = d_p * d_rotated_d_aa;
  }
  if (jacobians[1]) {
    Eigen::Map<RowMajor2x3> d_r_d_t(jacobians[1]);
    d_r_d_t = d_p;
  }
  return true;
}

// r = f n / sqrt(s) with n = x2 . e, e = t x (R x1), g = R^T (x2 x t), s = e_0^2 + e_1^2 + g_0^2 +
// g_1^2 + 1e-12, in the operation order of the former autodiff functor.
bool PriorEpipolarCost::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const double* aa = parameters[0];
  const double* t = parameters[1];
  const double x1[3] = {x_prev_.x(), x_prev_.y(), 1.0};
  const double x2[3] = {x_cur_.x(), x_cur_.y(), 1.0};
  const double minus_aa[3] = {-aa[0], -aa[1], -aa[2]};
  Eigen::Matrix3d d_a_d_aa, d_g_d_minus_aa;
  const bool want = jacobians != nullptr;
  std::optional<AngleAxisRotation> local_forward, local_inverse;
  const AngleAxisRotation& forward =
      RotationFor(rotations_ ? &rotations_->forward() : nullptr, aa, local_forward);
  const AngleAxisRotation& inverse =
      RotationFor(rotations_ ? &rotations_->inverse() : nullptr, minus_aa, local_inverse);
  const Eigen::Vector3d a =
      forward.Rotate(Eigen::Vector3d(x1[0], x1[1], x1[2]), want ? &d_a_d_aa : nullptr);
  double e[3], x2_cross_t[3];
  ceres::CrossProduct(t, a.data(), e);
  ceres::CrossProduct(x2, t, x2_cross_t);
  const Eigen::Vector3d g =
      inverse.Rotate(Eigen::Vector3d(x2_cross_t[0], x2_cross_t[1], x2_cross_t[2]),
                     want ? &d_g_d_minus_aa : nullptr);
  const double numerator = ceres::DotProduct(x2, e);
  const double denominator = e[0] * e[0] + e[1] * e[1] + g[0] * g[0] + g[1] * g[1] + 1e-12;
  const double root = std::sqrt(denominator);
  residuals[0] = focal_px_ * numerator / root;
  if (!want) return true;
  const Eigen::Vector3d t_vec(t[0], t[1], t[2]), x2_vec(x2[0], x2[1], x2[2]);
  const Eigen::Matrix3d& R_transpose = inverse.Matrix();  // R(-aa) = R(aa)^T
  // Jacobians of e and g by parameter block (0: aa, 1: t).
  const Eigen::Matrix3d d_e[2] = {Skew(t_vec) * d_a_d_aa, -Skew(a)};
  const Eigen::Matrix3d d_g[2] = {-d_g_d_minus_aa, R_transpose * Skew(x2_vec)};
  for (int block = 0; block < 2; ++block) {
    if (!jacobians[block]) continue;
    const Eigen::RowVector3d d_numerator = x2_vec.transpose() * d_e[block];
    const Eigen::RowVector3d d_denominator =
        2.0 * (e[0] * d_e[block].row(0) + e[1] * d_e[block].row(1) + g[0] * d_g[block].row(0) +
               g[1] * d_g[block].row(1));
    const Eigen::RowVector3d d_r =
        focal_px_ * (d_numerator / root - 0.5 * numerator / (denominator * root) * d_denominator);
    Eigen::Map<Eigen::RowVector3d> d_r_d_block(jacobians[block]);
    d_r_d_block = d_r;
  }
  return true;
}

}  // namespace galimo::backend
