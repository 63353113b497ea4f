// The per-frame motion refinement (analytic residuals, prior_costs.hpp) and the trimmed window
// bundle adjustment (schur_least_squares.hpp), both solved by our Levenberg-Marquardt
// (trust_region.hpp), and the window's Ceres autodiff functors (the reprojection, depth and ground
// residuals, almost every block, are analytic, window_costs.hpp).
// The autodiff functors are kept in one translation unit: their instantiation is the slowest part
// of the build.

#include "worker/backend/optimization.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <set>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "worker/backend/prior_costs.hpp"
#include "worker/backend/schur_least_squares.hpp"
#include "worker/backend/trust_region.hpp"
#include "worker/backend/window_costs.hpp"

namespace galimo::backend {
namespace {

// ---------------------------------------------------------------------------------------------
// Window BA functors. A KF pose is one block pose[6] = (omega, t) of T_cam_world = (Exp(omega)
// R_ref, t) with R_ref the KF's rotation when the window was built (window_costs.hpp): one block
// per KF halves the Schur complement's blocks.

// R p = Exp(omega) (R_ref p).
template <class T>
void Rotate(const T* omega, const Eigen::Matrix3d& reference, const T* p, T* rotated) {
  T p_ref[3];
  for (int i = 0; i < 3; ++i) {
    p_ref[i] = reference(i, 0) * p[0] + reference(i, 1) * p[1] + reference(i, 2) * p[2];
  }
  ceres::AngleAxisRotatePoint(omega, p_ref, rotated);
}

template <class T>
void WorldToCamera(const T* pose, const Eigen::Matrix3d& reference, const T* p_world, T* p_cam) {
  Rotate(pose, reference, p_world, p_cam);
  for (int i = 0; i < 3; ++i) p_cam[i] += pose[3 + i];
}

// Camera centre in the world: -R^T t = -R_ref^T Exp(-omega) t.
template <class T>
void CameraCenter(const T* pose, const Eigen::Matrix3d& reference, T* center) {
  const T minus_omega[3] = {-pose[0], -pose[1], -pose[2]};
  T r_t[3];
  ceres::AngleAxisRotatePoint(minus_omega, pose + 3, r_t);
  for (int i = 0; i < 3; ++i) {
    center[i] = -(reference(0, i) * r_t[0] + reference(1, i) * r_t[1] + reference(2, i) * r_t[2]);
  }
}

// Scale term (the paper's w0): the distance between the two oldest active KFs keeps its value.
struct ScaleCost {
  ScaleCost(double distance_m, const Eigen::Matrix3d& reference0, const Eigen::Matrix3d& reference1)
      : distance_m_(distance_m), reference0_(reference0), reference1_(reference1) {}

  template <class T>
  bool operator()(const T* pose0, const T* pose1, T* residual) const {
    T c0[3], c1[3];
    CameraCenter(pose0, reference0_, c0);
    CameraCenter(pose1, reference1_, c1);
    T d[3];
    for (int i = 0; i < 3; ++i) d[i] = c1[i] - c0[i];
    residual[0] = sqrt(ceres::DotProduct(d, d) + T(1e-18)) - T(distance_m_);
    return true;
  }

  double distance_m_;
  Eigen::Matrix3d reference0_, reference1_;
};

// Plane regularisers (original addGroundplaneRegularization; the normals of consecutive KFs are
// compared in their own frames, as the original does). Planes are plane[6] blocks
// (window_costs.hpp).
struct NormalDifferenceCost {
  NormalDifferenceCost(const NormalReference& reference0, const NormalReference& reference1)
      : reference0_(reference0), reference1_(reference1) {}

  template <class T>
  bool operator()(const T* plane0, const T* plane1, T* residual) const {
    T n0[3], n1[3];
    reference0_.Normal(plane0, n0);
    reference1_.Normal(plane1, n1);
    for (int i = 0; i < 3; ++i) residual[i] = n0[i] - n1[i];
    return true;
  }

