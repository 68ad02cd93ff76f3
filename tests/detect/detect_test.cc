#include "modules/detect/detect.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "modules/core/errors.h"
#include "modules/sim/render.h"
#include "modules/sim/target_field.h"
#include "tests/detect/small_camera.h"

namespace retrotrack {
namespace {

using testing_detect::SmallCamera;

ObjectModel Discs(const std::vector<Eigen::Vector3d>& where, double diameter_mm,
                  const Eigen::Vector3d& normal = Eigen::Vector3d(0, 0, -1)) {
  ObjectModel m;
  m.name = "obj";
  for (size_t i = 0; i < where.size(); ++i) {
    Target t;
    t.name = "D" + std::to_string(i);
    t.xyz = where[i];
    t.diameter_mm = diameter_mm;
    t.normal = normal.normalized();
    m.targets.push_back(t);
  }
  return m;
}

// A random field of `targets` discs in front of cam (MakeTargetField).
ObjectModel Field(const Camera& cam, int targets, double neighbour_fraction,
                  double border_px, uint64_t seed = 1) {
  TargetFieldOptions fo;
  fo.targets = targets;
  fo.neighbour_fraction = neighbour_fraction;
  fo.border_px = border_px;
  fo.seed = seed;
  return MakeTargetField(cam, fo);
}

RenderOptions Quiet(int bits = 8) {
  RenderOptions o;
  o.bits = bits;
  o.distractors = false;
  return o;
}

// What the detector finds in a render of `model` (its frame the camera's).
struct Detected {
  std::vector<TruthImagePoint> truth;
  std::vector<Blob> blobs;
  DetectStats stats;
};

Detected RenderAndDetect(const RenderOptions& render, const Camera& cam,
                         const ObjectModel& model, uint64_t seed,
                         const DetectOptions& options = DetectOptions()) {
  Detected d;
  Image image;
  ImageRenderer(render).Render(cam, Rigid3d(), {{&model, Rigid3d()}}, 0, seed, &image,
                               &d.truth);
  DetectWorkspace ws;
  DetectBlobs(image, options, &ws, &d.blobs, &d.stats);
  return d;
}

// The blob nearest to (u, v) within `within` px, or nullptr.
const Blob* Nearest(const std::vector<Blob>& blobs, double u, double v,
                    double within = 1.0) {
  const Blob* best = nullptr;
  double best_d = within;
  for (const Blob& b : blobs) {
    const double d = std::hypot(b.u - u, b.v - v);
    if (d < best_d) {
      best_d = d;
      best = &b;
    }
  }
  return best;
}

// Radial RMS distance from every point to its nearest blob; a point with no
// blob within 1 px fails the test (and makes the RMS infinite).
double RmsDistance(const std::vector<Blob>& blobs,
                   const std::vector<Eigen::Vector2d>& points) {
  double sum2 = 0;
  for (const Eigen::Vector2d& p : points) {
    const Blob* b = Nearest(blobs, p.x(), p.y());
    if (!b) {
      ADD_FAILURE() << "no blob within 1 px of (" << p.x() << ", " << p.y() << ")";
      return std::numeric_limits<double>::infinity();
    }
    sum2 += std::pow(b->u - p.x(), 2) + std::pow(b->v - p.y(), 2);
  }
  return std::sqrt(sum2 / points.size());
}

std::vector<Eigen::Vector2d> Centres(const std::vector<TruthImagePoint>& truth) {
  std::vector<Eigen::Vector2d> c;
  for (const TruthImagePoint& t : truth) c.emplace_back(t.u, t.v);
  return c;
}

std::vector<Eigen::Vector2d> Centres(const std::vector<Blob>& blobs) {
  std::vector<Eigen::Vector2d> c;
  for (const Blob& b : blobs) c.emplace_back(b.u, b.v);
  return c;
}

TEST(Detect, NoiseFreeCentresAreWithinAHundredthOfAPixel) {
  const Camera cam = SmallCamera();
  RenderOptions o = Quiet(16);
  o.noise = false;
  o.max_gradient_dn = 0;
  o.reference_peak_dn = 150;
  ImageRenderer renderer(o);
  DetectWorkspace ws;
  std::vector<Blob> blobs;
  int checked = 0;
  for (int k = 0; k < 12; ++k) {
    const double z = 1800 + 120 * k;
    const double tilt = 0.08 * k;
    const ObjectModel m =
        Discs({Eigen::Vector3d(-60 + 11.3 * k, 7.7 * k - 40, z)}, 5 + 0.4 * k,
              Eigen::Vector3d(std::sin(tilt), 0.3 * std::sin(tilt), -1));
    Image image;
    std::vector<TruthImagePoint> truth;
    renderer.Render(cam, Rigid3d(), {{&m, Rigid3d()}}, 0, k, &image, &truth);
    ASSERT_EQ(truth.size(), 1u);
    DetectBlobs(image, DetectOptions(), &ws, &blobs);
    ASSERT_EQ(blobs.size(), 1u) << "k=" << k;
    // Against the disc's intensity centroid (the truth's projection plus the
    // eccentricity the renderer states).
    EXPECT_NEAR(blobs[0].u, truth[0].u + truth[0].centroid_du, 0.01) << "k=" << k;
    EXPECT_NEAR(blobs[0].v, truth[0].v + truth[0].centroid_dv, 0.01) << "k=" << k;
    EXPECT_NEAR(blobs[0].diameter_px, truth[0].diameter_px,
                0.35 * truth[0].diameter_px);
    ++checked;
  }
  EXPECT_EQ(checked, 12);
}

TEST(Detect, NoisyFieldMeetsTheAccuracyFigure) {
  Camera cam = SmallCamera(1200, 900);
  const ObjectModel field = Field(cam, 60, 0, 12, 3);
  RenderOptions o = Quiet(8);
  o.read_noise_dn = 1.5;
  o.psf_sigma_px = 0.7;
  const auto [truth, blobs, stats] = RenderAndDetect(o, cam, field, 11);
  double sum2 = 0, sigma2 = 0;
  int found = 0;
  for (const TruthImagePoint& t : truth) {
    const Blob* b = Nearest(blobs, t.u, t.v);
    if (!b) continue;
    ++found;
    sum2 += std::pow(b->u - t.u, 2) + std::pow(b->v - t.v, 2);
    sigma2 += 2 * b->sigma_px * b->sigma_px;
  }
  ASSERT_GT(truth.size(), 50u);
  EXPECT_EQ(found, static_cast<int>(truth.size()));
  const double rms = std::sqrt(sum2 / found);
  EXPECT_LT(rms, 0.025);  // the figure, radial
  // The stated sigma (read noise only: no gain given) is of the right size.
  const double stated = std::sqrt(sigma2 / found);
  EXPECT_GT(stated, 0.3 * rms);
  EXPECT_LT(stated, 1.5 * rms);
  // Every blob is a target: no distractors were drawn.
  EXPECT_EQ(blobs.size(), truth.size());
}

TEST(Detect, SaturatedTargetIsFoundAndFlagged) {
  const Camera cam = SmallCamera();
  RenderOptions o = Quiet();
  o.reference_peak_dn = 900;
  const ObjectModel m = Discs({Eigen::Vector3d(3, -2, 2000)}, 8);
  const auto [truth, blobs, stats] = RenderAndDetect(o, cam, m, 5);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_TRUE(blobs[0].saturated);
  EXPECT_EQ(blobs[0].peak, 255);
  EXPECT_LT(std::hypot(blobs[0].u - truth[0].u, blobs[0].v - truth[0].v), 0.03);
}

TEST(Detect, BlobCutByTheBorderIsRejected) {
  Camera cam = SmallCamera();
  const ObjectModel m = Discs({Eigen::Vector3d(0, 0, 2000)}, 8);
  // Principal point moved so the disc's image sits on the left edge.
  cam.cx = 1.0;
  DetectOptions options;
  options.keep_rejected = true;
  const auto [truth, blobs, stats] = RenderAndDetect(Quiet(), cam, m, 5, options);
  // Noise specks come back too (as too small); exactly one blob is the cut
  // target.
  int border = 0;
  for (const Blob& b : blobs) {
    border += b.reject == RejectReason::kBorder;
    EXPECT_NE(b.reject, RejectReason::kNone);
  }
  EXPECT_EQ(border, 1);
  EXPECT_EQ(stats.accepted, 0);
}

TEST(Detect, MergedPairIsRejectedAndCloseNeighboursAreNot) {
  const Camera cam = SmallCamera();
  const double z = 2000, d = 10;  // 10 mm discs: 17 px images
  DetectOptions options;
  options.keep_rejected = true;
  // Centres 1.15 diameters apart: their blurred images touch.
  const ObjectModel merged =
      Discs({Eigen::Vector3d(-5.75, 0, z), Eigen::Vector3d(5.75, 0, z)}, d);
  const std::vector<Blob> one = RenderAndDetect(Quiet(), cam, merged, 6, options).blobs;
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].reject, RejectReason::kMerged);
  // 1.6 diameters apart: two separate, accepted targets.
  const ObjectModel pair =
      Discs({Eigen::Vector3d(-8, 0, z), Eigen::Vector3d(8, 0, z)}, d);
  const std::vector<Blob> two = RenderAndDetect(Quiet(), cam, pair, 6, options).blobs;
  ASSERT_EQ(two.size(), 2u);
  for (const Blob& b : two) EXPECT_EQ(b.reject, RejectReason::kNone);
}

