// AprilTag tiles on rendered images: the tag cells drawn from libapriltag's
// own bit pattern (through AprilTagCells, which follows the printed-sheet
// convention of apriltag_tile.h) into an image through a pinhole camera, with
// the tile's four dots and uncoded dots around it. The decoder must read the
// id, its homography must map tag coordinates onto the pixels where the tag
// was drawn (pixel centres at integers, spec section 1, and libapriltag's
// corner order), and the identifier must name every dot and no other blob.
//
// The scene, as a flash-lit retro-reflective image shows it: the tag's white
// cells are film (200), its black cells ink on the film (25), the dots film
// (250), the object's plate a dark diffuse surface (10) on a darker
// background (8); the tag film ends at its white border (tag36h11) or outer
// data ring (tagStandard41h12) and a dark gap separates it from the dots.
#include "modules/codes/apriltag_tile.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <tuple>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "modules/codes/dot4.h"
#include "modules/detect/detect.h"
#include "modules/naming/identify.h"

namespace retrotrack {
namespace {

constexpr double kHalfBorderMm = 20.0;  // tag coordinates +-1 are +-20 mm
constexpr double kDotDiameterMm = 5.0;
constexpr int kTagId = 137;
constexpr double kCorner[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};

constexpr double kBackground = 8, kPlate = 10, kInk = 25, kFilm = 200, kDotValue = 250;

Target Disc(const std::string& name, double x, double y, double diameter_mm) {
  Target t;
  t.name = name;
  t.xyz = Eigen::Vector3d(x, y, 0);
  t.diameter_mm = diameter_mm;
  t.shape = TargetShape::kDisc;
  t.normal = Eigen::Vector3d::UnitZ();
  return t;
}

// An AprilTag tile centred at (cx, cy) in the object's z = 0 plane, x right
// and y up as seen from the reflective side (+z), so a tag coordinate (x, y)
// (y down as printed) sits at (cx, cy) + (x, -y) * half_border_mm.
void AddAprilTile(CodeFamily family, int id, double cx, double cy,
                  double half_border_mm, const std::string& prefix,
                  ObjectModel* object) {
  Tile tile;
  tile.code = std::string(family == CodeFamily::kApriltag41h12 ? "apriltag41h12:"
                                                               : "apriltag36h11:") +
              std::to_string(id);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d t = AprilTileDotTag(family, k);
    object->targets.push_back(Disc(prefix + std::to_string(k + 1),
                                   cx + t.x() * half_border_mm,
                                   cy - t.y() * half_border_mm, kDotDiameterMm));
    tile.targets.push_back(object->targets.back().name);
  }
  object->tiles.push_back(tile);
}

// The tile of kTagId at the origin (dots D1..D4) and three uncoded dots.
ObjectModel TileObject() {
  ObjectModel object;
  object.name = "plate";
  AddAprilTile(CodeFamily::kApriltag36h11, kTagId, 0, 0, kHalfBorderMm, "D", &object);
  const double extra[3][2] = {{0, 45}, {46, -4}, {-44, -12}};
  for (int k = 0; k < 3; ++k) {
    object.targets.push_back(
        Disc("U" + std::to_string(k + 1), extra[k][0], extra[k][1], kDotDiameterMm));
  }
  return object;
}

// Mixed families on one object: an AprilTag tile (A1..A4) left, a dot4 tile
// (its 6 mm dots, T1..T4 in canonical order) right, two uncoded dots.
constexpr int kDot4Id = 9;
constexpr int kMixedTagId = 301;
ObjectModel MixedObject() {
  ObjectModel object;
  object.name = "bracket";
  AddAprilTile(CodeFamily::kApriltag36h11, kMixedTagId, -45, 0, 15.0, "A", &object);
  Tile dot4;
  dot4.code = "dot4:" + std::to_string(kDot4Id);
  const Dot4Code& code = Dot4Dictionary()[kDot4Id];
  for (int k = 0; k < 4; ++k) {
    object.targets.push_back(Disc("T" + std::to_string(k + 1), 45 + code.dots_mm[k].x(),
                                  code.dots_mm[k].y(), kDot4DotDiameterMm));
    dot4.targets.push_back(object.targets.back().name);
  }
  object.tiles.push_back(dot4);
  object.targets.push_back(Disc("U1", 0, 38, kDotDiameterMm));
  object.targets.push_back(Disc("U2", 5, -36, kDotDiameterMm));
  return object;
}

Camera TestCamera() {
  Camera c;
  c.id = "cam";
  c.width = 800;
  c.height = 600;
  c.fx = c.fy = 1400;
  c.cx = 401.3;
  c.cy = 297.8;
  return c;
}

// What the renderer draws of an object: its AprilTags (from its tiles and
// their dots), its discs and its plate.
struct TagPatch {
  Eigen::Vector2d centre, x_axis, y_axis;  // object plane; axes scaled by half border
  int n = 0;                               // cells across the tag image
  double b = 0;                            // tag coordinate of the tag's edge
  double film = 0;  // of the film's edge when cut wider than the tag, else 0
  std::vector<uint8_t> cells;
};

struct Scene {
  std::vector<TagPatch> tags;
  std::vector<Eigen::Vector3d> discs;  // x, y, radius
  Eigen::Vector2d plate_half;          // the plate: |x|, |y| below these
};

// film: the tag coordinate where the film is cut, 0 at the tag's white
// border (as printed sheets are).
Scene SceneOf(const ObjectModel& object, const Eigen::Vector2d& plate_half,
              double film = 0) {
  Scene scene;
  scene.plate_half = plate_half;
  for (const Target& t : object.targets) {
    EXPECT_EQ(t.xyz.z(), 0.0) << "the renderer draws the z = 0 plane";
    scene.discs.emplace_back(t.xyz.x(), t.xyz.y(), 0.5 * t.diameter_mm);
  }
  for (const Tile& tile : object.tiles) {
    if (tile.Family() == "dot4") continue;
    const CodeFamily family = tile.Family() == "apriltag41h12"
                                  ? CodeFamily::kApriltag41h12
                                  : CodeFamily::kApriltag36h11;
    Eigen::Vector2d dot[4];
    for (int k = 0; k < 4; ++k)
      dot[k] = object.targets[object.FindTarget(tile.targets[k])].xyz.head<2>();
    // Dot k at s * kCorner[k]: dot 1 - dot 0 is 2s along tag x, dot 0 - dot 3
    // 2s along tag y.
    const double s = AprilTileDotScale(family);
    TagPatch tag;
    tag.centre = 0.25 * (dot[0] + dot[1] + dot[2] + dot[3]);
    tag.x_axis = (dot[1] - dot[0]) / (2 * s);
    tag.y_axis = (dot[0] - dot[3]) / (2 * s);
    int w = 0;
    tag.cells = AprilTagCells(family, tile.Id(), &tag.n, &w);
    tag.b = static_cast<double>(tag.n) / w;
    tag.film = film;
    scene.tags.push_back(tag);
  }
  return scene;
}

double SceneValue(const Scene& scene, bool tags, double x, double y) {
  for (const Eigen::Vector3d& d : scene.discs) {
    const double dx = x - d.x(), dy = y - d.y();
    if (dx * dx + dy * dy <= d.z() * d.z()) return kDotValue;
  }
  for (const TagPatch& tag : scene.tags) {
    if (!tags) break;
    const Eigen::Vector2d p(x - tag.centre.x(), y - tag.centre.y());
    const double tx = p.dot(tag.x_axis) / tag.x_axis.squaredNorm();
    const double ty = p.dot(tag.y_axis) / tag.y_axis.squaredNorm();
    // Film cut wider than the tag (up to or over its dots): white there.
    if (std::abs(tx) < tag.film && std::abs(ty) < tag.film &&
        !(std::abs(tx) < tag.b && std::abs(ty) < tag.b)) {
      return kFilm;
    }
    if (std::abs(tx) < tag.b && std::abs(ty) < tag.b) {
      const double cell = 2 * tag.b / tag.n;
      const int col = std::clamp(static_cast<int>((tx + tag.b) / cell), 0, tag.n - 1);
      const int row = std::clamp(static_cast<int>((ty + tag.b) / cell), 0, tag.n - 1);
      return tag.cells[row * tag.n + col] ? kFilm : kInk;
    }
  }
  if (std::abs(x) < scene.plate_half.x() && std::abs(y) < scene.plate_half.y())
    return kPlate;
  return kBackground;
}

// The scene seen by `camera` at T_camera_object, pixel (c, r) covering
// [c - 0.5, c + 0.5] x [r - 0.5, r + 0.5]: pixels whose corners and centre
// see one value take it, others average 4x4 samples (every feature spans
// several pixels). `tags` false leaves the tags out (plate there).
Image RenderScene(const Scene& scene, const Camera& camera,
                  const Rigid3d& T_camera_object, bool tags = true) {
  Image image;
  image.width = camera.width;
  image.height = camera.height;
  image.bits = 8;
  image.data8.assign(static_cast<size_t>(image.width) * image.height, kBackground);
  const Rigid3d T_object_camera = T_camera_object.Inverse();
  const Eigen::Vector3d eye = T_object_camera.translation;
  const Eigen::Matrix3d R = T_object_camera.RotationMatrix();
  auto value = [&](double u, double v) {
    const Eigen::Vector3d ray = R * Eigen::Vector3d((u - camera.cx) / camera.fx,
                                                    (v - camera.cy) / camera.fy, 1);
    const double lambda = -eye.z() / ray.z();
    if (!(lambda > 0)) return kBackground;
    return SceneValue(scene, tags, eye.x() + lambda * ray.x(),
                      eye.y() + lambda * ray.y());
  };
  // The plate's image bounds the work (the plate holds every drawn feature).
  int c0 = 0, r0 = 0, c1 = image.width, r1 = image.height;
  {
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    bool all = true;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d X(kCorner[k][0] * scene.plate_half.x(),
                              kCorner[k][1] * scene.plate_half.y(), 0);
      Eigen::Vector2d uv;
      all = all && camera.Project(T_camera_object * X, &uv);
      u0 = std::min(u0, uv.x()), u1 = std::max(u1, uv.x());
      v0 = std::min(v0, uv.y()), v1 = std::max(v1, uv.y());
    }
    if (all) {
      c0 = std::clamp(static_cast<int>(std::floor(u0)) - 1, 0, image.width);
      c1 = std::clamp(static_cast<int>(std::ceil(u1)) + 2, 0, image.width);
      r0 = std::clamp(static_cast<int>(std::floor(v0)) - 1, 0, image.height);
      r1 = std::clamp(static_cast<int>(std::ceil(v1)) + 2, 0, image.height);
    }
  }
  const int cw = c1 - c0 + 1;
  std::vector<double> corner(static_cast<size_t>(cw) * (r1 - r0 + 1));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c)
      corner[(r - r0) * cw + (c - c0)] = value(c - 0.5, r - 0.5);
  }
  for (int r = r0; r < r1; ++r) {
    for (int c = c0; c < c1; ++c) {
      const double* top = &corner[(r - r0) * cw + (c - c0)];
      double out = top[0];
      if (top[0] != top[1] || top[0] != top[cw] || top[0] != top[cw + 1] ||
          top[0] != value(c, r)) {
        double sum = 0;
        for (int sy = 0; sy < 4; ++sy) {
          for (int sx = 0; sx < 4; ++sx)
            sum += value(c - 0.375 + 0.25 * sx, r - 0.375 + 0.25 * sy);
        }
        out = sum / 16;
      }
      image.data8[static_cast<size_t>(r) * image.width + c] =
          static_cast<uint8_t>(out + 0.5);
    }
  }
  return image;
}

