#include "modules/detect/centre.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace retrotrack {
namespace detect_internal {

namespace {

constexpr int kWindowMargin = 3;  // px around a component for its centre
constexpr int kCentroidIterations = 5;
// Centroid window: the moment ellipse grown by kWindowInnerPx, then a smooth
// taper of kWindowTaperPx. Chosen on renders with truth (bench detect): a
// wider window adds background noise, a tighter one cuts the blurred edge.
constexpr double kWindowInnerPx = 0.25;
constexpr double kWindowTaperPx = 1.5;

// The component's own intensity centroid over the plane: where the
// windowed iteration starts.
template <typename Pixel>
void IntensityCentroid(const Pixels<Pixel>& image, const DetectWorkspace::Impl& ws,
                       const Component& comp, const Plane& plane, double* u,
                       double* v) {
  double sw = 0, su = 0, sv = 0;
  for (int k = 0; k < comp.n_runs; ++k) {
    const Run& r = ws.runs[ws.run_order[comp.first_run + k]];
    const Pixel* row = image.Row(r.y);
    for (int x = r.x0; x <= r.x1; ++x) {
      const double w =
          row[x] - (plane.a + plane.b * (x - plane.xc) + plane.c * (r.y - plane.yc));
      sw += w;
      su += w * x;
      sv += w * r.y;
    }
  }
  *u = su / sw;
  *v = sv / sw;
}

}  // namespace

Window MeasurementWindow(const Component& comp, int width, int height) {
  Window w;
  w.x0 = std::max(0, comp.x0 - kWindowMargin);
  w.y0 = std::max(0, comp.y0 - kWindowMargin);
  w.x1 = std::min(width - 1, comp.x1 + kWindowMargin);
  w.y1 = std::min(height - 1, comp.y1 + kWindowMargin);
  return w;
}

bool MaskOtherComponents(const Window& window, int index, DetectWorkspace::Impl* ws) {
  const int wx0 = window.x0, wy0 = window.y0, wx1 = window.x1, wy1 = window.y1;
  const int ww = window.width();
  auto& mask = ws->other_mask;
  mask.assign(static_cast<size_t>(ww) * window.height(), 0);
  bool any_other = false;
  const int gx0 = std::max(0, wx0 / kCellSize - 1),
            gx1 = std::min(ws->cells_x - 1, wx1 / kCellSize + 1);
  const int gy0 = std::max(0, wy0 / kCellSize - 1),
            gy1 = std::min(ws->cells_y - 1, wy1 / kCellSize + 1);
  for (int gy = gy0; gy <= gy1; ++gy) {
    for (int gx = gx0; gx <= gx1; ++gx) {
      for (int c = ws->grid_head[gy * ws->cells_x + gx]; c >= 0; c = ws->grid_next[c]) {
        if (c == index) continue;
        const Component& o = ws->components[c];
        if (o.x1 + 1 < wx0 || o.x0 - 1 > wx1 || o.y1 + 1 < wy0 || o.y0 - 1 > wy1)
          continue;
        for (int k = 0; k < o.n_runs; ++k) {
          const Run& r = ws->runs[ws->run_order[o.first_run + k]];
          for (int y = r.y - 1; y <= r.y + 1; ++y) {
            if (y < wy0 || y > wy1) continue;
            for (int x = std::max(wx0, r.x0 - 1); x <= std::min(wx1, r.x1 + 1); ++x) {
              mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)] = 1;
              any_other = true;
            }
          }
        }
      }
    }
  }
  return any_other;
}

