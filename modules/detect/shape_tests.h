// Stage 3 of the detector, the rejection tests, each with its reason: on
// the component's footprint before any measurement (hot pixel, too small,
// too large, cut by the border), then on the measured ellipse (low
// contrast, streak, ragged, merged pair).
#pragma once

#include <vector>

#include "modules/detect/blob.h"
#include "modules/detect/centre.h"
#include "modules/detect/detect.h"
#include "modules/detect/detect_workspace.h"

namespace retrotrack {
namespace detect_internal {

// kHotPixel, kTooSmall, kTooLarge or kBorder, or kNone when the component
// is worth measuring. `peak` is its highest pixel, `background` the cell's.
template <typename Pixel>
RejectReason RejectByFootprint(const Pixels<Pixel>& image, const Component& comp,
                               double background, int peak,
                               const DetectOptions& options);

// kLowContrast, kElongated or kLowFill from the measured blob (its ellipse,
// peak, area), or kNone. `contrast` is the peak over the cell's background.
RejectReason RejectByShape(const Blob& blob, double contrast, double aspect,
                           double fill, const DetectOptions& options);

// Whether the profile along the blob's major axis (background-subtracted,
// about its centre) has a second maximum beyond a dip below
// options.merged_dip of it: two targets merged. `profile` is scratch.
template <typename Pixel>
bool IsMergedPair(const Pixels<Pixel>& image, const Window& window, const uint8_t* mask,
                  bool any_other, const Plane& plane, const Blob& blob,
                  const DetectOptions& options, std::vector<double>* profile);

// 0..1: roundness, fill and signal-to-noise combined.
double BlobQuality(double aspect, double fill, double snr);

}  // namespace detect_internal
}  // namespace retrotrack
