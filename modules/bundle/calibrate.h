// A camera network from images of known objects alone (issue 13): each
// camera started on its own (camera_init.h), the cameras placed from the
// frames they shared (camera_graph.h), every object's pose per frame started
// from the camera that saw most of it, and all of it adjusted together
// (adjust.h). The world is the reference camera's frame.
//
// Usage:
//   CalibrationInput input;                  // cameras, and what each saw
//   input.Add(camera, frame, object, xyz, uv, sigma) for every named target
//   CalibrationResult result;
//   if (!CalibrateNetwork(input, CalibrateOptions(), &result)) result.error
//   result.network, result.summary
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include "modules/bundle/adjust.h"
#include "modules/bundle/camera_graph.h"
#include "modules/bundle/camera_init.h"
#include "modules/core/network.h"

namespace retrotrack {

struct CalibrationInput {
  struct CameraInfo {
    std::string id;
    int width = 0, height = 0;
  };
  std::vector<CameraInfo> cameras;
  // Per camera, per (frame, object): the named targets of that object.
  std::vector<std::map<std::pair<int, int>, ObjectImage>> images;

  void Add(int camera, int frame, int object, const Eigen::Vector3d& xyz,
           const Eigen::Vector2d& uv, double sigma);
};

// Camera::Params indices for --fix names: fx, fy, cx, cy, k1, k2, p1, p2, k3,
// "focal" (fx, fy), "principal" (cx, cy), "distortion" (k1..k3),
// "intrinsics" (all); InputError for another name.
std::vector<int> FixedIntrinsics(const std::vector<std::string>& names);

struct CalibrateOptions {
  CameraInitOptions init;
  CameraGraphOptions graph;
  AdjustOptions adjust;  // world_camera is set to the graph's reference
};

struct CalibrationResult {
  Network network;
  AdjustSummary summary;
  std::vector<CameraInit> inits;  // per camera (empty without initialisation)
  CameraGraph graph;
  // Each adjusted (frame, object)'s pose in the network's world.
  std::map<std::pair<int, int>, Rigid3d> T_world_object;
  // The adjustment's observations (rejected ones marked); their `frame`
  // indexes frame_objects, the (frame, object) keys of T_world_object.
  std::vector<NetworkProblem::Observation> observations;
  std::vector<std::pair<int, int>> frame_objects;
  std::string error;  // names the camera(s) at fault, when false
};

bool CalibrateNetwork(const CalibrationInput& input, const CalibrateOptions& options,
                      CalibrationResult* result);

}  // namespace retrotrack
