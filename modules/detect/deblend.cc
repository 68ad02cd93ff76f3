#include "modules/detect/deblend.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Dense>

#include "modules/detect/edge_model.h"

namespace retrotrack {

namespace {

// Geometry of one image at the current parameters, for one pixel.
struct EdgeTerm {
  double s = 0;           // signed distance to the rim, px (inside > 0)
  double nx = 0, ny = 0;  // outward normal of the rim
  double ds_dscale = 0;   // d s / d c
  double kappa = 0;       // curvature of the rim there, 1/px
};

// The blur moves a curved rim's half-light contour inwards by
// sigma^2 kappa / 2 (a convex edge's blurred profile at the rim is
// 1/2 - phi(0) kappa sigma / 2).
inline double BlurShift(const EdgeTerm& e, double sigma) {
  return 0.5 * sigma * sigma * e.kappa;
}
inline double BlurredDistance(const EdgeTerm& e, double sigma) {
  return e.s - BlurShift(e, sigma);
}

struct Shape {
  Eigen::Vector2d major_dir, minor_dir;
  double a = 1, b = 1;                   // semi-axes at scale 1
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // pixels it reaches (for speed)
  // A film corner: the inward normals of its two edges.
  bool corner = false;
  Eigen::Vector2d n0 = Eigen::Vector2d::Zero(), n1 = Eigen::Vector2d::Zero();
};

// A corner's profile at pixel (x, y), apex (u, v): c = c0 c1 and the two
// edges' own parts, for the derivatives.
struct CornerTerm {
  double c = 0;
  double d0 = 0, d1 = 0;  // signed distances to the edges (inside > 0)
  double c0 = 0, p0 = 0, c1 = 0, p1 = 0;
};

inline CornerTerm Corner(const Shape& shape, const EdgeTables& edges, double inv_sigma,
                         double u, double v, int x, int y) {
  CornerTerm t;
  const double dx = x - u, dy = y - v;
  t.d0 = shape.n0.x() * dx + shape.n0.y() * dy;
  t.d1 = shape.n1.x() * dx + shape.n1.y() * dy;
  edges.Eval(t.d0 * inv_sigma, &t.c0, &t.p0);
  edges.Eval(t.d1 * inv_sigma, &t.c1, &t.p1);
  t.c = t.c0 * t.c1;
  return t;
}

// The inward normals of a corner's edges; false when the edges are
// (nearly) parallel or opposite, so that the corner bounds no region less
// than a half plane.
bool CornerNormals(const BlendImage& im, Eigen::Vector2d* n0, Eigen::Vector2d* n1) {
  if (im.edge_dir[0].norm() < 1e-9 || im.edge_dir[1].norm() < 1e-9) return false;
  const Eigen::Vector2d e0 = im.edge_dir[0].normalized();
  const Eigen::Vector2d e1 = im.edge_dir[1].normalized();
  if (std::abs(e0.x() * e1.y() - e0.y() * e1.x()) < 0.05) return false;
  *n0 = Eigen::Vector2d(-e0.y(), e0.x());
  if (n0->dot(e1) < 0) *n0 = -*n0;
  *n1 = Eigen::Vector2d(-e1.y(), e1.x());
  if (n1->dot(e0) < 0) *n1 = -*n1;
  return true;
}

// ia2, ib2: 1 / (c a)^2 and 1 / (c b)^2.
inline EdgeTerm Edge(const Shape& shape, double ia2, double ib2, double inv_scale,
                     double u, double v, int x, int y) {
  const double dx = x - u, dy = y - v;
  const double p = shape.major_dir.x() * dx + shape.major_dir.y() * dy;
  const double q = shape.minor_dir.x() * dx + shape.minor_dir.y() * dy;
  const double rho2 = p * p * ia2 + q * q * ib2;
  const double gp = 2 * p * ia2, gq = 2 * q * ib2;
  const double inv_gn = 1.0 / (std::sqrt(gp * gp + gq * gq) + 1e-12);
  EdgeTerm e;
  e.s = (1 - rho2) * inv_gn;
  e.nx = (gp * shape.major_dir.x() + gq * shape.minor_dir.x()) * inv_gn;
  e.ny = (gp * shape.major_dir.y() + gq * shape.minor_dir.y()) * inv_gn;
  e.ds_dscale = 2 * rho2 * inv_scale * inv_gn;
  // The rim's curvature where the pixel's direction from the centre meets
  // it: A B / (A^2 sin^2 t + B^2 cos^2 t)^(3/2), A and B the semi-axes (at
  // the centre, that of the circle of the same area).
  if (rho2 > 1e-12) {
    const double D = (q * q * ib2 / ia2 + p * p * ia2 / ib2) / rho2;
    e.kappa = 1.0 / (std::sqrt(ia2 * ib2) * D * std::sqrt(D));
  } else {
    e.kappa = std::sqrt(std::sqrt(ia2 * ib2));
  }
  return e;
}

// Half extents along u and v of image `im`'s ellipse with its axes scaled
// by `grow`.
void HalfExtents(const BlendImage& im, double grow, double* hx, double* hy) {
  const Eigen::Vector2d minor = im.minor_dir.norm() > 1e-9
                                    ? Eigen::Vector2d(im.minor_dir.normalized())
                                    : Eigen::Vector2d(0, 1);
  const double a = grow * std::max(0.5, 0.5 * im.major_px);
  const double b = grow * std::max(0.5, 0.5 * im.minor_px);
  *hx = std::hypot(a * minor.y(), b * minor.x());
  *hy = std::hypot(a * minor.x(), b * minor.y());
}

// The fit's window: the images' extents (grown by 30%, as the fit may)
// plus the reach of the blurred edge, context images left out. Empty
// (x1 < x0) when all are context.
struct Window {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
};
Window FitWindow(const std::vector<BlendImage>& images, const DeblendOptions& options) {
  Window w;
  const double reach = options.margin_px + 3 * options.initial_blur_px;
  for (const BlendImage& im : images) {
    if (im.context || im.kind == BlendImage::Kind::kCorner) continue;
    double hx, hy;
    HalfExtents(im, 1.3, &hx, &hy);
    w.x0 = std::min(w.x0, im.uv.x() - hx - reach);
    w.x1 = std::max(w.x1, im.uv.x() + hx + reach);
    w.y0 = std::min(w.y0, im.uv.y() - hy - reach);
    w.y1 = std::max(w.y1, im.uv.y() + hy + reach);
  }
  return w;
}

inline void AxesTerms(const Shape& shape, double scale, double* ia2, double* ib2) {
  *ia2 = 1.0 / (scale * scale * shape.a * shape.a);
  *ib2 = 1.0 / (scale * scale * shape.b * shape.b);
}

// The shape of every image, and the pixels it reaches: its ellipse's
// extents (grown by 30%, as the fit may) plus the reach of the blurred edge.
std::vector<Shape> MakeShapes(const std::vector<BlendImage>& images,
                              const DeblendOptions& options) {
  std::vector<Shape> shapes(images.size());
  const double reach = options.margin_px + 3 * options.initial_blur_px;
  for (size_t k = 0; k < images.size(); ++k) {
    const BlendImage& im = images[k];
    Shape& s = shapes[k];
    if (im.kind == BlendImage::Kind::kCorner) {
      // Its reach is the whole window (the caller keeps only corners that
      // reach it, with normals).
      s.corner = true;
      CornerNormals(im, &s.n0, &s.n1);
      s.x0 = s.y0 = std::numeric_limits<int>::min();
      s.x1 = s.y1 = std::numeric_limits<int>::max();
      continue;
    }
    s.minor_dir = im.minor_dir.norm() > 1e-9
                      ? Eigen::Vector2d(im.minor_dir.normalized())
                      : Eigen::Vector2d(0, 1);
    s.major_dir = Eigen::Vector2d(-s.minor_dir.y(), s.minor_dir.x());
    s.a = std::max(0.5, 0.5 * im.major_px);
    s.b = std::max(0.5, 0.5 * im.minor_px);
    double hx, hy;
    HalfExtents(im, 1.3, &hx, &hy);
    hx += reach;
    hy += reach;
    s.x0 = static_cast<int>(std::floor(im.uv.x() - hx));
    s.x1 = static_cast<int>(std::ceil(im.uv.x() + hx));
    s.y0 = static_cast<int>(std::floor(im.uv.y() - hy));
    s.y1 = static_cast<int>(std::ceil(im.uv.y() + hy));
  }
  return shapes;
}

// Pixels of the fit, inclusive.
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
};

// How many pixels' worth of a corner (apex at `apex`, blur sigma) the box
// holds.
double CornerCoverage(const Shape& shape, const Eigen::Vector2d& apex,
                      const PixelBox& box, double sigma) {
  const EdgeTables& edges = Edges();
  double sum = 0;
  for (int y = box.y0; y <= box.y1; ++y) {
    for (int x = box.x0; x <= box.x1; ++x)
      sum += Corner(shape, edges, 1.0 / sigma, apex.x(), apex.y(), x, y).c;
  }
  return sum;
}

// A corner is worth fitting where it covers a pixel's worth of the box
// somewhere on its search segment.
constexpr double kMinCornerCoverage = 1.0;
constexpr double kCornerSearchStepPx = 0.5;

// At most this many (a search is a few pixels; a projection near the
// camera's plane must not make it endless).
constexpr int kMaxCornerSearchSteps = 200;

int CornerSearchSteps(const BlendImage& im) {
  const double steps = std::ceil(im.search.norm() / kCornerSearchStepPx);
  return std::isfinite(steps)
             ? static_cast<int>(std::min<double>(steps, kMaxCornerSearchSteps))
             : 0;
}
Eigen::Vector2d CornerSearchPoint(const BlendImage& im, int i) {
  const int steps = CornerSearchSteps(im);
  return steps == 0 ? im.uv : Eigen::Vector2d(im.uv + (double(i) / steps) * im.search);
}

bool CornerReaches(const BlendImage& im, const PixelBox& box, double sigma) {
  Shape shape;
  if (!CornerNormals(im, &shape.n0, &shape.n1)) return false;
  for (int i = 0; i <= CornerSearchSteps(im); ++i) {
    if (CornerCoverage(shape, CornerSearchPoint(im, i), box, sigma) >=
        kMinCornerCoverage)
      return true;
  }
  return false;
}

// The sum-of-discs model over a box of pixels and its least-squares
// objective. Parameters theta: u_k, v_k, A_k for every image k, then B,
// sigma_e, c.
template <typename Pixel>
class BlendModel {
 public:
  BlendModel(const Pixel* pixels, int width, int max_value, const PixelBox& box,
             std::vector<Shape> shapes)
      : pixels_(pixels),
        width_(width),
        max_value_(max_value),
        box_(box),
        shapes_(std::move(shapes)),
        K_(static_cast<int>(shapes_.size())),
        P_(3 * K_ + 3),
        iB_(3 * K_),
        iS_(3 * K_ + 1),
        iC_(3 * K_ + 2),
        nz_index_(P_),
        nz_value_(P_),
        ia2_(K_),
        ib2_(K_) {}

