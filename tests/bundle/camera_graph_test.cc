// Cameras placed from frames they saw together (modules/bundle/camera_graph.h):
// exact poses chain to the truth, a wrong frame is outvoted, a camera that
// shares frames with only one other is placed through it, and one that
// shares none is named.
#include "modules/bundle/camera_graph.h"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "modules/sim/cell.h"

namespace retrotrack {
namespace {

struct Rig {
  Network network;
  std::vector<Rigid3d> T_world_object;

  explicit Rig(int frames) {
    CellOptions cell;
    cell.seed = 4;
    network = MakeCell(cell);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uni(-300, 300);
    std::normal_distribution<double> gauss(0, 1);
    for (int f = 0; f < frames; ++f) {
      T_world_object.emplace_back(
          Eigen::Quaterniond(gauss(rng), gauss(rng), gauss(rng), gauss(rng))
              .normalized(),
          Eigen::Vector3d(900 + uni(rng), uni(rng), 600 + uni(rng)));
    }
  }
  Rigid3d T_camera_object(int c, int f) const {
    return network.cameras[c].T_camera_world * T_world_object[f];
  }
  // The true T_camera_reference.
  Rigid3d Truth(int c, int reference) const {
    return network.cameras[c].T_camera_world *
           network.cameras[reference].T_camera_world.Inverse();
  }
};

// A small random motion: rotation sigma_deg about a random axis, translation
// sigma_mm per axis.
Rigid3d Jitter(std::mt19937_64* rng, double sigma_deg, double sigma_mm) {
  std::normal_distribution<double> gauss(0, 1);
  const Eigen::Vector3d w(gauss(*rng), gauss(*rng), gauss(*rng));
  const Eigen::Vector3d t(gauss(*rng), gauss(*rng), gauss(*rng));
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(sigma_deg * M_PI / 180 * w.norm(),
                                                      w.normalized())),
                 sigma_mm * t);
}

TEST(CameraGraph, ExactPosesChainToTheTruthAndAWrongFrameIsOutvoted) {
  const Rig rig(20);
  std::vector<std::map<int, Rigid3d>> sightings(4);
  for (int c = 0; c < 4; ++c) {
    for (int f = 0; f < 20; ++f) sightings[c][f] = rig.T_camera_object(c, f);
  }
  // Camera 1 got frame 7 badly wrong (a wrong pose of a symmetric view).
  std::mt19937_64 rng(1);
  sightings[1][7] = Jitter(&rng, 20, 50) * sightings[1][7];
  CameraGraph graph;
  ASSERT_TRUE(BuildCameraGraph(sightings, CameraGraphOptions(), &graph)) << graph.error;
  EXPECT_EQ(graph.edges.size(), 6u);
  for (const CameraGraph::Edge& e : graph.edges) {
    EXPECT_EQ(e.shared, 20);
    EXPECT_EQ(e.inliers, e.a == 1 || e.b == 1 ? 19 : 20);
  }
  for (int c = 0; c < 4; ++c) {
    const Rigid3d truth = rig.Truth(c, graph.reference);
    EXPECT_LT((graph.T_camera_reference[c].translation - truth.translation).norm(),
              1e-6);
    EXPECT_LT(RotationAngleDeg(graph.T_camera_reference[c].rotation, truth.rotation),
              1e-7);
  }
}

TEST(CameraGraph, NoisyPosesAverageAndAChainPlacesACameraThroughItsOnlyNeighbour) {
  const Rig rig(40);
  std::mt19937_64 rng(2);
  std::vector<std::map<int, Rigid3d>> sightings(4);
  // Cameras 0 and 1 see frames 0-29, camera 2 frames 20-39, camera 3 only
  // frames 35-39 (shared with camera 2 alone).
  const auto see = [&](int c, int first, int last) {
    for (int f = first; f <= last; ++f) {
      sightings[c][f] = Jitter(&rng, 0.02, 0.05) * rig.T_camera_object(c, f);
    }
  };
  see(0, 0, 29);
  see(1, 0, 29);
  see(2, 20, 39);
  see(3, 35, 39);
  CameraGraphOptions options;
  options.reference = 0;
  CameraGraph graph;
  ASSERT_TRUE(BuildCameraGraph(sightings, options, &graph)) << graph.error;
  EXPECT_EQ(graph.parent[3], 2);
  for (int c = 0; c < 4; ++c) {
    const Rigid3d truth = rig.Truth(c, 0);
    // Frame noise 0.05 mm at the object, levered over the cell: a few tenths
    // of a millimetre, averaged over the shared frames.
    EXPECT_LT((graph.T_camera_reference[c].translation - truth.translation).norm(), 1.5)
        << "camera " << c;
    EXPECT_LT(RotationAngleDeg(graph.T_camera_reference[c].rotation, truth.rotation),
              0.05)
        << "camera " << c;
  }
  for (const CameraGraph::Edge& e : graph.edges) {
    EXPECT_GT(e.rotation_rms_deg, 0.01);
    EXPECT_LT(e.rotation_rms_deg, 0.1);
  }
}

TEST(CameraGraph, ACameraThatSharesNoFrameIsNamed) {
  const Rig rig(10);
  std::vector<std::map<int, Rigid3d>> sightings(3);
  for (int f = 0; f < 5; ++f) {
    sightings[0][f] = rig.T_camera_object(0, f);
    sightings[1][f] = rig.T_camera_object(1, f);
  }
  for (int f = 5; f < 10; ++f) sightings[2][f] = rig.T_camera_object(2, f);
  CameraGraph graph;
  EXPECT_FALSE(BuildCameraGraph(sightings, CameraGraphOptions(), &graph));
  EXPECT_FALSE(graph.placed[2]);
  EXPECT_TRUE(graph.placed[0] && graph.placed[1]);
  EXPECT_NE(graph.error.find("camera(s) 2 "), std::string::npos) << graph.error;
}

}  // namespace
}  // namespace retrotrack
