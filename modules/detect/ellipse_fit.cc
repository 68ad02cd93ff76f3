#include "modules/detect/ellipse_fit.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "modules/detect/edge_model.h"

namespace retrotrack {
namespace detect_internal {

namespace {

// The disc's geometry at the current parameters.
struct DiscShape {
  double u, v;      // centre
  double ca, sa;    // cos and sin of the major axis' angle
  double ia2, ib2;  // 1 / (k r1)^2, 1 / (k r2)^2
  double sigma_e;   // edge blur
};

// Amplitude A and offset B by linear least squares at the starting shape
// (the model is linear in them). False when they are undetermined or A is
// not positive.
template <typename Pixel>
bool LinearAmplitude(const Pixels<Pixel>& image, const Window& window,
                     const uint8_t* mask, bool any_other, const Plane& plane,
                     const DiscShape& d, double* A, double* B) {
  const EdgeTables& edges = Edges();
  const int ww = window.width();
  double s11 = 0, s12 = 0, s22 = 0, t1 = 0, t2 = 0;
  for (int y = window.y0; y <= window.y1; ++y) {
    const Pixel* row = image.Row(y);
    for (int x = window.x0; x <= window.x1; ++x) {
      if (any_other && mask[static_cast<size_t>(y - window.y0) * ww + (x - window.x0)])
        continue;
      if (row[x] >= image.max_value) continue;
      const double dx = x - d.u, dy = y - d.v;
      const double p = d.ca * dx + d.sa * dy, q = -d.sa * dx + d.ca * dy;
      const double rho2 = p * p * d.ia2 + q * q * d.ib2;
      const double gn =
          2 * std::sqrt(p * p * d.ia2 * d.ia2 + q * q * d.ib2 * d.ib2) + 1e-12;
      double c, dc;
      edges.Eval((1 - rho2) / gn / d.sigma_e, &c, &dc);
      const double obs =
          row[x] - (plane.a + plane.b * (x - plane.xc) + plane.c * (y - plane.yc));
      s11 += c * c;
      s12 += c;
      s22 += 1;
      t1 += c * obs;
      t2 += obs;
    }
  }
  const double det = s11 * s22 - s12 * s12;
  if (!(det > 0)) return false;
  *A = (t1 * s22 - s12 * t2) / det;
  *B = (s11 * t2 - s12 * t1) / det;
  return *A > 0;
}

}  // namespace

template <typename Pixel>
EllipseFit FitBlurredEllipse(const Pixels<Pixel>& image, const Window& window,
                             const uint8_t* mask, bool any_other, double u0, double v0,
                             double semi1, double semi2, double angle,
                             const Plane& plane, double noise) {
  const EdgeTables& edges = Edges();
  EllipseFit fit;
  const int wx0 = window.x0, wy0 = window.y0, wx1 = window.x1, wy1 = window.y1;
  const int ww = window.width();
  double u = u0, v = v0;
  double k = 1.0;
  double sigma_e = 0.8;
  // Semi-axes of the disc itself: the moments include the blur.
  const double r1 = std::sqrt(std::max(0.25, semi1 * semi1 - 4 * sigma_e * sigma_e));
  const double r2 = std::sqrt(std::max(0.25, semi2 * semi2 - 4 * sigma_e * sigma_e));
  const double ca = std::cos(angle), sa = std::sin(angle);
  double A = 0, B = 0;  // B: offset over the plane
  {
    const DiscShape start{
        u, v, ca, sa, 1 / (k * k * r1 * r1), 1 / (k * k * r2 * r2), sigma_e};
    if (!LinearAmplitude(image, window, mask, any_other, plane, start, &A, &B)) {
      return fit;
    }
  }
  Eigen::Matrix<double, 6, 6> H;
  Eigen::Matrix<double, 6, 1> g;
  double chi2 = 0;
  int n_used = 0;
  for (int iter = 0; iter < 8; ++iter) {
    H.setZero();
    g.setZero();
    chi2 = 0;
    n_used = 0;
    const double ia2 = 1 / (k * k * r1 * r1), ib2 = 1 / (k * k * r2 * r2);
    for (int y = wy0; y <= wy1; ++y) {
      const Pixel* row = image.Row(y);
      for (int x = wx0; x <= wx1; ++x) {
        if (any_other && mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)]) continue;
        if (row[x] >= image.max_value) continue;
        const double dx = x - u, dy = y - v;
        const double p = ca * dx + sa * dy, q = -sa * dx + ca * dy;
        const double gp = 2 * p * ia2, gq = 2 * q * ib2;  // grad rho^2 in (p, q)
        const double rho2 = p * p * ia2 + q * q * ib2;
        const double gn = std::sqrt(gp * gp + gq * gq) + 1e-12;
        const double dist = (1 - rho2) / gn;
        const double z = dist / sigma_e;
        double c, d;
        edges.Eval(z, &c, &d);
        const double obs =
            row[x] - (plane.a + plane.b * (x - plane.xc) + plane.c * (y - plane.yc));
        const double model = B + A * c;
        const double r = obs - model;
        // Jacobian: centre moves the rim (d dist / d centre = unit normal),
        // k scales it (d dist / d k ~ 2 rho^2 / (k |grad|)), sigma_e widens it.
        const double slope = A * d / sigma_e;
        const double nx = (ca * gp - sa * gq) / gn, ny = (sa * gp + ca * gq) / gn;
        double J[6];
        J[0] = slope * nx;
        J[1] = slope * ny;
        J[2] = c;
        J[3] = 1.0;
        J[4] = slope * 2 * rho2 / (k * gn);
        J[5] = -slope * z;
        for (int a = 0; a < 6; ++a) {
          g[a] += J[a] * r;
          for (int b = a; b < 6; ++b) H(a, b) += J[a] * J[b];
        }
        chi2 += r * r;
        ++n_used;
      }
    }
    if (n_used < 12) return fit;
    for (int a = 0; a < 6; ++a) {
      for (int b = 0; b < a; ++b) H(a, b) = H(b, a);
    }
    // Levenberg damping keeps k and sigma_e sane on small targets.
    Eigen::Matrix<double, 6, 6> Hd = H;
    for (int a = 0; a < 6; ++a) Hd(a, a) *= 1.0 + 1e-3;
    const Eigen::Matrix<double, 6, 1> step = Hd.ldlt().solve(g);
    if (!step.allFinite()) return fit;
    u += std::clamp(step[0], -0.5, 0.5);
    v += std::clamp(step[1], -0.5, 0.5);
    A += step[2];
    B += step[3];
    k = std::clamp(k + std::clamp(step[4], -0.2, 0.2), 0.5, 2.0);
    sigma_e = std::clamp(sigma_e + std::clamp(step[5], -0.3, 0.3), 0.3, 4.0);
    if (std::abs(step[0]) < 1e-4 && std::abs(step[1]) < 1e-4 && iter >= 2) break;
  }
  if (!(A > 0) || std::hypot(u - u0, v - v0) > 1.0) return fit;
  // Covariance from the noise model, scaled up by the fit's own chi^2 when
  // the residuals are larger (shot noise, model mismatch).
  const Eigen::Matrix<double, 6, 6> cov = H.inverse();
  const double scale = std::max(noise * noise, chi2 / std::max(1, n_used - 6));
  fit.u = u;
  fit.v = v;
  fit.sigma_u = std::sqrt(std::max(0.0, cov(0, 0) * scale));
  fit.sigma_v = std::sqrt(std::max(0.0, cov(1, 1) * scale));
  fit.edge_sigma = sigma_e;
  fit.amplitude = A;
  fit.ok = std::isfinite(fit.sigma_u) && std::isfinite(fit.sigma_v);
  return fit;
}

template EllipseFit FitBlurredEllipse(const Pixels<uint8_t>&, const Window&,
                                      const uint8_t*, bool, double, double, double,
                                      double, double, const Plane&, double);
template EllipseFit FitBlurredEllipse(const Pixels<uint16_t>&, const Window&,
                                      const uint8_t*, bool, double, double, double,
                                      double, double, const Plane&, double);

}  // namespace detect_internal
}  // namespace retrotrack
