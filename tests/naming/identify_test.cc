// Naming every target of the cube and the artefact in single images of the
// simulated cell (blob lists from the true image points): no wrong name, and
// of the separable targets at least 98% named with intrinsics, 97% without
// (measured 98.57% and 98.07%), 87% under adversarial clutter (88.66%).
#include "modules/naming/identify.h"

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "modules/sim/cell.h"
#include "tests/naming/scene_views.h"

namespace retrotrack {
namespace {

using testing_codes::BlobNoise;
using testing_codes::MakeBlobs;
using testing_codes::ProjectScene;
using testing_codes::RandomPoses;
using testing_codes::Tally;
using testing_codes::TruthPoint;

std::vector<ObjectModel> CalibObjects() {
  return {ReadObjectFile(std::string(RETROTRACK_SOURCE_DIR) + "/calib/cube.json"),
          ReadObjectFile(std::string(RETROTRACK_SOURCE_DIR) + "/calib/artefact.json")};
}

void PrintTally(const char* what, const Tally& t, double ms_per_image) {
  std::printf(
      "%s: %lld of %lld separable targets named (%.2f%%), %lld truth-visible (%.2f%%), "
      "%lld wrong (%lld distractors where a missing target's image belongs), %.3f ms "
      "per image\n",
      what, t.named, t.visible, 100.0 * t.Rate(), t.truth_points,
      t.truth_points ? 100.0 * t.named / t.truth_points : 0.0, t.wrong, t.coincident,
      ms_per_image);
  for (int b = 0; b < 9; ++b) {
    if (t.by_angle_visible[b] == 0) continue;
    std::printf("  view %2d-%2d deg: %6.2f%% of %lld\n", 10 * b, 10 * b + 10,
                100.0 * t.by_angle_named[b] / t.by_angle_visible[b],
                t.by_angle_visible[b]);
  }
  for (const std::string& w : t.wrong_examples) std::printf("  wrong: %s\n", w.c_str());
}

Tally RunScenes(int scenes, uint64_t seed, bool intrinsics, const BlobNoise& noise,
                double* ms_per_image, double coincident_px = 1.5) {
  const std::vector<ObjectModel> objects = CalibObjects();
  CellOptions cell;
  IdentifyOptions options;
  options.focal.image_width = cell.width;
  options.focal.image_height = cell.height;
  cell.seed = seed;
  const Network network = MakeCell(cell);
  // One identifier per camera, as the frame pipeline has: without
  // intrinsics each learns its camera's focal length.
  std::vector<std::unique_ptr<TargetIdentifier>> identifiers;
  for (size_t c = 0; c < network.cameras.size(); ++c) {
    identifiers.push_back(std::make_unique<TargetIdentifier>(objects, options));
  }
  std::mt19937_64 rng(seed);
  Tally tally;
  tally.coincident_px = coincident_px;
  double ms = 0;
  int images = 0;
  for (int s = 0; s < scenes; ++s) {
    const std::vector<Rigid3d> poses = RandomPoses(2, rng);
    for (size_t c = 0; c < network.cameras.size(); ++c) {
      const NetworkCamera& node = network.cameras[c];
      std::vector<TruthPoint> all;
      const std::vector<TruthPoint> truth =
          ProjectScene(node.camera, node.T_camera_world, {&objects[0], &objects[1]},
                       poses, 85.0, &all);
      std::vector<int> truth_of_blob;
      const std::vector<Blob> blobs =
          MakeBlobs(truth, node.camera, noise, rng, &truth_of_blob);
      IdentifyStats stats;
      Image no_image;
      const std::vector<std::string> names = identifiers[c]->Identify(
          no_image, blobs, intrinsics ? &node.camera : nullptr, &stats);
      ms += stats.total_ms;
      ++images;
      tally.Add(truth, truth_of_blob, names, &blobs, &all);
    }
  }
  *ms_per_image = ms / images;
  return tally;
}

TEST(Identify, NamesCalibObjectsWithIntrinsics) {
  double ms;
  const Tally t = RunScenes(1500, 11, true, BlobNoise(), &ms);
  PrintTally("with intrinsics, 6000 images", t, ms);
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(t.Rate(), 0.98);
}

TEST(Identify, NamesCalibObjectsWithoutIntrinsics) {
  double ms;
  const Tally t = RunScenes(600, 12, false, BlobNoise(), &ms);
  PrintTally("without intrinsics, 2400 images", t, ms);
  // No wrong name here either. The last one (the cube's sphere B4 merged
  // with a dot of the artefact into one blob centred 3.2 px from the
  // sphere, 21.5 x 12.6 px, named B4) went with the elongation check of
  // SizeAgrees: the sphere's image is round.
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(t.Rate(), 0.97);
}

// The artefact's top face (tiles A5 and A6, eight coplanar dots) seen
// frontally, nothing else of it in view but grazing side faces: the tilt
// about the face's own centre is not measured to first order and the two
// pose branches fit the face alike. Every dot of the face must be named,
// and nothing wrongly. (On rendered views, bench codes, such faces were
// left unnamed before the pose prior of PredictImageSigmas; these truth-point
// blobs name them either way, so this guards the case, not that fix.)
TEST(Identify, NamesAFaceOfTilesSeenFrontally) {
  const std::vector<ObjectModel> objects = CalibObjects();
  CellOptions cell;
  cell.seed = 21;
  const Network network = MakeCell(cell);
  const NetworkCamera& node = network.cameras[0];
  IdentifyOptions options;
  TargetIdentifier identifier(objects, options);
  BlobNoise noise;
  noise.drop_probability = 0;
  noise.distractors_mean = 0;
  noise.near_distractors_mean = 0;
  std::mt19937_64 rng(21);
  const Eigen::Matrix3d face_to_camera = Eigen::Vector3d(1, -1, -1).asDiagonal();
  int images = 0, ambiguous = 0;
  for (double tilt_deg : {0.0, 2.0, 5.0, 10.0}) {
    for (double spin_deg : {0.0, 40.0, 90.0}) {
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(tilt_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(spin_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) *
          face_to_camera;
      const Rigid3d T_camera_object =
          Rigid3d::FromRotationTranslation(R, Eigen::Vector3d(40, -30, 1800));
      const Rigid3d T_world_object = node.T_camera_world.Inverse() * T_camera_object;
      const std::vector<TruthPoint> truth = ProjectScene(
          node.camera, node.T_camera_world, {&objects[1]}, {T_world_object});
      std::vector<int> truth_of_blob;
      const std::vector<Blob> blobs =
          MakeBlobs(truth, node.camera, noise, rng, &truth_of_blob);
      IdentifyStats stats;
      const std::vector<std::string> names =
          identifier.Identify(Image(), blobs, &node.camera, &stats);
      int face = 0, named = 0;
      for (size_t b = 0; b < blobs.size(); ++b) {
        const int t = truth_of_blob[b];
        ASSERT_TRUE(names[b].empty() || (t >= 0 && names[b] == truth[t].name))
            << "tilt " << tilt_deg << " spin " << spin_deg << ": " << names[b];
        const bool on_face = t >= 0 && (truth[t].name.rfind("artefact/A5", 0) == 0 ||
                                        truth[t].name.rfind("artefact/A6", 0) == 0);
        face += on_face;
        named += on_face && !names[b].empty();
      }
      EXPECT_EQ(face, 8) << "tilt " << tilt_deg << " spin " << spin_deg;
      EXPECT_EQ(named, face) << "tilt " << tilt_deg << " spin " << spin_deg;
      ++images;
      for (const ObjectSighting& s : stats.sightings) ambiguous += s.ambiguous_pose;
    }
  }
  std::printf("frontal face: %d images, %d with an ambiguous pose\n", images,
              ambiguous);
}

TEST(Identify, HeavyClutterNeverNamesWrongly) {
  BlobNoise noise;
  noise.distractors_mean = 40;
  noise.near_distractors_mean = 15;
  noise.drop_probability = 0.15;
  double ms;
  const Tally t = RunScenes(400, 13, true, noise, &ms, 2.0);
  PrintTally("clutter, 1600 images", t, ms);
  // Adversarial clutter: 55 distractors an image, 15 within 60 px of a
  // target, 15% of dots dropped. Three wrong names were left before the
  // leave-one-out residuals (DropLeveragedOutliers): distractors 2.2-2.6 px
  // from a dropped target's image, matched by poses their leverage pulled
  // onto them, and one dot named 45 px away; none is now. Fewer are named:
  // a dropped dot can take its tile's reading with it.
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(t.Rate(), 0.87);
}

}  // namespace
}  // namespace retrotrack
