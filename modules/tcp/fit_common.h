// Helpers shared by the sphere fits (sphere_fit.cc) and the pivot fits
// (pivot_fit.cc): weights, index sets, RANSAC sampling, the Ceres settings
// and the conditioning of a Jacobian. Internal to modules/tcp.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <ceres/ceres.h>
#include <Eigen/Core>

namespace retrotrack {

// Below this ratio of the smallest to the largest singular value a linear
// system is treated as rank deficient.
constexpr double kRankTolerance = 1e-10;

inline double Weight(const std::vector<double>& weights, size_t i) {
  return weights.empty() ? 1.0 : weights[i];
}

// Levenberg-Marquardt to machine precision, dense QR, silent, one thread.
ceres::Solver::Options SolverOptions();
// Converged, or stopped at a zero cost (exact data).
bool Converged(const ceres::Solver::Summary& summary);

// Ratio of the largest to the smallest singular value of J; infinite when J
// has fewer rows than columns or is singular.
double ConditionNumber(const Eigen::MatrixXd& J);

std::vector<int> AllIndices(size_t n);
std::vector<int> MaskIndices(const std::vector<bool>& mask);

// Throws InputError (naming `what`) unless weights is empty or has n positive
// finite values.
void CheckWeights(size_t n, const std::vector<double>& weights, const char* what);

// The radial residual of an offset v from a centre, e = |v| - r, and the
// unit direction u = v / |v| (zero at v = 0): the Jacobian row of e is
// -u^T with respect to the centre.
struct RadialResidual {
  double e = 0.0;
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
};
RadialResidual RadialResidualOf(const Eigen::Vector3d& v, double radius_mm);

// Sets *inlier to all true unless it has n entries already; returns how many
// are true.
int CountInliersOrAll(size_t n, std::vector<bool>* inlier);

// Draws sample->size() distinct indices in [0, n) with `pick` (uniform on
// [0, n - 1]), in order, redrawing repeats: a RANSAC minimal set.
void DrawDistinctSample(std::mt19937_64* rng,
                        std::uniform_int_distribution<size_t>* pick,
                        std::vector<int>* sample);

}  // namespace retrotrack