TEST(Detect, ObliqueSingleDiscIsNotMistakenForAMergedPair) {
  const Camera cam = SmallCamera();
  for (double tilt_deg : {50.0, 60.0, 70.0}) {
    const double t = tilt_deg * M_PI / 180;
    const ObjectModel m = Discs({Eigen::Vector3d(2, 1, 1800)}, 10,
                                Eigen::Vector3d(std::sin(t), 0, -std::cos(t)));
    const auto [truth, blobs, stats] = RenderAndDetect(Quiet(), cam, m, 9);
    ASSERT_EQ(blobs.size(), 1u) << tilt_deg;
    EXPECT_LT(std::hypot(blobs[0].u - truth[0].u, blobs[0].v - truth[0].v), 0.05);
  }
}

TEST(Detect, HotPixelAndStreakAreRejectedWithTheirReason) {
  Image image;
  image.Allocate(300, 200, 8);
  std::fill(image.data8.begin(), image.data8.end(), 6);
  image.data8[100 * 300 + 150] = 230;  // hot pixel
  // A streak: a 2 px wide, 80 px long line.
  for (int x = 20; x < 100; ++x) {
    image.data8[40 * 300 + x] = 120;
    image.data8[41 * 300 + x] = 120;
  }
  DetectOptions options;
  options.keep_rejected = true;
  DetectWorkspace ws;
  std::vector<Blob> blobs;
  DetectBlobs(image, options, &ws, &blobs);
  ASSERT_EQ(blobs.size(), 2u);
  int hot = 0, streak = 0;
  for (const Blob& b : blobs) {
    hot += b.reject == RejectReason::kHotPixel;
    streak += b.reject == RejectReason::kElongated;
  }
  EXPECT_EQ(hot, 1);
  EXPECT_EQ(streak, 1);
  options.keep_rejected = false;
  DetectBlobs(image, options, &ws, &blobs);
  EXPECT_TRUE(blobs.empty());
}