template <typename Pixel>
Plane FitFramePlane(const Pixels<Pixel>& image, const Window& window,
                    const uint8_t* mask, double background, double noise) {
  const int wx0 = window.x0, wy0 = window.y0, wx1 = window.x1, wy1 = window.y1;
  const int ww = window.width();
  Plane plane;
  plane.xc = 0.5 * (wx0 + wx1);
  plane.yc = 0.5 * (wy0 + wy1);
  plane.a = background;
  double s1 = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, sv = 0, sxv = 0, syv = 0;
  const double limit = background + 4 * noise + 1;
  auto add = [&](int x, int y) {
    if (mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)]) return;
    const double v = image.Row(y)[x];
    if (v > limit) return;
    const double dx = x - plane.xc, dy = y - plane.yc;
    s1 += 1;
    sx += dx;
    sy += dy;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
    sv += v;
    sxv += dx * v;
    syv += dy * v;
  };
  for (int x = wx0; x <= wx1; ++x) {
    add(x, wy0);
    if (wy1 > wy0) add(x, wy1);
  }
  for (int y = wy0 + 1; y < wy1; ++y) {
    add(wx0, y);
    if (wx1 > wx0) add(wx1, y);
  }
  if (s1 >= 12) {
    Eigen::Matrix3d A;
    A << s1, sx, sy, sx, sxx, sxy, sy, sxy, syy;
    const Eigen::Vector3d rhs(sv, sxv, syv);
    const Eigen::Vector3d sol = A.ldlt().solve(rhs);
    if (sol.allFinite()) {
      plane.a = sol[0];
      plane.b = sol[1];
      plane.c = sol[2];
    }
  } else if (s1 >= 1) {
    plane.a = sv / s1;
  }
  return plane;
}

// The window starts as a circle around the component and becomes, after
// the first pass, the second-moment ellipse grown by kWindowInnerPx with a
// cosine taper of kWindowTaperPx: pixels outside the blurred disc add noise
// to the centroid and no information. Inside the ellipse the weight is 1,
// across the taper a smooth step to 0.
template <typename Pixel>
Moments WindowedCentroid(const Pixels<Pixel>& image, const DetectWorkspace::Impl& ws,
                         const Component& comp, const Window& window,
                         const uint8_t* mask, bool any_other, const Plane& plane,
                         double noise, double gain_e_per_dn) {
  const int wx0 = window.x0, wy0 = window.y0, wx1 = window.x1, wy1 = window.y1;
  const int ww = window.width();
  const double plane_a = plane.a, plane_b = plane.b, plane_c = plane.c;
  const double xc = plane.xc, yc = plane.yc;
  double u = 0, v = 0;
  IntensityCentroid(image, ws, comp, plane, &u, &v);
  const double half_extent =
      0.5 * std::max(comp.x1 - comp.x0 + 1, comp.y1 - comp.y0 + 1);
  double q11 = 1.0 / ((half_extent + 1) * (half_extent + 1)), q22 = q11, q12 = 0;
  double taper = 2.0 / (half_extent + 1);  // in units of the window "radius"
  double m00 = 0, mu20 = 0, mu02 = 0, mu11 = 0, var_u = 0, var_v = 0;
  const double noise_var = noise * noise;
  const double inv_gain = gain_e_per_dn > 0 ? 1.0 / gain_e_per_dn : 0.0;
  for (int iter = 0; iter < kCentroidIterations; ++iter) {
    double sw = 0, su = 0, sv = 0, s20 = 0, s02 = 0, s11 = 0, vu = 0, vv = 0;
    const double rho_out = 1 + taper;
    const double rho_out2 = rho_out * rho_out;
    // Only the rows and columns inside the outer ellipse are visited.
    const double q_det = q11 * q22 - q12 * q12;
    const double y_reach = rho_out * std::sqrt(q11 / q_det);
    const int ya = std::max(wy0, static_cast<int>(std::ceil(v - y_reach)));
    const int yb = std::min(wy1, static_cast<int>(std::floor(v + y_reach)));
    for (int y = ya; y <= yb; ++y) {
      const Pixel* row = image.Row(y);
      const uint8_t* mrow = mask + static_cast<size_t>(y - wy0) * ww;
      const double dy = y - v;
      const double plane_row = plane_a + plane_c * (y - yc);
      const double disc_x = q12 * q12 * dy * dy - q11 * (q22 * dy * dy - rho_out2);
      if (disc_x <= 0) continue;
      const double root = std::sqrt(disc_x);
      const int xa =
          std::max(wx0, static_cast<int>(std::ceil(u + (-q12 * dy - root) / q11)));
      const int xb =
          std::min(wx1, static_cast<int>(std::floor(u + (-q12 * dy + root) / q11)));
      for (int x = xa; x <= xb; ++x) {
        if (any_other && mrow[x - wx0]) continue;
        const double dx = x - u;
        const double rho2 = q11 * dx * dx + 2 * q12 * dx * dy + q22 * dy * dy;
        if (rho2 >= rho_out2) continue;
        double weight = 1.0;
        if (rho2 > 1.0) {
          const double rho = std::sqrt(rho2);
          // Smooth step from 1 to 0 across the taper (a cubic: the cosine
          // costs more and measures no better).
          const double t = (rho - 1) / taper;
          weight = 1 - t * t * (3 - 2 * t);
        }
        const double signal = row[x] - (plane_row + plane_b * (x - xc));
        const double w = weight * signal;
        sw += w;
        su += w * dx;
        sv += w * dy;
        s20 += w * dx * dx;
        s02 += w * dy * dy;
        s11 += w * dx * dy;
        // Noise of this pixel: read noise plus shot noise when the gain is
        // known.
        const double var = noise_var + (signal > 0 ? signal * inv_gain : 0.0);
        vu += weight * weight * dx * dx * var;
        vv += weight * weight * dy * dy * var;
      }
    }
    if (!(sw > 0)) break;
    const double du = su / sw, dv = sv / sw;
    u += du;
    v += dv;
    m00 = sw;
    mu20 = s20 / sw - du * du;
    mu02 = s02 / sw - dv * dv;
    mu11 = s11 / sw - du * dv;
    var_u = vu / (sw * sw);
    var_v = vv / (sw * sw);
    // Window from the moments: semi-axes 2 sqrt(eigenvalue) (the radius of a
    // uniform disc) plus the inner margin.
    const double tr = mu20 + mu02;
    const double disc =
        std::sqrt(std::max(0.0, 0.25 * (mu20 - mu02) * (mu20 - mu02) + mu11 * mu11));
    const double l1 = std::max(0.25, 0.5 * tr + disc),
                 l2 = std::max(0.25, 0.5 * tr - disc);
    const double a1 = 2 * std::sqrt(l1) + kWindowInnerPx,
                 a2 = 2 * std::sqrt(l2) + kWindowInnerPx;
    const double phi = 0.5 * std::atan2(2 * mu11, mu20 - mu02);
    const double c = std::cos(phi), s = std::sin(phi);
    // Q = R diag(1/a1^2, 1/a2^2) R^T.
    q11 = c * c / (a1 * a1) + s * s / (a2 * a2);
    q22 = s * s / (a1 * a1) + c * c / (a2 * a2);
    q12 = c * s * (1 / (a1 * a1) - 1 / (a2 * a2));
    taper = kWindowTaperPx / std::sqrt(a1 * a2);
    if (iter > 0 && std::abs(du) < 2e-4 && std::abs(dv) < 2e-4) break;
  }
  Moments m;
  m.u = u;
  m.v = v;
  m.m00 = m00;
  m.mu20 = mu20;
  m.mu02 = mu02;
  m.mu11 = mu11;
  m.var_u = var_u;
  m.var_v = var_v;
  return m;
}

