#include "modules/sim/render.h"

#include <cmath>

#include <gtest/gtest.h>

#include "modules/sim/cell.h"
#include "modules/sim/simulate.h"

namespace retrotrack {
namespace {

// A crop of the 5 MP camera around its principal point.
Camera SmallCamera(int width = 320, int height = 240) {
  Camera c;
  c.id = "cam";
  c.width = width;
  c.height = height;
  c.fx = c.fy = 3478.0;
  c.cx = width / 2.0 - 0.3;
  c.cy = height / 2.0 + 0.2;
  c.distortion = {-0.09, 0.1, 1e-4, -1e-4, -0.02};
  return c;
}

ObjectModel SingleDisc(const Eigen::Vector3d& normal, double diameter_mm = 6.0) {
  ObjectModel m;
  m.name = "obj";
  Target t;
  t.name = "D";
  t.diameter_mm = diameter_mm;
  t.normal = normal.normalized();
  m.targets.push_back(t);
  return m;
}

// One object at `where` (mm, camera frame), unrotated.
SceneObject At(const ObjectModel& model, const Eigen::Vector3d& where) {
  return {&model, Rigid3d(Eigen::Quaterniond::Identity(), where)};
}

RenderOptions NoiseFree() {
  RenderOptions o;
  o.bits = 16;
  o.noise = false;
  o.distractors = false;
  o.max_gradient_dn = 0;
  // Dim enough that no case saturates (a clipped target has another centroid).
  o.reference_peak_dn = 2.0;
  o.min_visible_contrast_dn = 0.0;
  return o;
}

// Intensity centroid of the background-subtracted image in a window.
Eigen::Vector2d Centroid(const Image& image, double background,
                         const Eigen::Vector2d& around, int half_window) {
  double sw = 0, su = 0, sv = 0;
  const int x0 = static_cast<int>(around.x()) - half_window;
  const int y0 = static_cast<int>(around.y()) - half_window;
  for (int y = std::max(0, y0); y <= std::min(image.height - 1, y0 + 2 * half_window);
       ++y) {
    for (int x = std::max(0, x0); x <= std::min(image.width - 1, x0 + 2 * half_window);
         ++x) {
      const double w = image.data16[y * image.width + x] - background;
      sw += w;
      su += w * x;
      sv += w * y;
    }
  }
  return {su / sw, sv / sw};
}

struct CentroidCase {
  double tilt_deg;
  double distance_mm;
  double psf;
};

class NoiseFreeCentroid : public ::testing::TestWithParam<CentroidCase> {};

TEST_P(NoiseFreeCentroid, IsTheProjectionPlusTheStatedEccentricity) {
  const CentroidCase c = GetParam();
  const Camera cam = SmallCamera();
  RenderOptions o = NoiseFree();
  o.psf_sigma_px = c.psf;
  ImageRenderer renderer(o);
  const double tilt = c.tilt_deg * M_PI / 180;
  // Disc facing the camera, tilted about a skew axis; placed off-axis so the
  // eccentricity has both components.
  const ObjectModel disc = SingleDisc(
      Eigen::Vector3d(std::sin(tilt) * 0.6, std::sin(tilt) * 0.8, -std::cos(tilt)));
  for (int k = 0; k < 5; ++k) {
    const Eigen::Vector3d where(2.1 + 3.3 * k, -5.7 + 2.2 * k, c.distance_mm);
    Image image;
    std::vector<TruthImagePoint> points;
    renderer.Render(cam, Rigid3d(), {At(disc, where)}, 0, 1, &image, &points);
    ASSERT_EQ(points.size(), 1u);
    const TruthImagePoint& p = points[0];
    const Eigen::Vector2d centroid =
        Centroid(image, o.pedestal_dn * 256, Eigen::Vector2d(p.u, p.v), 20);
    EXPECT_NEAR(centroid.x(), p.u + p.centroid_du, 0.005) << "k=" << k;
    EXPECT_NEAR(centroid.y(), p.v + p.centroid_dv, 0.005) << "k=" << k;
    if (c.tilt_deg == 0) {
      EXPECT_LT(std::hypot(p.centroid_du, p.centroid_dv), 0.005);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Render, NoiseFreeCentroid,
                         ::testing::Values(CentroidCase{0, 2600, 0.7},
                                           CentroidCase{45, 1500, 0.5},
                                           CentroidCase{70, 1200, 0.7},
                                           CentroidCase{60, 3200, 1.0},
                                           CentroidCase{30, 900, 0.5}));

TEST(Render, EccentricityOfAnObliqueNearDiscIsStated) {
  const Camera cam = SmallCamera();
  ImageRenderer renderer(NoiseFree());
  // 20 mm disc at 400 mm, 60 degrees: the ellipse centre moves measurably.
  const ObjectModel disc =
      SingleDisc(Eigen::Vector3d(std::sin(1.05), 0, -std::cos(1.05)), 20);
  Image image;
  std::vector<TruthImagePoint> points;
  renderer.Render(cam, Rigid3d(), {At(disc, {3, 2, 400})}, 0, 1, &image, &points);
  ASSERT_EQ(points.size(), 1u);
  // Perspective: the nearer half of the disc is larger in the image.
  EXPECT_GT(std::abs(points[0].centroid_du), 0.05);
  const Eigen::Vector2d centroid =
      Centroid(image, 6.0 * 256, {points[0].u, points[0].v}, 60);
  EXPECT_NEAR(centroid.x(), points[0].u + points[0].centroid_du, 0.005);
}

TEST(Render, DiscFacingAwayOrHiddenIsNotDrawn) {
  const Camera cam = SmallCamera();
  ImageRenderer renderer(NoiseFree());
  const ObjectModel away = SingleDisc(Eigen::Vector3d(0, 0, 1));
  ObjectModel blocker;
  blocker.name = "blocker";
  blocker.body = BodyBox{Eigen::Vector3d(-50, -50, -10), Eigen::Vector3d(50, 50, 10)};
  const ObjectModel facing = SingleDisc(Eigen::Vector3d(0, 0, -1));
  Image image;
  std::vector<TruthImagePoint> points;
  renderer.Render(cam, Rigid3d(), {At(away, {0, 0, 2000})}, 0, 1, &image, &points);
  EXPECT_TRUE(points.empty());
  renderer.Render(cam, Rigid3d(), {At(facing, {0, 0, 2000}), At(blocker, {0, 0, 1000})},
                  0, 1, &image, &points);
  EXPECT_TRUE(points.empty());
  // Without the blocker, it is drawn.
  renderer.Render(cam, Rigid3d(), {At(facing, {0, 0, 2000})}, 0, 1, &image, &points);
  EXPECT_EQ(points.size(), 1u);
}

TEST(Render, NearTargetsSaturateAnd16BitKeepsRange) {
  const Camera cam = SmallCamera();
  RenderOptions o = NoiseFree();
  o.bits = 8;
  o.reference_peak_dn = 190;
  ImageRenderer renderer(o);
  const ObjectModel disc = SingleDisc(Eigen::Vector3d(0, 0, -1));
  Image image;
  std::vector<TruthImagePoint> points;
  renderer.Render(cam, Rigid3d(), {At(disc, {0, 0, 1200})}, 0, 1, &image, &points);
  ASSERT_EQ(image.bits, 8);
  EXPECT_EQ(*std::max_element(image.data8.begin(), image.data8.end()), 255);
  o.bits = 16;
  ImageRenderer renderer16(o);
  renderer16.Render(cam, Rigid3d(), {At(disc, {0, 0, 2600})}, 0, 1, &image, &points);
  ASSERT_EQ(image.bits, 16);
  const int peak = *std::max_element(image.data16.begin(), image.data16.end());
  EXPECT_GT(peak, 100 * 256);
  EXPECT_LT(peak, 65535);
}

TEST(Render, SameSeedSameImage) {
  const Network net = MakeCell(CellOptions());
  const ObjectModel cube = DefaultCube();
  RenderOptions o;
  ImageRenderer a(o), b(o);
  const std::vector<SceneObject> scene = {At(cube, {900, 0, 500})};
  Image ia, ib;
  std::vector<TruthImagePoint> pa, pb;
  a.Render(net.cameras[0].camera, net.cameras[0].T_camera_world, scene, 0, 42, &ia,
           &pa);
  b.Render(net.cameras[0].camera, net.cameras[0].T_camera_world, scene, 0, 42, &ib,
           &pb);
  EXPECT_EQ(ia.data8, ib.data8);
  ASSERT_EQ(pa.size(), pb.size());
  EXPECT_GE(pa.size(), 8u);  // the cube is in view of every node
  a.Render(net.cameras[0].camera, net.cameras[0].T_camera_world, scene, 0, 43, &ia,
           &pa);
  EXPECT_NE(ia.data8, ib.data8);
}

TEST(Cell, EveryNodeSeesTheVolumeCentre) {
  for (int n : {3, 4, 6}) {
    CellOptions options;
    options.num_cameras = n;
    const Network net = MakeCell(options);
    ASSERT_EQ(static_cast<int>(net.cameras.size()), n);
    for (const NetworkCamera& c : net.cameras) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(c.camera.Project(c.T_camera_world * options.volume_centre_mm, &uv));
      EXPECT_TRUE(c.camera.IsInImage(uv, 100)) << c.camera.id;
      const double distance = (c.T_camera_world * options.volume_centre_mm).norm();
      EXPECT_GT(distance, 2000);
      EXPECT_LT(distance, 3500);
    }
  }
}

}  // namespace
}  // namespace retrotrack
