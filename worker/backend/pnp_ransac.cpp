#include "worker/backend/pnp_ransac.hpp"

#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "common/random.hpp"

namespace galimo::backend {
namespace {

using Matrix12d = Eigen::Matrix<double, 12, 12>;
using Vector12d = Eigen::Matrix<double, 12, 1>;
using Vector10d = Eigen::Matrix<double, 10, 1>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6x10d = Eigen::Matrix<double, 6, 10>;

constexpr int kSampleSize = 5;  // EPnP's minimal sample in the RANSAC (OpenCV's choice as well)
constexpr int kGaussNewtonIterations = 5;  // EPnP paper, sec. 3.4 (a handful suffice)
// The control point pairs whose distances EPnP preserves (rows of L and rho).
constexpr std::array<std::array<int, 2>, 6> kPairs{{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}};

// The correspondences of one solve: points[index[i]], pixels[index[i]] for i < n (index null: i).
struct Selection {
  const Eigen::Vector3d* points = nullptr;
  const Eigen::Vector2d* pixels = nullptr;
  const int* index = nullptr;
  int n = 0;
  const Eigen::Vector3d& Point(int i) const { return points[index ? index[i] : i]; }
  const Eigen::Vector2d& Pixel(int i) const { return pixels[index ? index[i] : i]; }
};

// Betas of the null-space combination: camera control points c_j = sum_i beta_i v_i[3j .. 3j+2].
using Betas = Eigen::Vector4d;

// EPnP (IJCV 2009). Every point is a barycentric combination of four control points
// (alphas, the same in the world and in the camera frame); the camera control points lie in the
// null space of M^T M (12 x 12), spanned by its four weakest eigenvectors; the betas combining
// them come from the preserved control point distances (L beta^2 = rho), three closed-form guesses
// each refined by Gauss-Newton; the pose is the rigid alignment of the points in both frames.
class Epnp {
 public:
  Epnp(const Selection& s, const CameraIntrinsics& k) : s_(s), k_(k), world_(3, s.n), alphas_(4, s.n) {}

  std::optional<Eigen::Isometry3d> Solve() {
    if (!ChooseControlPoints()) return std::nullopt;
    NullSpace();
    std::optional<Eigen::Isometry3d> best;
    double best_error = std::numeric_limits<double>::infinity();
    for (const Betas& guess : {GuessFourBetas(), GuessTwoBetas(), GuessThreeBetas()}) {
      Betas beta = guess;
      GaussNewton(&beta);
      if (!beta.allFinite()) continue;
      const std::optional<Eigen::Isometry3d> T = Pose(beta);
      if (!T) continue;
      const double error = MeanReprojectionError(*T);
      if (error < best_error) {
        best_error = error;
        best = T;
      }
    }
    return best;
  }

 private:
  // The centroid and the principal axes scaled by the points' spread along them; alphas against
  // them. A flat (or collinear) set has no spread along its last axes: their alphas are 0.
  bool ChooseControlPoints() {
    const int n = s_.n;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) centroid += s_.Point(i);
    centroid /= n;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d d = s_.Point(i) - centroid;
      scatter.noalias() += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
    const double largest = std::sqrt(std::max(pca.eigenvalues()(2), 0.0) / n);
    if (!(largest > 0.0) || !std::isfinite(largest)) return false;
    control_world_[0] = centroid;
    Eigen::Matrix3d to_alpha;  // rows: axis^T / spread (0 for a vanishing spread)
    for (int j = 0; j < 3; ++j) {
      const double spread = std::sqrt(std::max(pca.eigenvalues()(2 - j), 0.0) / n);
      const Eigen::Vector3d axis = pca.eigenvectors().col(2 - j);
      control_world_[j + 1] = centroid + spread * axis;
      to_alpha.row(j) = Eigen::RowVector3d::Zero();
      if (spread > 1e-12 * largest) to_alpha.row(j) = axis.transpose() / spread;
    }
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d a = to_alpha * (s_.Point(i) - centroid);
      alphas_.col(i) << 1.0 - a.sum(), a;
      world_.col(i) = s_.Point(i);
    }
    return true;
  }

