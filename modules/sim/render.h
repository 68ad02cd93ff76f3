// Image formation for retro-reflective targets lit by the camera's flash.
//
// Each target is drawn from the true geometry: a flat disc's rim (or a
// sphere's silhouette circle) is projected through the full camera model,
// so its image is the exact distorted ellipse, whose centroid is not the
// projection of the centre. The region is integrated with a fan quadrature
// (Gauss-Legendre along rays from the projected centre, one ray per rim
// segment at most PSF/2 apart), and every quadrature point is splatted as a
// Gaussian PSF integrated exactly over pixel areas (differences of the normal
// CDF). Brightness falls with the flash distance squared, with the viewing
// angle of discs and with vignetting. Then: a background with a gradient,
// read noise and shot noise, 8- or 16-bit quantisation and saturation, and
// distractors (round specular glints, streaks from the robot, hot pixels).
// Targets hidden behind an object's body box (another object's; for spheres
// off the body, their own's too) are not drawn; dots of a tile merge when
// their images overlap at grazing views.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "modules/core/camera.h"
#include "modules/core/object.h"
#include "modules/core/rigid.h"
#include "modules/core/truth.h"
#include "modules/image/image.h"

namespace retrotrack {

struct RenderOptions {
  int bits = 8;                    // 8 or 16
  double psf_sigma_px = 0.7;       // Gaussian PSF, 1-sigma
  double read_noise_dn = 1.5;      // 1-sigma, in 8-bit DN
  double electrons_per_dn = 40.0;  // conversion gain (8-bit DN) for shot noise
  double pedestal_dn = 6.0;        // dark level
  double max_gradient_dn = 8.0;    // ambient light gradient across the image
  // Peak of a face-on 6 mm disc at the reference distance, before noise.
  double reference_peak_dn = 190.0;
  double reference_distance_mm = 2600.0;
  double max_view_angle_deg = 85.0;  // retro film returns nothing beyond
  // Targets whose noise-free image rises less than this above the background
  // (8-bit DN) are drawn but not listed in the truth: not visible.
  double min_visible_contrast_dn = 10.0;
  bool noise = true;
  bool distractors = true;
  double glints_per_image = 3.0;  // Poisson means
  double streaks_per_image = 0.7;
  double hot_pixels_per_image = 15.0;

  void Check() const;  // throws OptionError naming the field out of range
};

// One object in the scene.
struct SceneObject {
  const ObjectModel* model = nullptr;
  Rigid3d T_world_object;
};

// A distractor drawn into the last image, for benchmarks that count false
// detections by kind.
struct Distractor {
  enum Kind { kGlint, kStreak, kHotPixel } kind;
  double u0, v0, u1, v1;  // position (a streak from (u0, v0) to (u1, v1))
  double size_px;         // glint or streak 1-sigma width
};

class ImageRenderer {
 public:
  explicit ImageRenderer(const RenderOptions& options);

  // Renders what `camera` at T_camera_world sees of the objects into `image`
  // (allocated to the camera's size) and appends the truth row of every
  // visible target to `points` (camera id and frame filled). `seed` makes the
  // noise and distractors of this image reproducible.
  void Render(const Camera& camera, const Rigid3d& T_camera_world,
              const std::vector<SceneObject>& objects, int frame, uint64_t seed,
              Image* image, std::vector<TruthImagePoint>* points);

  // The distractors of the last Render().
  const std::vector<Distractor>& distractors() const { return distractors_; }
  // Truth rows of the targets the last Render() drew but did not list: their
  // image rises less than min_visible_contrast_dn above the background. A
  // scorer may accept their names (they are those targets) without counting
  // them as visible.
  const std::vector<TruthImagePoint>& faint() const { return faint_; }

 private:
  struct Rect {
    int x0, y0, x1, y1;  // inclusive
  };
  // A target's image: its truth row and the rectangle it was drawn in.
  struct Drawn {
    size_t point_index;
    int x0, y0, x1, y1;  // inclusive, may reach outside the image
  };
  // Adds weight * (PSF integrated over each pixel) at (u, v).
  void Splat(double u, double v, double weight, double sigma_px);
  // Marks a rectangle (clipped to the image) as holding signal.
  void AddRect(int x0, int y0, int x1, int y1);
  // Draws the region inside rim_ (about the projected centre uv) with the
  // given radiance; returns the drawn light's centroid relative to uv.
  void DrawRegion(const Eigen::Vector2d& uv, double radiance, double diameter_px,
                  double* centroid_du, double* centroid_dv);
  // Sets the noise-free peak of every drawn target and moves those too faint
  // to see from *points to faint_.
  void ListVisibleTargets(std::vector<TruthImagePoint>* points);
  void DrawDistractors(std::mt19937_64& rng);
  // Background, noise and quantisation of signal_ into *image; signal_ is
  // left zero.
  void Compose(std::mt19937_64& rng, Image* image);

  RenderOptions options_;
  int width_ = 0, height_ = 0;
  std::vector<float> signal_;  // noise-free signal, DN, zero outside rects
  std::vector<Rect> rects_;
  std::vector<Distractor> distractors_;
  std::vector<TruthImagePoint> faint_;
  double gradient_x_ = 0, gradient_y_ = 0;
  std::vector<double> wx_, wy_;  // scratch for Splat
  // Scratch of Render, kept to reuse its capacity.
  std::vector<Drawn> drawn_;
  std::vector<Eigen::Vector2d> rim_;  // the rim polygon of the target drawn
  std::vector<bool> keep_;
};

}  // namespace retrotrack