  NormalReference reference0_, reference1_;
};

// The motion from KF a to KF b, seen from a, lies in a's ground plane.
struct MotionInPlaneCost {
  MotionInPlaneCost(const Eigen::Matrix3d& reference_a, const Eigen::Matrix3d& reference_b,
                    const NormalReference& normal_a)
      : reference_a_(reference_a), reference_b_(reference_b), normal_a_(normal_a) {}

  template <class T>
  bool operator()(const T* pose_a, const T* pose_b, const T* plane_a, T* residual) const {
    T c_b[3], p[3], n[3];
    CameraCenter(pose_b, reference_b_, c_b);
    WorldToCamera(pose_a, reference_a_, c_b, p);
    normal_a_.Normal(plane_a, n);
    const T norm = sqrt(ceres::DotProduct(p, p) + T(1e-12));
    residual[0] = ceres::DotProduct(n, p) / norm;
    return true;
  }

  Eigen::Matrix3d reference_a_, reference_b_;
  NormalReference normal_a_;
};

struct NormalUpCost {
  explicit NormalUpCost(const NormalReference& reference) : reference_(reference) {}

  template <class T>
  bool operator()(const T* plane, T* residual) const {
    T n[3];
    reference_.Normal(plane, n);
    residual[0] = n[0];
    residual[1] = n[1] + T(1.0);  // up is -y in the camera frame
    residual[2] = n[2];
    return true;
  }

  NormalReference reference_;
};

ceres::LossFunction* Weighted(ceres::LossFunction* loss, double weight) {
  return new ceres::ScaledLoss(loss, weight, ceres::TAKE_OWNERSHIP);
}

// ---------------------------------------------------------------------------------------------
// Motion refinement.

// The refinement's residuals and their losses, owned here: one allocation per kind instead of
// two per residual (thousands per frame).
struct PriorResiduals {
  explicit PriorResiduals(const MotionPriorOptions& options)
      : reprojection_loss(options.reprojection_loss_px),
        epipolar_loss(new ceres::CauchyLoss(options.epipolar_loss_px), options.epipolar_weight,
                      ceres::TAKE_OWNERSHIP) {}

  std::deque<PriorReprojectionCost> reprojection;  // deques: Ceres cost functions do not move
  std::deque<PriorEpipolarCost> epipolar;
  ceres::CauchyLoss reprojection_loss;
  ceres::ScaledLoss epipolar_loss;
};

void AddPriorResiduals(const std::vector<PriorCorrespondence>& correspondences,
                       const std::vector<int>& pnp_inliers, const CameraIntrinsics& k,
                       const MotionPriorOptions& options, const PriorRotations& rotations,
                       PriorResiduals& residuals) {
  auto add_reprojection = [&](const PriorCorrespondence& c) {
    const Eigen::Vector3d p_prev = k.BackProject(c.uv_prev.x(), c.uv_prev.y(), c.depth_prev_m);
    residuals.reprojection.emplace_back(p_prev, c.uv_cur, k, &rotations);
  };
  if (pnp_inliers.empty()) {
    for (const PriorCorrespondence& c : correspondences) {
      if (c.depth_prev_m > 0.0) add_reprojection(c);
    }
  } else {
    for (int i : pnp_inliers) add_reprojection(correspondences[i]);
  }
  int without_depth = 0;
  for (const PriorCorrespondence& c : correspondences) without_depth += c.depth_prev_m <= 0.0;
  if (options.max_epipolar_points == 0 || options.epipolar_weight == 0.0) return;
  // An even stride caps the cost of frames with thousands of depthless tracks.
  const int stride = std::max(1, (without_depth + options.max_epipolar_points - 1) /
                                     options.max_epipolar_points);
  const double focal_px = 0.5 * (k.fx + k.fy);
  int index = 0;
  for (const PriorCorrespondence& c : correspondences) {
    if (c.depth_prev_m > 0.0 || (index++ % stride) != 0) continue;
    residuals.epipolar.emplace_back(k.Ray(c.uv_prev.x(), c.uv_prev.y()),
                                    k.Ray(c.uv_cur.x(), c.uv_cur.y()), focal_px, &rotations);
  }
}

// The refinement's least squares over x = (aa, t) for MinimizeTrustRegion (trust_region.hpp) on
// its 6 x 6 normal equations (docs/design.md, "Motion prior"). Ceres spent more on its
// per-residual bookkeeping (scratch Jacobians copied into a dense N x 6 matrix, validity checks, a
// QR of that matrix) than on the residuals themselves.
class MotionLeastSquares {
 public:
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;

