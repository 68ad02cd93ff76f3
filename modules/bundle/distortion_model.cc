#include "modules/bundle/distortion_model.h"

#include <algorithm>
#include <cstdio>

#include <boost/math/distributions/fisher_f.hpp>

#include "modules/bundle/adjust_problem.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

namespace {

int NextCount(int n) { return n == 5 ? 8 : n == 8 ? 12 : n == 12 ? 14 : 0; }

// Per observation, its weighted squared residual (r / sigma)^2.
std::vector<double> WeightedSquares(const NetworkProblem& problem) {
  const std::vector<Eigen::Vector2d> r = Residuals(problem);
  std::vector<double> w(r.size());
  for (size_t i = 0; i < r.size(); ++i) {
    const double s = problem.observations[i].sigma_px;
    w[i] = r[i].squaredNorm() / (s * s);
  }
  return w;
}

bool DistortionHeld(const AdjustOptions& adjust) {
  for (const int i : {4, 5, 8}) {
    if (std::find(adjust.fixed_intrinsics.begin(), adjust.fixed_intrinsics.end(), i) ==
        adjust.fixed_intrinsics.end()) {
      return false;
    }
  }
  return true;
}

void SetCount(Camera* camera, int n) {
  for (int i = n; i < Camera::kMaxDistortion; ++i) camera->distortion[i] = 0;
  camera->num_distortion = n;
}

std::string Format(const char* format, double a, double b, double c) {
  char text[200];
  std::snprintf(text, sizeof(text), format, a, b, c);
  return text;
}

// Every camera's residual structure, from one projection of the problem.
void MeasureStructures(const NetworkProblem& problem,
                       std::vector<DistortionChoice>* choices) {
  const std::vector<Eigen::Vector2d> residuals = Residuals(problem);
  for (size_t c = 0; c < choices->size(); ++c) {
    (*choices)[c].structure =
        MeasureResidualStructure(problem, static_cast<int>(c), residuals);
  }
}

}  // namespace

void DistortionSelectionOptions::Check() const {
  CHECK_OPTION("DistortionSelectionOptions", fixed_count,
               fixed_count == 0 || IsDistortionCount(fixed_count));
  CHECK_OPTION("DistortionSelectionOptions", structure_p,
               structure_p > 0 && structure_p < 1);
  CHECK_OPTION("DistortionSelectionOptions", f_test_p, f_test_p > 0 && f_test_p < 1);
  CHECK_OPTION("DistortionSelectionOptions", max_count, IsDistortionCount(max_count));
}

void SelectDistortionModels(const DistortionSelectionOptions& options,
                            const AdjustOptions& adjust, NetworkProblem* problem,
                            AdjustSummary* summary,
                            std::vector<DistortionChoice>* choices) {
  options.Check();
  const int n = static_cast<int>(problem->cameras.size());
  choices->assign(n, DistortionChoice());
  const bool held = DistortionHeld(adjust);
  if (options.fixed_count != 0 && options.fixed_count != 5 && !held) {
    for (auto& c : problem->cameras) SetCount(&c.camera, options.fixed_count);
    AdjustNetwork(adjust, problem, summary);
    for (int c = 0; c < n; ++c) {
      (*choices)[c].steps.push_back("model given: " +
                                    std::to_string(options.fixed_count));
    }
  }
  std::vector<bool> climbing(n, options.fixed_count == 0 && !held);
  MeasureStructures(*problem, choices);
  while (true) {
    // Cameras whose residuals still carry a pattern take the next model.
    std::vector<int> up;
    for (int c = 0; c < n; ++c) {
      const Camera& cam = problem->cameras[c].camera;
      const ResidualStructure& s = (*choices)[c].structure;
      const int next = NextCount(cam.num_distortion);
      if (!climbing[c] || AreIntrinsicsHeld(adjust, c) || next == 0 ||
          next > options.max_count) {
        continue;
      }
      if (s.dof == 0 || s.p_value >= options.structure_p) continue;
      (*choices)[c].steps.push_back(
          Format("%g coefficients: residual pattern %.4f px over the image (p = %.2g)",
                 cam.num_distortion, s.systematic_px, s.p_value));
      up.push_back(c);
    }
    if (up.empty()) break;
    const NetworkProblem before = *problem;
    const AdjustSummary before_summary = *summary;
    const std::vector<double> w0 = WeightedSquares(before);
    for (const int c : up) {
      SetCount(&problem->cameras[c].camera,
               NextCount(problem->cameras[c].camera.num_distortion));
    }
    AdjustNetwork(adjust, problem, summary);
    const std::vector<double> w1 = WeightedSquares(*problem);
    // The F-test per camera over the observations used in both adjustments.
    std::vector<int> reverted;
    for (const int c : up) {
      double rss0 = 0, rss1 = 0;
      int m = 0;
      for (size_t i = 0; i < w1.size(); ++i) {
        const NetworkProblem::Observation& o = problem->observations[i];
        if (o.camera != c || o.rejected || before.observations[i].rejected) continue;
        rss0 += w0[i];
        rss1 += w1[i];
        ++m;
      }
      const int extra = problem->cameras[c].camera.num_distortion -
                        before.cameras[c].camera.num_distortion;
      const int dof = 2 * m - problem->cameras[c].camera.NumParams() - 6;
      double p = 1.0;
      if (dof > 0 && rss1 > 0 && rss0 > rss1) {
        const double f = ((rss0 - rss1) / extra) / (rss1 / dof);
        p = boost::math::cdf(
            boost::math::complement(boost::math::fisher_f(extra, dof), f));
      }
      const int count = problem->cameras[c].camera.num_distortion;
      if (p < options.f_test_p) {
        (*choices)[c].steps.push_back(
            Format("%g coefficients kept: residuals down %.1f%% (F-test p = %.2g)",
                   count, 100.0 * (1.0 - rss1 / std::max(rss0, 1e-300)), p));
      } else {
        (*choices)[c].steps.push_back(Format(
            "%g coefficients rejected: residuals down only %.2f%% (F-test p = %.2g)",
            count, 100.0 * (1.0 - rss1 / std::max(rss0, 1e-300)), p));
        reverted.push_back(c);
        climbing[c] = false;
      }
    }
    if (!reverted.empty()) {
      if (reverted.size() == up.size()) {
        // Nothing gained: back to where this step started.
        *problem = before;
        *summary = before_summary;
      } else {
        for (const int c : reverted) {
          problem->cameras[c].camera = before.cameras[c].camera;
        }
        AdjustNetwork(adjust, problem, summary);
      }
    }
    MeasureStructures(*problem, choices);
  }
  for (int c = 0; c < n; ++c) {
    (*choices)[c].num_distortion = problem->cameras[c].camera.num_distortion;
  }
}

}  // namespace retrotrack
