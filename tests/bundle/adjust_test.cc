// The network's bundle adjustment (modules/bundle/adjust.h) on exact
// projections of the cube seen by the simulated cell: a perturbed network
// comes back to 1e-6 px, fixed parameters stay put, and a wrong centre is
// removed by the stated rule.
#include "modules/bundle/adjust.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "modules/core/object.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"

namespace retrotrack {
namespace {

Rigid3d Jitter(std::mt19937_64* rng, double deg, double mm) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector3d w(g(*rng), g(*rng), g(*rng)), t(g(*rng), g(*rng), g(*rng));
  return Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, w.normalized())),
      mm * t.normalized());
}

struct Truth {
  Network network;
  ObjectModel cube;
  NetworkProblem problem;  // the truth, exact observations

  explicit Truth(int frames) {
    CellOptions cell;
    cell.seed = 6;
    network = MakeCell(cell);
    cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
    for (const NetworkCamera& c : network.cameras) {
      problem.cameras.push_back({c.camera, c.T_camera_world});
    }
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uni(-1, 1);
    std::normal_distribution<double> g(0, 1);
    std::vector<TargetImage> predicted;
    for (int f = 0; f < frames; ++f) {
      const Rigid3d T(
          Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized(),
          Eigen::Vector3d(900 + 500 * uni(rng), 500 * uni(rng), 600 + 300 * uni(rng)));
      problem.frames.push_back({f, T});
      for (size_t c = 0; c < network.cameras.size(); ++c) {
        const NetworkCamera& node = network.cameras[c];
        const Rigid3d T_camera_object = node.T_camera_world * T;
        PredictTargetImages(cube, node.camera, T_camera_object, PredictOptions(),
                            &predicted);
        for (size_t t = 0; t < cube.targets.size(); ++t) {
          Eigen::Vector2d uv;
          if (predicted[t].state != TargetImage::kSought ||
              !node.camera.Project(T_camera_object * cube.targets[t].xyz, &uv)) {
            continue;
          }
          problem.observations.push_back(
              {static_cast<int>(c), f, cube.targets[t].xyz, uv, 0.02, false});
        }
      }
    }
  }

  // The truth with every camera but the world's moved, every frame's object
  // moved, and all intrinsics off.
  NetworkProblem Perturbed(std::mt19937_64* rng) const {
    NetworkProblem p = problem;
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      Camera& cam = p.cameras[c].camera;
      cam.fx *= 1.01;
      cam.fy *= 0.99;
      cam.cx += 12;
      cam.cy -= 9;
      cam.distortion[0] += 0.01;
      cam.distortion[1] -= 0.02;
      cam.distortion[2] += 2e-4;
      if (c > 0)
        p.cameras[c].T_camera_world = Jitter(rng, 0.5, 5) * p.cameras[c].T_camera_world;
    }
    for (NetworkProblem::Frame& f : p.frames) {
      f.T_world_object = Jitter(rng, 0.3, 3) * f.T_world_object;
    }
    return p;
  }
};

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