struct View {
  std::string label;
  Rigid3d T_camera_object;
};

// The object faces the camera (its +z towards the camera: object z = -camera
// z before the rotation), then turns by angle_deg about axis (camera frame).
View Facing(const std::string& label, double angle_deg, const Eigen::Vector3d& axis,
            const Eigen::Vector3d& t) {
  const Eigen::Matrix3d facing = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())
                                     .toRotationMatrix();  // z -> -z, y -> -y
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(angle_deg * M_PI / 180, axis.normalized()).toRotationMatrix() *
      facing;
  return {label, Rigid3d::FromRotationTranslation(R, t)};
}

std::vector<View> TileViews() {
  std::vector<View> views = {
      Facing("face-on", 0, Eigen::Vector3d::UnitX(), Eigen::Vector3d(3, -2, 420)),
      Facing("tilt 25", 25, Eigen::Vector3d::UnitX(), Eigen::Vector3d(-10, 5, 450)),
      Facing("tilt 35 diagonal", 35, Eigen::Vector3d(1, 1, 0),
             Eigen::Vector3d(8, 12, 480)),
      Facing("in-plane 90", 90, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 430)),
      Facing("200 about a skew axis", 200, Eigen::Vector3d(0.2, -0.3, 1),
             Eigen::Vector3d(-5, -8, 440)),
  };
  for (int a = 0; a < 360; a += 30) {
    views.push_back(Facing("in-plane " + std::to_string(a), a, Eigen::Vector3d::UnitZ(),
                           Eigen::Vector3d(4, -3, 430)));
  }
  for (int a : {30, 45, 60}) {
    const std::string deg = std::to_string(a);
    views.push_back(Facing("tilt " + deg + " about x", a, Eigen::Vector3d::UnitX(),
                           Eigen::Vector3d(-6, 4, 450)));
    views.push_back(Facing("tilt " + deg + " about y", -a, Eigen::Vector3d::UnitY(),
                           Eigen::Vector3d(5, 6, 450)));
    views.push_back(Facing("tilt " + deg + " diagonal", a, Eigen::Vector3d(1, -1, 0),
                           Eigen::Vector3d(-3, -5, 450)));
  }
  // Near (the tag's border 190 px across) and far (62 px, its cells 8 px).
  views.push_back(
      Facing("near", 17, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(7, -4, 300)));
  views.push_back(
      Facing("far", 17, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(7, -4, 900)));
  return views;
}

