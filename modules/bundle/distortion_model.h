// The distortion model each camera's data supports (issue 13): every camera
// starts with OpenCV's 5 coefficients; a camera whose residuals keep a pattern
// over the image (diagnostics.h, p below structure_p) moves up OpenCV's
// ladder, 8 (rational k4..k6), then 12 (thin prism s1..s4), then 14 (tilted
// sensor), one step per adjustment of the whole network. A step is kept when
// the camera's weighted residual sum falls by more than its new parameters
// explain (an F-test, p below f_test_p, over the observations used in both);
// otherwise the camera keeps its shorter model and climbs no further.
//
// Usage:
//   DistortionSelectionOptions options;     // or options.fixed_count = 12
//   std::vector<DistortionChoice> choices;
//   SelectDistortionModels(options, adjust, &problem, &summary, &choices);
#pragma once

#include <string>
#include <vector>

#include "modules/bundle/adjust.h"
#include "modules/bundle/diagnostics.h"

namespace retrotrack {

struct DistortionSelectionOptions {
  // 0: chosen per camera from the data; 5, 8, 12 or 14: that model for all.
  int fixed_count = 0;
  double structure_p = 1e-4;
  double f_test_p = 1e-4;
  int max_count = 14;  // the ladder's top

  void Check() const;  // OptionError naming the field
};

struct DistortionChoice {
  int num_distortion = 5;
  ResidualStructure structure;     // of the chosen model's residuals
  std::vector<std::string> steps;  // what was tried and why, in words
};

// `problem` and `summary` come from AdjustNetwork(adjust, ...) with the
// 5-coefficient start; both are left at the chosen models' adjustment.
// Cameras whose distortion is held (adjust.fixed_intrinsics covers k1..k3)
// keep their model.
void SelectDistortionModels(const DistortionSelectionOptions& options,
                            const AdjustOptions& adjust, NetworkProblem* problem,
                            AdjustSummary* summary,
                            std::vector<DistortionChoice>* choices);

}  // namespace retrotrack
