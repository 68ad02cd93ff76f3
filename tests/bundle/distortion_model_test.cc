// The per-camera distortion model (modules/bundle/distortion_model.h): a
// camera whose lens has rational and thin-prism terms climbs to the model
// that fits it; cameras with Brown-Conrady lenses keep 5 coefficients; the
// residual test sees no pattern in noise and a pattern of the size the
// 5-coefficient model leaves.
#include "modules/bundle/distortion_model.h"

#include <gtest/gtest.h>

#include "modules/bundle/compare.h"
#include "modules/core/errors.h"
#include "tests/bundle/synthetic_network.h"

namespace retrotrack {
namespace {

// Camera 1's lens has rational and thin-prism terms the 5-coefficient model
// cannot follow (about 0.1 px at the corners); the others are Brown-Conrady.
void HardLensOnCamera1(Camera* camera) {
  if (camera->id != "node2") return;
  camera->num_distortion = 12;
  camera->distortion[5] = 1.5;
  camera->distortion[6] = -4.0;
  camera->distortion[7] = 12.0;
  camera->distortion[8] = 2e-3;
  camera->distortion[9] = -3e-3;
  camera->distortion[10] = -1.5e-3;
  camera->distortion[11] = 2e-3;
}

// The truth's cameras, all with the 5-coefficient model, start a fit.
NetworkProblem FiveCoefficientStart(const Truth& truth) {
  NetworkProblem p = truth.problem;
  for (auto& c : p.cameras) {
    for (int i = 5; i < Camera::kMaxDistortion; ++i) c.camera.distortion[i] = 0;
    c.camera.num_distortion = 5;
  }
  return p;
}

std::string Steps(const DistortionChoice& choice) {
  std::string s;
  for (const std::string& step : choice.steps) s += step + "; ";
  return s;
}

TEST(DistortionModel, AHardLensClimbsAndTheOthersKeepFive) {
  const Truth truth(40, HardLensOnCamera1, 0.02);
  ASSERT_EQ(truth.network.cameras[1].camera.id, "node2");
  NetworkProblem problem = FiveCoefficientStart(truth);
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  const ResidualStructure five = MeasureResidualStructure(problem, 1);
  EXPECT_LT(five.p_value, 1e-10);
  EXPECT_GT(five.systematic_px, 0.01);
  std::vector<DistortionChoice> choices;
  SelectDistortionModels(DistortionSelectionOptions(), AdjustOptions(), &problem,
                         &summary, &choices);
  ASSERT_EQ(choices.size(), problem.cameras.size());
  EXPECT_GE(choices[1].num_distortion, 12) << Steps(choices[1]);
  EXPECT_GT(choices[1].structure.p_value, 1e-4);
  for (size_t c = 0; c < choices.size(); ++c) {
    if (c == 1) continue;
    EXPECT_EQ(choices[c].num_distortion, 5) << "camera " << c;
    EXPECT_GT(choices[c].structure.p_value, 1e-4) << "camera " << c;
    EXPECT_TRUE(choices[c].steps.empty()) << Steps(choices[c]);
  }
  // The network measures as the noise allows (0.02 px on the cube).
  const NetworkComparison cmp =
      CompareNetworks(truth.network, truth.NetworkOf(problem),
                      Eigen::Vector3d(900, 0, 600), Eigen::Vector3d(500, 500, 300));
  EXPECT_LT(cmp.rms_mm, 0.01);
  EXPECT_NEAR(summary.rms_px, 0.02 * std::sqrt(2.0), 0.004);
}

TEST(DistortionModel, BrownConradyLensesShowNoPatternAndKeepFive) {
  const Truth truth(40, nullptr, 0.02);
  NetworkProblem problem = FiveCoefficientStart(truth);
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  std::vector<DistortionChoice> choices;
  SelectDistortionModels(DistortionSelectionOptions(), AdjustOptions(), &problem,
                         &summary, &choices);
  for (size_t c = 0; c < choices.size(); ++c) {
    EXPECT_EQ(choices[c].num_distortion, 5) << "camera " << c;
    EXPECT_GT(choices[c].structure.p_value, 1e-3) << "camera " << c;
    EXPECT_LT(choices[c].structure.systematic_px, 0.005) << "camera " << c;
    EXPECT_NEAR(choices[c].structure.noise_scale, 1.0, 0.1) << "camera " << c;
    const ImageCoverage coverage = MeasureCoverage(problem, static_cast<int>(c));
    EXPECT_EQ(coverage.cells, 80);
    EXPECT_GT(coverage.fraction, 0.3) << "camera " << c;
  }
}

TEST(DistortionModel, AGivenModelIsUsedForEveryCamera) {
  const Truth truth(20, HardLensOnCamera1, 0.0);
  NetworkProblem problem = FiveCoefficientStart(truth);
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  DistortionSelectionOptions options;
  options.fixed_count = 12;
  std::vector<DistortionChoice> choices;
  SelectDistortionModels(options, AdjustOptions(), &problem, &summary, &choices);
  for (const auto& c : problem.cameras) EXPECT_EQ(c.camera.num_distortion, 12);
  // Exact projections through the true models: the fit is exact again.
  EXPECT_LT(summary.rms_px, 1e-5);
  options.fixed_count = 9;
  EXPECT_THROW(
      SelectDistortionModels(options, AdjustOptions(), &problem, &summary, &choices),
      OptionError);
}

}  // namespace
}  // namespace retrotrack
