// The cameras placed relative to each other from frames they saw together:
// the second step of network calibration (issue 13), after each camera's own
// start (camera_init.h).
//
// A frame whose object two cameras a and b both posed gives their relative
// pose T_a_b = T_a_object * T_b_object^-1. Per pair, the frames' relative
// poses are averaged robustly: the medoid rotation (least summed angle to
// the others), the frames within max_rotation_deg of it, the median
// translation of those and the ones within max_translation_mm of it; the
// inliers' mean is the pair's pose (an edge weighted by its inliers). A
// maximum spanning tree over the edges, from the best connected camera,
// places every camera it reaches by chaining: a camera that shares frames
// with only one other is still placed. Its frame is the world until the
// adjustment chooses another.
//
// Usage:
//   std::vector<std::map<int, Rigid3d>> sightings(cameras);  // frame ->
//   T_camera_object CameraGraph graph; BuildCameraGraph(sightings,
//   CameraGraphOptions(), &graph); graph.T_camera_reference[c] (graph.placed[c]),
//   graph.edges, graph.reference
#pragma once

#include <map>
#include <string>
#include <vector>

#include "modules/core/rigid.h"

namespace retrotrack {

struct CameraGraphOptions {
  int min_shared_frames = 2;      // inlier frames an edge needs
  double max_rotation_deg = 0.5;  // a frame's relative rotation off the medoid
  double max_translation_mm = 3.0;
  int reference = -1;  // the camera whose frame is the world; -1: best connected

  void Check() const;  // OptionError naming the field
};

struct CameraGraph {
  struct Edge {
    int a = 0, b = 0;
    Rigid3d T_a_b;
    int shared = 0;                                       // frames both posed
    int inliers = 0;                                      // frames that agreed
    double rotation_rms_deg = 0, translation_rms_mm = 0;  // inliers' spread
  };
  int reference = -1;
  std::vector<bool> placed;                 // per camera
  std::vector<Rigid3d> T_camera_reference;  // per placed camera
  std::vector<int> parent;                  // in the spanning tree; -1 at the root
  std::vector<Edge> edges;                  // every pair with min_shared_frames
  std::string error;  // names the cameras not placed (by index), when any
};

// False (graph->error says which) when some camera could not be placed.
bool BuildCameraGraph(const std::vector<std::map<int, Rigid3d>>& sightings,
                      const CameraGraphOptions& options, CameraGraph* graph);

}  // namespace retrotrack
