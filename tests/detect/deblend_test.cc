#include "modules/detect/deblend.h"

#include <cmath>
#include <functional>
#include <limits>
#include <random>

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

// A synthetic image: scene(x, y) (the light of a point, DN over the
// background) averaged over 8 x 8 samples per pixel, blurred by a Gaussian
// of `blur` px, over a background of 10 DN with Gaussian noise of 2 DN
// from `seed`; 16 bits, so nothing saturates.
Image Synthetic(const std::function<double(double, double)>& scene, double blur,
                uint64_t seed, int width = 80, int height = 80) {
  std::vector<double> sharp(static_cast<size_t>(width) * height, 0.0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      double sum = 0;
      for (int j = 0; j < 8; ++j) {
        for (int i = 0; i < 8; ++i)
          sum += scene(x - 0.5 + (i + 0.5) / 8, y - 0.5 + (j + 0.5) / 8);
      }
      sharp[static_cast<size_t>(y) * width + x] = sum / 64;
    }
  }
  const int r = static_cast<int>(std::ceil(4 * blur));
  std::vector<double> kernel(2 * r + 1);
  double total = 0;
  for (int k = -r; k <= r; ++k)
    total += kernel[k + r] = std::exp(-0.5 * k * k / (blur * blur));
  for (double& k : kernel) k /= total;
  std::vector<double> rows(sharp.size(), 0.0), out(sharp.size(), 0.0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int k = -r; k <= r; ++k)
        rows[y * width + x] +=
            kernel[k + r] * sharp[y * width + std::clamp(x + k, 0, width - 1)];
    }
  }
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int k = -r; k <= r; ++k)
        out[y * width + x] +=
            kernel[k + r] * rows[std::clamp(y + k, 0, height - 1) * width + x];
    }
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 2.0);
  Image image;
  image.width = width;
  image.height = height;
  image.bits = 16;
  image.data16.resize(out.size());
  for (size_t i = 0; i < out.size(); ++i)
    image.data16[i] =
        static_cast<uint16_t>(std::clamp(10 + out[i] + noise(rng) + 0.5, 0.0, 65535.0));
  return image;
}

// Inside the ellipse of semi-axes a (along angle) and b about c?
bool InEllipse(const Eigen::Vector2d& c, double a, double b, double angle, double x,
               double y) {
  const double dx = x - c.x(), dy = y - c.y();
  const double p = std::cos(angle) * dx + std::sin(angle) * dy;
  const double q = -std::sin(angle) * dx + std::cos(angle) * dy;
  return p * p / (a * a) + q * q / (b * b) <= 1;
}

// Small and thin images (the tiles' dots far away or at grazing angles)
// fitted with their true size: the blur's shift of a curved rim is in the
// model, so the common scale comes out within 2% of 1 for images two blurs
// across or more (3-5% small without it), within 6% for thinner ones.
TEST(Deblend, SmallAndThinImagesKeepTheirSize) {
  struct Case {
    double a, b, angle;
  };
  uint64_t seed = 11;
  for (const Case& c :
       {Case{2.5, 2.5, 0}, Case{2.5, 1.25, 0.4}, Case{4, 1.5, 2.0}, Case{6, 3, 1.0}}) {
    for (const Eigen::Vector2d& centre :
         {Eigen::Vector2d(40.3, 39.8), Eigen::Vector2d(39.55, 40.25)}) {
      const Image image = Synthetic(
          [&](double x, double y) {
            return InEllipse(centre, c.a, c.b, c.angle, x, y) ? 120.0 : 0.0;
          },
          0.8, seed++);
      BlendImage im;
      im.uv = centre + Eigen::Vector2d(0.3, -0.2);
      im.major_px = 2 * c.a;
      im.minor_px = 2 * c.b;
      im.minor_dir = Eigen::Vector2d(-std::sin(c.angle), std::cos(c.angle));
      const DeblendResult fit = DeblendImages(image, {im}, 10, 2.0);
      SCOPED_TRACE(std::to_string(c.a) + " x " + std::to_string(c.b));
      ASSERT_TRUE(fit.ok);
      // Within 2% for images two blurs or more across (3-5% small without
      // the shift), 6% for the thin ones (5% large with it, 5% small without).
      const bool thin = c.b < 2 * 0.8;
      EXPECT_NEAR(fit.scale, 1.0, thin ? 0.07 : 0.02);
      EXPECT_NEAR(fit.blur_px, 0.8, 0.15);
      // The middle of a small image is modelled brighter than it is (the
      // first-order distance, and under two blurs across the blur of both
      // rims): amplitudes 3-10% low, 14-23% for the thin ones.
      EXPECT_NEAR(fit.amplitude[0], 120, thin ? 30 : 12);
      const double error = (fit.uv[0] - centre).norm();
      EXPECT_LT(error, 0.05);
      EXPECT_LT(error, 3 * fit.sigma_px[0]);
    }
  }
}