  MotionLeastSquares(const PriorResiduals& residuals, PriorRotations& rotations, double* aa,
                     double* t)
      : residuals_(residuals), rotations_(rotations), aa_(aa), t_(t) {
    x_ << aa[0], aa[1], aa[2], t[0], t[1], t[2];
  }

  bool Linearize() {
    if (!Evaluate(x_, &cost_, &jtj_, &jtf_)) return false;
    if (!scaled_) {  // Ceres's Jacobi scaling, fixed at the first point: the LM diagonal is
                     // clamped in the scaled columns
      for (int i = 0; i < 6; ++i) scale_[i] = 1.0 / (1.0 + std::sqrt(jtj_(i, i)));
      scaled_ = true;
    }
    return true;
  }
  double cost() const { return cost_; }
  double GradientMaxNorm() const { return jtf_.lpNorm<Eigen::Infinity>(); }
  double PointNorm() const { return x_.norm(); }
  bool ComputeStep(double radius, double* model_cost_change, double* step_norm) {
    using O = TrustRegionOptions;
    Matrix6d lhs = jtj_;
    for (int i = 0; i < 6; ++i) {
      const double scaled =
          std::clamp(jtj_(i, i) * scale_[i] * scale_[i], O::kMinDiagonal, O::kMaxDiagonal);
      lhs(i, i) += scaled / (scale_[i] * scale_[i]) / radius;
    }
    step_ = lhs.ldlt().solve(-jtf_);
    if (!step_.allFinite()) return false;
    *model_cost_change = -(jtf_.dot(step_) + 0.5 * step_.dot(jtj_ * step_));
    *step_norm = step_.norm();
    return true;
  }
  bool TryStep(double* cost) {
    previous_ = x_;
    x_ += step_;
    return Evaluate(x_, cost, nullptr, nullptr);
  }
  void Reject() { x_ = previous_; }
  // The point into aa and t.
  void Write() {
    for (int i = 0; i < 3; ++i) aa_[i] = x_[i], t_[i] = x_[3 + i];
  }

 private:
  // cost = 1/2 sum rho(|f_i|^2) at x, and J^T J and J^T f of the residuals and Jacobians as
  // LossCorrection (trust_region.hpp) rescales them for the loss.
  bool Evaluate(const Vector6d& x, double* cost, Matrix6d* jtj, Vector6d* jtf) {
    for (int i = 0; i < 3; ++i) aa_[i] = x[i], t_[i] = x[3 + i];
    rotations_.Prepare();
    *cost = 0.0;
    if (jtj) jtj->setZero(), jtf->setZero();
    const double* parameters[2] = {aa_, t_};
    auto add = [&](const ceres::CostFunction& residual, const ceres::LossFunction& loss) {
      const int rows = residual.num_residuals();  // 1 or 2
      double f[2], d_aa[6], d_t[6];
      double* jacobians[2] = {d_aa, d_t};
      if (!residual.Evaluate(parameters, f, jtj ? jacobians : nullptr)) return false;
      double s = 0.0;
      for (int r = 0; r < rows; ++r) s += f[r] * f[r];
      double rho[3];
      loss.Evaluate(s, rho);
      *cost += 0.5 * rho[0];
      if (!jtj) return true;
      const LossCorrection correction(s, rho);
      const double sqrt_rho1 = correction.sqrt_rho1, alpha_sq_norm = correction.alpha_sq_norm;
      const double residual_scaling = correction.residual_scaling;
      Eigen::Matrix<double, 2, 6> J;
      for (int r = 0; r < rows; ++r) {
        for (int c = 0; c < 3; ++c) J(r, c) = d_aa[3 * r + c], J(r, 3 + c) = d_t[3 * r + c];
      }
      if (rows == 1) {
        const Vector6d j = sqrt_rho1 * (1.0 - alpha_sq_norm * f[0] * f[0]) * J.row(0).transpose();
        jtj->selfadjointView<Eigen::Lower>().rankUpdate(j);
        *jtf += j * (residual_scaling * f[0]);
      } else {
        const Eigen::Map<const Eigen::Vector2d> f_map(f);
        const Eigen::Matrix<double, 2, 6> Jc =
            sqrt_rho1 * (J - alpha_sq_norm * f_map * (f_map.transpose() * J));
        jtj->selfadjointView<Eigen::Lower>().rankUpdate(Jc.transpose());
        *jtf += Jc.transpose() * (residual_scaling * f_map);
      }
      return true;
    };
    for (const PriorReprojectionCost& r : residuals_.reprojection) {
      if (!add(r, residuals_.reprojection_loss)) return false;
    }
    for (const PriorEpipolarCost& r : residuals_.epipolar) {
      if (!add(r, residuals_.epipolar_loss)) return false;
    }
    if (jtj) *jtj = jtj->selfadjointView<Eigen::Lower>();
    return std::isfinite(*cost);
  }

