#include "modules/bundle/moved_cameras.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "modules/bundle/reprojection.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

void MovedCameraOptions::Check() const {
  CHECK_OPTION("MovedCameraOptions", k_sigma, k_sigma > 0);
  CHECK_OPTION("MovedCameraOptions", floor_mm, floor_mm >= 0);
  CHECK_OPTION("MovedCameraOptions", reference_variance_ratio,
               reference_variance_ratio >= 0);
  CHECK_OPTION("MovedCameraOptions", max_rounds, max_rounds >= 1);
}

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// A camera's centre and the points lever_mm along its axes, in world.
void AddFramePoints(const Rigid3d& T_camera_world, double lever_mm,
                    std::vector<Eigen::Vector3d>* points) {
  const Eigen::Matrix3d R = T_camera_world.RotationMatrix();
  const Eigen::Vector3d centre = -R.transpose() * T_camera_world.translation;
  points->push_back(centre);
  for (int k = 0; k < 3; ++k)
    points->push_back(centre + lever_mm * R.row(k).transpose());
}

// T_to_from minimising the summed squared distances (Umeyama without
// scale, i.e. Kabsch).
Rigid3d Kabsch(const std::vector<Eigen::Vector3d>& from,
               const std::vector<Eigen::Vector3d>& to) {
  Eigen::Matrix3Xd a(3, from.size()), b(3, to.size());
  for (size_t i = 0; i < from.size(); ++i) {
    a.col(i) = from[i];
    b.col(i) = to[i];
  }
  return Rigid3d::FromMatrix(Eigen::umeyama(a, b, false));
}

// The pairs of cameras both networks hold, and what the residuals need.
struct Shared {
  std::vector<int> estimate, reference;  // indices, pairwise
  std::vector<Rigid3d> T_reference;      // T_camera_world in the earlier network
  std::vector<double> lever_mm;
};

// Per shared camera [centre residual (mm, earlier world); rotation residual
// (rad)] after the alignment on the shared cameras in S, for the estimate's
// pose blocks.
Eigen::VectorXd Residuals(const Shared& shared,
                          const std::vector<std::array<double, 6>>& blocks,
                          const std::vector<int>& S, Rigid3d* T_reference_estimate) {
  std::vector<Eigen::Vector3d> from, to;
  for (int k : S) {
    AddFramePoints(PoseFromBlock(blocks[shared.estimate[k]].data()), shared.lever_mm[k],
                   &from);
    AddFramePoints(shared.T_reference[k], shared.lever_mm[k], &to);
  }
  const Rigid3d T = Kabsch(from, to);
  const Rigid3d T_estimate_reference = T.Inverse();
  Eigen::VectorXd r(6 * shared.estimate.size());
  for (size_t k = 0; k < shared.estimate.size(); ++k) {
    const Rigid3d aligned =
        PoseFromBlock(blocks[shared.estimate[k]].data()) * T_estimate_reference;
    const Rigid3d& old = shared.T_reference[k];
    const Eigen::Vector3d c_old = -(old.rotation.inverse() * old.translation);
    const Eigen::Vector3d c_new = -(aligned.rotation.inverse() * aligned.translation);
    const Eigen::AngleAxisd dr(old.rotation * aligned.rotation.inverse());
    r.segment<3>(6 * k) = c_old - c_new;
    r.segment<3>(6 * k + 3) = dr.angle() * dr.axis();
  }
  if (T_reference_estimate != nullptr) *T_reference_estimate = T;
  return r;
}

// Every shared camera's move, sigmas and verdict under the alignment on S.
std::vector<CameraMove> Evaluate(const Shared& shared,
                                 const std::vector<std::array<double, 6>>& blocks,
                                 const Eigen::MatrixXd& covariance,
                                 const MovedCameraOptions& options,
                                 const std::vector<int>& S, Rigid3d* T) {
  const Eigen::VectorXd r0 = Residuals(shared, blocks, S, T);
  const int m = static_cast<int>(shared.estimate.size());
  // d residuals / d the shared cameras' blocks, by central differences.
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6 * m, covariance.cols());
  std::vector<std::array<double, 6>> b = blocks;
  for (int k = 0; k < m; ++k) {
    const int c = shared.estimate[k];
    for (int i = 0; i < 6; ++i) {
      const double h = i < 3 ? 1e-7 : 1e-4;
      const double x = b[c][i];
      b[c][i] = x + h;
      const Eigen::VectorXd plus = Residuals(shared, b, S, nullptr);
      b[c][i] = x - h;
      const Eigen::VectorXd minus = Residuals(shared, b, S, nullptr);
      b[c][i] = x;
      J.col(6 * c + i) = (plus - minus) / (2 * h);
    }
  }
  const Eigen::MatrixXd C =
      (1.0 + options.reference_variance_ratio) * J * covariance * J.transpose();
  std::vector<CameraMove> moves(m);
  for (int k = 0; k < m; ++k) {
    CameraMove& move = moves[k];
    move.reference = shared.reference[k];
    move.lever_mm = shared.lever_mm[k];
    move.dt_mm = r0.segment<3>(6 * k).norm();
    move.dr_deg = r0.segment<3>(6 * k + 3).norm() * kRadToDeg;
    move.sigma_dt_mm = std::sqrt(std::max(0.0, C.block<3, 3>(6 * k, 6 * k).trace()));
    move.sigma_dr_deg =
        std::sqrt(std::max(0.0, C.block<3, 3>(6 * k + 3, 6 * k + 3).trace())) *
        kRadToDeg;
    move.limit_dt_mm = std::max(options.k_sigma * move.sigma_dt_mm, options.floor_mm);
    move.limit_dr_deg = std::max(options.k_sigma * move.sigma_dr_deg,
                                 options.floor_mm / move.lever_mm * kRadToDeg);
    move.moved = move.dt_mm > move.limit_dt_mm || move.dr_deg > move.limit_dr_deg;
  }
  return moves;
}

