#include "modules/sim/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <mutex>

#include "modules/core/check.h"
#include "modules/core/normal_cdf_table.h"

namespace retrotrack {

namespace {

constexpr double kRadPerDeg = M_PI / 180.0;

// The normal CDF for the pixel integrals of the PSF (error below 2e-7).
using CdfTable = NormalCdfTable<8192>;

const CdfTable& Cdf() {
  static const CdfTable table;
  return table;
}

// Standard normal quantiles at (k + 0.5) / 65536: a 16-bit random index gives
// a normal deviate (exact to the table's resolution, tails to 4.3 sigma).
const std::array<float, 65536>& NormalTable() {
  static const std::array<float, 65536> table = [] {
    std::array<float, 65536> t{};
    // Invert the CDF by bisection once at start-up.
    for (int k = 0; k < 65536; ++k) {
      const double p = (k + 0.5) / 65536.0;
      double lo = -6, hi = 6;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      t[k] = static_cast<float>(0.5 * (lo + hi));
    }
    return t;
  }();
  return table;
}

// Gauss-Legendre nodes and weights on [0, 1].
struct GaussLegendre {
  std::vector<double> node, weight;
};

const GaussLegendre& GaussLegendreRule(int n) {
  static std::mutex mutex;
  static std::vector<GaussLegendre> cache(129);
  std::lock_guard<std::mutex> lock(mutex);
  GaussLegendre& rule = cache[n];
  if (rule.node.empty()) {
    for (int i = 0; i < n; ++i) {
      double x = std::cos(M_PI * (i + 0.75) / (n + 0.5));
      double dp = 0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1, p1 = x;
        for (int k = 2; k <= n; ++k) {
          const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = n * (x * p1 - p0) / (x * x - 1);
        const double dx = p1 / dp;
        x -= dx;
        if (std::abs(dx) < 1e-15) break;
      }
      rule.node.push_back(0.5 * (1 + x));
      rule.weight.push_back(1.0 / ((1 - x * x) * dp * dp));  // 2/(..) on [-1,1], halved
    }
  }
  return rule;
}

// xorshift64*: fast, and good enough for noise.
struct FastRng {
  uint64_t state;
  explicit FastRng(uint64_t seed) : state(seed * 0x9E3779B97F4A7C15ull + 1) {}
  uint64_t Next() {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    return state * 0x2545F4914F6CDD1Dull;
  }
};

// A target as the camera sees it.
struct TargetView {
  Eigen::Vector3d X;    // centre, camera frame
  double distance = 0;  // |X|, mm
  double radius_mm = 0;
  double view_angle_deg = 0;  // of a disc's normal from the line of sight
  double angular_gain = 0.8;  // retro spheres return less than film
  Eigen::Vector2d uv;         // the centre's projection
};

// Whether `target` of `object` (at T_camera_object) is seen by the camera
// at centre_world: in front of it, a disc facing it within the film's
// limit, not hidden behind an object's body (its own, for spheres off the
// body), its centre projecting into the image.
bool SeeTarget(const Camera& camera, const double* params,
               const Eigen::Vector3d& centre_world, const Rigid3d& T_camera_object,
               const SceneObject& object, const Target& target,
               const std::vector<SceneObject>& objects, double max_view_angle_deg,
               TargetView* view) {
  const Eigen::Vector3d X_world = object.T_world_object * target.xyz;
  const Eigen::Vector3d X = T_camera_object * target.xyz;
  if (X.z() <= 1.0) return false;
  view->X = X;
  view->distance = X.norm();
  view->radius_mm = 0.5 * target.diameter_mm;
  if (target.shape == TargetShape::kDisc) {
    const Eigen::Vector3d n = T_camera_object.rotation * target.normal;
    const double cos_view = -n.dot(X) / view->distance;
    view->view_angle_deg = std::acos(std::clamp(cos_view, -1.0, 1.0)) / kRadPerDeg;
    if (view->view_angle_deg >= max_view_angle_deg) return false;
    // Retro-reflective film: brightness falls with the entrance angle, and
    // to nothing at the film's limit.
    const double taper =
        std::clamp((max_view_angle_deg - view->view_angle_deg) / 15.0, 0.0, 1.0);
    view->angular_gain = std::sqrt(cos_view) * taper;
  } else if (view->distance <= view->radius_mm * 1.01) {
    return false;
  }
  for (const SceneObject& other : objects) {
    if (!other.model->body) continue;
    if (other.model == object.model && target.shape == TargetShape::kDisc) continue;
    const Rigid3d T_other_world = other.T_world_object.Inverse();
    // Aim at the point of the target nearest the camera, so a sphere on a
    // bar is hidden only when its centre line of sight is blocked.
    if (other.model->body->Blocks(T_other_world * centre_world, T_other_world * X_world,
                                  0.3)) {
      return false;
    }
  }
  if (!OpenCVProject(params, camera.num_distortion, X.data(), view->uv.data())) {
    return false;
  }
  return camera.IsInImage(view->uv);
}

// The rim's image: bounding box and largest diameter of the polygon.
struct RimImage {
  double umin, umax, vmin, vmax;  // with the projected centre
  double diameter_px = 0;
};

// Projects the rim (the disc's edge circle, or the sphere's silhouette
// circle: the tangent points of the cone from the camera centre) into *rim,
// an even number of points at most PSF/2 apart. False when a point does not
// project.
bool ProjectRim(const double* params, int num_distortion,
                const Rigid3d& T_camera_object, const Target& target,
                const TargetView& view, double f_px, double sigma,
                std::vector<Eigen::Vector2d>* rim, RimImage* image) {
  const Eigen::Vector3d& X = view.X;
  const double radius_mm = view.radius_mm, distance = view.distance;
  Eigen::Vector3d rim_centre, e1, e2;
  double rim_radius;
  if (target.shape == TargetShape::kDisc) {
    const Eigen::Vector3d n = T_camera_object.rotation * target.normal;
    OrthonormalBasis(n, &e1, &e2);
    rim_centre = X;
    rim_radius = radius_mm;
  } else {
    const Eigen::Vector3d w = X / distance;
    OrthonormalBasis(w, &e1, &e2);
    rim_centre = X - (radius_mm * radius_mm / distance) * w;
    rim_radius =
        radius_mm * std::sqrt(1 - radius_mm * radius_mm / (distance * distance));
  }
  const double approx_radius_px = f_px * radius_mm / X.z();
  const int n_rim = std::clamp(static_cast<int>(std::ceil(4 * M_PI * approx_radius_px /
                                                          std::min(sigma, 1.0))),
                               48, 2048) &
                    ~1;
  rim->resize(n_rim);
  image->umin = image->umax = view.uv.x();
  image->vmin = image->vmax = view.uv.y();
  for (int j = 0; j < n_rim; ++j) {
    const double psi = 2 * M_PI * j / n_rim;
    const Eigen::Vector3d P =
        rim_centre + rim_radius * (std::cos(psi) * e1 + std::sin(psi) * e2);
    Eigen::Vector2d& q = (*rim)[j];
    if (!OpenCVProject(params, num_distortion, P.data(), q.data())) return false;
    image->umin = std::min(image->umin, q.x());
    image->umax = std::max(image->umax, q.x());
    image->vmin = std::min(image->vmin, q.y());
    image->vmax = std::max(image->vmax, q.y());
  }
  image->diameter_px = 0;
  for (int j = 0; j < n_rim / 2; ++j) {
    image->diameter_px =
        std::max(image->diameter_px, ((*rim)[j] - (*rim)[j + n_rim / 2]).norm());
  }
  return true;
}

}  // namespace

void RenderOptions::Check() const {
  CHECK_OPTION("RenderOptions", bits, bits == 8 || bits == 16);
  CHECK_OPTION("RenderOptions", psf_sigma_px, psf_sigma_px >= 0.3 && psf_sigma_px <= 5);
  CHECK_OPTION("RenderOptions", read_noise_dn, read_noise_dn >= 0);
  CHECK_OPTION("RenderOptions", electrons_per_dn, electrons_per_dn > 0);
}

ImageRenderer::ImageRenderer(const RenderOptions& options) : options_(options) {
  options_.Check();
  Cdf();
  NormalTable();
}

void ImageRenderer::AddRect(int x0, int y0, int x1, int y1) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, width_ - 1);
  y1 = std::min(y1, height_ - 1);
  if (x0 <= x1 && y0 <= y1) rects_.push_back({x0, y0, x1, y1});
}