// The blobs the identifier gets: DetectBlobs on the full image (dots, and
// the tags' white cells and border pieces the detector reports as clutter),
// the rejected ones too as the frame pipeline gives them (the tag's film is
// one: AprilTileReader looks for dots about it).
std::vector<Blob> NamingBlobs(const Image& full, DetectWorkspace* workspace) {
  std::vector<Blob> blobs;
  DetectOptions options;
  options.keep_rejected = true;
  DetectBlobs(full, options, workspace, &blobs);
  return blobs;
}

// Every target of `object` named on the blob at its image (within 1 px), and
// no other blob named.
void ExpectAllNamed(const ObjectModel& object, const Camera& camera, const Rigid3d& T,
                    const std::vector<Blob>& blobs,
                    const std::vector<std::string>& names, const IdentifyStats& stats) {
  int named = 0;
  for (const Target& target : object.targets) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.Project(T * target.xyz, &uv));
    int here = -1;
    for (size_t b = 0; b < blobs.size(); ++b) {
      if ((Eigen::Vector2d(blobs[b].u, blobs[b].v) - uv).norm() < 1.0)
        here = static_cast<int>(b);
    }
    ASSERT_GE(here, 0) << target.name << " not detected at " << uv.transpose();
    EXPECT_EQ(names[here], object.name + "/" + target.name);
    named += names[here] == object.name + "/" + target.name;
  }
  EXPECT_EQ(named, static_cast<int>(object.targets.size()));
  EXPECT_EQ(stats.named, named) << "a blob that is no target was named";
}

struct RenderedView {
  View view;
  Image image;
  std::vector<Blob> blobs;  // NamingBlobs
};

// The tile object's views, rendered once for the tests below.
const std::vector<RenderedView>& TileRenders() {
  static const std::vector<RenderedView> renders = [] {
    const ObjectModel object = TileObject();
    const Scene scene = SceneOf(object, Eigen::Vector2d(60, 60));
    const Camera camera = TestCamera();
    DetectWorkspace workspace;
    std::vector<RenderedView> out;
    for (const View& view : TileViews()) {
      RenderedView r;
      r.view = view;
      r.image = RenderScene(scene, camera, view.T_camera_object);
      r.blobs = NamingBlobs(r.image, &workspace);
      out.push_back(std::move(r));
    }
    return out;
  }();
  return renders;
}

TEST(AprilTagTile, HomographyFollowsPixelAndCornerConventions) {
  const ObjectModel object = TileObject();
  const Camera camera = TestCamera();
  AprilTagOptions options;
  options.quad_decimate = 1.0f;
  AprilTagDecoder decoder(true, false, options);
  for (const RenderedView& r : TileRenders()) {
    SCOPED_TRACE(r.view.label);
    const Rigid3d& T = r.view.T_camera_object;
    const std::vector<AprilTagReading> readings = decoder.Decode(r.image);
    ASSERT_EQ(readings.size(), 1u);
    EXPECT_EQ(readings[0].id, kTagId);
    EXPECT_EQ(readings[0].family, CodeFamily::kApriltag36h11);
    for (int k = 0; k < 4; ++k) {
      // Corner k of the detection: tag coordinates kCorner[k].
      const Eigen::Vector3d X =
          T * (Eigen::Vector3d(kCorner[k][0], -kCorner[k][1], 0) * kHalfBorderMm);
      Eigen::Vector2d expected;
      ASSERT_TRUE(camera.Project(X, &expected));
      const Eigen::Vector3d h =
          readings[0].H_image_tag * Eigen::Vector3d(kCorner[k][0], kCorner[k][1], 1);
      EXPECT_LT((h.head<2>() / h.z() - expected).norm(), 0.35)
          << "corner " << k << " at " << (h.head<2>() / h.z()).transpose()
          << ", drawn at " << expected.transpose();
      // Dot k, predicted by the homography outside the tag.
      Eigen::Vector2d dot;
      ASSERT_TRUE(camera.Project(T * object.targets[k].xyz, &dot));
      EXPECT_LT((readings[0].DotImage(k) - dot).norm(), 0.8) << "dot " << k;
    }
  }
}