std::vector<int> Unmoved(const std::vector<CameraMove>& moves) {
  std::vector<int> S;
  for (size_t k = 0; k < moves.size(); ++k) {
    if (!moves[k].moved) S.push_back(static_cast<int>(k));
  }
  return S;
}

// Summed squared moves over their limits of the unmoved: how well a
// hypothesis fits the cameras it keeps.
double Spread(const std::vector<CameraMove>& moves) {
  double sum = 0;
  for (const CameraMove& m : moves) {
    if (m.moved) continue;
    sum +=
        std::pow(m.dt_mm / m.limit_dt_mm, 2) + std::pow(m.dr_deg / m.limit_dr_deg, 2);
  }
  return sum;
}

}  // namespace

bool AlignOnUnmovedCameras(const Network& reference, const Network& estimate,
                           const Eigen::MatrixXd& pose_covariance,
                           const std::vector<double>& lever_mm,
                           const MovedCameraOptions& options,
                           NetworkAlignment* alignment, std::string* error) {
  options.Check();
  const int n = static_cast<int>(estimate.cameras.size());
  THROW_CHECK_EQ(static_cast<int>(pose_covariance.rows()), 6 * n);
  THROW_CHECK_EQ(static_cast<int>(pose_covariance.cols()), 6 * n);
  THROW_CHECK_EQ(static_cast<int>(lever_mm.size()), n);
  *alignment = NetworkAlignment();
  alignment->options = options;
  alignment->cameras.assign(n, CameraMove());
  Shared shared;
  std::vector<std::array<double, 6>> blocks;
  for (int c = 0; c < n; ++c) {
    blocks.push_back(PoseBlock(estimate.cameras[c].T_camera_world));
    const int r = reference.FindCamera(estimate.cameras[c].camera.id);
    if (r < 0) continue;
    THROW_CHECK_GT(lever_mm[c], 0.0);
    shared.estimate.push_back(c);
    shared.reference.push_back(r);
    shared.T_reference.push_back(reference.cameras[r].T_camera_world);
    shared.lever_mm.push_back(lever_mm[c]);
  }
  const int m = static_cast<int>(shared.estimate.size());
  if (m < 2) {
    *error = "the earlier network shares " + std::to_string(m) +
             " camera(s) with the new one: at least 2 are needed to tell which moved";
    return false;
  }
  // Hypotheses: each shared camera alone.
  std::vector<int> best_S;
  double best_spread = 0;
  Rigid3d T;
  for (int k = 0; k < m; ++k) {
    const std::vector<CameraMove> moves =
        Evaluate(shared, blocks, pose_covariance, options, {k}, &T);
    const std::vector<int> S = Unmoved(moves);
    const double spread = Spread(moves);
    if (S.size() > best_S.size() ||
        (S.size() == best_S.size() && spread < best_spread)) {
      best_S = S;
      best_spread = spread;
    }
  }
  // The alignment on the unmoved, until they stay the same.
  std::vector<int> S = best_S;
  std::vector<CameraMove> moves;
  for (int round = 0; round < options.max_rounds; ++round) {
    moves = Evaluate(shared, blocks, pose_covariance, options, S, &T);
    alignment->rounds = round + 1;
    const std::vector<int> next = Unmoved(moves);
    if (next == S || next.empty()) break;
    S = next;
  }
  alignment->T_reference_estimate = T;
  for (int k = 0; k < m; ++k) alignment->cameras[shared.estimate[k]] = moves[k];
  for (int k : Unmoved(moves)) alignment->unmoved.push_back(shared.estimate[k]);
  const int kept = static_cast<int>(alignment->unmoved.size());
  if (kept < 2 || 2 * kept <= m) {
    std::string ids;
    for (int c : alignment->unmoved)
      ids += (ids.empty() ? "" : ", ") + estimate.cameras[c].camera.id;
    *error =
        "cannot tell which cameras moved: the most cameras that agree with each "
        "other (" +
        (ids.empty() ? std::string("none") : ids) + ") are not more than half of the " +
        std::to_string(m) + " both networks hold";
    return false;
  }
  return true;
}

}  // namespace retrotrack