MomentEllipse EllipseOfMoments(const Moments& m) {
  const double tr = m.mu20 + m.mu02;
  const double det_term = std::sqrt(
      std::max(0.0, 0.25 * (m.mu20 - m.mu02) * (m.mu20 - m.mu02) + m.mu11 * m.mu11));
  MomentEllipse e;
  e.l1 = std::max(0.0, 0.5 * tr + det_term);
  e.l2 = std::max(0.0, 0.5 * tr - det_term);
  e.angle = 0.5 * std::atan2(2 * m.mu11, m.mu20 - m.mu02);
  return e;
}

template Plane FitFramePlane(const Pixels<uint8_t>&, const Window&, const uint8_t*,
                             double, double);
template Plane FitFramePlane(const Pixels<uint16_t>&, const Window&, const uint8_t*,
                             double, double);
template Moments WindowedCentroid(const Pixels<uint8_t>&, const DetectWorkspace::Impl&,
                                  const Component&, const Window&, const uint8_t*, bool,
                                  const Plane&, double, double);
template Moments WindowedCentroid(const Pixels<uint16_t>&, const DetectWorkspace::Impl&,
                                  const Component&, const Window&, const uint8_t*, bool,
                                  const Plane&, double, double);

}  // namespace detect_internal
}  // namespace retrotrack
