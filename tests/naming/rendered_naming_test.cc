// Naming on rendered images (ImageRenderer + DetectBlobs, bench/codes_bench.h):
// 100 scenes of the cube and the artefact, 4 cameras, glints; no wrong name,
// with or without intrinsics. `retrotrack bench codes` runs the
// same on more views and prints the rates.
#include "bench/codes_bench.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "modules/naming/identify.h"
#include "modules/detect/detect.h"
#include "modules/sim/cell.h"
#include "modules/sim/render.h"
#include "modules/sim/simulate.h"

namespace retrotrack {
namespace {

TEST(RenderedNaming, NoWrongNameWithAndWithoutIntrinsics) {
  CodesBenchOptions options;
  options.scenes = 100;
  options.seed = 7;
  options.streams = 2;
  const CodesBenchResult r = EvaluateRenderedNaming(options);
  for (const NamingTally* t : {&r.with_intrinsics, &r.without_intrinsics}) {
    std::printf(
        "%s: %lld images, named %.2f%% of visible, %.2f%% of detected, %lld wrong\n",
        t == &r.with_intrinsics ? "with intrinsics" : "without intrinsics", t->images,
        100 * t->RateVisible(), 100 * t->RateDetected(), t->wrong);
    for (const std::string& w : t->wrong_examples)
      std::printf("  wrong: %s\n", w.c_str());
    EXPECT_EQ(t->images, 400);
    // No wrong name, with or without intrinsics (merged blobs split too).
    EXPECT_EQ(t->wrong, 0);
    // Measured 98.7% (with) and 97.7% (without) of visible targets here,
    // 99.3% and 98.5% of detected ones.
    EXPECT_GE(t->RateDetected(), 0.975);
    EXPECT_GE(t->RateVisible(), 0.96);
  }
}

// The artefact seen nearly end-on, 1.5 m away: its end tile A9 is the only
// readable one, the side faces A3 and A4 are film at about 82 degrees, too
// thin and faint for blobs of their own (at 9 degrees of tilt they have
// them, and the object is named without fits). The lone tile's pose alone is not
// trusted (confirm_by_fits off: nothing named); the fits of its
// neighbours' predicted images confirm it (on: A9 and side dots named, none
// wrongly: 10 names). Seen exactly end-on (the sides beyond the film's
// limit) nothing confirms it and nothing is named.
TEST(RenderedNaming, LoneTileIsNamedOnlyWhenFitsOfItsNeighboursConfirmIt) {
  const ObjectModel artefact = DefaultArtefact();
  const Camera camera = MakeCell(CellOptions()).cameras[0].camera;
  ImageRenderer renderer{RenderOptions()};
  DetectOptions keep_rejected;
  keep_rejected.keep_rejected = true;
  DetectWorkspace workspace;
  for (double tilt_deg : {8.0, 0.0}) {
    // A9's normal (object -y) towards the camera, turned by tilt about the
    // camera's y axis so that the -x faces turn towards it.
    const Eigen::Matrix3d R =
        (Eigen::AngleAxisd(tilt_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    const Rigid3d T_camera_object =
        Rigid3d::FromRotationTranslation(R, Eigen::Vector3d(20, -30, 1650));
    Image image;
    std::vector<TruthImagePoint> truth;
    renderer.Render(camera, Rigid3d(), {{&artefact, T_camera_object}}, 0, 5, &image,
                    &truth);
    int a9 = 0, sides = 0;
    for (const TruthImagePoint& p : truth) {
      if (p.target.rfind("artefact/A9", 0) == 0) {
        ++a9;
        EXPECT_LT(p.view_angle_deg, tilt_deg + 3);
      } else {
        ++sides;
        EXPECT_GT(p.view_angle_deg, 75);
      }
    }
    ASSERT_EQ(a9, 4);
    ASSERT_EQ(sides, tilt_deg > 0 ? 8 : 0) << "tilt " << tilt_deg;
    std::vector<Blob> detected;
    DetectBlobs(image, keep_rejected, &workspace, &detected);
    for (bool confirm : {false, true}) {
      IdentifyOptions options;
      options.split.confirm_by_fits = confirm;
      TargetIdentifier identifier({artefact}, options);
      std::vector<Blob> blobs = detected;
      IdentifyStats stats;
      const std::vector<std::string> names =
          identifier.Identify(image, &blobs, &camera, &stats);
      int named = 0, wrong = 0;
      for (size_t b = 0; b < blobs.size(); ++b) {
        if (names[b].empty()) continue;
        ++named;
        bool right = false;
        for (const TruthImagePoint& p : truth) {
          right = right || (p.target == names[b] &&
                            std::hypot(blobs[b].u - p.u, blobs[b].v - p.v) < 1.0);
        }
        wrong += !right;
      }
      std::printf("tilt %.0f deg, confirm_by_fits %d: %d named, %d wrong\n", tilt_deg,
                  confirm, named, wrong);
      EXPECT_EQ(wrong, 0);
      if (confirm && tilt_deg > 0) {
        EXPECT_EQ(stats.confirmed_by_fits, 1);
        EXPECT_GE(named, 4 + 4);  // A9 and at least half the side dots
      } else {
        EXPECT_EQ(named, 0) << "tilt " << tilt_deg << " confirm " << confirm;
      }
    }
  }
}

}  // namespace
}  // namespace retrotrack