void ImageRenderer::Splat(double u, double v, double weight, double sigma_px) {
  const double reach = 3.6 * sigma_px + 0.5;
  const int x0 = std::max(0, static_cast<int>(std::floor(u - reach + 0.5)));
  const int x1 = std::min(width_ - 1, static_cast<int>(std::floor(u + reach + 0.5)));
  const int y0 = std::max(0, static_cast<int>(std::floor(v - reach + 0.5)));
  const int y1 = std::min(height_ - 1, static_cast<int>(std::floor(v + reach + 0.5)));
  if (x0 > x1 || y0 > y1) return;
  const CdfTable& cdf = Cdf();
  const double inv = 1.0 / sigma_px;
  wx_.resize(x1 - x0 + 1);
  wy_.resize(y1 - y0 + 1);
  double prev = cdf.Cdf((x0 - 0.5 - u) * inv);
  for (int i = x0; i <= x1; ++i) {
    const double next = cdf.Cdf((i + 0.5 - u) * inv);
    wx_[i - x0] = next - prev;
    prev = next;
  }
  prev = cdf.Cdf((y0 - 0.5 - v) * inv);
  for (int j = y0; j <= y1; ++j) {
    const double next = cdf.Cdf((j + 0.5 - v) * inv);
    wy_[j - y0] = (next - prev) * weight;
    prev = next;
  }
  for (int j = y0; j <= y1; ++j) {
    float* row = signal_.data() + static_cast<size_t>(j) * width_;
    const double wj = wy_[j - y0];
    for (int i = x0; i <= x1; ++i) row[i] += static_cast<float>(wj * wx_[i - x0]);
  }
}