  int num_images() const { return K_; }
  const Shape& shape(int k) const { return shapes_[k]; }
  const PixelBox& box() const { return box_; }
  int num_params() const { return P_; }
  int iB() const { return iB_; }
  int iS() const { return iS_; }
  int iC() const { return iC_; }

  // Amplitudes and background of *theta (its centres, blur and scale set)
  // by linear least squares at its geometry, amplitudes kept non-negative.
  // False when singular.
  bool SolveLinear(Eigen::VectorXd* theta) const;

  // The weak prior on every centre about th0's (weight: noise over
  // centre_prior_px, in the pixels' units).
  void SetCentrePrior(const Eigen::VectorXd& th0, double weight) {
    th0_ = th0;
    prior_weight_ = weight;
  }
  // chi2 (of Evaluate at th) without the prior's part.
  double WithoutPrior(double chi2, const Eigen::VectorXd& th) const;

  // chi^2 of the pixels plus the prior at th, the pixels counted in
  // *n_pixels; with `jacobian`, J^T J (lower triangle) and J^T r too.
  double Evaluate(const Eigen::VectorXd& th, bool jacobian, int* n_pixels,
                  Eigen::MatrixXd& JtJ, Eigen::VectorXd& Jtr);

  // The highest pixel of every image's model at theta, over B.
  std::vector<double> Peaks(const Eigen::VectorXd& theta) const;

