// A detected blob: a candidate retro-reflective target in one image.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

namespace retrotrack {

// Why a blob is not a target; kNone for accepted blobs. Rejected blobs are
// kept (with their reason) only when DetectOptions::keep_rejected is set, for
// debugging output.
enum class RejectReason : uint8_t {
  kNone = 0,
  kTooSmall,     // fewer pixels than a target's image can have
  kTooLarge,     // more pixels than any target's image
  kHotPixel,     // a single bright pixel with dark neighbours
  kBorder,       // touches the image border: its centre would be biased
  kElongated,    // streak: second moments far from a disc's
  kLowFill,      // area far below that of its ellipse: ragged, not a disc
  kMerged,       // two or more targets merged (several peaks, saddle between)
  kLowContrast,  // small, and its peak too close to the noise floor
};

const char* RejectReasonName(RejectReason reason);

struct Blob {
  double u = 0, v = 0;     // centre, pixels (spec section 1)
  double sigma_px = 0;     // 1-sigma of the centre from the noise model
  double diameter_px = 0;  // 2 sqrt(area / pi) of the thresholded region
  double major_px = 0;     // full axes of the second-moment ellipse (4 sqrt(eig))
  double minor_px = 0;
  double angle_deg = 0;    // of the major axis, from +u towards +v
  double peak = 0;         // highest pixel value (raw DN)
  double flux = 0;         // background-subtracted sum in the centroid window, DN
  double background = 0;   // background of its cell, DN
  double noise = 0;        // noise 1-sigma of its cell, DN
  int area_px = 0;         // pixels above threshold
  bool saturated = false;  // pixels at the maximum value
  double quality = 0;      // 0..1: roundness, fill, signal-to-noise combined
  bool deblended = false;  // measured by DeblendImages (naming: merged, or in no blob)
  RejectReason reject = RejectReason::kNone;
};

// Whether the point (u, v) lies inside the blob's second-moment ellipse
// (its full axes major_px, minor_px) grown by slack px.
inline bool InsideBlob(const Blob& blob, double u, double v, double slack) {
  const double c = std::cos(blob.angle_deg * M_PI / 180.0);
  const double s = std::sin(blob.angle_deg * M_PI / 180.0);
  const double dx = u - blob.u, dy = v - blob.v;
  const double x = c * dx + s * dy, y = -s * dx + c * dy;
  const double ra = 0.5 * blob.major_px + slack, rb = 0.5 * blob.minor_px + slack;
  return (x * x) / (ra * ra) + (y * y) / (rb * rb) <= 1.0;
}

}  // namespace retrotrack