void ImageRenderer::Render(const Camera& camera, const Rigid3d& T_camera_world,
                           const std::vector<SceneObject>& objects, int frame,
                           uint64_t seed, Image* image,
                           std::vector<TruthImagePoint>* points) {
  width_ = camera.width;
  height_ = camera.height;
  const size_t n_pixels = static_cast<size_t>(width_) * height_;
  if (signal_.size() != n_pixels) signal_.assign(n_pixels, 0.0f);
  rects_.clear();
  distractors_.clear();
  faint_.clear();
  drawn_.clear();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  gradient_x_ = options_.max_gradient_dn * (2 * uni(rng) - 1);
  gradient_y_ = options_.max_gradient_dn * (2 * uni(rng) - 1);

  const auto params = camera.Params();
  const Eigen::Vector3d centre_world = T_camera_world.Inverse().translation;
  const double sigma = options_.psf_sigma_px;
  const double f_px = 0.5 * (camera.fx + camera.fy);
  for (const SceneObject& object : objects) {
    const Rigid3d T_camera_object = T_camera_world * object.T_world_object;
    for (const Target& target : object.model->targets) {
      TargetView view;
      if (!SeeTarget(camera, params.data(), centre_world, T_camera_object, object,
                     target, objects, options_.max_view_angle_deg, &view)) {
        continue;
      }
      RimImage rim;
      if (!ProjectRim(params.data(), camera.num_distortion, T_camera_object, target,
                      view, f_px, sigma, &rim_, &rim)) {
        continue;
      }
      // Radiance in DN per unit of covered image area.
      const double ray_cos = view.X.z() / view.distance;
      const double vignetting = std::pow(ray_cos, 4);
      const double flash = std::pow(options_.reference_distance_mm / view.distance, 2);
      const double reflectivity = 0.92 + 0.16 * uni(rng);
      const double radiance = options_.reference_peak_dn * flash * view.angular_gain *
                              vignetting * reflectivity;
      TruthImagePoint p;
      p.camera = camera.id;
      p.frame = frame;
      p.target = object.model->name + "/" + target.name;
      p.u = view.uv.x();
      p.v = view.uv.y();
      p.diameter_px = rim.diameter_px;
      DrawRegion(view.uv, radiance, rim.diameter_px, &p.centroid_du, &p.centroid_dv);
      p.view_angle_deg = view.view_angle_deg;
      const int reach = static_cast<int>(std::ceil(3.6 * sigma + 1));
      const Drawn d{points->size(), static_cast<int>(std::floor(rim.umin)) - reach,
                    static_cast<int>(std::floor(rim.vmin)) - reach,
                    static_cast<int>(std::ceil(rim.umax)) + reach,
                    static_cast<int>(std::ceil(rim.vmax)) + reach};
      AddRect(d.x0, d.y0, d.x1, d.y1);
      drawn_.push_back(d);
      points->push_back(p);
    }
  }
  ListVisibleTargets(points);
  if (options_.distractors && options_.noise) DrawDistractors(rng);
  Compose(rng, image);
}

