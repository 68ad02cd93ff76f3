// Projections of a known object through a camera network, for the bundle
// tests that need many calibrations in seconds: random poses of the object
// in the simulated cell's working volume, and every visible target's image
// with Gaussian noise.
#pragma once

#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "modules/bundle/calibrate.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/pose/predict.h"

namespace retrotrack {

// T_world_object uniform in the cell's volume (modules/sim/cell.h), any
// orientation.
inline std::vector<Rigid3d> RandomVolumePoses(int frames, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1, 1);
  std::normal_distribution<double> g(0, 1);
  std::vector<Rigid3d> poses;
  for (int f = 0; f < frames; ++f) {
    poses.emplace_back(
        Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized(),
        Eigen::Vector3d(900 + 500 * uni(rng), 500 * uni(rng), 600 + 300 * uni(rng)));
  }
  return poses;
}

// Frame f is the object at poses[f]; sigma_px is what each image is said
// to have (noise_px when 0).
inline CalibrationInput ProjectViews(const Network& network, const ObjectModel& object,
                                     const std::vector<Rigid3d>& poses, double noise_px,
                                     uint64_t seed, double sigma_px = 0) {
  CalibrationInput input;
  for (const NetworkCamera& c : network.cameras) {
    input.cameras.push_back({c.camera.id, c.camera.width, c.camera.height});
  }
  input.images.resize(network.cameras.size());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<TargetImage> predicted;
  for (size_t f = 0; f < poses.size(); ++f) {
    for (size_t c = 0; c < network.cameras.size(); ++c) {
      const NetworkCamera& node = network.cameras[c];
      const Rigid3d T_camera_object = node.T_camera_world * poses[f];
      PredictTargetImages(object, node.camera, T_camera_object, PredictOptions(),
                          &predicted);
      for (size_t t = 0; t < object.targets.size(); ++t) {
        Eigen::Vector2d uv;
        if (predicted[t].state != TargetImage::kSought ||
            !node.camera.Project(T_camera_object * object.targets[t].xyz, &uv)) {
          continue;
        }
        uv += noise_px * Eigen::Vector2d(g(rng), g(rng));
        input.Add(static_cast<int>(c), static_cast<int>(f), 0, object.targets[t].xyz,
                  uv, sigma_px > 0 ? sigma_px : noise_px);
      }
    }
  }
  return input;
}

}  // namespace retrotrack

namespace retrotrack {

// Camera c of network knocked: its centre moved by dt_mm and its orientation
// turned by dr_deg about its centre, in directions drawn from seed.
inline void KnockCamera(Network* network, int c, double dt_mm, double dr_deg,
                        uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector3d direction =
      Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  Rigid3d& T = network->cameras[c].T_camera_world;
  const Rigid3d T_world_camera = T.Inverse();
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(dr_deg * M_PI / 180, axis));
  T = Rigid3d(turn * T_world_camera.rotation,
              T_world_camera.translation + dt_mm * direction)
          .Inverse();
}

}  // namespace retrotrack
