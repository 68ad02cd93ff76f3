// The network's bundle adjustment: every camera's intrinsics and pose and the
// known object's pose in every frame, from all its target images at once
// (issue 13). Ceres, one problem, a robust loss, weights from each centre's
// sigma; the world is one camera's frame (held fixed, with the object's
// coordinates fixing the scale); observations beyond reject_sigmas robust
// sigmas are removed and the problem solved again, until none is.
//
// Usage:
//   NetworkProblem problem;                   // cameras, frames, observations
//   problem.cameras[c] = {camera, T_camera_world};
//   problem.frames[f].T_world_object = ...;    // a start (camera_graph.h)
//   problem.observations.push_back({c, f, xyz_object, uv, sigma});
//   AdjustSummary summary;
//   AdjustNetwork(AdjustOptions(), &problem, &summary);
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/camera.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct NetworkProblem {
  struct CameraState {
    Camera camera;
    Rigid3d T_camera_world;
  };
  struct Frame {
    int frame = 0;  // the dataset's number
    Rigid3d T_world_object;
  };
  struct Observation {
    int camera = 0, frame = 0;  // indices into cameras and frames
    Eigen::Vector3d xyz_object = Eigen::Vector3d::Zero();
    Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();
    double sigma_px = 1.0;
    bool rejected = false;  // set by AdjustNetwork
    // Object refinement: the index of the target's point in `points`, whose
    // coordinates are then unknowns (xyz_object follows them); -1: fixed.
    int point = -1;
  };
  // A target refined with the network: a prior at its nominal place (the
  // object file's) with sigma_mm per axis holds what the images do not fix
  // (the object frame's position, orientation and scale).
  struct Point {
    Eigen::Vector3d xyz = Eigen::Vector3d::Zero();      // estimate
    Eigen::Vector3d nominal = Eigen::Vector3d::Zero();  // the object file's
    double sigma_mm = 0.1;
  };
  // A certified distance between two refined points.
  struct Distance {
    int a = 0, b = 0;  // indices into points
    double mm = 0, sigma_mm = 0.001;
  };
  std::vector<CameraState> cameras;
  std::vector<Frame> frames;
  std::vector<Observation> observations;
  std::vector<Point> points;
  std::vector<Distance> distances;
};

struct AdjustOptions {
  int world_camera = 0;  // its pose stays as given (the world's frame)
  double huber_sigmas = 3.0;
  // An observation beyond this many robust sigmas of all normalised
  // residuals (their median against a 2D Gaussian's, at least 1) is removed,
  // and the problem solved again (at most max_rounds times).
  double reject_sigmas = 5.0;
  int max_rounds = 5;
  int max_iterations = 100;
  // Intrinsics held at their start: indices into Camera::Params (fx, fy, cx,
  // cy, k1, k2, p1, p2, k3), for every camera; fixed_cameras hold a
  // camera's pose too.
  std::vector<int> fixed_intrinsics;
  std::vector<int> fixed_cameras;
  // Cameras whose intrinsics are all held (a recalibration's check holds
  // the earlier network's cameras' lenses, recalibrate.h).
  std::vector<int> fixed_camera_intrinsics;

  void Check() const;  // OptionError naming the field
};

struct AdjustSummary {
  struct PerCamera {
    int observations = 0;  // used
    int rejected = 0;
    double rms_px = 0;
  };
  std::vector<PerCamera> cameras;
  int rounds = 0;
  int iterations = 0;  // Ceres steps (successful or not) over all rounds
  int observations = 0, rejected = 0;
  double rms_px = 0;  // all used observations
  double initial_cost = 0, final_cost = 0;
  bool converged = false;
  std::string message;  // Ceres' last report
};

// Solves in place. Throws OptionError for out-of-range options or indices.
void AdjustNetwork(const AdjustOptions& options, NetworkProblem* problem,
                   AdjustSummary* summary);

}  // namespace retrotrack