// Fan quadrature from the projected centre over the rim polygon (rim_):
// Gauss-Legendre along every ray, each node splatted with its weight.
void ImageRenderer::DrawRegion(const Eigen::Vector2d& uv, double radiance,
                               double diameter_px, double* centroid_du,
                               double* centroid_dv) {
  const double sigma = options_.psf_sigma_px;
  const int n_rim = static_cast<int>(rim_.size());
  const int n_radial = std::clamp(
      static_cast<int>(std::ceil(1.2 * 0.5 * diameter_px / sigma)) + 2, 3, 128);
  const GaussLegendre& gl = GaussLegendreRule(n_radial);
  double sum_w = 0, sum_u = 0, sum_v = 0;
  for (int j = 0; j < n_rim; ++j) {
    const Eigen::Vector2d& a = rim_[j];
    const Eigen::Vector2d& b = rim_[(j + 1) % n_rim];
    const Eigen::Vector2d da = a - uv, db = b - uv;
    const double tri_area = 0.5 * std::abs(da.x() * db.y() - da.y() * db.x());
    const Eigen::Vector2d mid = 0.5 * (da + db);
    for (int k = 0; k < n_radial; ++k) {
      const double s = gl.node[k];
      const double w = radiance * tri_area * 2 * s * gl.weight[k];
      const double pu = uv.x() + s * mid.x(), pv = uv.y() + s * mid.y();
      Splat(pu, pv, w, sigma);
      sum_w += w;
      sum_u += w * pu;
      sum_v += w * pv;
    }
  }
  *centroid_du = sum_u / sum_w - uv.x();
  *centroid_dv = sum_v / sum_w - uv.y();
}

// Noise-free peaks, background included, before distractors and noise. A
// target whose image rises less than min_visible_contrast_dn above the
// background (film at its entrance-angle limit, far and dim) is drawn but
// not listed: it is not visible in the image. Its row goes to faint_.
void ImageRenderer::ListVisibleTargets(std::vector<TruthImagePoint>* points) {
  const double scale = options_.bits == 8 ? 1.0 : 256.0;
  keep_.assign(points->size(), true);
  bool any_dropped = false;
  for (const Drawn& d : drawn_) {
    double peak = 0;
    for (int y = std::max(d.y0, 0); y <= std::min(d.y1, height_ - 1); ++y) {
      for (int x = std::max(d.x0, 0); x <= std::min(d.x1, width_ - 1); ++x) {
        peak = std::max(
            peak, static_cast<double>(signal_[static_cast<size_t>(y) * width_ + x]));
      }
    }
    TruthImagePoint& p = (*points)[d.point_index];
    const double background =
        options_.pedestal_dn + gradient_x_ * p.u / width_ + gradient_y_ * p.v / height_;
    p.peak_dn =
        std::min((peak + background) * scale, options_.bits == 8 ? 255.0 : 65535.0);
    if (peak < options_.min_visible_contrast_dn) {
      keep_[d.point_index] = false;
      any_dropped = true;
    }
  }
  if (!any_dropped) return;
  size_t out = 0;
  for (size_t i = 0; i < points->size(); ++i) {
    if (keep_[i]) {
      (*points)[out++] = (*points)[i];
    } else {
      faint_.push_back((*points)[i]);
    }
  }
  points->resize(out);
}

