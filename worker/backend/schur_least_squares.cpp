#include "worker/backend/schur_least_squares.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace galimo::backend {

int SchurLeastSquares::AddPoint(double* values) {
  points_.push_back({values});
  return static_cast<int>(points_.size()) - 1;
}

int SchurLeastSquares::AddFrame(double* values) {
  frames_.push_back({values});
  return static_cast<int>(frames_.size()) - 1;
}

int SchurLeastSquares::AddResidual(const ceres::CostFunction* cost,
                                   const ceres::LossFunction* loss,
                                   std::initializer_list<Block> blocks) {
  Residual r{cost, loss, {}, 0, false};
  for (const Block& b : blocks) r.blocks[r.num_blocks++] = b;
  residuals_.push_back(r);
  return static_cast<int>(residuals_.size()) - 1;
}

void SchurLeastSquares::Structure() {
  for (Point& p : points_) p.num_residuals = 0;
  for (Frame& f : frames_) f.free = -1;
  // The point of each residual, counted per point (then placed by a counting sort).
  std::vector<int> point_of(residuals_.size(), -1);
  frame_residuals_.clear();
  for (int i = 0; i < static_cast<int>(residuals_.size()); ++i) {
    const Residual& r = residuals_[i];
    if (r.removed) continue;
    for (int k = 0; k < r.num_blocks; ++k) {
      const Block& b = r.blocks[k];
      if (b.point) {
        point_of[i] = b.index;
      } else if (!frames_[b.index].constant) {
        frames_[b.index].free = 0;  // numbered below, in frame order
      }
    }
    if (point_of[i] >= 0) {
      ++points_[point_of[i]].num_residuals;
    } else {
      frame_residuals_.push_back(i);
    }
  }
  num_free_ = 0;
  for (Frame& f : frames_) {
    if (f.free == 0) f.free = num_free_++;
  }
  solved_points_.clear();
  int placed = 0;
  for (int p = 0; p < static_cast<int>(points_.size()); ++p) {
    if (points_[p].num_residuals == 0) continue;
    solved_points_.push_back(p);
    points_[p].first_residual = placed;
    placed += points_[p].num_residuals;
  }
  point_residuals_.resize(placed);
  std::vector<int> next(points_.size());
  for (const int p : solved_points_) next[p] = points_[p].first_residual;
  for (int i = 0; i < static_cast<int>(residuals_.size()); ++i) {
    if (point_of[i] >= 0) point_residuals_[next[point_of[i]]++] = i;
  }
  pair_frames_.clear();
  for (const int p : solved_points_) {
    Point& point = points_[p];
    point.first_pair = static_cast<int>(pair_frames_.size());
    for (int k = 0; k < point.num_residuals; ++k) {
      const Residual& r = residuals_[point_residuals_[point.first_residual + k]];
      for (int b = 0; b < r.num_blocks; ++b) {
        if (!r.blocks[b].point && frames_[r.blocks[b].index].free >= 0) {
          pair_frames_.push_back(frames_[r.blocks[b].index].free);
        }
      }
    }
    std::sort(pair_frames_.begin() + point.first_pair, pair_frames_.end());
    pair_frames_.erase(std::unique(pair_frames_.begin() + point.first_pair, pair_frames_.end()),
                       pair_frames_.end());
    point.num_pairs = static_cast<int>(pair_frames_.size()) - point.first_pair;
  }
}

bool SchurLeastSquares::EvaluateRaw(const Residual& r, double* f, double** jacobian_rows,
                                    double* squared_norm) const {
  const double* parameters[kMaxBlocks];
  for (int k = 0; k < r.num_blocks; ++k) {
    const Block& b = r.blocks[k];
    parameters[k] = b.point ? points_[b.index].values : frames_[b.index].values;
  }
  if (!r.cost->Evaluate(parameters, f, jacobian_rows)) return false;
  *squared_norm = 0.0;
  for (int i = 0; i < r.cost->num_residuals(); ++i) *squared_norm += f[i] * f[i];
  return true;
}

