#include "modules/detect/shape_tests.h"

#include <algorithm>
#include <cmath>

namespace retrotrack {
namespace detect_internal {

namespace {

// A hot pixel has dark neighbours; a faint small target does not.
template <typename Pixel>
RejectReason HotPixelOrTooSmall(const Pixels<Pixel>& image, const Component& comp,
                                double background, int peak) {
  double neighbours = 0;
  int n = 0;
  for (int y = comp.y0 - 1; y <= comp.y1 + 1; ++y) {
    for (int x = comp.x0 - 1; x <= comp.x1 + 1; ++x) {
      if (x < 0 || y < 0 || x >= image.width || y >= image.height) continue;
      if (x >= comp.x0 && x <= comp.x1 && y >= comp.y0 && y <= comp.y1) continue;
      neighbours += image.Row(y)[x];
      ++n;
    }
  }
  const double lift = n > 0 ? neighbours / n - background : 0;
  return lift < 0.12 * (peak - background) ? RejectReason::kHotPixel
                                           : RejectReason::kTooSmall;
}

}  // namespace

template <typename Pixel>
RejectReason RejectByFootprint(const Pixels<Pixel>& image, const Component& comp,
                               double background, int peak,
                               const DetectOptions& options) {
  if (comp.area <= 2) return HotPixelOrTooSmall(image, comp, background, peak);
  if (comp.area < options.min_area_px) return RejectReason::kTooSmall;
  if (comp.area > options.max_area_px) return RejectReason::kTooLarge;
  if (comp.x0 < options.border_px || comp.y0 < options.border_px ||
      comp.x1 >= image.width - options.border_px ||
      comp.y1 >= image.height - options.border_px) {
    return RejectReason::kBorder;
  }
  return RejectReason::kNone;
}

RejectReason RejectByShape(const Blob& blob, double contrast, double aspect,
                           double fill, const DetectOptions& options) {
  // Small and faint: a noise cluster or a target at the film's limit; the
  // latter still rises 7 sigma above the background.
  if (!(contrast > 1.4 * options.threshold_sigma * blob.noise) &&
      blob.area_px < 3 * options.min_area_px) {
    return RejectReason::kLowContrast;
  }
  if (aspect < options.min_aspect) return RejectReason::kElongated;
  if (fill < options.min_fill) return RejectReason::kLowFill;
  return RejectReason::kNone;
}

// A single tilted disc has one maximum along its major axis; a merged pair
// two, with a saddle between them.
template <typename Pixel>
bool IsMergedPair(const Pixels<Pixel>& image, const Window& window, const uint8_t* mask,
                  bool any_other, const Plane& plane, const Blob& blob,
                  const DetectOptions& options, std::vector<double>* profile_buffer) {
  const int wx0 = window.x0, wy0 = window.y0, ww = window.width();
  const double u = blob.u, v = blob.v, noise = blob.noise;
  const double angle = blob.angle_deg * M_PI / 180;
  const double ca = std::cos(angle), sa = std::sin(angle);
  const int half_bins = static_cast<int>(std::ceil(0.5 * blob.major_px + 3));
  std::vector<double>& profile = *profile_buffer;
  profile.assign(2 * half_bins + 1, 0.0);
  for (int y = wy0; y <= window.y1; ++y) {
    const Pixel* row = image.Row(y);
    const uint8_t* mrow = mask + static_cast<size_t>(y - wy0) * ww;
    for (int x = wx0; x <= window.x1; ++x) {
      if (any_other && mrow[x - wx0]) continue;
      // Linear split between the two nearest bins: plain binning of a
      // rotated pixel grid puts a varying number of pixels in each bin and
      // fakes dips.
      const double t = (x - u) * ca + (y - v) * sa + half_bins;
      const int bin = static_cast<int>(std::floor(t));
      if (bin < 0 || bin + 1 >= static_cast<int>(profile.size())) continue;
      const double f = t - bin;
      const double value =
          row[x] - (plane.a + plane.b * (x - plane.xc) + plane.c * (y - plane.yc));
      profile[bin] += (1 - f) * value;
      profile[bin + 1] += f * value;
    }
  }
  const int n = static_cast<int>(profile.size());
  int best = 0;
  for (int k = 1; k < n; ++k) {
    if (profile[k] > profile[best]) best = k;
  }
  // The highest maximum on each side of the global one, beyond a dip.
  for (int dir : {-1, 1}) {
    double lowest = profile[best];
    for (int k = best + dir; k >= 0 && k < n; k += dir) {
      lowest = std::min(lowest, profile[k]);
      const bool local_max = (k - 1 < 0 || profile[k] >= profile[k - 1]) &&
                             (k + 1 >= n || profile[k] >= profile[k + 1]);
      if (local_max && profile[k] > 0.25 * profile[best] &&
          lowest < options.merged_dip * profile[k] &&
          profile[k] - lowest > 6 * noise * std::sqrt(2.0 * blob.minor_px + 1)) {
        return true;
      }
    }
  }
  return false;
}

double BlobQuality(double aspect, double fill, double snr) {
  return std::clamp(std::sqrt(std::min(1.0, aspect / 0.6)) * std::min(1.0, fill / 0.8) *
                        (1 - std::exp(-snr / 25.0)),
                    0.0, 1.0);
}

template RejectReason RejectByFootprint(const Pixels<uint8_t>&, const Component&,
                                        double, int, const DetectOptions&);
template RejectReason RejectByFootprint(const Pixels<uint16_t>&, const Component&,
                                        double, int, const DetectOptions&);
template bool IsMergedPair(const Pixels<uint8_t>&, const Window&, const uint8_t*, bool,
                           const Plane&, const Blob&, const DetectOptions&,
                           std::vector<double>*);
template bool IsMergedPair(const Pixels<uint16_t>&, const Window&, const uint8_t*, bool,
                           const Plane&, const Blob&, const DetectOptions&,
                           std::vector<double>*);

}  // namespace detect_internal
}  // namespace retrotrack
