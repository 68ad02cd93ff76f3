// The detector's optional model fit (DetectOptions::fit_model): a blurred
// elliptical disc fitted to a component's window,
//   mu(x) = B + A Phi(s(x) / sigma_e),  s = (1 - rho^2) / |grad rho^2|,
// rho^2 the ellipse's quadratic form about (u, v) with the axes of the
// moments scaled by k. s is the signed distance to the rim to first order,
// so the model is a disc whose edge is blurred by a Gaussian (PSF and pixel
// together). Parameters u, v, A, B, k, sigma_e by damped Gauss-Newton;
// saturated pixels and other components' pixels are left out. The
// information about the centre is at the edge, which a centroid weights no
// more than the flat top or the background; the fit weights it by the
// model's slope.
#pragma once

#include <cstdint>

#include "modules/detect/centre.h"
#include "modules/detect/detect_workspace.h"

namespace retrotrack {
namespace detect_internal {

struct EllipseFit {
  double u, v;  // centre
  double sigma_u, sigma_v;
  double edge_sigma;  // blur of the edge, px
  double amplitude;
  bool ok = false;
};

// Starts from the centroid (u0, v0), the moments' semi-axes semi1 >= semi2
// (px, blur included) with the major axis at `angle` (rad); B is an offset
// over `plane`. Not ok when the fit fails or moves the centre by more than
// 1 px.
template <typename Pixel>
EllipseFit FitBlurredEllipse(const Pixels<Pixel>& image, const Window& window,
                             const uint8_t* mask, bool any_other, double u0, double v0,
                             double semi1, double semi2, double angle,
                             const Plane& plane, double noise);

}  // namespace detect_internal
}  // namespace retrotrack
