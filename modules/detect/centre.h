// Stage 3 of the detector, the centre: a grey-weighted centroid of
// background-subtracted intensities over a window grown from the component,
// the background being a plane fitted to the window's frame, iterated with a
// soft elliptical window re-centred on the estimate; the second moments give
// the ellipse and, with the noise model, the centre's 1-sigma.
#pragma once

#include <cstdint>

#include "modules/detect/detect_workspace.h"

namespace retrotrack {
namespace detect_internal {

// A component's measurement window: its box grown by kWindowMargin px,
// clipped to the image. Inclusive bounds.
struct Window {
  int x0, y0, x1, y1;
  int width() const { return x1 - x0 + 1; }
  int height() const { return y1 - y0 + 1; }
};

Window MeasurementWindow(const Component& comp, int width, int height);

// ws->other_mask (window-sized, row-major): 1 on the pixels of the other
// components (grown by one) inside the window, so a near neighbour does not
// pull the centre. Returns whether any pixel is marked.
bool MaskOtherComponents(const Window& window, int index, DetectWorkspace::Impl* ws);

// The local background a + b (x - xc) + c (y - yc), (xc, yc) the window's
// middle.
struct Plane {
  double a = 0, b = 0, c = 0;
  double xc = 0, yc = 0;
};

// Least-squares plane over the window's frame, leaving out masked pixels
// and bright ones (above background + 4 noise + 1: other targets, glints).
// The constant `background` when the frame has too few pixels.
template <typename Pixel>
Plane FitFramePlane(const Pixels<Pixel>& image, const Window& window,
                    const uint8_t* mask, double background, double noise);

// The windowed centroid and the moments about it.
struct Moments {
  double u = 0, v = 0;                  // centre
  double m00 = 0;                       // background-subtracted, windowed sum
  double mu20 = 0, mu02 = 0, mu11 = 0;  // central second moments
  double var_u = 0, var_v = 0;          // variance of the centre (noise model)
};

// Iterates the soft-windowed centroid from the component's own intensity
// centroid. `noise` is the read noise (DN), gain_e_per_dn the conversion
// gain for shot noise (0: unknown).
template <typename Pixel>
Moments WindowedCentroid(const Pixels<Pixel>& image, const DetectWorkspace::Impl& ws,
                         const Component& comp, const Window& window,
                         const uint8_t* mask, bool any_other, const Plane& plane,
                         double noise, double gain_e_per_dn);

// The ellipse of the second moments: eigenvalues l1 >= l2 (px^2) and the
// angle of the major axis (rad, from +u towards +v).
struct MomentEllipse {
  double l1 = 0, l2 = 0;
  double angle = 0;
};

MomentEllipse EllipseOfMoments(const Moments& m);

}  // namespace detect_internal
}  // namespace retrotrack
