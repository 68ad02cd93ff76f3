#include "modules/detect/detect.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "modules/core/check.h"
#include "modules/detect/background.h"
#include "modules/detect/centre.h"
#include "modules/detect/detect_workspace.h"
#include "modules/detect/ellipse_fit.h"
#include "modules/detect/label.h"
#include "modules/detect/shape_tests.h"

namespace retrotrack {

DetectWorkspace::DetectWorkspace() : impl_(new Impl) {}
DetectWorkspace::~DetectWorkspace() { delete impl_; }

const char* RejectReasonName(RejectReason reason) {
  // Indexed by the enum's values, in its order.
  static constexpr const char* kNames[] = {"ok",        "too_small", "too_large",
                                           "hot_pixel", "border",    "elongated",
                                           "low_fill",  "merged",    "low_contrast"};
  static_assert(sizeof(kNames) / sizeof(kNames[0]) ==
                    static_cast<size_t>(RejectReason::kLowContrast) + 1,
                "one name per RejectReason");
  const size_t i = static_cast<size_t>(reason);
  return i < sizeof(kNames) / sizeof(kNames[0]) ? kNames[i] : "unknown";
}

void DetectOptions::Check() const {
  CHECK_OPTION("DetectOptions", threshold_sigma, threshold_sigma > 0);
  CHECK_OPTION("DetectOptions", min_area_px, min_area_px >= 1);
  CHECK_OPTION("DetectOptions", max_area_px, max_area_px >= min_area_px);
  CHECK_OPTION("DetectOptions", min_aspect, min_aspect >= 0 && min_aspect < 1);
}

namespace detect_internal {
namespace {

// Measures component `index` into *blob: its footprint's tests, then the
// centre, the ellipse, the shape tests and (fit_model) the model fit.
template <typename Pixel>
void MeasureComponent(const Pixels<Pixel>& image, const DetectOptions& options,
                      DetectWorkspace::Impl* ws, int index, Blob* blob) {
  const Component& comp = ws->components[index];
  const int cell =
      (std::min(image.height - 1, (comp.y0 + comp.y1) / 2) / kCellSize) * ws->cells_x +
      std::min(image.width - 1, (comp.x0 + comp.x1) / 2) / kCellSize;
  const double cell_background = ws->cell_background[cell];
  const double noise = ws->cell_noise[cell];
  blob->background = cell_background;
  blob->noise = noise;
  blob->area_px = comp.area;

  // Peak and saturation from the component's own pixels.
  int peak = 0;
  for (int k = 0; k < comp.n_runs; ++k) {
    const Run& r = ws->runs[ws->run_order[comp.first_run + k]];
    const Pixel* row = image.Row(r.y);
    for (int x = r.x0; x <= r.x1; ++x) peak = std::max<int>(peak, row[x]);
  }
  blob->peak = peak;
  blob->saturated = peak >= image.max_value;
  blob->u = 0.5 * (comp.x0 + comp.x1);
  blob->v = 0.5 * (comp.y0 + comp.y1);
  blob->diameter_px = 2 * std::sqrt(comp.area / M_PI);
  blob->reject = RejectByFootprint(image, comp, cell_background, peak, options);
  if (blob->reject != RejectReason::kNone) return;

  const Window window = MeasurementWindow(comp, image.width, image.height);
  const bool any_other = MaskOtherComponents(window, index, ws);
  const uint8_t* mask = ws->other_mask.data();
  const Plane plane = FitFramePlane(image, window, mask, cell_background, noise);
  const Moments m = WindowedCentroid(image, *ws, comp, window, mask, any_other, plane,
                                     noise, options.gain_e_per_dn);
  blob->u = m.u;
  blob->v = m.v;
  blob->flux = m.m00;
  blob->sigma_px = std::sqrt(0.5 * (m.var_u + m.var_v));
  // Full axes 4 sqrt(eigenvalue): the diameter for a uniform disc.
  const MomentEllipse ellipse = EllipseOfMoments(m);
  blob->major_px = 4 * std::sqrt(ellipse.l1);
  blob->minor_px = 4 * std::sqrt(ellipse.l2);
  blob->angle_deg = ellipse.angle * 180 / M_PI;

  const double contrast = peak - cell_background;
  const double aspect = blob->major_px > 0 ? blob->minor_px / blob->major_px : 0;
  const double ellipse_area = M_PI / 4 * blob->major_px * blob->minor_px;
  const double fill = ellipse_area > 0 ? comp.area / ellipse_area : 0;
  blob->reject = RejectByShape(*blob, contrast, aspect, fill, options);
  if (blob->reject == RejectReason::kNone && aspect < 0.8 && blob->major_px > 4 &&
      IsMergedPair(image, window, mask, any_other, plane, *blob, options,
                   &ws->profile)) {
    blob->reject = RejectReason::kMerged;
  }
  if (blob->reject == RejectReason::kNone && options.fit_model) {
    const double semi1 = 2 * std::sqrt(ellipse.l1), semi2 = 2 * std::sqrt(ellipse.l2);
    const EllipseFit fit =
        FitBlurredEllipse(image, window, mask, any_other, m.u, m.v, semi1, semi2,
                          blob->angle_deg * M_PI / 180, plane, noise);
    if (fit.ok) {
      blob->u = fit.u;
      blob->v = fit.v;
      blob->sigma_px =
          std::sqrt(0.5 * (fit.sigma_u * fit.sigma_u + fit.sigma_v * fit.sigma_v));
    }
  }
  blob->quality = BlobQuality(aspect, fill, contrast / std::max(noise, 1e-6));
}

template <typename Pixel>
void DetectTyped(const Pixels<Pixel>& image, int bits, const DetectOptions& options,
                 DetectWorkspace::Impl* ws, std::vector<Blob>* blobs,
                 DetectStats* stats) {
  const double dn_scale = bits == 8 ? 1.0 : 256.0;
  EstimateBackground(image, 0.3 * dn_scale, ws);
  SetCellThresholds(options, dn_scale, ws);
  ScanImage(image, ws);
  BuildComponents(ws);
  IndexComponentsByCell(ws);

  DetectStats local;
  local.components = static_cast<int>(ws->components.size());
  for (size_t c = 0; c < ws->components.size(); ++c) {
    Blob blob;
    MeasureComponent(image, options, ws, static_cast<int>(c), &blob);
    local.rejected[static_cast<int>(blob.reject)] += blob.reject != RejectReason::kNone;
    if (blob.reject == RejectReason::kNone) {
      ++local.accepted;
      blobs->push_back(blob);
    } else if (options.keep_rejected) {
      blobs->push_back(blob);
    }
  }
  local.background = MedianOf(ws->cell_background, &ws->scratch);
  local.noise = MedianOf(ws->cell_noise, &ws->scratch);
  if (stats) *stats = local;
}

}  // namespace
}  // namespace detect_internal

void DetectBlobs(const Image& image, const DetectOptions& options,
                 DetectWorkspace* workspace, std::vector<Blob>* blobs,
                 DetectStats* stats) {
  blobs->clear();
  if (image.empty()) {
    if (stats) *stats = DetectStats();
    return;
  }
  using detect_internal::DetectTyped;
  using detect_internal::Pixels;
  if (image.bits == 8) {
    const Pixels<uint8_t> pixels{image.data8.data(), image.width, image.height,
                                 image.MaxValue()};
    DetectTyped(pixels, image.bits, options, workspace->impl(), blobs, stats);
  } else {
    const Pixels<uint16_t> pixels{image.data16.data(), image.width, image.height,
                                  image.MaxValue()};
    DetectTyped(pixels, image.bits, options, workspace->impl(), blobs, stats);
  }
}

}  // namespace retrotrack
