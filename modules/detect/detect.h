// Retro-reflective target detection with sub-pixel centres.
//
// Pipeline, per image, without a float copy of the image and without
// allocations in the hot path (buffers live in a DetectWorkspace that is
// reused across frames):
//   1. Background and noise on a grid of cells (64 px) from a sparse,
//      staggered lattice of samples (background.h). Per cell, the mean and
//      RMS of its samples, kept when no sample lies beyond 4 RMS (+1.5 DN)
//      and the RMS is not far above the typical cell's; otherwise (bright
//      structure in the cell) the dark mode from the lower quantiles (q05,
//      q25) and the mean and RMS of the samples within 3 sigma of it. Then a
//      3x3 median over cells, so gradients and vignetting are followed and
//      cells crossed by a target are not biased. The threshold of a cell is
//      background + threshold_sigma * noise (at least min_contrast_dn above
//      background).
//   2. One scan of the image with SSE2 compares, 16 bytes at a time: only
//      chunks holding a pixel above threshold are looked at, and those give
//      runs. Runs are joined into 8-connected components with union-find on
//      runs (Rosenfeld & Pfaltz style, one pass plus a flattening; label.h).
//   3. Per component: rejection tests with a reason (hot pixel, border,
//      too small or large, low contrast, streak, ragged, merged pair;
//      shape_tests.h), then the centre (centre.h). The centre is a
//      grey-weighted centroid of background-subtracted intensities over a
//      window grown from the component, the background being a plane fitted
//      to the window's frame, iterated with a soft window re-centred on the
//      estimate; the second moments give the ellipse. The centre's 1-sigma
//      follows from the noise model. With fit_model, a blurred-ellipse fit
//      refines the centre (ellipse_fit.h).
#pragma once

#include <cstdint>
#include <vector>

#include "modules/detect/blob.h"
#include "modules/image/image.h"

namespace retrotrack {

struct DetectOptions {
  double threshold_sigma = 5.0;  // threshold above background, in noise sigmas
  double min_contrast_dn = 4.0;  // threshold at least this above background (8-bit DN;
                                 // scaled by 256 for 16-bit images)
  int min_area_px = 4;           // fewer pixels above threshold: too small
  int max_area_px = 20000;       // more: too large (a reflection, not a target)
  double min_aspect = 0.22;      // minor / major below this: streak
  double min_fill = 0.55;        // thresholded area / ellipse area below this: ragged
  double merged_dip = 0.75;      // saddle below this fraction of the lower peak: merged
  int border_px = 1;             // blobs this close to the border are cut
  double gain_e_per_dn = 0.0;  // conversion gain for shot noise in sigma_px; 0: unknown
  bool fit_model = false;      // refine centres by a blurred-ellipse fit (see README)
  bool keep_rejected = false;  // return rejected blobs too (debug output)

  void Check() const;  // throws OptionError naming the field out of range
};

struct DetectStats {
  int components = 0;  // connected components above threshold
  int accepted = 0;
  int rejected[16] = {};  // by RejectReason
  double background = 0;  // median over cells
  double noise = 0;       // median over cells
};

// Buffers reused across images; one per thread.
class DetectWorkspace {
 public:
  DetectWorkspace();
  ~DetectWorkspace();
  DetectWorkspace(const DetectWorkspace&) = delete;
  DetectWorkspace& operator=(const DetectWorkspace&) = delete;

  struct Impl;
  Impl* impl() { return impl_; }

 private:
  Impl* impl_;
};

// Detects blobs in an 8- or 16-bit image. `blobs` is cleared and filled with
// the accepted blobs (and the rejected ones when keep_rejected is set), in
// scan order.
void DetectBlobs(const Image& image, const DetectOptions& options,
                 DetectWorkspace* workspace, std::vector<Blob>* blobs,
                 DetectStats* stats = nullptr);

}  // namespace retrotrack