  const PriorResiduals& residuals_;
  PriorRotations& rotations_;
  double* aa_;
  double* t_;
  Vector6d x_, previous_, step_, jtf_, scale_;
  Matrix6d jtj_;
  double cost_ = 0.0;
  bool scaled_ = false;
};

}  // namespace

Eigen::Isometry3d RefineMotion(const std::vector<PriorCorrespondence>& correspondences,
                               const std::vector<int>& pnp_inliers,
                               const CameraIntrinsics& intrinsics,
                               const MotionPriorOptions& options,
                               const Eigen::Isometry3d& T_cur_prev_init) {
  double aa[3], t[3];
  const Eigen::AngleAxisd angle_axis(T_cur_prev_init.linear());
  const Eigen::Vector3d aa_init = angle_axis.angle() * angle_axis.axis();
  for (int i = 0; i < 3; ++i) {
    aa[i] = aa_init[i];
    t[i] = T_cur_prev_init.translation()[i];
  }
  PriorRotations rotations(aa);  // R(aa) and R(-aa), shared by every residual
  PriorResiduals residuals(options);
  AddPriorResiduals(correspondences, pnp_inliers, intrinsics, options, rotations, residuals);
  if (residuals.reprojection.empty() && residuals.epipolar.empty()) return T_cur_prev_init;
  MotionLeastSquares least_squares(residuals, rotations, aa, t);
  TrustRegionOptions solve;
  solve.max_iterations = options.max_iterations;
  if (!MinimizeTrustRegion(least_squares, solve).usable) return T_cur_prev_init;
  least_squares.Write();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d aa_out(aa[0], aa[1], aa[2]);
  if (aa_out.norm() > 0.0) T.linear() = Eigen::AngleAxisd(aa_out.norm(), aa_out.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  return T;
}

// ---------------------------------------------------------------------------------------------
// Window bundle adjustment.
namespace {

enum ResidualType { kReprojection = 0, kDepth = 1, kGround = 2 };

// The window's parameters copied into one buffer with a fixed layout (landmarks by id, then per
// active KF oldest first: pose[6] = (omega, t), plane[6] = (a, d, 0, 0, 0)), and each KF's
// reference rotation and normal (window_costs.hpp): one allocation, and values that the solver
// gathers and scatters in a fixed order.
class WindowParameters {
 public:
  static constexpr int kKeyframeSize = 6 + kPlaneSize;

  WindowParameters(const WindowInput& input, const std::vector<Keyframe>& keyframes,
                   const LandmarkMap& landmarks)
      : input_(input), slots_(keyframes.size(), -1) {
    values_.reserve(3 * input.selected.size() + kKeyframeSize * input.active.size());
    for (std::uint64_t id : input.selected) {
      const auto& p = landmarks.at(id).p_world;
      values_.insert(values_.end(), p.begin(), p.end());
    }
    for (std::size_t slot = 0; slot < input.active.size(); ++slot) {
      const Keyframe& kf = keyframes[input.active[slot]];
      slots_[input.active[slot]] = static_cast<int>(slot);
      const auto& q = kf.q_cam_world;
      references_.emplace_back(q[0], q[1], q[2], q[3]);
      values_.insert(values_.end(), {0.0, 0.0, 0.0});
      values_.insert(values_.end(), kf.t_cam_world.begin(), kf.t_cam_world.end());
      const auto& n = kf.plane_normal;
      normals_.emplace_back(Eigen::Vector3d(n[0], n[1], n[2]));
      values_.insert(values_.end(), {0.0, 0.0, kf.plane_distance, 0.0, 0.0, 0.0});
    }
  }

  int slot(int kf) const { return slots_[kf]; }  // -1 when the KF is not active
  double* landmark(std::uint64_t id) {
    const auto it = std::lower_bound(input_.selected.begin(), input_.selected.end(), id);
    return values_.data() + 3 * (it - input_.selected.begin());
  }
  double* pose(int slot) { return keyframe(slot); }
  double* plane(int slot) { return keyframe(slot) + 6; }
  const NormalReference& normal(int slot) const { return normals_[slot]; }
  // R_ref of the KF in `slot`: its rotation when the window was built.
  Eigen::Matrix3d reference(int slot) const { return references_[slot].toRotationMatrix(); }

  void WriteBack(std::vector<Keyframe>& keyframes, LandmarkMap& landmarks) {
    for (std::uint64_t id : input_.selected) {
      const double* p = landmark(id);
      landmarks.at(id).p_world = {p[0], p[1], p[2]};
    }
    for (std::size_t slot = 0; slot < input_.active.size(); ++slot) {
      Keyframe& kf = keyframes[input_.active[slot]];
      const double* x = keyframe(static_cast<int>(slot));
      const Eigen::Vector3d omega(x[0], x[1], x[2]);
      if (omega != Eigen::Vector3d::Zero()) {  // R = Exp(omega) R_ref
        const Eigen::Quaterniond q =
            (Eigen::Quaterniond(Eigen::AngleAxisd(omega.norm(), omega.normalized())) *
             references_[slot])
                .normalized();
        kf.q_cam_world = {q.w(), q.x(), q.y(), q.z()};
      }
      std::copy(x + 3, x + 6, kf.t_cam_world.begin());
      const double* plane = x + 6;
      if (plane[0] != 0.0 || plane[1] != 0.0) {
        const Eigen::Vector3d n = normals_[slot].Normal(plane, nullptr);
        kf.plane_normal = {n[0], n[1], n[2]};
      }
      kf.plane_distance = plane[kPlaneDistance];
    }
  }

 private:
  double* keyframe(int slot) {
    return values_.data() + 3 * input_.selected.size() + kKeyframeSize * slot;
  }

  const WindowInput& input_;
  std::vector<int> slots_;
  std::vector<double> values_;
  std::vector<Eigen::Quaterniond> references_;
  std::vector<NormalReference> normals_;
};

// The window's least squares (schur_least_squares.hpp): frame blocks 2 slot (pose) and 2 slot + 1
// (plane) of each active KF, a point per landmark with residuals.
class WindowProblem {
 public:
  WindowProblem(const WindowInput& input, const BundleAdjustmentOptions& options,
                const std::vector<Keyframe>& keyframes, const LandmarkMap& landmarks,
                WindowParameters& parameters)
      : input_(input), options_(options), keyframes_(keyframes), landmarks_(landmarks),
        x_(parameters), least_squares_(&rotations_) {}

  void Build() {
    for (int slot = 0; slot < static_cast<int>(input_.active.size()); ++slot) {
      rotations_.Add(x_.pose(slot), x_.reference(slot));
      least_squares_.AddFrame(x_.pose(slot));
      least_squares_.AddFrame(x_.plane(slot));
    }
    for (std::uint64_t id : input_.selected) AddLandmark(landmarks_.at(id));
    AddScaleTerm();
    if (!blocks_[kGround].empty()) AddPlaneRegularization();
    FixGaugeAndPlanes();
  }

  // Original solveTrimmed step 3: all residuals of a trimmed landmark go (the scale term keeps
  // the weight computed before trimming, as in the original); a point without residuals is left
  // out of the solves.
  void Remove(const std::set<std::uint64_t>& trimmed) {
    auto gone = [&](const Block& b) { return trimmed.count(b.landmark) > 0; };
    for (auto& blocks : blocks_) {
      for (const Block& b : blocks) {
        if (gone(b)) least_squares_.RemoveResidual(b.id);
      }
      blocks.erase(std::remove_if(blocks.begin(), blocks.end(), gone), blocks.end());
    }
  }

  // Solves with at most `iterations` (no time limit: determinism).
  TrustRegionSummary Solve(int iterations) {
    TrustRegionOptions solve;
    solve.max_iterations = iterations;
    solve.function_tolerance = options_.function_tolerance;
    return least_squares_.Solve(solve);
  }

  // Per residual type (reprojection, depth): landmarks whose largest raw residual norm is in the
  // top (1 - q) fraction (original TrimmerQuantile), when the type has >= min_groups landmarks.
  std::set<std::uint64_t> TrimmedLandmarks(double quantile) const {
    std::set<std::uint64_t> trimmed;
    for (int type : {kReprojection, kDepth}) {
      const std::vector<std::pair<double, std::uint64_t>> worst = LargestResiduals(type);
      if (static_cast<int>(worst.size()) < options_.min_groups_for_trimming) continue;
      const auto keep = static_cast<std::size_t>(std::floor(worst.size() * quantile));
      for (std::size_t i = keep; i < worst.size(); ++i) trimmed.insert(worst[i].second);
    }
    return trimmed;
  }

  int count(ResidualType type) const { return static_cast<int>(blocks_[type].size()); }
  bool scale_term() const { return scale_term_; }

 private:
  struct Block {
    int id;  // the residual in least_squares_
    std::uint64_t landmark;
  };

  // Cauchy losses of reprojection / depth, one object per (type, weight): thousands of blocks
  // share two weights (1 and shrubbery_weight), so this saves thousands of allocations.
  ceres::LossFunction* SharedLoss(ResidualType type, double weight) {
    ceres::LossFunction*& loss = shared_[type][weight == 1.0 ? 0 : 1];
    if (!loss) {
      const double scale = type == kReprojection ? options_.reprojection_loss_px : options_.depth_loss_m;
      loss = Owned(Weighted(new ceres::CauchyLoss(scale), weight));
    }
    return loss;
  }
  ceres::LossFunction* Owned(ceres::LossFunction* loss) {
    losses_.emplace_back(loss);
    return loss;
  }
  ceres::CostFunction* Owned(ceres::CostFunction* cost) {
    costs_.emplace_back(cost);
    return cost;
  }

  void AddLandmark(const Landmark& landmark) {
    const double weight = landmark.shrubbery ? input_.shrubbery_weight : 1.0;
    // A landmark needs two active views or one depth; a single ray leaves it unconstrained.
    int views = 0, depths = 0;
    for (int kf : landmark.keyframes) {
      if (x_.slot(kf) < 0) continue;
      ++views;
      depths += keyframes_[kf].Find(landmark.id)->depth_kind != DepthKind::kNone;
    }
    if (views == 0 || (views < 2 && depths == 0)) return;
    const int point = least_squares_.AddPoint(x_.landmark(landmark.id));
    for (int kf : landmark.keyframes) {
      if (x_.slot(kf) >= 0) AddObservation(landmark.id, kf, weight, point);
    }
    if (landmark.ground) AddGroundResidual(landmark, point);
  }

  static SchurLeastSquares::Block Pose(int slot) { return {false, 2 * slot}; }
  static SchurLeastSquares::Block Plane(int slot) { return {false, 2 * slot + 1}; }
  static SchurLeastSquares::Block Point(int point) { return {true, point}; }

  void AddObservation(std::uint64_t id, int kf, double weight, int point) {
    const TrackObservation& obs = *keyframes_[kf].Find(id);
    const int slot = x_.slot(kf);
    blocks_[kReprojection].push_back(
        {least_squares_.AddResidual(
             &reprojection_costs_.emplace_back(obs.u, obs.v, input_.intrinsics, &rotations_.at(slot)),
             SharedLoss(kReprojection, weight), {Pose(slot), Point(point)}),
         id});
    if (obs.depth_kind == DepthKind::kNone || obs.depth_m <= 0.0f) return;
    blocks_[kDepth].push_back(
        {least_squares_.AddResidual(&depth_costs_.emplace_back(obs.depth_m, &rotations_.at(slot)),
                                    SharedLoss(kDepth, weight), {Pose(slot), Point(point)}),
         id});
  }

  // The active KF nearest to the landmark carries its plane residual (docs/design.md, "Bundle
  // adjustment and trimming").
  void AddGroundResidual(const Landmark& landmark, int point) {
    int nearest = -1;
    double nearest_m = options_.ground_range_m;
    for (int slot = 0; slot < static_cast<int>(input_.active.size()); ++slot) {
      const double d = (keyframes_[input_.active[slot]].position_world() - landmark.position()).norm();
      if (d < nearest_m) nearest_m = d, nearest = slot;
    }
    if (nearest < 0) return;
    const double weight = options_.ground_weight * (1.0 - nearest_m / options_.ground_range_m);
    blocks_[kGround].push_back(
        {least_squares_.AddResidual(
             &ground_costs_.emplace_back(&rotations_.at(nearest), &x_.normal(nearest),
                                         &distances_free_),
             Owned(Weighted(new ceres::HuberLoss(options_.ground_huber_m), weight)),
             {Pose(nearest), Plane(nearest), Point(point)}),
         landmark.id});
  }

  // Original solve(): scale observed by depth or ground residuals gets 1000 / (n_depth + n_gp)
  // unless there are >= 30 ground residuals; unobserved scale gets 1000.
  void AddScaleTerm() {
    scale_term_ = false;
    if (input_.active.size() < 2) return;
    const int n_depth = count(kDepth), n_gp = count(kGround);
    const bool observed =
        n_depth > options_.scale_observed_count || n_gp > options_.scale_observed_count;
    if (observed && n_gp >= options_.ground_count_no_scale) return;
    const double weight =
        observed ? options_.scale_weight / (n_depth + n_gp) : options_.scale_weight;
    const Keyframe& k0 = keyframes_[input_.active[0]];
    const Keyframe& k1 = keyframes_[input_.active[1]];
    const double distance_m = (k1.position_world() - k0.position_world()).norm();
    least_squares_.AddResidual(
        Owned(new ceres::AutoDiffCostFunction<ScaleCost, 1, 6, 6>(
            new ScaleCost(distance_m, rotations_.at(0).reference(), rotations_.at(1).reference()))),
        Owned(Weighted(nullptr, weight)), {Pose(0), Pose(1)});
    scale_term_ = true;
  }

  void AddPlaneRegularization() {
    const double w = options_.plane_regularization_weight;
    const int n = static_cast<int>(input_.active.size());
    for (int a = 0; a < n; ++a) {
      least_squares_.AddResidual(
          Owned(new ceres::AutoDiffCostFunction<NormalUpCost, 3, kPlaneSize>(
              new NormalUpCost(x_.normal(a)))),
          Owned(Weighted(nullptr, w)), {Plane(a)});
      if (a + 1 == n) break;
      const int b = a + 1;
      least_squares_.AddResidual(
          Owned(new ceres::AutoDiffCostFunction<NormalDifferenceCost, 3, kPlaneSize, kPlaneSize>(
              new NormalDifferenceCost(x_.normal(a), x_.normal(b)))),
          Owned(Weighted(nullptr, 3 * w)), {Plane(a), Plane(b)});
      least_squares_.AddResidual(Owned(new DistanceDifferenceCost(&distances_free_)),
                                 Owned(Weighted(nullptr, w)), {Plane(a), Plane(b)});
      least_squares_.AddResidual(
          Owned(new ceres::AutoDiffCostFunction<MotionInPlaneCost, 1, 6, 6, kPlaneSize>(
              new MotionInPlaneCost(rotations_.at(a).reference(), rotations_.at(b).reference(),
                                    x_.normal(a)))),
          Owned(Weighted(nullptr, 2 * w)), {Pose(a), Pose(b), Plane(a)});
    }
  }

  // The oldest active KF is the gauge: pose and plane constant (docs/design.md, "Bundle adjustment
  // and trimming"). Fewer than 10 depth residuals: every plane distance held.
  void FixGaugeAndPlanes() {
    least_squares_.SetFrameConstant(Pose(0).index);
    least_squares_.SetFrameConstant(Plane(0).index);
    distances_free_ = count(kDepth) >= options_.min_depth_for_free_plane;
  }

  // (largest raw residual norm, landmark id) per landmark, ascending; ties by id.
  std::vector<std::pair<double, std::uint64_t>> LargestResiduals(int type) const {
    std::map<std::uint64_t, double> worst;
    for (const Block& block : blocks_[type]) {
      double norm = 0.0;
      if (!least_squares_.RawNorm(block.id, &norm)) norm = 0.0;
      double& w = worst[block.landmark];
      w = std::max(w, norm);
    }
    std::vector<std::pair<double, std::uint64_t>> sorted;
    sorted.reserve(worst.size());
    for (const auto& [id, norm] : worst) sorted.emplace_back(norm, id);
    std::sort(sorted.begin(), sorted.end());
    return sorted;
  }

  const WindowInput& input_;
  const BundleAdjustmentOptions& options_;
  const std::vector<Keyframe>& keyframes_;
  const LandmarkMap& landmarks_;
  WindowParameters& x_;
  // Declared before least_squares_: they outlive it.
  std::vector<std::unique_ptr<ceres::LossFunction>> losses_;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs_;
  WindowRotations rotations_;
  std::deque<ReprojectionCost> reprojection_costs_;  // deques: Ceres cost functions do not move
  std::deque<DepthCost> depth_costs_;
  std::deque<GroundPlaneCost> ground_costs_;
  ceres::LossFunction* shared_[2][2] = {{nullptr, nullptr}, {nullptr, nullptr}};
  SchurLeastSquares least_squares_;
  std::vector<Block> blocks_[3];
  bool scale_term_ = false;
  bool distances_free_ = false;  // read by the ground and distance residuals
};

}  // namespace

WindowSummary SolveWindow(const WindowInput& input, const BundleAdjustmentOptions& options,
                          std::vector<Keyframe>& keyframes, LandmarkMap& landmarks) {
  WindowParameters parameters(input, keyframes, landmarks);
  WindowProblem problem(input, options, keyframes, landmarks, parameters);
  problem.Build();
  std::set<std::uint64_t> excluded;
  // Original solveTrimmed (docs/design.md, "Bundle adjustment and trimming"): only with > 100
  // selected landmarks.
  const bool trim = static_cast<int>(input.selected.size()) > options.min_landmarks_for_trimming &&
                    input.quantile < 1.0;
  for (int round = 0; trim && round < options.trimming_rounds; ++round) {
    const TrustRegionSummary first = problem.Solve(options.trimming_iterations);
    if (first.final_cost >= first.initial_cost) problem.Solve(options.trimming_retry_iterations);
    const std::set<std::uint64_t> trimmed = problem.TrimmedLandmarks(input.quantile);
    problem.Remove(trimmed);
    excluded.insert(trimmed.begin(), trimmed.end());
  }
  const TrustRegionSummary final_summary = problem.Solve(options.max_iterations);
  WindowSummary summary;
  summary.reprojection_residuals = problem.count(kReprojection);
  summary.depth_residuals = problem.count(kDepth);
  summary.ground_residuals = problem.count(kGround);
  summary.trimmed_landmarks = static_cast<int>(excluded.size());
  summary.scale_term = problem.scale_term();
  summary.iterations = final_summary.iterations;
  summary.usable = summary.reprojection_residuals > 0 && final_summary.usable;
  if (summary.usable) parameters.WriteBack(keyframes, landmarks);
  return summary;
}

}  // namespace galimo::backend