TEST(Detect, EmptyAndConstantImagesGiveNothing) {
  DetectWorkspace ws;
  std::vector<Blob> blobs = {Blob()};
  Image empty;
  DetectBlobs(empty, DetectOptions(), &ws, &blobs);
  EXPECT_TRUE(blobs.empty());
  for (int bits : {8, 16}) {
    Image constant;
    constant.Allocate(257, 131, bits);  // not a multiple of the cell or vector size
    if (bits == 8) {
      std::fill(constant.data8.begin(), constant.data8.end(), 200);
    } else {
      std::fill(constant.data16.begin(), constant.data16.end(), 40000);
    }
    DetectBlobs(constant, DetectOptions(), &ws, &blobs);
    EXPECT_TRUE(blobs.empty()) << bits;
  }
}

// The same scene rendered with the same noise at 8 and 16 bits: the 16-bit
// image's centres are those of the 8-bit image (to the 8-bit quantisation),
// and near the truth.
TEST(Detect, SixteenBitImagesGiveTheSameCentres) {
  const Camera cam = SmallCamera(640, 480);
  const ObjectModel field = Field(cam, 20, 0.2, 20);
  const Detected d8 = RenderAndDetect(Quiet(8), cam, field, 4);
  const Detected d16 = RenderAndDetect(Quiet(16), cam, field, 4);
  ASSERT_EQ(d16.blobs.size(), d16.truth.size());
  ASSERT_EQ(d8.blobs.size(), d16.blobs.size());
  EXPECT_LT(RmsDistance(d8.blobs, Centres(d16.blobs)), 0.005);  // 0.002 measured
  EXPECT_LT(RmsDistance(d16.blobs, Centres(d16.truth)), 0.03);
}

// The blurred-ellipse fit's centres agree with the centroid's (to about
// their error against the truth), and are as close to the truth.
TEST(Detect, ModelFitAgreesWithTheCentroid) {
  const Camera cam = SmallCamera(800, 600);
  const ObjectModel field = Field(cam, 25, 0, 12);
  DetectOptions fit;
  fit.fit_model = true;
  const auto [truth, fitted, stats] = RenderAndDetect(Quiet(), cam, field, 8, fit);
  const std::vector<Blob> centroids = RenderAndDetect(Quiet(), cam, field, 8).blobs;
  ASSERT_EQ(fitted.size(), truth.size());
  ASSERT_EQ(centroids.size(), truth.size());
  EXPECT_LT(RmsDistance(centroids, Centres(fitted)), 0.015);  // 0.006 measured
  EXPECT_LT(RmsDistance(fitted, Centres(truth)), 0.025);
}

TEST(ReadImage, TruncatedPngIsReportedWithItsName) {
  const std::string dir = ::testing::TempDir() + "/detect_truncated";
  std::filesystem::create_directories(dir);
  Image image;
  image.Allocate(64, 48, 8);
  for (size_t i = 0; i < image.data8.size(); ++i)
    image.data8[i] = static_cast<uint8_t>(i * 7);
  const std::string good = dir + "/good.png", bad = dir + "/bad.png";
  WriteImage(good, image);
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)),
                      std::istreambuf_iterator<char>());
    std::ofstream out(bad, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  Image back;
  ReadImage(good, &back);
  EXPECT_EQ(back.data8, image.data8);
  try {
    ReadImage(bad, &back);
    FAIL() << "no error for a truncated PNG";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.png"), std::string::npos) << e.what();
  }
  try {
    ReadImage(dir + "/missing.png", &back);
    FAIL() << "no error for a missing file";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace retrotrack