  // The four eigenvectors of M^T M with the smallest eigenvalues (v_.col(0) the smallest), and
  // the distance equations L, rho over them. For a flat set the last control point's columns of M
  // are 0: three of the four span its free position, which the distances then fix.
  void NullSpace() {
    Matrix12d mtm = Matrix12d::Zero();
    for (int i = 0; i < s_.n; ++i) {
      const Eigen::Vector2d& uv = s_.Pixel(i);
      Vector12d row_u, row_v;
      for (int j = 0; j < 4; ++j) {
        const double a = alphas_(j, i);
        row_u.segment<3>(3 * j) << a * k_.fx, 0.0, a * (k_.cx - uv.x());
        row_v.segment<3>(3 * j) << 0.0, a * k_.fy, a * (k_.cy - uv.y());
      }
      mtm.noalias() += row_u * row_u.transpose() + row_v * row_v.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Matrix12d> eigen(mtm);
    v_ = eigen.eigenvectors().leftCols<4>();
    for (int p = 0; p < 6; ++p) {
      const int a = kPairs[p][0], b = kPairs[p][1];
      Eigen::Matrix<double, 3, 4> d;
      for (int i = 0; i < 4; ++i) d.col(i) = v_.col(i).segment<3>(3 * a) - v_.col(i).segment<3>(3 * b);
      const Eigen::Matrix4d g = d.transpose() * d;
      // Columns: beta11, beta12, beta22, beta13, beta23, beta33, beta14, beta24, beta34, beta44.
      l_.row(p) << g(0, 0), 2 * g(0, 1), g(1, 1), 2 * g(0, 2), 2 * g(1, 2), g(2, 2), 2 * g(0, 3),
          2 * g(1, 3), 2 * g(2, 3), g(3, 3);
      rho_(p) = (control_world_[a] - control_world_[b]).squaredNorm();
    }
  }

  // Least squares of L's columns `cols` against rho, minimum norm when they are dependent.
  template <int N>
  Eigen::Matrix<double, N, 1> SolveColumns(const std::array<int, N>& cols) const {
    Eigen::Matrix<double, 6, N> a;
    for (int c = 0; c < N; ++c) a.col(c) = l_.col(cols[c]);
    return a.completeOrthogonalDecomposition().solve(rho_);
  }

  // Four betas from beta11, beta12, beta13, beta14 (the other products taken as free).
  Betas GuessFourBetas() const {
    const Eigen::Vector4d b = SolveColumns<4>({0, 1, 3, 6});
    const double b0 = std::sqrt(std::abs(b(0)));
    const double sign = b(0) < 0 ? -1.0 : 1.0;
    return {b0, sign * b(1) / b0, sign * b(2) / b0, sign * b(3) / b0};
  }

  // Two betas from beta11, beta12, beta22.
  Betas GuessTwoBetas() const {
    const Eigen::Vector3d b = SolveColumns<3>({0, 1, 2});
    return FirstTwo(b(0), b(1), b(2));
  }

  // Three betas from beta11, beta12, beta22, beta13, beta23.
  Betas GuessThreeBetas() const {
    const Eigen::Matrix<double, 5, 1> b = SolveColumns<5>({0, 1, 2, 3, 4});
    Betas beta = FirstTwo(b(0), b(1), b(2));
    beta(2) = b(3) / beta(0);
    return beta;
  }

  // beta1, beta2 from beta11, beta12, beta22 (the others 0).
  static Betas FirstTwo(double b11, double b12, double b22) {
    double beta0, beta1;
    if (b11 < 0) {
      beta0 = std::sqrt(-b11);
      beta1 = b22 < 0 ? std::sqrt(-b22) : 0.0;
    } else {
      beta0 = std::sqrt(b11);
      beta1 = b22 > 0 ? std::sqrt(b22) : 0.0;
    }
    if (b12 < 0) beta0 = -beta0;
    return {beta0, beta1, 0.0, 0.0};
  }

  // Gauss-Newton on the six distance equations L (beta products) = rho.
  void GaussNewton(Betas* beta) const {
    for (int it = 0; it < kGaussNewtonIterations; ++it) {
      const Betas& b = *beta;
      Vector10d products;
      products << b(0) * b(0), b(0) * b(1), b(1) * b(1), b(0) * b(2), b(1) * b(2), b(2) * b(2),
          b(0) * b(3), b(1) * b(3), b(2) * b(3), b(3) * b(3);
      Eigen::Matrix<double, 6, 4> jacobian;
      for (int p = 0; p < 6; ++p) {
        const auto l = l_.row(p);
        jacobian.row(p) << 2 * l(0) * b(0) + l(1) * b(1) + l(3) * b(2) + l(6) * b(3),
            l(1) * b(0) + 2 * l(2) * b(1) + l(4) * b(2) + l(7) * b(3),
            l(3) * b(0) + l(4) * b(1) + 2 * l(5) * b(2) + l(8) * b(3),
            l(6) * b(0) + l(7) * b(1) + l(8) * b(2) + 2 * l(9) * b(3);
      }
      const Vector6d residual = rho_ - l_ * products;
      // Normal equations: 4 x 4, an LDL^T for a fraction of a 6 x 4 QR's work.
      *beta += (jacobian.transpose() * jacobian).ldlt().solve(jacobian.transpose() * residual);
    }
  }

  // The points in the camera frame from the betas (in front of it), aligned with the world points.
  std::optional<Eigen::Isometry3d> Pose(const Betas& beta) const {
    Eigen::Matrix<double, 3, 4> control_camera;
    for (int j = 0; j < 4; ++j) control_camera.col(j) = (v_.middleRows<3>(3 * j) * beta);
    Eigen::Matrix3Xd camera = control_camera * alphas_;
    if (camera(2, 0) < 0) camera = -camera;
    Eigen::Isometry3d T;
    T.matrix() = Eigen::umeyama(world_, camera, false);
    if (!T.matrix().allFinite()) return std::nullopt;
    return T;
  }

  double MeanReprojectionError(const Eigen::Isometry3d& T) const {
    double sum = 0.0;
    for (int i = 0; i < s_.n; ++i) sum += (k_.Project(T * s_.Point(i)) - s_.Pixel(i)).norm();
    return sum / s_.n;
  }

  const Selection& s_;
  const CameraIntrinsics& k_;
  std::array<Eigen::Vector3d, 4> control_world_;
  Eigen::Matrix3Xd world_;            // the points, one column each
  Eigen::Matrix4Xd alphas_;           // one column per correspondence
  Eigen::Matrix<double, 12, 4> v_;    // null-space basis
  Matrix6x10d l_;
  Vector6d rho_;
};

// Marks the correspondences that `T` reprojects within threshold_px; returns how many.
int MarkInliers(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector2d>& pixels,
                const CameraIntrinsics& k, const Eigen::Isometry3d& T, double threshold_px,
                std::vector<unsigned char>* mask) {
  const double limit = threshold_px * threshold_px;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  int count = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    // False for NaN (a point at depth 0).
    const bool inlier = (k.Project(R * points[i] + t) - pixels[i]).squaredNorm() <= limit;
    (*mask)[i] = inlier;
    count += inlier;
  }
  return count;
}

