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
#include "modules/bundle/calibration_quality.h"
#include "modules/bundle/camera_graph.h"
#include "modules/bundle/camera_init.h"
#include "modules/bundle/distortion_model.h"
#include "modules/bundle/refine_objects.h"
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
  // The objects whose targets the images show (indexed as the images' object
  // numbers); needed to refine them.
  std::vector<ObjectModel> objects;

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
  DistortionSelectionOptions distortion;
  ObjectRefineOptions refine;  // refine.enabled needs CalibrationInput::objects
  // Cameras (by id) whose intrinsics are held at their start: the earlier
  // network's with recalibration, else their own start (camera_init.h).
  std::vector<std::string> fixed_camera_ids;
};

// Whether a --fix name is a parameter name (FixedIntrinsics accepts it).
bool IsParameterName(const std::string& name);

struct CalibrationResult {
  Network network;
  AdjustSummary summary;
  std::vector<CameraInit> inits;  // per camera (empty without initialisation)
  std::vector<DistortionChoice> distortion;  // per camera: the model and why
  RefinedObjects refined;                    // with options.refine.enabled
  CalibrationQuality quality;                // coverage, 3D residuals, warnings
  NetworkProblem problem;            // as adjusted (world: the reference camera)
  std::vector<int> object_of_frame;  // per problem frame
  CameraGraph graph;
  // Each adjusted (frame, object)'s pose in the network's world.
  std::map<std::pair<int, int>, Rigid3d> T_world_object;
  // The (frame, object) key of each of problem.frames (problem.observations'
  // `frame` indexes it).
  std::vector<std::pair<int, int>> frame_objects;
  std::string error;  // names the camera(s) at fault, when false
  // When false: the cameras at fault (indices into the input's cameras).
  std::vector<int> failed_cameras;
};

bool CalibrateNetwork(const CalibrationInput& input, const CalibrateOptions& options,
                      CalibrationResult* result);

// The end of a calibration (and of a recalibration): from the adjusted
// problem (its frames' keys in result->frame_objects, result->network built
// from it in its camera order), the quality, the parameters' uncertainties
// and the warnings as the network's optional keys; the problem kept.
void FinishCalibration(const CalibrationInput& input, const AdjustOptions& adjust,
                       NetworkProblem problem, CalibrationResult* result);

}  // namespace retrotrack