bool SchurLeastSquares::EvaluateResidual(const Residual& r, double* cost, double* f,
                                         JacobianBuffer* jacobians) {
  const int rows = r.cost->num_residuals();
  double* jacobian_rows[kMaxBlocks];
  for (int k = 0; jacobians && k < r.num_blocks; ++k) {
    const Block& b = r.blocks[k];
    const bool solved = b.point || frames_[b.index].free >= 0;
    jacobian_rows[k] = solved ? jacobians[k].data() : nullptr;
  }
  double s = 0.0;
  if (!EvaluateRaw(r, f, jacobians ? jacobian_rows : nullptr, &s)) return false;
  if (!r.loss) {
    *cost = 0.5 * s;
    return true;
  }
  double rho[3];
  r.loss->Evaluate(s, rho);
  *cost = 0.5 * rho[0];
  if (!jacobians) return true;
  const LossCorrection correction(s, rho);
  const double sqrt_rho1 = correction.sqrt_rho1, alpha_sq_norm = correction.alpha_sq_norm;
  for (int k = 0; k < r.num_blocks; ++k) {
    if (!jacobian_rows[k]) continue;
    const int cols = r.blocks[k].point ? kPointSize : kFrameSize;
    double* j = jacobian_rows[k];
    if (alpha_sq_norm == 0.0) {
      for (int i = 0; i < rows * cols; ++i) j[i] *= sqrt_rho1;
      continue;
    }
    for (int c = 0; c < cols; ++c) {
      double fj = 0.0;
      for (int i = 0; i < rows; ++i) fj += f[i] * j[i * cols + c];
      for (int i = 0; i < rows; ++i) {
        j[i * cols + c] = sqrt_rho1 * (j[i * cols + c] - alpha_sq_norm * f[i] * fj);
      }
    }
  }
  for (int i = 0; i < rows; ++i) f[i] *= correction.residual_scaling;
  return true;
}

namespace {

// A JacobianBuffer's first R x C values as the matrix.
template <int R, int C>
Eigen::Map<const Eigen::Matrix<double, R, C, Eigen::RowMajor>> Rows(const double* j) {
  return Eigen::Map<const Eigen::Matrix<double, R, C, Eigen::RowMajor>>(j);
}

}  // namespace

bool SchurLeastSquares::Linearize() {
  Prepare(true);
  const int P = static_cast<int>(solved_points_.size());
  cost_ = 0.0;
  v_.assign(P, Matrix3d::Zero());
  g_point_.assign(P, Vector3d::Zero());
  w_.assign(pair_frames_.size(), Matrix36d::Zero());
  u_.setZero(kFrameSize * num_free_, kFrameSize * num_free_);
  g_frame_.setZero(kFrameSize * num_free_);
  JacobianBuffer jacobians[kMaxBlocks];
  double f[kMaxRows];

  // One residual's terms of J^T J and J^T f; `point` its point's slot in solved_points_ or -1.
  auto accumulate = [&]<int R>(const Residual& r, int point) {
    int frame_of[kMaxBlocks];
    for (int k = 0; k < r.num_blocks; ++k) {
      frame_of[k] = r.blocks[k].point ? -1 : frames_[r.blocks[k].index].free;
    }
    const Eigen::Map<const Eigen::Matrix<double, R, 1>> fr(f);
    for (int k = 0; k < r.num_blocks; ++k) {
      if (frame_of[k] < 0) continue;
      const auto jk = Rows<R, kFrameSize>(jacobians[k].data());
      const int a = frame_of[k];
      g_frame_.segment<kFrameSize>(kFrameSize * a).noalias() += jk.transpose() * fr;
      for (int l = k; l < r.num_blocks; ++l) {
        if (frame_of[l] < 0) continue;
        const auto jl = Rows<R, kFrameSize>(jacobians[l].data());
        const int b = frame_of[l];
        if (a < b) {
          u_.block<kFrameSize, kFrameSize>(kFrameSize * a, kFrameSize * b).noalias() +=
              jk.transpose() * jl;
        } else if (b < a) {
          u_.block<kFrameSize, kFrameSize>(kFrameSize * b, kFrameSize * a).noalias() +=
              jl.transpose() * jk;
        } else if (k == l) {
          u_.block<kFrameSize, kFrameSize>(kFrameSize * a, kFrameSize * a).noalias() +=
              jk.transpose() * jk;
        } else {
          u_.block<kFrameSize, kFrameSize>(kFrameSize * a, kFrameSize * a).noalias() +=
              jk.transpose() * jl + jl.transpose() * jk;
        }
      }
    }
    if (point < 0) return;
    int e = 0;
    while (!r.blocks[e].point) ++e;
    const auto je = Rows<R, kPointSize>(jacobians[e].data());
    v_[point].noalias() += je.transpose() * je;
    g_point_[point].noalias() += je.transpose() * fr;
    const Point& p = points_[solved_points_[point]];
    for (int k = 0; k < r.num_blocks; ++k) {
      if (frame_of[k] < 0) continue;
      int pair = p.first_pair;
      while (pair_frames_[pair] != frame_of[k]) ++pair;
      w_[pair].noalias() += je.transpose() * Rows<R, kFrameSize>(jacobians[k].data());
    }
  };
  auto add = [&](int index, int point) {
    const Residual& r = residuals_[index];
    double c = 0.0;
    if (!EvaluateResidual(r, &c, f, jacobians)) return false;
    cost_ += c;
    switch (r.cost->num_residuals()) {
      case 1: accumulate.operator()<1>(r, point); break;
      case 2: accumulate.operator()<2>(r, point); break;
      default: accumulate.operator()<3>(r, point); break;
    }
    return true;
  };
  if (!ForEachResidual(add) || !std::isfinite(cost_)) return false;
  u_ = u_.selfadjointView<Eigen::Upper>();
  using O = TrustRegionOptions;
  d_.resize(kPointSize * P + kFrameSize * num_free_);
  for (int i = 0; i < P; ++i) {
    for (int c = 0; c < kPointSize; ++c) {
      d_[kPointSize * i + c] = std::clamp(v_[i](c, c), O::kMinDiagonal, O::kMaxDiagonal);
    }
  }
  for (int c = 0; c < kFrameSize * num_free_; ++c) {
    d_[kPointSize * P + c] = std::clamp(u_(c, c), O::kMinDiagonal, O::kMaxDiagonal);
  }
  return true;
}

