// Ceres settings for the project's fits that are to end at the solver's
// precision, not at Ceres' default cost tolerance of 1e-6 (which stops a
// pose 1e-4 mm short on noisy images): quiet, on `threads` threads. Include
// only from the translation units that build Ceres problems.
#pragma once

#include <ceres/ceres.h>

namespace retrotrack {

inline ceres::Solver::Options PreciseSolverOptions(
    ceres::LinearSolverType linear_solver, int max_iterations,
    double parameter_tolerance, int threads = 1) {
  ceres::Solver::Options options;
  options.linear_solver_type = linear_solver;
  options.max_num_iterations = max_iterations;
  options.parameter_tolerance = parameter_tolerance;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.num_threads = threads;
  options.logging_type = ceres::SILENT;
  return options;
}

}  // namespace retrotrack
