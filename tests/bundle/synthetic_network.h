// A network problem from the simulated cell for the adjustment's tests: the
// cube at random poses in the working volume, its visible targets projected
// exactly (or with noise) through every camera.
#pragma once

#include <functional>
#include <random>

#include <Eigen/Geometry>

#include "modules/bundle/adjust.h"
#include "modules/core/object.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"

namespace retrotrack {

inline Rigid3d Jitter(std::mt19937_64* rng, double deg, double mm) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector3d w(g(*rng), g(*rng), g(*rng)), t(g(*rng), g(*rng), g(*rng));
  return Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180, w.normalized())),
      mm * t.normalized());
}

struct Truth {
  Network network;
  ObjectModel cube, true_cube;
  NetworkProblem problem;  // the truth, exact observations

  // lens(camera) may change a camera's model before the projections;
  // noise_px adds Gaussian noise (seed 11) to them; target_error_mm moves
  // every target of the cube that is seen (true_cube) off the file's (cube)
  // by that much per axis (seed 12).
  explicit Truth(int frames, const std::function<void(Camera*)>& lens = nullptr,
                 double noise_px = 0.0, double target_error_mm = 0.0) {
    CellOptions cell;
    cell.seed = 6;
    network = MakeCell(cell);
    if (lens) {
      for (NetworkCamera& c : network.cameras) lens(&c.camera);
    }
    std::mt19937_64 noise_rng(11);
    std::normal_distribution<double> noise(0.0, noise_px);
    cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
    true_cube = cube;
    std::mt19937_64 target_rng(12);
    std::normal_distribution<double> target_error(0.0, target_error_mm);
    for (Target& t : true_cube.targets) {
      if (target_error_mm > 0) {
        t.xyz += Eigen::Vector3d(target_error(target_rng), target_error(target_rng),
                                 target_error(target_rng));
      }
    }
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
              !node.camera.Project(T_camera_object * true_cube.targets[t].xyz, &uv)) {
            continue;
          }
          if (noise_px > 0) uv += Eigen::Vector2d(noise(noise_rng), noise(noise_rng));
          problem.observations.push_back(
              {static_cast<int>(c), f, cube.targets[t].xyz, uv, 0.02, false});
        }
      }
    }
  }

  // An adjusted problem's cameras as a network like the truth's.
  Network NetworkOf(const NetworkProblem& p) const {
    Network n = network;
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      const Camera& truth_camera = network.cameras[c].camera;
      n.cameras[c].camera = p.cameras[c].camera;
      n.cameras[c].camera.id = truth_camera.id;
      n.cameras[c].camera.width = truth_camera.width;
      n.cameras[c].camera.height = truth_camera.height;
      n.cameras[c].T_camera_world = p.cameras[c].T_camera_world;
    }
    return n;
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

}  // namespace retrotrack