 private:
  // f(x, y, value) for every unsaturated pixel of the box.
  template <typename F>
  void ForPixels(F&& f) const {
    for (int y = box_.y0; y <= box_.y1; ++y) {
      const Pixel* row = pixels_ + static_cast<size_t>(y) * width_;
      for (int x = box_.x0; x <= box_.x1; ++x) {
        if (row[x] >= max_value_) continue;
        f(x, y, static_cast<double>(row[x]));
      }
    }
  }

  const Pixel* pixels_;
  int width_, max_value_;
  PixelBox box_;
  std::vector<Shape> shapes_;
  int K_, P_, iB_, iS_, iC_;
  Eigen::VectorXd th0_;
  double prior_weight_ = 0;
  // A pixel's Jacobian row is sparse (the images that reach it, and the
  // shared B, sigma_e, c): kept as index/value pairs.
  std::vector<int> nz_index_;
  std::vector<double> nz_value_;
  std::vector<double> ia2_, ib2_;
};

template <typename Pixel>
bool BlendModel<Pixel>::SolveLinear(Eigen::VectorXd* theta_out) const {
  const EdgeTables& edges = Edges();
  Eigen::VectorXd& theta = *theta_out;
  const int K = K_;
  Eigen::MatrixXd AtA = Eigen::MatrixXd::Zero(K + 1, K + 1);
  Eigen::VectorXd Atb = Eigen::VectorXd::Zero(K + 1);
  Eigen::VectorXd row(K + 1);
  ForPixels([&](int x, int y, double obs) {
    for (int k = 0; k < K; ++k) {
      double c = 0, d = 0;
      if (shapes_[k].corner) {
        c = Corner(shapes_[k], edges, 1.0 / theta(iS_), theta(3 * k), theta(3 * k + 1),
                   x, y)
                .c;
      } else if (x >= shapes_[k].x0 && x <= shapes_[k].x1 && y >= shapes_[k].y0 &&
                 y <= shapes_[k].y1) {
        double ia2, ib2;
        AxesTerms(shapes_[k], 1.0, &ia2, &ib2);
        const EdgeTerm e =
            Edge(shapes_[k], ia2, ib2, 1.0, theta(3 * k), theta(3 * k + 1), x, y);
        edges.Eval(BlurredDistance(e, theta(iS_)) / theta(iS_), &c, &d);
      }
      row(k) = c;
    }
    row(K) = 1;
    AtA += row * row.transpose();
    Atb += row * obs;
  });
  const Eigen::VectorXd sol = AtA.ldlt().solve(Atb);
  if (!sol.allFinite()) return false;
  for (int k = 0; k < K; ++k) theta(3 * k + 2) = std::max(0.0, sol(k));
  theta(iB_) = sol(K);
  return true;
}

template <typename Pixel>
double BlendModel<Pixel>::WithoutPrior(double chi2, const Eigen::VectorXd& th) const {
  if (prior_weight_ <= 0) return chi2;
  for (int k = 0; k < K_; ++k) {
    chi2 -= std::pow(prior_weight_ * (th0_(3 * k) - th(3 * k)), 2) +
            std::pow(prior_weight_ * (th0_(3 * k + 1) - th(3 * k + 1)), 2);
  }
  return chi2;
}

template <typename Pixel>
double BlendModel<Pixel>::Evaluate(const Eigen::VectorXd& th, bool jacobian,
                                   int* n_pixels, Eigen::MatrixXd& JtJ,
                                   Eigen::VectorXd& Jtr) {
  const EdgeTables& edges = Edges();
  const int K = K_;
  double chi2 = 0;
  int n = 0;
  if (jacobian) {
    JtJ.setZero();
    Jtr.setZero();
  }
  const double sigma = th(iS_), scale = th(iC_);
  const double inv_sigma = 1.0 / sigma, inv_scale = 1.0 / scale;
  for (int k = 0; k < K; ++k) AxesTerms(shapes_[k], scale, &ia2_[k], &ib2_[k]);
  ForPixels([&](int x, int y, double obs) {
    double model = th(iB_);
    int nz = 0;
    double d_sigma = 0, d_scale = 0;
    for (int k = 0; k < K; ++k) {
      const Shape& s = shapes_[k];
      if (s.corner) {
        const CornerTerm t =
            Corner(s, edges, inv_sigma, th(3 * k), th(3 * k + 1), x, y);
        if (t.c == 0 && t.p0 * t.c1 == 0 && t.c0 * t.p1 == 0) continue;
        const double A = th(3 * k + 2);
        model += A * t.c;
        if (jacobian) {
          const double g0 = A * t.p0 * t.c1 * inv_sigma;
          const double g1 = A * t.c0 * t.p1 * inv_sigma;
          nz_index_[nz] = 3 * k;
          nz_value_[nz++] = -(g0 * s.n0.x() + g1 * s.n1.x());
          nz_index_[nz] = 3 * k + 1;
          nz_value_[nz++] = -(g0 * s.n0.y() + g1 * s.n1.y());
          nz_index_[nz] = 3 * k + 2;
          nz_value_[nz++] = t.c;
          d_sigma += -(g0 * t.d0 + g1 * t.d1) * inv_sigma;
        }
        continue;
      }
      if (x < s.x0 || x > s.x1 || y < s.y0 || y > s.y1) continue;
      const EdgeTerm e =
          Edge(s, ia2_[k], ib2_[k], inv_scale, th(3 * k), th(3 * k + 1), x, y);
      const double shift = BlurShift(e, sigma);
      const double s_blur = e.s - shift;
      double c = 0, d = 0;
      edges.Eval(s_blur * inv_sigma, &c, &d);
      if (c == 0 && d == 0) continue;
      const double A = th(3 * k + 2);
      model += A * c;
      if (jacobian) {
        const double slope = A * d * inv_sigma;
        nz_index_[nz] = 3 * k;
        nz_value_[nz++] = slope * e.nx;
        nz_index_[nz] = 3 * k + 1;
        nz_value_[nz++] = slope * e.ny;
        nz_index_[nz] = 3 * k + 2;
        nz_value_[nz++] = c;
        // d shift / d sigma = 2 shift / sigma; kappa goes as 1 / c.
        d_sigma += -slope * (s_blur * inv_sigma + 2 * shift * inv_sigma);
        d_scale += slope * (e.ds_dscale + shift * inv_scale);
      }
    }
    const double r = obs - model;
    chi2 += r * r;
    ++n;
    if (jacobian) {
      nz_index_[nz] = iB_;
      nz_value_[nz++] = 1;
      if (d_sigma != 0 || d_scale != 0) {
        nz_index_[nz] = iS_;
        nz_value_[nz++] = d_sigma;
        nz_index_[nz] = iC_;
        nz_value_[nz++] = d_scale;
      }
      for (int a = 0; a < nz; ++a) {
        const int ia = nz_index_[a];
        const double va = nz_value_[a];
        Jtr(ia) += va * r;
        for (int b = 0; b <= a; ++b) JtJ(ia, nz_index_[b]) += va * nz_value_[b];
      }
    }
  });
  // The centres' prior, in the pixels' units.
  for (int k = 0; k < K && prior_weight_ > 0; ++k) {
    for (int i = 0; i < 2; ++i) {
      const int ip = 3 * k + i;
      const double r = prior_weight_ * (th0_(ip) - th(ip));
      chi2 += r * r;
      if (jacobian) {
        JtJ(ip, ip) += prior_weight_ * prior_weight_;
        Jtr(ip) += prior_weight_ * r;
      }
    }
  }
  *n_pixels = n;
  return chi2;
}

template <typename Pixel>
std::vector<double> BlendModel<Pixel>::Peaks(const Eigen::VectorXd& theta) const {
  const EdgeTables& edges = Edges();
  std::vector<double> peak(K_, 0.0);
  ForPixels([&](int x, int y, double) {
    for (int k = 0; k < K_; ++k) {
      const Shape& s = shapes_[k];
      if (s.corner) {
        peak[k] = std::max(
            peak[k], theta(3 * k + 2) * Corner(s, edges, 1.0 / theta(iS_), theta(3 * k),
                                               theta(3 * k + 1), x, y)
                                            .c);
        continue;
      }
      if (x < s.x0 || x > s.x1 || y < s.y0 || y > s.y1) continue;
      double a2, b2;
      AxesTerms(s, theta(iC_), &a2, &b2);
      const EdgeTerm e =
          Edge(s, a2, b2, 1.0 / theta(iC_), theta(3 * k), theta(3 * k + 1), x, y);
      double c = 0, d = 0;
      edges.Eval(BlurredDistance(e, theta(iS_)) / theta(iS_), &c, &d);
      peak[k] = std::max(peak[k], theta(3 * k + 2) * c);
    }
  });
  return peak;
}

// Levenberg-Marquardt from *theta, whose chi2, pixel count and Jacobian
// products come in evaluated; each trial step is evaluated with its
// Jacobian, which is kept when the step is taken. Returns the iterations
// done, or -1 when a step is not finite.
template <typename Pixel>
int MinimiseLM(BlendModel<Pixel>& model, int max_iterations, Eigen::VectorXd* theta,
               double* chi2, int* n, Eigen::MatrixXd& JtJ, Eigen::VectorXd& Jtr) {
  const int P = model.num_params(), K = model.num_images();
  Eigen::MatrixXd JtJ_trial(P, P);
  Eigen::VectorXd Jtr_trial(P);
  double lambda = 1e-3;
  int iter = 0;
  Eigen::MatrixXd H(P, P), H0(P, P);
  for (; iter < max_iterations; ++iter) {
    H0 = JtJ.selfadjointView<Eigen::Lower>();
    bool improved = false;
    Eigen::VectorXd delta;
    const double previous = *chi2;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      H = H0;
      for (int i = 0; i < P; ++i) H(i, i) += lambda * std::max(H0(i, i), 1e-9);
      delta = H.ldlt().solve(Jtr);
      if (!delta.allFinite()) return -1;
      Eigen::VectorXd trial = *theta + delta;
      trial(model.iS()) = std::clamp(trial(model.iS()), 0.2, 4.0);
      trial(model.iC()) = std::clamp(trial(model.iC()), 0.5, 2.0);
      for (int k = 0; k < K; ++k) trial(3 * k + 2) = std::max(0.0, trial(3 * k + 2));
      int m = 0;
      const double c2 = model.Evaluate(trial, true, &m, JtJ_trial, Jtr_trial);
      if (c2 < *chi2) {
        *theta = trial;
        *chi2 = c2;
        *n = m;
        JtJ.swap(JtJ_trial);
        Jtr.swap(Jtr_trial);
        lambda = std::max(1e-7, lambda * 0.2);
        improved = true;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
    double moved = 0;
    for (int k = 0; k < K; ++k) moved = std::max(moved, delta.segment<2>(3 * k).norm());
    if (moved < 1e-3 && previous - *chi2 < 1e-4 * previous) break;
  }
  return iter;
}

// The window's pixels, clipped to the image; empty (x1 < x0) when there
// are none.
PixelBox ClipWindow(const Window& window, int width, int height) {
  PixelBox box;
  box.x0 = std::max(0, static_cast<int>(std::floor(window.x0)));
  box.y0 = std::max(0, static_cast<int>(std::floor(window.y0)));
  box.x1 = std::min(width - 1, static_cast<int>(std::ceil(window.x1)));
  box.y1 = std::min(height - 1, static_cast<int>(std::ceil(window.y1)));
  return box;
}

template <typename Pixel>
DeblendResult Fit(const Pixel* pixels, int width, int height, int max_value,
                  const std::vector<BlendImage>& images, double background,
                  double noise, const DeblendOptions& options) {
  DeblendResult result;
  const int K = static_cast<int>(images.size());
  if (K == 0) return result;
  const Window window = FitWindow(images, options);
  if (window.x1 < window.x0) return result;  // context images only
  const PixelBox box = ClipWindow(window, width, height);
  if (box.x1 < box.x0 || box.y1 < box.y0) return result;
  if ((box.x1 - box.x0 + 1) * (box.y1 - box.y0 + 1) > options.max_pixels) return result;
  BlendModel<Pixel> model(pixels, width, max_value, box, MakeShapes(images, options));
  const int P = model.num_params();

  Eigen::VectorXd theta(P);
  for (int k = 0; k < K; ++k) {
    theta(3 * k) = images[k].uv.x();
    theta(3 * k + 1) = images[k].uv.y();
    theta(3 * k + 2) = 0;
  }
  theta(model.iB()) = background;
  theta(model.iS()) = options.initial_blur_px;
  theta(model.iC()) = 1.0;
  // Amplitudes and background first: linear at the starting geometry.
  if (!model.SolveLinear(&theta)) return result;
  // Corners whose apex is sought: each in turn, where the linear fit is best.
  Eigen::MatrixXd JtJ(P, P);
  Eigen::VectorXd Jtr(P);
  for (int k = 0; k < K; ++k) {
    const BlendImage& im = images[k];
    if (im.kind != BlendImage::Kind::kCorner || CornerSearchSteps(im) == 0) continue;
    double best = std::numeric_limits<double>::infinity();
    Eigen::VectorXd best_theta = theta;
    for (int i = 0; i <= CornerSearchSteps(im); ++i) {
      const Eigen::Vector2d apex = CornerSearchPoint(im, i);
      if (CornerCoverage(model.shape(k), apex, model.box(), options.initial_blur_px) <
          kMinCornerCoverage)
        continue;
      Eigen::VectorXd trial = theta;
      trial(3 * k) = apex.x();
      trial(3 * k + 1) = apex.y();
      if (!model.SolveLinear(&trial)) continue;
      int m = 0;
      const double c2 = model.Evaluate(trial, false, &m, JtJ, Jtr);
      if (c2 < best) {
        best = c2;
        best_theta = trial;
      }
    }
    theta = best_theta;
  }
  model.SetCentrePrior(theta, options.centre_prior_px > 0
                                  ? std::max(noise, 1e-3) / options.centre_prior_px
                                  : 0.0);

  int n = 0;
  double chi2 = model.Evaluate(theta, true, &n, JtJ, Jtr);
  if (n <= P) return result;
  const int iterations =
      MinimiseLM(model, options.max_iterations, &theta, &chi2, &n, JtJ, Jtr);
  if (iterations < 0) return result;

  result.iterations = iterations;
  result.pixels = n;
  // The pixels' part of the objective, without the centres' prior.
  chi2 = std::max(0.0, model.WithoutPrior(chi2, theta));
  result.rms = std::sqrt(chi2 / n);
  result.noise = noise;
  // Covariance: (J^T J)^-1 times the residual variance (or the noise
  // model's, whichever is larger: residuals of a wrong model are not noise).
  const Eigen::MatrixXd H = JtJ.selfadjointView<Eigen::Lower>();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(H);
  if (!lu.isInvertible()) return result;
  const Eigen::MatrixXd cov = lu.inverse();
  const double s2 = std::max(chi2 / std::max(1, n - P), noise * noise);
  result.uv.resize(K);
  result.sigma_px.resize(K);
  result.amplitude.resize(K);
  for (int k = 0; k < K; ++k) {
    result.uv[k] = Eigen::Vector2d(theta(3 * k), theta(3 * k + 1));
    const Eigen::Matrix2d c = s2 * cov.block<2, 2>(3 * k, 3 * k);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
    result.sigma_px[k] = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
    result.amplitude[k] = theta(3 * k + 2);
  }
  result.peak = model.Peaks(theta);
  result.background = theta(model.iB());
  result.blur_px = theta(model.iS());
  result.scale = theta(model.iC());
  result.ok = theta.allFinite();
  return result;
}

}  // namespace

DeblendResult DeblendImages(const Image& image, const std::vector<BlendImage>& images,
                            double background, double noise,
                            const DeblendOptions& options) {
  if (image.empty()) return DeblendResult();
  // Context images whose ellipse does not reach into the window of the
  // others (only a blurred tail would) are left out: nothing there could
  // measure them.
  // Corners are kept where they cover some of the window.
  const Window w = FitWindow(images, options);
  const PixelBox box =
      w.x1 >= w.x0 ? ClipWindow(w, image.width, image.height) : PixelBox();
  std::vector<int> kept;
  for (size_t k = 0; k < images.size(); ++k) {
    const BlendImage& im = images[k];
    if (im.kind == BlendImage::Kind::kCorner) {
      if (w.x1 >= w.x0 && CornerReaches(im, box, options.initial_blur_px))
        kept.push_back(static_cast<int>(k));
      continue;
    }
    double hx = 0, hy = 0;
    if (im.context) HalfExtents(im, 1.0, &hx, &hy);
    if (!im.context || (im.uv.x() + hx >= w.x0 && im.uv.x() - hx <= w.x1 &&
                        im.uv.y() + hy >= w.y0 && im.uv.y() - hy <= w.y1)) {
      kept.push_back(static_cast<int>(k));
    }
  }
  std::vector<BlendImage> subset;
  for (int k : kept) subset.push_back(images[k]);
  DeblendResult fit = image.bits == 16
                          ? Fit(image.data16.data(), image.width, image.height,
                                image.MaxValue(), subset, background, noise, options)
                          : Fit(image.data8.data(), image.width, image.height,
                                image.MaxValue(), subset, background, noise, options);
  if (!fit.ok || kept.size() == images.size()) return fit;
  // Back to the caller's order; a left-out image keeps its place, unmeasured.
  DeblendResult result = fit;
  const size_t K = images.size();
  result.uv.assign(K, Eigen::Vector2d::Zero());
  result.sigma_px.assign(K, std::numeric_limits<double>::infinity());
  result.amplitude.assign(K, 0.0);
  result.peak.assign(K, 0.0);
  for (size_t k = 0; k < K; ++k) result.uv[k] = images[k].uv;
  for (size_t i = 0; i < kept.size(); ++i) {
    result.uv[kept[i]] = fit.uv[i];
    result.sigma_px[kept[i]] = fit.sigma_px[i];
    result.amplitude[kept[i]] = fit.amplitude[i];
    result.peak[kept[i]] = fit.peak[i];
  }
  return result;
}

}  // namespace retrotrack
