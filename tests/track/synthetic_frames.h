// Synthetic frames for the tracking tests: the cube and the artefact of
// calib/ at known poses in the simulated cell (four distorted cameras), each
// target the renderer would show (PredictTargetImages: in front, facing the
// camera, not behind its own body or the other object's, inside the image)
// made a detection at its exact projection plus Gaussian noise, named
// "object/target", with a stated centre sigma. No images, no detector: the
// tracker's input as a detections log gives it, with a known truth.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "modules/core/detections.h"
#include "modules/core/network.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"
#include "modules/pose/predict.h"
#include "modules/sim/cell.h"

namespace retrotrack {
namespace testing_track {

struct SyntheticCell {
  Network network;
  std::vector<std::string> cameras;  // network order
  std::vector<ObjectModel> objects;  // cube, artefact

  SyntheticCell() {
    CellOptions cell;
    cell.num_cameras = 4;
    cell.seed = 5;
    network = MakeCell(cell);
    for (const NetworkCamera& c : network.cameras) cameras.push_back(c.camera.id);
    objects = {ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json"),
               ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/artefact.json")};
  }
};

// Per camera, the detections of every visible target of every object at
// T_world_object[o], u and v each with noise N(0, noise_px), sigma_px stated.
inline std::vector<CameraDetections> SyntheticFrame(
    const SyntheticCell& cell, const std::vector<Rigid3d>& T_world_object,
    double noise_px, double sigma_px, std::mt19937_64* rng) {
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<CameraDetections> images(cell.cameras.size());
  std::vector<TargetImage> predicted;
  for (size_t c = 0; c < cell.cameras.size(); ++c) {
    const NetworkCamera& node = cell.network.cameras[c];
    images[c].status = CameraDetections::Status::kOk;
    std::vector<Rigid3d> T_camera_object;
    for (const Rigid3d& T : T_world_object)
      T_camera_object.push_back(node.T_camera_world * T);
    std::vector<const Rigid3d*> poses;
    for (const Rigid3d& T : T_camera_object) poses.push_back(&T);
    for (size_t o = 0; o < cell.objects.size(); ++o) {
      const ObjectModel& object = cell.objects[o];
      PredictTargetImages(object, node.camera, T_camera_object[o], PredictOptions(),
                          &predicted);
      for (size_t t = 0; t < object.targets.size(); ++t) {
        if (predicted[t].state != TargetImage::kSought) continue;
        if (HiddenByOtherBodies(cell.objects, poses, static_cast<int>(o),
                                static_cast<int>(t), 1.0)) {
          continue;
        }
        Detection d;
        d.camera = node.camera.id;
        d.u = predicted[t].uv_px.x() + noise_px * noise(*rng);
        d.v = predicted[t].uv_px.y() + noise_px * noise(*rng);
        d.name = object.name + "/" + object.targets[t].name;
        d.diameter_px = predicted[t].size_px.x();
        d.major_px = predicted[t].size_px.x();
        d.minor_px = predicted[t].size_px.y();
        d.peak = 200;
        d.quality = 1;
        d.sigma_px = sigma_px;
        images[c].blobs.push_back(d);
      }
    }
  }
  return images;
}

// Poses of the cube and the artefact in the working volume, apart.
inline std::vector<Rigid3d> FixedPoses() {
  return {Rigid3d::FromRotationTranslation(RotationFromEulerXyzDeg(10, -25, 40),
                                           Eigen::Vector3d(880, -230, 560)),
          Rigid3d::FromRotationTranslation(RotationFromEulerXyzDeg(-30, 15, 120),
                                           Eigen::Vector3d(950, 240, 680))};
}

inline Eigen::Quaterniond RandomRotation(std::mt19937_64* rng) {
  std::normal_distribution<double> gauss(0, 1);
  return Eigen::Quaterniond(gauss(*rng), gauss(*rng), gauss(*rng), gauss(*rng))
      .normalized();
}

// The two objects at random poses in the working volume, 300 mm or more apart.
inline std::vector<Rigid3d> RandomPoses(std::mt19937_64* rng) {
  std::uniform_real_distribution<double> uni(-1, 1);
  const Eigen::Vector3d centre(900, 0, 600), half(450, 450, 300);
  std::vector<Rigid3d> poses;
  while (poses.size() < 2) {
    const Eigen::Vector3d t =
        centre + Eigen::Vector3d(half.x() * uni(*rng), half.y() * uni(*rng),
                                 half.z() * uni(*rng));
    if (poses.empty() || (poses[0].translation - t).norm() >= 300.0) {
      poses.emplace_back(RandomRotation(rng), t);
    }
  }
  return poses;
}

// Largest distance between a target placed by a and by b (mm).
inline double TargetErrorMm(const ObjectModel& object, const Rigid3d& a,
                            const Rigid3d& b) {
  double worst = 0;
  for (const Target& t : object.targets) {
    worst = std::max(worst, (a * t.xyz - b * t.xyz).norm());
  }
  return worst;
}

}  // namespace testing_track
}  // namespace retrotrack