// Decoders live and die independently: one destroyed while another still
// decodes (an identifier per camera, renaming rounds) must not take the
// other's decoding tables with it.
TEST(AprilTagTile, ADecoderOutlivesAnotherOne) {
  AprilTagOptions options;
  options.quad_decimate = 1.0f;
  auto first = std::make_unique<AprilTagDecoder>(true, true, options);
  AprilTagDecoder second(true, true, options);
  first.reset();
  for (const RenderedView& r : TileRenders()) {
    SCOPED_TRACE(r.view.label);
    const std::vector<AprilTagReading> readings = second.Decode(r.image);
    ASSERT_EQ(readings.size(), 1u);
    EXPECT_EQ(readings[0].id, kTagId);
    EXPECT_EQ(readings[0].family, CodeFamily::kApriltag36h11);
  }
}

// tagStandard41h12: its detection corners are the inner border (+-1), its
// data ring (white cells are film) runs outside them to 1.8, its dots sit at
// 2.2, where the corner errors arrive about five times larger (up to 2 px at
// 60 degrees here; a wrong corner order or cell convention would be a cell,
// 10 px or more, off). The tile and two uncoded dots are named.
TEST(AprilTagTile, Standard41h12FollowsTheSameConventionsAndIsNamed) {
  constexpr int kId = 1234;
  constexpr double kHalfBorder41Mm = 15.0;
  ObjectModel object;
  object.name = "plate";
  AddAprilTile(CodeFamily::kApriltag41h12, kId, 0, 0, kHalfBorder41Mm, "D", &object);
  object.targets.push_back(Disc("U1", 2, 48, kDotDiameterMm));
  object.targets.push_back(Disc("U2", 50, -6, kDotDiameterMm));
  const Scene scene = SceneOf(object, Eigen::Vector2d(60, 60));
  const Camera camera = TestCamera();
  IdentifyOptions options;
  options.apriltag.quad_decimate = 1.0f;
  AprilTagDecoder decoder(false, true, options.apriltag);
  TargetIdentifier identifier({object}, options);
  DetectWorkspace workspace;
  for (const View& view :
       {Facing("face-on", 0, Eigen::Vector3d::UnitX(), Eigen::Vector3d(3, -2, 420)),
        Facing("in-plane 120", 120, Eigen::Vector3d::UnitZ(),
               Eigen::Vector3d(-4, 6, 400)),
        Facing("tilt 45", 45, Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(5, 3, 430)),
        Facing("tilt 60", -60, Eigen::Vector3d::UnitY(),
               Eigen::Vector3d(-5, 2, 380))}) {
    SCOPED_TRACE(view.label);
    const Rigid3d& T = view.T_camera_object;
    const Image image = RenderScene(scene, camera, T);
    const std::vector<AprilTagReading> readings = decoder.Decode(image);
    ASSERT_EQ(readings.size(), 1u);
    EXPECT_EQ(readings[0].id, kId);
    EXPECT_EQ(readings[0].family, CodeFamily::kApriltag41h12);
    for (int k = 0; k < 4; ++k) {
      Eigen::Vector2d corner, dot;
      ASSERT_TRUE(camera.Project(
          T * (Eigen::Vector3d(kCorner[k][0], -kCorner[k][1], 0) * kHalfBorder41Mm),
          &corner));
      const Eigen::Vector3d h =
          readings[0].H_image_tag * Eigen::Vector3d(kCorner[k][0], kCorner[k][1], 1);
      EXPECT_LT((h.head<2>() / h.z() - corner).norm(), 0.5) << "corner " << k;
      ASSERT_TRUE(camera.Project(T * object.targets[k].xyz, &dot));
      EXPECT_LT((readings[0].DotImage(k) - dot).norm(), 2.0) << "dot " << k;
    }
    const std::vector<Blob> blobs = NamingBlobs(image, &workspace);
    IdentifyStats stats;
    const std::vector<std::string> names =
        identifier.Identify(image, blobs, &camera, &stats);
    EXPECT_EQ(stats.tiles_confirmed, 1);
    ExpectAllNamed(object, camera, T, blobs, names, stats);
  }
}

TEST(AprilTagTile, NamesTheTileDotsAndUncodedTargets) {
  const ObjectModel object = TileObject();
  const Camera camera = TestCamera();
  IdentifyOptions options;
  options.apriltag.quad_decimate = 1.0f;
  TargetIdentifier identifier({object}, options);
  for (const RenderedView& r : TileRenders()) {
    SCOPED_TRACE(r.view.label);
    IdentifyStats stats;
    const std::vector<std::string> names =
        identifier.Identify(r.image, r.blobs, &camera, &stats);
    EXPECT_EQ(stats.apriltag_readings, 1);
    EXPECT_EQ(stats.seeds, 1);
    EXPECT_EQ(stats.tiles_confirmed, 1);
    ExpectAllNamed(object, camera, r.view.T_camera_object, r.blobs, names, stats);
  }
}

// The camera's image as a cell's 5 MP cameras form it, blurred and noisy:
// a Gaussian PSF of sigma 0.8 px, the film dimmed to half (far from the
// flash: film 104 DN, dots 129, ink 16, plate 9), read noise of 2 DN and
// shot noise of 4 e-/DN, from a fixed seed.
Image CellImage(const Image& sharp, uint64_t seed, double exposure = 0.5) {
  const double sigma = 0.8;
  const int radius = 3;
  std::vector<double> kernel(2 * radius + 1);
  double sum = 0;
  for (int k = -radius; k <= radius; ++k)
    sum += kernel[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
  for (double& k : kernel) k /= sum;
  const int w = sharp.width, h = sharp.height;
  std::vector<double> a(static_cast<size_t>(w) * h), b(a.size());
  for (size_t i = 0; i < a.size(); ++i)
    a[i] = kBackground + exposure * (sharp.data8[i] - kBackground);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      double v = 0;
      for (int k = -radius; k <= radius; ++k)
        v += kernel[k + radius] * a[r * w + std::clamp(c + k, 0, w - 1)];
      b[r * w + c] = v;
    }
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  Image out = sharp;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      double v = 0;
      for (int k = -radius; k <= radius; ++k)
        v += kernel[k + radius] * b[std::clamp(r + k, 0, h - 1) * w + c];
      v += unit(rng) * std::sqrt(4.0 + v / 4.0);
      out.data8[static_cast<size_t>(r) * w + c] =
          static_cast<uint8_t>(std::clamp(v + 0.5, 0.0, 255.0));
    }
  }
  return out;
}

