#include "modules/bundle/adjust.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/ceres.h>

#include "modules/bundle/adjust_problem.h"
#include "modules/bundle/reprojection.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/interrupt.h"
#include "modules/core/thread_pool.h"
#include "modules/pose/ceres_options.h"
#include "modules/pose/refine.h"

namespace retrotrack {

namespace {

// Ends the solve at the next iteration after SIGINT or SIGTERM
// (modules/core/interrupt.h); Solve() then throws InterruptedError.
class InterruptCallback : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return Interrupted() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }
};

ceres::Solver::Summary Solve(const AdjustOptions& options,
                             const NetworkProblem& problem, NetworkBlocks* blocks) {
  ceres::Problem ceres_problem;
  BuildAdjustProblem(options, problem, blocks, &ceres_problem);
  ceres::Solver::Options solver =
      PreciseSolverOptions(ceres::SPARSE_SCHUR, options.max_iterations, 1e-12,
                           GlobalThreadPool().num_threads());
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (auto& frame : blocks->frames) {
    if (ceres_problem.HasParameterBlock(frame.data())) {
      ordering->AddElementToGroup(frame.data(), 0);
    }
  }
  for (auto& point : blocks->points) {
    if (ceres_problem.HasParameterBlock(point.data())) {
      ordering->AddElementToGroup(point.data(), 1);
    }
  }
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    if (!ceres_problem.HasParameterBlock(blocks->cameras[c].data())) continue;
    ordering->AddElementToGroup(blocks->cameras[c].data(), 2);
    ordering->AddElementToGroup(blocks->intrinsics[c].data(), 2);
  }
  solver.linear_solver_ordering.reset(ordering);
  InterruptCallback interrupt;
  solver.callbacks.push_back(&interrupt);
  ceres::Solver::Summary summary;
  ThrowIfInterrupted();
  ceres::Solve(solver, &ceres_problem, &summary);
  ThrowIfInterrupted();
  return summary;
}

// |residual| / sigma of every observation (infinity behind its camera).
std::vector<double> NormalisedResiduals(const NetworkProblem& problem) {
  std::vector<double> r(problem.observations.size(), 0.0);
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const NetworkProblem::Observation& o = problem.observations[i];
    const NetworkProblem::CameraState& c = problem.cameras[o.camera];
    Eigen::Vector2d uv;
    r[i] = c.camera.Project(c.T_camera_world *
                                (problem.frames[o.frame].T_world_object * o.xyz_object),
                            &uv)
               ? (uv - o.uv_px).norm() / o.sigma_px
               : std::numeric_limits<double>::infinity();
  }
  return r;
}

}  // namespace

void AdjustOptions::Check() const {
  CHECK_OPTION("AdjustOptions", world_camera, world_camera >= 0);
  CHECK_OPTION("AdjustOptions", huber_sigmas, huber_sigmas > 0);
  CHECK_OPTION("AdjustOptions", reject_sigmas, reject_sigmas > 0);
  CHECK_OPTION("AdjustOptions", max_rounds, max_rounds >= 1);
  CHECK_OPTION("AdjustOptions", max_iterations, max_iterations >= 1);
  for (const int index : fixed_intrinsics) {
    if (index < 0 || index >= Camera::kNumParams) {
      throw OptionError("AdjustOptions.fixed_intrinsics: " + std::to_string(index) +
                        " is not a camera parameter index (0 to 17)");
    }
  }
}

