#include "modules/tcp/fit_common.h"

#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Dense>

#include "modules/core/errors.h"

namespace retrotrack {

ceres::Solver::Options SolverOptions() {
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-15;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  options.num_threads = 1;
  return options;
}

bool Converged(const ceres::Solver::Summary& summary) {
  return summary.termination_type == ceres::CONVERGENCE ||
         (summary.termination_type == ceres::NO_CONVERGENCE &&
          summary.final_cost < 1e-20);
}

double ConditionNumber(const Eigen::MatrixXd& J) {
  if (J.rows() < J.cols()) return std::numeric_limits<double>::infinity();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
  const Eigen::VectorXd& s = svd.singularValues();
  if (s.size() == 0 || s(s.size() - 1) <= 0.0)
    return std::numeric_limits<double>::infinity();
  return s(0) / s(s.size() - 1);
}

std::vector<int> AllIndices(size_t n) {
  std::vector<int> idx(n);
  for (size_t i = 0; i < n; ++i) idx[i] = static_cast<int>(i);
  return idx;
}

std::vector<int> MaskIndices(const std::vector<bool>& mask) {
  std::vector<int> idx;
  for (size_t i = 0; i < mask.size(); ++i) {
    if (mask[i]) idx.push_back(static_cast<int>(i));
  }
  return idx;
}

void CheckWeights(size_t n, const std::vector<double>& weights, const char* what) {
  if (!weights.empty() && weights.size() != n) {
    throw InputError(std::string(what) + ": " + std::to_string(weights.size()) +
                     " weights for " + std::to_string(n) + " points");
  }
  for (double w : weights) {
    if (!(w > 0.0 && std::isfinite(w))) {
      throw InputError(std::string(what) + ": weights must be positive and finite");
    }
  }
}

RadialResidual RadialResidualOf(const Eigen::Vector3d& v, double radius_mm) {
  RadialResidual r;
  const double dist = v.norm();
  r.e = dist - radius_mm;
  r.u = dist > 0 ? Eigen::Vector3d(v / dist) : Eigen::Vector3d::Zero();
  return r;
}

int CountInliersOrAll(size_t n, std::vector<bool>* inlier) {
  if (inlier->size() != n) inlier->assign(n, true);
  int used = 0;
  for (size_t i = 0; i < n; ++i) used += (*inlier)[i] ? 1 : 0;
  return used;
}

void DrawDistinctSample(std::mt19937_64* rng,
                        std::uniform_int_distribution<size_t>* pick,
                        std::vector<int>* sample) {
  for (size_t j = 0; j < sample->size(); ++j) {
    bool fresh;
    do {
      (*sample)[j] = static_cast<int>((*pick)(*rng));
      fresh = true;
      for (size_t m = 0; m < j; ++m) fresh = fresh && (*sample)[m] != (*sample)[j];
    } while (!fresh);
  }
}

}  // namespace retrotrack