double SchurLeastSquares::GradientMaxNorm() const {
  double norm = g_frame_.size() > 0 ? g_frame_.lpNorm<Eigen::Infinity>() : 0.0;
  for (const Vector3d& g : g_point_) norm = std::max(norm, g.lpNorm<Eigen::Infinity>());
  return norm;
}

double SchurLeastSquares::PointNorm() const {
  double sum = 0.0;
  for (const int p : solved_points_) {
    for (int c = 0; c < kPointSize; ++c) sum += points_[p].values[c] * points_[p].values[c];
  }
  for (const Frame& f : frames_) {
    if (f.free < 0) continue;
    for (int c = 0; c < kFrameSize; ++c) sum += f.values[c] * f.values[c];
  }
  return std::sqrt(sum);
}

// (J^T J + D / radius) dx = -g by the Schur complement on the frames:
// (U_D - W^T V_D^-1 W) dx_f = -g_f + W^T V_D^-1 g_p, then dx_p = -V_D^-1 (g_p + W dx_f).
bool SchurLeastSquares::ComputeStep(double radius, double* model_cost_change, double* step_norm) {
  const int P = static_cast<int>(solved_points_.size());
  const int n = kFrameSize * num_free_;
  const int frames_at = kPointSize * P;
  Eigen::MatrixXd s = u_;
  s.diagonal() += d_.tail(n) / radius;
  Eigen::VectorXd rhs = -g_frame_;
  v_inverse_.resize(P);
  for (int i = 0; i < P; ++i) {
    Matrix3d v = v_[i];
    v.diagonal() += d_.segment<kPointSize>(kPointSize * i) / radius;
    v_inverse_[i] = v.llt().solve(Matrix3d::Identity());
    const Point& p = points_[solved_points_[i]];
    const Vector3d v_g = v_inverse_[i] * g_point_[i];
    for (int a = 0; a < p.num_pairs; ++a) {
      const int fa = pair_frames_[p.first_pair + a];
      const Matrix36d& wa = w_[p.first_pair + a];
      rhs.segment<kFrameSize>(kFrameSize * fa).noalias() += wa.transpose() * v_g;
      // (V_D^-1 W_a)^T stored column-major, so that the products below run down its columns in
      // SIMD pairs (the transpose of a 3 x 6 product would be read with a stride).
      const Eigen::Matrix<double, kFrameSize, kPointSize> t = (v_inverse_[i] * wa).transpose();
      for (int b = a; b < p.num_pairs; ++b) {
        const int fb = pair_frames_[p.first_pair + b];
        s.block<kFrameSize, kFrameSize>(kFrameSize * fa, kFrameSize * fb).noalias() -=
            t * w_[p.first_pair + b];
      }
    }
  }
  step_.resize(frames_at + n);
  if (n > 0) {
    const Eigen::LLT<Eigen::MatrixXd, Eigen::Upper> llt(s);
    if (llt.info() != Eigen::Success) return false;
    step_.tail(n) = llt.solve(rhs);
  }
  w_step_.resize(pair_frames_.size());  // W_a dx_fa, for the back-substitution and the model
  for (int i = 0; i < P; ++i) {
    const Point& p = points_[solved_points_[i]];
    Vector3d b = g_point_[i];
    for (int a = p.first_pair; a < p.first_pair + p.num_pairs; ++a) {
      w_step_[a].noalias() = w_[a] * step_.segment<kFrameSize>(frames_at + kFrameSize * pair_frames_[a]);
      b += w_step_[a];
    }
    step_.segment<kPointSize>(kPointSize * i).noalias() = -(v_inverse_[i] * b);
  }
  if (!step_.allFinite()) return false;
  // The model's cost change -(g . dx + dx^T J^T J dx / 2), the quadratic form by blocks.
  const auto dx_f = step_.tail(n);
  double g_dx = g_frame_.dot(dx_f);
  double quadratic = dx_f.dot(u_ * dx_f);
  for (int i = 0; i < P; ++i) {
    const Point& p = points_[solved_points_[i]];
    const Vector3d dx_p = step_.segment<kPointSize>(kPointSize * i);
    g_dx += g_point_[i].dot(dx_p);
    double cross = 0.0;
    for (int a = p.first_pair; a < p.first_pair + p.num_pairs; ++a) cross += dx_p.dot(w_step_[a]);
    quadratic += dx_p.dot(v_[i] * dx_p) + 2.0 * cross;
  }
  *model_cost_change = -(g_dx + 0.5 * quadratic);
  *step_norm = step_.norm();
  return true;
}

