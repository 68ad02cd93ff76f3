#include "modules/pose/refine.h"

#include "modules/pose/ceres_refine.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "modules/core/check.h"

namespace retrotrack {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The robust weight of a residual s (in sigmas) for iteratively reweighted
// least squares, and its cost rho(s^2) / 2.
double RobustWeight(const PoseRefineOptions& o, double s, double* cost) {
  switch (o.loss) {
    case PoseLoss::kHuber: {
      const double k = o.huber_sigmas;
      if (s <= k) {
        *cost = 0.5 * s * s;
        return 1.0;
      }
      *cost = k * s - 0.5 * k * k;
      return k / s;
    }
    case PoseLoss::kCauchy: {
      const double c2 = o.cauchy_sigmas * o.cauchy_sigmas;
      *cost = 0.5 * c2 * std::log1p(s * s / c2);
      return 1.0 / (1.0 + s * s / c2);
    }
    case PoseLoss::kLeastSquares:
    default:
      *cost = 0.5 * s * s;
      return 1.0;
  }
}

// The normal equations of all views at one pose.
struct Linearization {
  Matrix6d JtWJ = Matrix6d::Zero();
  Vector6d JtWr = Vector6d::Zero();
  double cost = 0;
  double sum_sq_px = 0, max_sq_px = 0;
  int n = 0;
};

// False when a point falls behind its camera.
// The views as a range without copies (one view, or a vector of them).
struct Views {
  const PoseView* begin_;
  const PoseView* end_;
  const PoseView* begin() const { return begin_; }
  const PoseView* end() const { return end_; }
};

bool Linearize(const Views& views, const PoseRefineOptions& options,
               const Eigen::Matrix3d& R, const Eigen::Vector3d& t, Linearization* lin) {
  *lin = Linearization();
  for (const PoseView& view : views) {
    const Camera& cam = *view.camera;
    const bool pinhole = cam.IsPinhole();
    const Eigen::Matrix3d R_cw = view.T_camera_world.RotationMatrix();
    const Eigen::Vector3d& t_cw = view.T_camera_world.translation;
    // A single camera whose frame is the world (naming): no transform.
    const bool world_is_camera = view.T_camera_world.translation.isZero(0.0) &&
                                 R_cw == Eigen::Matrix3d::Identity();
    const auto params = cam.Params();
    for (int k = 0; k < view.size(); ++k) {
      const Eigen::Vector3d X_w = R * view.xyz_object[k] + t;
      const Eigen::Vector3d X =
          world_is_camera ? X_w : Eigen::Vector3d(R_cw * X_w + t_cw);
      if (X.z() <= 1e-6) return false;
      // d(x/z, y/z) of the camera point for the update in the world frame.
      const double iz = 1.0 / X.z();
      Eigen::Matrix<double, 2, 3> dp_w;
      dp_w << iz, 0, -X.x() * iz * iz, 0, iz, -X.y() * iz * iz;
      if (!world_is_camera) dp_w = dp_w * R_cw;
      Eigen::Matrix3d skew;  // dX_w/dw = w x X_w
      skew << 0, X_w.z(), -X_w.y(), -X_w.z(), 0, X_w.x(), X_w.y(), -X_w.x(), 0;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = dp_w * skew;
      J.rightCols<3>() = dp_w;
      Eigen::Vector2d r;
      if (pinhole) {
        r = Eigen::Vector2d(cam.fx * (X.x() * iz) + cam.cx - view.uv_px[k].x(),
                            cam.fy * (X.y() * iz) + cam.cy - view.uv_px[k].y());
        J.row(0) *= cam.fx;
        J.row(1) *= cam.fy;
      } else {
        double uv[2] = {0, 0};
        OpenCVProject(params.data(), cam.num_distortion, X.data(), uv);
        r = Eigen::Vector2d(uv[0], uv[1]) - view.uv_px[k];
        J = DistortionJacobian(cam, X.head<2>() / X.z()) * J;
      }
      const double sigma = view.sigma_px[k];
      const double d2 = r.squaredNorm();
      double w = 1.0 / (sigma * sigma), cost = 0.5 * d2 * w;
      if (options.loss != PoseLoss::kLeastSquares) {
        w *= RobustWeight(options, std::sqrt(d2) / sigma, &cost);
      }
      lin->JtWJ += w * (J.transpose() * J);
      lin->JtWr += w * (J.transpose() * r);
      lin->cost += cost;
      lin->sum_sq_px += d2;
      lin->max_sq_px = std::max(lin->max_sq_px, d2);
      ++lin->n;
    }
  }
  return true;
}

// T <- exp([w, dt]) T.
void ApplyStep(const Vector6d& delta, Eigen::Matrix3d* R, Eigen::Vector3d* t) {
  const Eigen::Vector3d w = delta.head<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d dR =
      angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                : Eigen::Matrix3d::Identity();
  *R = dR * *R;
  *t = dR * *t + delta.tail<3>();
}

}  // namespace

void PoseRefineOptions::Check() const {
  CHECK_OPTION("PoseRefineOptions", max_iterations, max_iterations >= 1);
  CHECK_OPTION("PoseRefineOptions", step_tolerance, step_tolerance >= 0);
  CHECK_OPTION("PoseRefineOptions", initial_lambda, initial_lambda >= 0);
  CHECK_OPTION("PoseRefineOptions", huber_sigmas, huber_sigmas > 0);
  CHECK_OPTION("PoseRefineOptions", cauchy_sigmas, cauchy_sigmas > 0);
  CHECK_OPTION("PoseRefineOptions", min_observations, min_observations >= 3);
}