// At the cell's distances: a 40 mm tag of 40 to 60 px (its cells 5 to 7.5
// px, fewer along a tilt) through a camera of a 5 MP cell's focal length
// (3200 px; the image cut to 800 x 600 about the tile), tilted to 60
// degrees about three axes and turned in its plane, blurred and noisy.
// Every view's tag is read at its dots and every target named.
// A view at the cell's distances: the object at z mm facing the camera,
// tilted by tilt_deg about axis, then turned by turn_deg in its plane.
View CellView(int tag_px, double z, int tilt_deg, const Eigen::Vector3d& axis,
              int turn_deg) {
  View view = Facing(std::to_string(tag_px) + " px, tilt " + std::to_string(tilt_deg) +
                         ", turn " + std::to_string(turn_deg),
                     tilt_deg, axis, Eigen::Vector3d(3, -2, z));
  const Eigen::Matrix3d spin =
      Eigen::AngleAxisd(turn_deg * M_PI / 180, Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  view.T_camera_object = Rigid3d::FromRotationTranslation(
      view.T_camera_object.RotationMatrix() * spin, view.T_camera_object.translation);
  return view;
}

// The cell-distance views of one scene: tags of tag_px_list, tilts of
// tilt_list about three axes, four in-plane turns; every tag read and every
// target named, with stage 4's fits (as the frame pipeline names).
void ExpectCellViewsNamed(double film, const std::vector<int>& tag_px_list,
                          const std::vector<int>& tilt_list) {
  const ObjectModel object = TileObject();
  const Scene scene = SceneOf(object, Eigen::Vector2d(60, 60), film);
  Camera camera = TestCamera();
  camera.fx = camera.fy = 3200;
  IdentifyOptions options;
  TargetIdentifier identifier({object}, options);
  DetectWorkspace workspace;
  int views = 0, read = 0;
  double detect_ms = 0, april_ms = 0;
  std::printf("tags read at their dots (tag px x tilt deg):\n");
  for (const int tag_px : tag_px_list) {
    const double z = camera.fx * 2 * kHalfBorderMm / tag_px;
    std::printf("  %2d px:", tag_px);
    for (const int tilt : tilt_list) {
      int here = 0, n = 0;
      for (const Eigen::Vector3d& axis : std::vector<Eigen::Vector3d>{
               Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
               Eigen::Vector3d(1, 1, 0)}) {
        for (const int turn : {0, 70, 160, 250}) {
          const View view = CellView(tag_px, z, tilt, axis, turn);
          const Rigid3d& T = view.T_camera_object;
          SCOPED_TRACE(view.label);
          const Image image =
              CellImage(RenderScene(scene, camera, T),
                        static_cast<uint64_t>(1000 * tag_px + 10 * tilt + turn));
          const auto t0 = std::chrono::steady_clock::now();
          std::vector<Blob> blobs = NamingBlobs(image, &workspace);
          detect_ms += std::chrono::duration<double, std::milli>(
                           std::chrono::steady_clock::now() - t0)
                           .count();
          IdentifyStats stats;
          const std::vector<std::string> names =
              identifier.Identify(image, &blobs, &camera, &stats);
          april_ms += stats.apriltag_ms;
          ++n;
          ++views;
          if (stats.apriltag_readings == 1) {
            ++here;
            ++read;
          }
          EXPECT_EQ(stats.apriltag_readings, 1);
          ExpectAllNamed(object, camera, T, blobs, names, stats);
        }
      }
      std::printf("  %2d deg %2d/%2d", tilt, here, n);
    }
    std::printf("\n");
  }
  // The cost is measured on whole 5 MP images by `retrotrack bench codes`.
  std::printf(
      "  %d of %d views read; reading %.3f ms per image, detection %.3f ms "
      "(800 x 600)\n",
      read, views, april_ms / views, detect_ms / views);
}

TEST(AprilTagTile, ReadsTagsAtCellDistancesAndTilts) {
  ExpectCellViewsNamed(0, {40, 50, 60}, {0, 30, 45, 60});
}

// The film cut wider than the tag, to 1.5 (the dots at 1.6, 0.125 in
// radius): every dot's image merges with the film's and no four dots are
// blobs, so the tag is read by libapriltag in a crop about the film's blob
// and seeds the pose from its own corners: the plate is named, its uncoded
// targets rightly and nothing wrongly; stage 4's fits measure every merged
// dot beside the film's corner (whose apex they seek, as the film's cut is
// not known), as precisely as the detector measures isolated dots.
TEST(AprilTagTile, ReadsTagsWhoseDotsMergeWithTheFilm) {
  // Three more uncoded targets: with the tile's dots all merged, a pose
  // needs four matched targets.
  ObjectModel object = TileObject();
  for (const auto& [name, x, y] : std::vector<std::tuple<std::string, double, double>>{
           {"U4", 48, 40}, {"U5", -47, 42}, {"U6", -4, -50}}) {
    object.targets.push_back(Disc(name, x, y, kDotDiameterMm));
  }
  const Scene scene = SceneOf(object, Eigen::Vector2d(60, 60), 1.5);
  Camera camera = TestCamera();
  camera.fx = camera.fy = 3200;
  TargetIdentifier identifier({object}, IdentifyOptions());
  DetectWorkspace workspace;
  int views = 0, crops = 0;
  double apriltag_ms = 0;
  // Errors of centres against the truth, and against their sigmas (the
  // larger axis of each centre's covariance).
  struct Errors {
    int n = 0;
    double sum2 = 0, normalised2 = 0, max = 0;
    void Add(double e, double sigma) {
      ++n;
      sum2 += e * e;
      normalised2 += (e / sigma) * (e / sigma);
      max = std::max(max, e);
    }
    double Rms() const { return std::sqrt(sum2 / std::max(1, n)); }
    double NormalisedRms() const { return std::sqrt(normalised2 / std::max(1, n)); }
  } tile_error, uncoded_error;
  for (const int tag_px : {40, 60}) {
    const double z = camera.fx * 2 * kHalfBorderMm / tag_px;
    for (const int tilt : {0, 45, 60}) {
      for (const int turn : {0, 70, 160, 250}) {
        const View view = CellView(tag_px, z, tilt, Eigen::Vector3d(1, 0.3, 0), turn);
        const Rigid3d& T = view.T_camera_object;
        SCOPED_TRACE(view.label);
        const Image image =
            CellImage(RenderScene(scene, camera, T),
                      static_cast<uint64_t>(7000 + 10 * tag_px + tilt + turn));
        std::vector<Blob> blobs = NamingBlobs(image, &workspace);
        IdentifyStats stats;
        const std::vector<std::string> names =
            identifier.Identify(image, &blobs, &camera, &stats);
        ++views;
        crops += stats.apriltag_crops;
        apriltag_ms += stats.apriltag_ms;
        EXPECT_EQ(stats.apriltag_readings, 1);
        int uncoded = 0, named = 0;
        for (const Target& target : object.targets) {
          Eigen::Vector2d uv;
          ASSERT_TRUE(camera.Project(T * target.xyz, &uv));
          for (size_t b = 0; b < blobs.size(); ++b) {
            if (names[b] != object.name + "/" + target.name) continue;
            const double error = (Eigen::Vector2d(blobs[b].u, blobs[b].v) - uv).norm();
            EXPECT_LT(error, 1.0) << target.name << " named away from its image";
            ++named;
            if (target.name[0] == 'U') {
              ++uncoded;
              uncoded_error.Add(error, blobs[b].sigma_px);
            } else {
              EXPECT_TRUE(blobs[b].deblended) << target.name;
              EXPECT_LT(error, 0.2) << target.name << " pulled by the film";
              tile_error.Add(error, blobs[b].sigma_px);
            }
          }
        }
        EXPECT_EQ(uncoded, 6) << "the plate's uncoded targets";
        EXPECT_EQ(stats.named, named) << "a blob that is no target was named";
      }
    }
  }
  // Every merged dot measured, about as well as the isolated uncoded dots
  // the detector measures in the same images (0.040 and 0.044 px RMS here;
  // without the film's corner in the fits, 89 of 96 at 0.34 px RMS,
  // pulled towards the film).
  EXPECT_EQ(tile_error.n, 4 * views);
  EXPECT_LT(tile_error.Rms(), 0.06);
  EXPECT_LT(tile_error.Rms(), 1.25 * uncoded_error.Rms());
  // Their sigmas within a factor of two of the errors (2D errors against
  // the larger axis's sigma: sqrt(2) if exact).
  EXPECT_LT(tile_error.NormalisedRms(), 2 * std::sqrt(2.0));
  std::printf(
      "merged film: %d views, tags read in all; %d of %d tile dots measured, %.3f px "
      "RMS (max %.3f, %.2f sigma RMS); isolated uncoded dots %.3f px RMS; %.2f film "
      "crops and %.2f ms of AprilTag reading per view\n",
      views, tile_error.n, 4 * views, tile_error.Rms(), tile_error.max,
      tile_error.NormalisedRms(), uncoded_error.Rms(), double(crops) / views,
      apriltag_ms / views);
}

// Film far too dim (a fifth of the other cell images' exposure: dots 24 DN
// over the background before the blur, the tag's white cells 19): the
// detector breaks
// most dots into specks, so no tile has three usable dots and no pose has
// four matches, but the tag is read in a crop about its film. Its dots are
// measured where the tag predicts them and naming runs again: every target
// is named, each within 1 px of its image (without that, 119 of 168). The
// two planar poses of the lone tile measure the uncoded dots alike and
// the better fitting one names them.
TEST(AprilTagTile, NamesAPlateWhoseDotsAreTooFaintForTheDetector) {
  const ObjectModel object = TileObject();
  const Scene scene = SceneOf(object, Eigen::Vector2d(60, 60));
  Camera camera = TestCamera();
  camera.fx = camera.fy = 3200;
  for (const bool measure_faint : {true, false}) {
    IdentifyOptions options;
    options.measure_faint_tile_dots = measure_faint;
    TargetIdentifier identifier({object}, options);
    DetectWorkspace workspace;
    int views = 0, named = 0, faint_dots = 0;
    double sum2 = 0;
    for (const int tag_px : {40, 60}) {
      const double z = camera.fx * 2 * kHalfBorderMm / tag_px;
      for (const int tilt : {0, 30, 45}) {
        for (const int turn : {0, 70, 160, 250}) {
          const View view = CellView(tag_px, z, tilt, Eigen::Vector3d(1, 0.3, 0), turn);
          SCOPED_TRACE(view.label);
          const Rigid3d& T = view.T_camera_object;
          const Image image =
              CellImage(RenderScene(scene, camera, T),
                        static_cast<uint64_t>(9000 + 10 * tag_px + tilt + turn), 0.10);
          std::vector<Blob> blobs = NamingBlobs(image, &workspace);
          IdentifyStats stats;
          const std::vector<std::string> names =
              identifier.Identify(image, &blobs, &camera, &stats);
          ++views;
          EXPECT_GE(stats.apriltag_readings, 1);
          faint_dots += stats.faint_tile_dots;
          for (size_t b = 0; b < blobs.size(); ++b) {
            if (names[b].empty()) continue;
            const int t = object.FindTarget(names[b].substr(object.name.size() + 1));
            ASSERT_GE(t, 0) << names[b];
            Eigen::Vector2d uv;
            ASSERT_TRUE(camera.Project(T * object.targets[t].xyz, &uv));
            const double error = (Eigen::Vector2d(blobs[b].u, blobs[b].v) - uv).norm();
            EXPECT_LT(error, 1.0) << names[b] << " named away from its image";
            sum2 += error * error;
            ++named;
          }
        }
      }
    }
    const int all = views * static_cast<int>(object.targets.size());
    if (measure_faint) {
      EXPECT_EQ(named, all);
      EXPECT_GT(faint_dots, 0);
    } else {
      EXPECT_LT(named, 0.8 * all) << "the faint dots are no longer faint";
    }
    std::printf(
        "dim film, faint dots %s: %d of %d targets named (%d dots measured at the "
        "tags' predictions), %.3f px RMS\n",
        measure_faint ? "measured" : "not measured", named, all, faint_dots,
        std::sqrt(sum2 / std::max(1, named)));
  }
}

// The seed itself: the four dot blobs in the tile's order, found among the
// tag's clutter; -1 for a dot with no usable blob, and none when a dot has
// a rival next to it.
TEST(AprilTagTile, MatchesTheFourDotsOrNone) {
  const ObjectModel object = TileObject();
  const Camera camera = TestCamera();
  AprilTagOptions options;
  options.quad_decimate = 1.0f;
  AprilTagDecoder decoder(true, false, options);
  for (const RenderedView& r : TileRenders()) {
    SCOPED_TRACE(r.view.label);
    const std::vector<AprilTagReading> readings = decoder.Decode(r.image);
    ASSERT_EQ(readings.size(), 1u);
    std::vector<Eigen::Vector2d> uv;
    for (const Blob& b : r.blobs) uv.emplace_back(b.u, b.v);
    std::vector<char> usable(uv.size(), 1);
    std::array<int, 4> dots;
    ASSERT_TRUE(MatchAprilTileDots(readings[0], uv, usable, &dots));
    for (int k = 0; k < 4; ++k) {
      Eigen::Vector2d truth;
      ASSERT_TRUE(
          camera.Project(r.view.T_camera_object * object.targets[k].xyz, &truth));
      EXPECT_LT((uv[dots[k]] - truth).norm(), 0.5) << "dot " << k;
    }
    // Dot 2 not usable (too faint for naming): the seed keeps the other
    // three, dot 2's blob -1 (the pose predicts it).
    std::vector<char> without = usable;
    const std::array<int, 4> all = dots;
    without[all[2]] = 0;
    ASSERT_TRUE(MatchAprilTileDots(readings[0], uv, without, &dots));
    EXPECT_EQ(dots[2], -1);
    EXPECT_EQ(dots[0], all[0]);
    EXPECT_EQ(dots[1], all[1]);
    EXPECT_EQ(dots[3], all[3]);
    // With no dot usable the seed is the tag's own corners (all -1).
    without[all[0]] = without[all[1]] = without[all[3]] = 0;
    ASSERT_TRUE(MatchAprilTileDots(readings[0], uv, without, &dots));
    EXPECT_EQ(dots, (std::array<int, 4>{-1, -1, -1, -1}));
    dots = all;
    // A rival blob 2 px from dot 1: no seed.
    std::vector<Eigen::Vector2d> rival = uv;
    ASSERT_TRUE(MatchAprilTileDots(readings[0], uv, usable, &dots));
    rival.push_back(uv[dots[1]] + Eigen::Vector2d(2, 0));
    std::vector<char> rival_usable(rival.size(), 1);
    EXPECT_FALSE(MatchAprilTileDots(readings[0], rival, rival_usable, &dots));
  }
}

// Tags that do not read (their data cells blanked white, as a tag far too
// small or oblique to resolve): each tile's four dots still look like a
// tile (white and black borders right), so they seed every AprilTag tile in
// each rotation. With two such tiles on a plate the poses agree and every
// target is named rightly (its uncoded dots, placed without symmetry, tell
// the tiles apart); a lone unread tile names nothing.
TEST(AprilTagTile, UnreadTagsNameAPlateOnlyWithTwoAgreeingTiles) {
  ObjectModel two;
  two.name = "plate2";
  AddAprilTile(CodeFamily::kApriltag36h11, 5, -45, 0, 15.0, "A", &two);
  AddAprilTile(CodeFamily::kApriltag36h11, 9, 45, 0, 15.0, "B", &two);
  for (const auto& [name, x, y] :
       std::vector<std::tuple<std::string, double, double>>{{"U1", 0, 38},
                                                            {"U2", 30, -30},
                                                            {"U3", -80, 40},
                                                            {"U4", 95, 35},
                                                            {"U5", -10, -45}}) {
    two.targets.push_back(Disc(name, x, y, kDotDiameterMm));
  }
  ObjectModel one;
  one.name = "plate1";
  AddAprilTile(CodeFamily::kApriltag36h11, 7, 0, 0, 15.0, "C", &one);
  for (const auto& [name, x, y] : std::vector<std::tuple<std::string, double, double>>{
           {"V1", 0, 45}, {"V2", 46, -4}, {"V3", -44, -12}}) {
    one.targets.push_back(Disc(name, x, y, kDotDiameterMm));
  }
  // Blank the data: every cell inside the black border white.
  const auto blank = [](Scene scene) {
    for (TagPatch& tag : scene.tags) {
      for (int r = 2; r < tag.n - 2; ++r) {
        for (int c = 2; c < tag.n - 2; ++c) tag.cells[r * tag.n + c] = 255;
      }
    }
    return scene;
  };
  const Camera camera = TestCamera();
  DetectWorkspace workspace;
  IdentifyOptions options;
  for (const View& view :
       {Facing("face-on", 0, Eigen::Vector3d::UnitX(), Eigen::Vector3d(4, -3, 520)),
        Facing("tilt 35", 35, Eigen::Vector3d(1, 0.4, 0), Eigen::Vector3d(-6, 5, 540)),
        Facing("in-plane 130", 130, Eigen::Vector3d::UnitZ(),
               Eigen::Vector3d(3, 2, 530))}) {
    SCOPED_TRACE(view.label);
    {
      TargetIdentifier identifier({two}, options);
      const Image image = RenderScene(blank(SceneOf(two, Eigen::Vector2d(110, 60))),
                                      camera, view.T_camera_object);
      const std::vector<Blob> blobs = NamingBlobs(image, &workspace);
      IdentifyStats stats;
      const std::vector<std::string> names =
          identifier.Identify(image, blobs, &camera, &stats);
      EXPECT_EQ(stats.apriltag_readings, 0);
      EXPECT_EQ(stats.apriltag_unread, 2);
      ExpectAllNamed(two, camera, view.T_camera_object, blobs, names, stats);
    }
    {
      TargetIdentifier identifier({one}, options);
      const Image image = RenderScene(blank(SceneOf(one, Eigen::Vector2d(60, 60))),
                                      camera, view.T_camera_object);
      const std::vector<Blob> blobs = NamingBlobs(image, &workspace);
      IdentifyStats stats;
      identifier.Identify(image, blobs, &camera, &stats);
      EXPECT_EQ(stats.apriltag_unread, 1);
      EXPECT_EQ(stats.named, 0) << "a lone unread tile named its plate";
    }
  }
}

// Degenerate input reads nothing and does not fault: images of one pixel,
// blobs on a line or on one point, NaN and far-away centres, a square of
// dots off the image's edge.
TEST(AprilTagTile, ReaderSurvivesDegenerateInput) {
  AprilTileReader reader(true, true, AprilTileReadOptions());
  const auto dot = [](double u, double v) {
    Blob b;
    b.u = u;
    b.v = v;
    b.major_px = b.minor_px = b.diameter_px = 6;
    b.area_px = 28;
    b.peak = 200;
    b.noise = 2;
    return b;
  };
  std::vector<Blob> blobs = {
      dot(10, 10),   dot(74, 10),  dot(74, 74),  dot(10, 74), dot(42, 42),
      dot(42, 42),   dot(100, 42), dot(164, 42), dot(NAN, 3), dot(1e300, -1e300),
      dot(-30, -30), dot(34, -30), dot(34, 34),  dot(-30, 34)};
  const std::vector<char> usable(blobs.size(), 1);
  for (const int size : {1, 2, 48, 200}) {
    Image image;
    image.Allocate(size, size, size == 48 ? 16 : 8);
    std::vector<std::array<int, 4>> unread;
    EXPECT_TRUE(reader.Read(image, blobs, usable, 10.0, 11.0, &unread).empty()) << size;
  }
  Image empty;
  EXPECT_TRUE(reader.Read(empty, blobs, usable, 10.0, 11.0).empty());
  EXPECT_TRUE(reader.Read(empty, {}, {}, 10.0, 11.0).empty());
}

// An object may mix families: a dot4 tile and an AprilTag tile in one image,
// both tiles' dots named.
TEST(AprilTagTile, NamesMixedDot4AndAprilTagTiles) {
  const ObjectModel object = MixedObject();
  const Scene scene = SceneOf(object, Eigen::Vector2d(75, 50));
  const Camera camera = TestCamera();
  IdentifyOptions options;
  options.apriltag.quad_decimate = 1.0f;
  TargetIdentifier identifier({object}, options);
  DetectWorkspace workspace;
  for (const View& view :
       {Facing("face-on", 0, Eigen::Vector3d::UnitX(), Eigen::Vector3d(4, -3, 480)),
        Facing("in-plane 150", 150, Eigen::Vector3d::UnitZ(),
               Eigen::Vector3d(-6, 5, 500)),
        Facing("tilt 45", 45, Eigen::Vector3d(0.3, 1, 0), Eigen::Vector3d(8, 2, 520)),
        Facing("tilt 60", 60, Eigen::Vector3d::UnitX(), Eigen::Vector3d(-2, 6, 500))}) {
    SCOPED_TRACE(view.label);
    const Image image = RenderScene(scene, camera, view.T_camera_object);
    const std::vector<Blob> blobs = NamingBlobs(image, &workspace);
    IdentifyStats stats;
    const std::vector<std::string> names =
        identifier.Identify(image, blobs, &camera, &stats);
    EXPECT_EQ(stats.apriltag_readings, 1);
    EXPECT_GE(stats.dot4_candidates, 1);
    EXPECT_EQ(stats.tiles_confirmed, 2) << "the dot4 and the AprilTag reading";
    ExpectAllNamed(object, camera, view.T_camera_object, blobs, names, stats);
  }
}

// DetectBlobs on the full image, next to the tag: a 64 px background cell
// holding tag cells (film 200 and ink 25) has a bimodal histogram whose mean
// and RMS pass the detector's quick normality test with a spread of tens of
// DN; its threshold must not rise above the dots (the detector falls back to
// the dark mode for cells whose RMS is far above the typical cell's).
TEST(AprilTagTile, DetectorKeepsTheDotsBesideATag) {
  const ObjectModel object = TileObject();
  const Camera camera = TestCamera();
  DetectWorkspace workspace;
  int lost = 0, views_with_loss = 0;
  for (const RenderedView& r : TileRenders()) {
    std::vector<Blob> blobs;
    DetectBlobs(r.image, DetectOptions(), &workspace, &blobs);
    int lost_here = 0;
    for (const Target& target : object.targets) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(camera.Project(r.view.T_camera_object * target.xyz, &uv));
      bool found = false;
      for (const Blob& b : blobs)
        found = found || std::hypot(b.u - uv.x(), b.v - uv.y()) < 1.0;
      lost_here += !found;
    }
    lost += lost_here;
    views_with_loss += lost_here > 0;
  }
  std::printf("DetectBlobs beside a tag: %d of %zu dots lost, in %d of %zu views\n",
              lost, TileRenders().size() * object.targets.size(), views_with_loss,
              TileRenders().size());
  EXPECT_EQ(lost, 0);
}

}  // namespace
}  // namespace retrotrack