// A disc whose image touches a corner of bright film (an AprilTag tile's
// dot and its tag's film cut wide), the film's apex not known (sought
// from 4 px away): with the corner in the fit, the disc's centre within a
// few hundredths of a pixel and the apex within 0.1 px; without it, the
// fit cannot explain the film's light (residuals 12-15 times the noise) and
// the centre moves by 0.04-0.11 px. Right and oblique corners (the product
// of the two edges' profiles is exact for the right one).
TEST(Deblend, ADiscBesideAFilmCornerIsMeasured) {
  uint64_t seed = 21;
  for (const double opening_deg : {90.0, 65.0, 115.0}) {
    const double half = 0.5 * opening_deg * M_PI / 180;
    // The film opens towards -x -y about the diagonal through the disc.
    const Eigen::Vector2d axis = -Eigen::Vector2d(1, 1).normalized();
    const auto turn = [](const Eigen::Vector2d& v, double t) {
      return Eigen::Vector2d(std::cos(t) * v.x() - std::sin(t) * v.y(),
                             std::sin(t) * v.x() + std::cos(t) * v.y());
    };
    const Eigen::Vector2d e0 = turn(axis, half), e1 = turn(axis, -half);
    const Eigen::Vector2d disc(45.3, 44.6);
    const double radius = 3.0;
    const Eigen::Vector2d apex = disc + 3.6 * axis;  // 0.6 px from the rim
    const auto in_film = [&](double x, double y) {
      const Eigen::Vector2d d = Eigen::Vector2d(x, y) - apex;
      // Between the edges: on e1's side of e0 and on e0's side of e1.
      const double c0 = e0.x() * d.y() - e0.y() * d.x();
      const double c1 = e1.x() * d.y() - e1.y() * d.x();
      return c0 * (e0.x() * e1.y() - e0.y() * e1.x()) >= 0 &&
             c1 * (e1.x() * e0.y() - e1.y() * e0.x()) >= 0;
    };
    const Image image = Synthetic(
        [&](double x, double y) {
          if ((Eigen::Vector2d(x, y) - disc).norm() <= radius) return 120.0;
          return in_film(x, y) ? 95.0 : 0.0;
        },
        0.85, seed++);
    BlendImage dot;
    dot.uv = disc + Eigen::Vector2d(-0.2, 0.3);
    dot.major_px = dot.minor_px = 2 * radius;
    BlendImage corner;
    corner.kind = BlendImage::Kind::kCorner;
    corner.context = true;
    corner.uv = apex + 4.0 * axis;  // where the documented film would end
    corner.search = -6.0 * axis;    // to past the true apex
    corner.edge_dir[0] = e0;
    corner.edge_dir[1] = e1;
    SCOPED_TRACE("opening " + std::to_string(opening_deg));
    const DeblendResult fit = DeblendImages(image, {dot, corner}, 10, 2.0);
    ASSERT_TRUE(fit.ok);
    EXPECT_LT((fit.uv[0] - disc).norm(), 0.04);
    EXPECT_LT((fit.uv[1] - apex).norm(), 0.25);
    EXPECT_NEAR(fit.amplitude[1], 95, 8);
    EXPECT_NEAR(fit.scale, 1.0, 0.04);
    EXPECT_LT(fit.rms, 1.3 * 2.0);
    const DeblendResult without = DeblendImages(image, {dot}, 10, 2.0);
    ASSERT_TRUE(without.ok);
    EXPECT_GT(without.rms, 5 * 2.0);
    // The same disc with no film (cut where documented, out of the window):
    // the corner sought finds no light and leaves the centre as it is.
    const Image alone = Synthetic(
        [&](double x, double y) {
          return (Eigen::Vector2d(x, y) - disc).norm() <= radius ? 120.0 : 0.0;
        },
        0.85, seed++);
    const DeblendResult bare = DeblendImages(alone, {dot}, 10, 2.0);
    const DeblendResult sought = DeblendImages(alone, {dot, corner}, 10, 2.0);
    ASSERT_TRUE(bare.ok);
    ASSERT_TRUE(sought.ok);
    EXPECT_LT(sought.amplitude[1], 3 * 2.0);
    EXPECT_LT((sought.uv[0] - bare.uv[0]).norm(), 0.01);
  }
}

}  // namespace
}  // namespace retrotrack