void AdjustNetwork(const AdjustOptions& options, NetworkProblem* problem,
                   AdjustSummary* summary) {
  options.Check();
  const int n_cameras = static_cast<int>(problem->cameras.size());
  const int n_frames = static_cast<int>(problem->frames.size());
  if (options.world_camera >= n_cameras) {
    throw OptionError(
        "AdjustOptions.world_camera = " + std::to_string(options.world_camera) +
        ": the problem has " + std::to_string(n_cameras) + " cameras");
  }
  const int n_points = static_cast<int>(problem->points.size());
  for (const NetworkProblem::Observation& o : problem->observations) {
    THROW_CHECK(o.camera >= 0 && o.camera < n_cameras);
    THROW_CHECK(o.frame >= 0 && o.frame < n_frames);
    THROW_CHECK(o.point >= -1 && o.point < n_points);
    THROW_CHECK_GT(o.sigma_px, 0.0);
  }
  for (const NetworkProblem::Point& p : problem->points)
    THROW_CHECK_GT(p.sigma_mm, 0.0);
  for (const NetworkProblem::Distance& d : problem->distances) {
    THROW_CHECK(d.a >= 0 && d.a < n_points && d.b >= 0 && d.b < n_points && d.a != d.b);
    THROW_CHECK_GT(d.sigma_mm, 0.0);
  }
  NetworkBlocks blocks(*problem);
  *summary = AdjustSummary();
  for (int round = 0; round < options.max_rounds; ++round) {
    const ceres::Solver::Summary result = Solve(options, *problem, &blocks);
    if (round == 0) summary->initial_cost = result.initial_cost;
    summary->final_cost = result.final_cost;
    summary->converged = result.termination_type == ceres::CONVERGENCE;
    summary->message = result.message;
    summary->rounds = round + 1;
    summary->iterations += result.num_successful_steps + result.num_unsuccessful_steps;
    for (int c = 0; c < n_cameras; ++c) {
      problem->cameras[c].camera.SetParams(blocks.intrinsics[c].data());
      problem->cameras[c].T_camera_world = PoseFromBlock(blocks.cameras[c].data());
    }
    for (int f = 0; f < n_frames; ++f) {
      problem->frames[f].T_world_object = PoseFromBlock(blocks.frames[f].data());
    }
    for (size_t p = 0; p < problem->points.size(); ++p) {
      problem->points[p].xyz = Eigen::Vector3d(blocks.points[p].data());
    }
    for (NetworkProblem::Observation& o : problem->observations) {
      if (o.point >= 0) o.xyz_object = problem->points[o.point].xyz;
    }
    // The rejection rule: beyond reject_sigmas robust sigmas of the
    // residuals still in use.
    const std::vector<double> r = NormalisedResiduals(*problem);
    std::vector<double> used;
    for (size_t i = 0; i < r.size(); ++i) {
      if (!problem->observations[i].rejected) used.push_back(r[i]);
    }
    if (used.empty()) break;
    const double limit =
        options.reject_sigmas * std::max(1.0, RobustResidualScale(&used));
    int newly = 0;
    for (size_t i = 0; i < r.size(); ++i) {
      if (!problem->observations[i].rejected && r[i] > limit) {
        problem->observations[i].rejected = true;
        ++newly;
      }
    }
    if (newly == 0) break;
  }
  // The residuals of what was used.
  const std::vector<double> r = NormalisedResiduals(*problem);
  summary->cameras.assign(n_cameras, AdjustSummary::PerCamera());
  std::vector<double> sum(n_cameras, 0.0);
  double total = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    const NetworkProblem::Observation& o = problem->observations[i];
    AdjustSummary::PerCamera& pc = summary->cameras[o.camera];
    if (o.rejected) {
      ++pc.rejected;
      ++summary->rejected;
      continue;
    }
    const double px = r[i] * o.sigma_px;
    sum[o.camera] += px * px;
    total += px * px;
    ++pc.observations;
    ++summary->observations;
  }
  for (int c = 0; c < n_cameras; ++c) {
    const AdjustSummary::PerCamera& pc = summary->cameras[c];
    summary->cameras[c].rms_px =
        pc.observations > 0 ? std::sqrt(sum[c] / pc.observations) : 0;
  }
  summary->rms_px =
      summary->observations > 0 ? std::sqrt(total / summary->observations) : 0.0;
}

}  // namespace retrotrack
