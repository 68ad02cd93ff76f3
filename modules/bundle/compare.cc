#include "modules/bundle/compare.h"

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "modules/core/errors.h"

namespace retrotrack {

NetworkComparison CompareNetworks(const Network& reference, const Network& estimate,
                                  const Eigen::Vector3d& centre,
                                  const Eigen::Vector3d& half, int points,
                                  uint64_t seed) {
  std::vector<int> match;
  for (const NetworkCamera& c : reference.cameras) {
    const int e = estimate.FindCamera(c.camera.id);
    if (e < 0) throw InputError("network: camera '" + c.camera.id + "' is missing");
    match.push_back(e);
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1, 1);
  std::vector<Eigen::Vector3d> a, b;  // triangulated, true
  for (int i = 0; i < points; ++i) {
    const Eigen::Vector3d X =
        centre + half.cwiseProduct(Eigen::Vector3d(uni(rng), uni(rng), uni(rng)));
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    bool all = true;
    for (size_t c = 0; c < reference.cameras.size() && all; ++c) {
      const NetworkCamera& r = reference.cameras[c];
      Eigen::Vector2d uv;
      all = r.camera.Project(r.T_camera_world * X, &uv) && r.camera.IsInImage(uv);
      if (!all) break;
      const NetworkCamera& e = estimate.cameras[match[c]];
      const Eigen::Vector2d xn = e.camera.ImageToNormalized(uv);
      const Eigen::Matrix<double, 3, 4> P = e.T_camera_world.ToMatrix().topRows<3>();
      const Eigen::RowVector4d r0 = xn.x() * P.row(2) - P.row(0);
      const Eigen::RowVector4d r1 = xn.y() * P.row(2) - P.row(1);
      A += r0.transpose() * r0 + r1.transpose() * r1;
    }
    if (!all) continue;
    const Eigen::Vector4d h =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(A).eigenvectors().col(0);
    a.push_back(h.hnormalized());
    b.push_back(X);
  }
  NetworkComparison result;
  result.points = static_cast<int>(a.size());
  if (a.size() < 3) return result;
  // Kabsch.
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= static_cast<double>(a.size());
  mb /= static_cast<double>(b.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) H += (a[i] - ma) * (b[i] - mb).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  double sum = 0, aa = 0, ab = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector3d ra = R * (a[i] - ma);
    sum += (ra - (b[i] - mb)).squaredNorm();
    aa += ra.squaredNorm();
    ab += ra.dot(b[i] - mb);
  }
  result.rms_mm = std::sqrt(sum / a.size());
  result.scale_ppm = (ab / aa - 1.0) * 1e6;
  double d2 = 0;
  long long pairs = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = i + 1; j < a.size(); ++j) {
      const double e = (a[i] - a[j]).norm() - (b[i] - b[j]).norm();
      d2 += e * e;
      ++pairs;
    }
  }
  result.distance_rms_mm = std::sqrt(d2 / pairs);
  return result;
}

}  // namespace retrotrack
