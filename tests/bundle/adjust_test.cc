// The network's bundle adjustment (modules/bundle/adjust.h) on exact
// projections of the cube seen by the simulated cell: a perturbed network
// comes back to 1e-6 px, fixed parameters stay put, and a wrong centre is
// removed by the stated rule.
#include "modules/bundle/adjust.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "tests/bundle/synthetic_network.h"

namespace retrotrack {
namespace {

TEST(AdjustNetwork, APerturbedNetworkComesBackFromExactProjections) {
  const Truth truth(30);
  std::mt19937_64 rng(1);
  NetworkProblem problem = truth.Perturbed(&rng);
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  EXPECT_LT(summary.rms_px, 1e-6);
  EXPECT_EQ(summary.rejected, 0);
  EXPECT_EQ(summary.observations, static_cast<int>(truth.problem.observations.size()));
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    const Camera& a = problem.cameras[c].camera;
    const Camera& b = truth.problem.cameras[c].camera;
    EXPECT_NEAR(a.fx, b.fx, 1e-5) << "camera " << c;
    EXPECT_NEAR(a.cx, b.cx, 1e-5) << "camera " << c;
    EXPECT_NEAR(a.cy, b.cy, 1e-5) << "camera " << c;
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(a.distortion[k], b.distortion[k], 1e-8);
    const Rigid3d& Ta = problem.cameras[c].T_camera_world;
    const Rigid3d& Tb = truth.problem.cameras[c].T_camera_world;
    EXPECT_LT((Ta.translation - Tb.translation).norm(), 1e-6) << "camera " << c;
    EXPECT_LT(RotationAngleDeg(Ta.rotation, Tb.rotation), 1e-8) << "camera " << c;
  }
}

TEST(AdjustNetwork, FixedParametersStayFixedAndAWrongCentreIsRemoved) {
  const Truth truth(20);
  std::mt19937_64 rng(2);
  NetworkProblem problem = truth.Perturbed(&rng);
  // k3 held at its (true) start; camera 2's pose held at the truth, so the
  // solution is still exact.
  AdjustOptions options;
  options.fixed_intrinsics = {8};
  options.fixed_cameras = {2};
  problem.cameras[2].T_camera_world = truth.problem.cameras[2].T_camera_world;
  const Rigid3d held = problem.cameras[2].T_camera_world;
  std::vector<double> k3;
  for (const auto& c : problem.cameras) k3.push_back(c.camera.distortion[4]);
  // A centre 3 px off (a wrong name).
  problem.observations[17].uv_px.x() += 3.0;
  AdjustSummary summary;
  AdjustNetwork(options, &problem, &summary);
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    EXPECT_EQ(problem.cameras[c].camera.distortion[4], k3[c]);
  }
  EXPECT_EQ(problem.cameras[2].T_camera_world.translation, held.translation);
  EXPECT_TRUE(problem.observations[17].rejected);
  EXPECT_EQ(summary.rejected, 1);
  EXPECT_GE(summary.rounds, 2);
  EXPECT_LT(summary.rms_px, 1e-6);
  EXPECT_LT((problem.cameras[1].T_camera_world.translation -
             truth.problem.cameras[1].T_camera_world.translation)
                .norm(),
            1e-6);
}

}  // namespace
}  // namespace retrotrack