Eigen::Matrix<double, 2, 6> NormalizedProjectionJacobian(const Eigen::Vector3d& X) {
  const double iz = 1.0 / X.z();
  Eigen::Matrix<double, 2, 3> dp;
  dp << iz, 0, -X.x() * iz * iz, 0, iz, -X.y() * iz * iz;
  Eigen::Matrix3d skew;  // dX/dw = w x X = -[X]x w
  skew << 0, X.z(), -X.y(), -X.z(), 0, X.x(), X.y(), -X.x(), 0;
  Eigen::Matrix<double, 2, 6> J;
  J.leftCols<3>() = dp * skew;
  J.rightCols<3>() = dp;
  return J;
}

double RobustResidualScale(std::vector<double>* normalised) {
  if (normalised->empty()) return 0.0;
  constexpr double kMedianRayleigh = 1.1774100225154747;  // sqrt(2 ln 2)
  const auto middle = normalised->begin() + normalised->size() / 2;
  std::nth_element(normalised->begin(), middle, normalised->end());
  return *middle / kMedianRayleigh;
}

Eigen::Matrix2d DistortionJacobian(const Camera& camera, const Eigen::Vector2d& xy) {
  Eigen::Vector2d distorted;
  Eigen::Matrix2d D = camera.DistortNormalized(xy, &distorted);
  D.row(0) *= camera.fx;
  D.row(1) *= camera.fy;
  return D;
}

static bool Refine(const Views& views, const PoseRefineOptions& options,
                   Rigid3d* T_world_object, PoseSummary* summary) {
  THROW_CHECK(T_world_object != nullptr);
  int n = 0;
  for (const PoseView& view : views) {
    THROW_CHECK(view.camera != nullptr);
    THROW_CHECK_EQ(view.xyz_object.size(), view.uv_px.size());
    THROW_CHECK_EQ(view.sigma_px.size(), view.uv_px.size());
    n += view.size();
  }
  if (n < options.min_observations) return false;
  Eigen::Matrix3d R = T_world_object->RotationMatrix();
  Eigen::Vector3d t = T_world_object->translation;
  Linearization lin;
  if (!Linearize(views, options, R, t, &lin)) return false;
  PoseSummary s;
  s.initial_cost = lin.cost;
  double lambda = options.initial_lambda;
  for (int it = 0; it < options.max_iterations; ++it) {
    s.iterations = it + 1;
    Matrix6d A = lin.JtWJ;
    if (options.solver == PoseSolver::kLevenbergMarquardt && lambda > 0)
      A.diagonal() += lambda * lin.JtWJ.diagonal();
    const Vector6d delta = -A.ldlt().solve(lin.JtWr);
    if (!delta.allFinite()) return false;
    Eigen::Matrix3d R_trial = R;
    Eigen::Vector3d t_trial = t;
    ApplyStep(delta, &R_trial, &t_trial);
    // A last plain step needs no linearization unless a summary asks for
    // the residuals there.
    if (options.solver == PoseSolver::kGaussNewton &&
        it + 1 == options.max_iterations && summary == nullptr &&
        !options.compute_covariance) {
      R = R_trial;
      t = t_trial;
      break;
    }
    Linearization trial;
    const bool small =
        delta.norm() < options.step_tolerance * std::max(1.0, t_trial.norm());
    const bool ok = Linearize(views, options, R_trial, t_trial, &trial);
    if (options.solver == PoseSolver::kGaussNewton) {
      if (!ok) return false;
    } else if (!ok || trial.cost > lin.cost) {
      // The step overshoots: damp it and try again from here.
      lambda = lambda > 0 ? lambda * 10.0 : 1e-4;
      if (small) {
        s.converged = true;
        break;
      }
      continue;
    } else {
      lambda = lambda > 0 ? std::max(lambda / 10.0, 1e-12) : 0.0;
    }
    R = R_trial;
    t = t_trial;
    lin = trial;
    if (small) {
      s.converged = true;
      break;
    }
  }
  *T_world_object = Rigid3d::FromRotationTranslation(R, t);
  s.final_cost = lin.cost;
  s.observations = lin.n;
  s.rms_px = lin.n > 0 ? std::sqrt(lin.sum_sq_px / lin.n) : 0.0;
  s.max_px = std::sqrt(lin.max_sq_px);
  if (options.compute_covariance) {
    const Eigen::LDLT<Matrix6d> ldlt(lin.JtWJ);
    if (ldlt.info() == Eigen::Success) s.covariance = ldlt.solve(Matrix6d::Identity());
  }
  if (summary != nullptr) *summary = s;
  return true;
}

bool RefinePose(const std::vector<PoseView>& views, const PoseRefineOptions& options,
                Rigid3d* T_world_object, PoseSummary* summary) {
  if (options.solver == PoseSolver::kCeres) {
    return RefinePoseCeres(views, options, T_world_object, summary);
  }
  return Refine(Views{views.data(), views.data() + views.size()}, options,
                T_world_object, summary);
}

bool RefinePose(const PoseView& view, const PoseRefineOptions& options,
                Rigid3d* T_world_object, PoseSummary* summary) {
  if (options.solver == PoseSolver::kCeres) {
    return RefinePoseCeres({view}, options, T_world_object, summary);
  }
  return Refine(Views{&view, &view + 1}, options, T_world_object, summary);
}

}  // namespace retrotrack
