#include "modules/detect/deblend.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "modules/sim/render.h"
#include "modules/sim/target_field.h"
#include "tests/detect/small_camera.h"

namespace retrotrack {
namespace {

using testing_detect::SmallCamera;

// Face-on 10 mm discs at 3 m (11.6 px images, peak about 140 DN), x in mm.
ObjectModel Discs(const std::vector<double>& x_mm) {
  ObjectModel m;
  m.name = "obj";
  for (size_t i = 0; i < x_mm.size(); ++i) {
    Target t;
    t.name = "D" + std::to_string(i);
    t.xyz = Eigen::Vector3d(x_mm[i], 0, 3000);
    t.diameter_mm = 10;
    t.normal = Eigen::Vector3d(0, 0, -1);
    m.targets.push_back(t);
  }
  return m;
}

struct Scene {
  Image image;
  std::vector<TruthImagePoint> truth;
};

Scene Render(const ObjectModel& model, uint64_t seed) {
  RenderOptions options;
  options.distractors = false;
  options.max_gradient_dn = 0;
  ImageRenderer renderer(options);
  Scene s;
  renderer.Render(SmallCamera(), Rigid3d(), {{&model, Rigid3d()}}, 0, seed, &s.image,
                  &s.truth);
  return s;
}

BlendImage Predicted(const TruthImagePoint& p, double du, double dv) {
  BlendImage im;
  im.uv = Eigen::Vector2d(p.u + du, p.v + dv);
  im.major_px = im.minor_px = p.diameter_px;
  return im;
}

constexpr double kNoiseDn = 2.5;  // read noise and shot noise near the peak

// Two discs whose blurred images merge into one blob (centres 1.1 diameters
// apart), predicted half a pixel off: the fit finds both centres to a few
// hundredths of a pixel, consistently with its own sigmas, over seeds.
TEST(Deblend, MergedPairIsMeasuredToAFewHundredthsOfAPixel) {
  const ObjectModel model = Discs({-5.5, 5.5});
  double worst = 0, worst_z = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Scene s = Render(model, seed);
    ASSERT_EQ(s.truth.size(), 2u);
    const DeblendResult fit = DeblendImages(
        s.image, {Predicted(s.truth[0], 0.4, -0.3), Predicted(s.truth[1], -0.3, 0.4)},
        6, kNoiseDn);
    ASSERT_TRUE(fit.ok) << "seed " << seed;
    for (int k = 0; k < 2; ++k) {
      const double e = (fit.uv[k] - Eigen::Vector2d(s.truth[k].u, s.truth[k].v)).norm();
      worst = std::max(worst, e);
      worst_z = std::max(worst_z, e / fit.sigma_px[k]);
      EXPECT_GT(fit.amplitude[k], 100) << "seed " << seed;
    }
    EXPECT_LT(fit.rms, 2.5 * kNoiseDn) << "seed " << seed;
  }
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(worst_z, 4.0);
}

// A predicted image where there is no light (a target too faint to see)
// neither makes the fit fail nor moves the others: it comes out with no
// amplitude and a centre sigma near the prior's.
TEST(Deblend, ImageWithoutLightLeavesTheOthersMeasured) {
  const ObjectModel model = Discs({-5.5, 5.5});
  const Scene s = Render(model, 7);
  ASSERT_EQ(s.truth.size(), 2u);
  TruthImagePoint absent = s.truth[1];
  absent.u += 12;  // one diameter beyond the pair, on dark background
  const DeblendResult fit =
      DeblendImages(s.image,
                    {Predicted(s.truth[0], 0.3, 0), Predicted(s.truth[1], 0, 0.3),
                     Predicted(absent, 0, 0)},
                    6, kNoiseDn);
  ASSERT_TRUE(fit.ok);
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT((fit.uv[k] - Eigen::Vector2d(s.truth[k].u, s.truth[k].v)).norm(), 0.05);
  }
  EXPECT_LT(fit.amplitude[2], 3 * kNoiseDn);
  EXPECT_GT(fit.sigma_px[2], 1.0);
}

// Context images (other blobs reaching into the window) are fitted but do
// not widen the window: a long streak-like blob through it leaves the fit
// small; one whose ellipse lies outside the window is left out, unmeasured.
TEST(Deblend, ContextImagesDoNotWidenTheWindow) {
  const ObjectModel model = Discs({0});
  const Scene s = Render(model, 3);
  ASSERT_EQ(s.truth.size(), 1u);
  BlendImage streak;
  streak.uv = Eigen::Vector2d(s.truth[0].u + 9, s.truth[0].v);
  streak.major_px = 400;  // along v, across the whole image
  streak.minor_px = 2;
  streak.minor_dir = Eigen::Vector2d(1, 0);
  streak.context = true;
  BlendImage far;
  far.uv = Eigen::Vector2d(s.truth[0].u - 60, s.truth[0].v);
  far.major_px = far.minor_px = 10;
  far.context = true;
  const DeblendResult fit = DeblendImages(
      s.image, {Predicted(s.truth[0], 0.3, 0.3), streak, far}, 6, kNoiseDn);
  ASSERT_TRUE(fit.ok);
  EXPECT_LT(fit.pixels, 1000);
  EXPECT_LT((fit.uv[0] - Eigen::Vector2d(s.truth[0].u, s.truth[0].v)).norm(), 0.05);
  EXPECT_LT(fit.amplitude[1], 3 * kNoiseDn);  // nothing there
  EXPECT_EQ(fit.amplitude[2], 0.0);
  EXPECT_EQ(fit.sigma_px[2], std::numeric_limits<double>::infinity());
  EXPECT_EQ(fit.uv[2], far.uv);
  // Context images alone give no window and no fit.
  EXPECT_FALSE(DeblendImages(s.image, {streak}, 6, kNoiseDn).ok);
}

}  // namespace
}  // namespace retrotrack