// Distinct indices in [0, n), n > kSampleSize.
void DrawSample(int n, Rng* rng, std::array<int, kSampleSize>* sample) {
  for (int i = 0; i < kSampleSize; ++i) {
    int& index = (*sample)[i];
    do {
      index = static_cast<int>(rng->UniformIndex(n));
    } while (std::find(sample->begin(), sample->begin() + i, index) != sample->begin() + i);
  }
}

// The RANSAC loop: the inlier mask of the best sample's model, all 0 when no model has
// kSampleSize inliers. Precondition: points.size() > kSampleSize.
std::vector<unsigned char> BestConsensus(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector2d>& pixels,
                                         const CameraIntrinsics& k, const PnpRansacOptions& options) {
  const int n = static_cast<int>(points.size());
  Rng rng(options.seed);
  std::array<int, kSampleSize> sample;
  std::vector<unsigned char> mask(n), best_mask(n);
  int best_count = 0;
  int iterations = std::max(options.max_iterations, 1);
  for (int iteration = 0; iteration < iterations; ++iteration) {
    DrawSample(n, &rng, &sample);
    const Selection selection{points.data(), pixels.data(), sample.data(), kSampleSize};
    const std::optional<Eigen::Isometry3d> T = Epnp(selection, k).Solve();
    if (!T) continue;
    const int count = MarkInliers(points, pixels, k, *T, options.threshold_px, &mask);
    // A model must explain more than its own sample.
    if (count > std::max(best_count, kSampleSize - 1)) {
      best_count = count;
      std::swap(mask, best_mask);
      iterations = RansacIterations(options.confidence, static_cast<double>(n - count) / n,
                                    kSampleSize, iterations);
    }
  }
  return best_mask;
}

}  // namespace

std::optional<Eigen::Isometry3d> SolveEpnp(const std::vector<Eigen::Vector3d>& points,
                                           const std::vector<Eigen::Vector2d>& pixels,
                                           const CameraIntrinsics& k) {
  const Selection all{points.data(), pixels.data(), nullptr, static_cast<int>(points.size())};
  return Epnp(all, k).Solve();
}

int RansacIterations(double confidence, double outlier_share, int sample_size, int max_iterations) {
  const double p = std::clamp(confidence, 0.0, 1.0);
  const double e = std::clamp(outlier_share, 0.0, 1.0);
  const double miss = 1.0 - std::pow(1.0 - e, sample_size);  // a sample holds an outlier
  if (miss < DBL_MIN) return 0;
  const double num = std::log(std::max(1.0 - p, DBL_MIN));
  const double denom = std::log(miss);
  if (denom >= 0 || -num >= max_iterations * -denom) return max_iterations;
  return static_cast<int>(std::lround(num / denom));
}

std::optional<PnpRansacResult> PnpRansac(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<Eigen::Vector2d>& pixels,
                                         const CameraIntrinsics& k, const PnpRansacOptions& options) {
  const int n = static_cast<int>(points.size());
  PnpRansacResult result;
  if (n <= kSampleSize) {
    for (int i = 0; i < n; ++i) result.inliers.push_back(i);
  } else {
    const std::vector<unsigned char> mask = BestConsensus(points, pixels, k, options);
    for (int i = 0; i < n; ++i) {
      if (mask[i]) result.inliers.push_back(i);
    }
    if (result.inliers.empty()) return std::nullopt;
  }
  const Selection inliers{points.data(), pixels.data(), result.inliers.data(),
                          static_cast<int>(result.inliers.size())};
  const std::optional<Eigen::Isometry3d> T = Epnp(inliers, k).Solve();
  if (!T) return std::nullopt;
  result.T_camera_points = *T;
  return result;
}

}  // namespace galimo::backend