void ImageRenderer::DrawDistractors(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::poisson_distribution<int> n_glints(options_.glints_per_image);
  std::poisson_distribution<int> n_streaks(options_.streaks_per_image);
  std::poisson_distribution<int> n_hot(options_.hot_pixels_per_image);
  // Specular glints: round spots, some of them target-like.
  for (int g = n_glints(rng); g > 0; --g) {
    const double u = width_ * uni(rng), v = height_ * uni(rng);
    const double s = 0.6 + 1.6 * uni(rng);
    const double peak = 60 + 200 * uni(rng);
    Splat(u, v, peak * 2 * M_PI * s * s, s);
    distractors_.push_back({Distractor::kGlint, u, v, u, v, s});
    const int r = static_cast<int>(4 * s + 2);
    AddRect(static_cast<int>(u) - r, static_cast<int>(v) - r, static_cast<int>(u) + r,
            static_cast<int>(v) + r);
  }
  // Streaks: glints smeared along the robot's motion during the exposure.
  for (int g = n_streaks(rng); g > 0; --g) {
    const double u = width_ * uni(rng), v = height_ * uni(rng);
    const double angle = 2 * M_PI * uni(rng);
    const double length = 30 + 220 * uni(rng);
    const double s = 0.6 + 0.8 * uni(rng);
    const double line_density = (40 + 160 * uni(rng)) * std::sqrt(2 * M_PI) * s;
    const double step = 0.25;
    const double du = std::cos(angle) * step, dv = std::sin(angle) * step;
    const int n = static_cast<int>(length / step);
    for (int k = 0; k < n; ++k) Splat(u + k * du, v + k * dv, line_density * step, s);
    const double u1 = u + n * du, v1 = v + n * dv;
    distractors_.push_back({Distractor::kStreak, u, v, u1, v1, s});
    const int r = static_cast<int>(4 * s + 2);
    AddRect(
        static_cast<int>(std::min(u, u1)) - r, static_cast<int>(std::min(v, v1)) - r,
        static_cast<int>(std::max(u, u1)) + r, static_cast<int>(std::max(v, v1)) + r);
  }
  // Hot pixels: single pixels, no optics.
  for (int g = n_hot(rng); g > 0; --g) {
    const int x = std::min(width_ - 1, static_cast<int>(width_ * uni(rng)));
    const int y = std::min(height_ - 1, static_cast<int>(height_ * uni(rng)));
    signal_[static_cast<size_t>(y) * width_ + x] +=
        static_cast<float>(80 + 175 * uni(rng));
    distractors_.push_back(
        {Distractor::kHotPixel, double(x), double(y), double(x), double(y), 0});
    AddRect(x, y, x, y);
  }
}

void ImageRenderer::Compose(std::mt19937_64& rng, Image* image) {
  image->Allocate(width_, height_, options_.bits);
  const double scale = options_.bits == 8 ? 1.0 : 256.0;
  const double max_value = options_.bits == 8 ? 255.0 : 65535.0;
  const float sigma_read =
      static_cast<float>(options_.noise ? options_.read_noise_dn : 0.0);
  const auto& normal = NormalTable();
  FastRng fast(rng());
  const float gx = static_cast<float>(gradient_x_ / width_);
  const float gy = static_cast<float>(gradient_y_ / height_);
  const float pedestal = static_cast<float>(options_.pedestal_dn);

  // Background: dark level, gradient, read noise; four deviates per draw.
  for (int y = 0; y < height_; ++y) {
    const float row_level = pedestal + gy * y;
    const size_t row = static_cast<size_t>(y) * width_;
    int x = 0;
    while (x < width_) {
      uint64_t bits = fast.Next();
      for (int k = 0; k < 4 && x < width_; ++k, ++x, bits >>= 16) {
        const float value = (row_level + gx * x + sigma_read * normal[bits & 0xFFFF]) *
                            static_cast<float>(scale);
        const float clamped =
            std::min(std::max(value + 0.5f, 0.0f), static_cast<float>(max_value));
        if (options_.bits == 8) {
          image->data8[row + x] = static_cast<uint8_t>(clamped);
        } else {
          image->data16[row + x] = static_cast<uint16_t>(clamped);
        }
      }
    }
  }
  // Signal: shot noise on top of read noise, then quantise and saturate.
  const double read_var = static_cast<double>(sigma_read) * sigma_read;
  for (const Rect& r : rects_) {
    for (int y = r.y0; y <= r.y1; ++y) {
      const size_t row = static_cast<size_t>(y) * width_;
      for (int x = r.x0; x <= r.x1; ++x) {
        float& s = signal_[row + x];
        if (s == 0.0f) continue;
        double value = pedestal + gx * x + gy * y + s;
        if (options_.noise) {
          const double sd = std::sqrt(read_var + std::max(0.0, static_cast<double>(s)) /
                                                     options_.electrons_per_dn);
          value += sd * normal[fast.Next() & 0xFFFF];
        }
        const double q = std::clamp(value * scale + 0.5, 0.0, max_value);
        if (options_.bits == 8) {
          image->data8[row + x] = static_cast<uint8_t>(q);
        } else {
          image->data16[row + x] = static_cast<uint16_t>(q);
        }
        s = 0.0f;
      }
    }
  }
  rects_.clear();
}

}  // namespace retrotrack