void SchurLeastSquares::Gather(Eigen::VectorXd* x) const {
  const int P = static_cast<int>(solved_points_.size());
  x->resize(kPointSize * P + kFrameSize * num_free_);
  for (int i = 0; i < P; ++i) {
    x->segment<kPointSize>(kPointSize * i) = Eigen::Map<const Vector3d>(points_[solved_points_[i]].values);
  }
  for (const Frame& f : frames_) {
    if (f.free >= 0) {
      x->segment<kFrameSize>(kPointSize * P + kFrameSize * f.free) = Eigen::Map<const Vector6d>(f.values);
    }
  }
}

void SchurLeastSquares::Scatter(const Eigen::VectorXd& x) {
  const int P = static_cast<int>(solved_points_.size());
  for (int i = 0; i < P; ++i) {
    Eigen::Map<Vector3d>(points_[solved_points_[i]].values) = x.segment<kPointSize>(kPointSize * i);
  }
  for (const Frame& f : frames_) {
    if (f.free >= 0) {
      Eigen::Map<Vector6d>(f.values) = x.segment<kFrameSize>(kPointSize * P + kFrameSize * f.free);
    }
  }
}

bool SchurLeastSquares::Cost(double* cost) {
  *cost = 0.0;
  double f[kMaxRows];
  auto add = [&](int index, int /*point*/) {
    double c = 0.0;
    if (!EvaluateResidual(residuals_[index], &c, f, nullptr)) return false;
    *cost += c;
    return true;
  };
  return ForEachResidual(add) && std::isfinite(*cost);
}

bool SchurLeastSquares::TryStep(double* cost) {
  Gather(&x_);
  Scatter(x_ + step_);
  Prepare(false);
  return Cost(cost);
}

void SchurLeastSquares::Reject() { Scatter(x_); }

TrustRegionSummary SchurLeastSquares::Solve(const TrustRegionOptions& options) {
  Structure();
  if (solved_points_.empty() && frame_residuals_.empty()) return {};
  Eigen::VectorXd start;
  Gather(&start);
  const TrustRegionSummary summary = MinimizeTrustRegion(*this, options);
  if (!summary.usable) Scatter(start);
  Prepare(false);  // for the values the solve leaves
  return summary;
}

bool SchurLeastSquares::RawNorm(int residual, double* norm) const {
  double f[kMaxRows], s = 0.0;
  if (!EvaluateRaw(residuals_[residual], f, nullptr, &s)) return false;
  *norm = std::sqrt(s);
  return true;
}

}  // namespace galimo::backend
