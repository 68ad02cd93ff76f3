// Internal to naming: stage 4, the images of named objects' targets that
// have no blob of their own (merged with a neighbour's, or too faint and
// thin for the detector's shape tests: film seen near grazing), measured by
// fitting the predicted ellipses to the pixels (modules/detect/deblend.h).
#pragma once

#include <string>
#include <vector>

#include "modules/detect/blob.h"
#include "modules/detect/deblend.h"
#include "modules/image/image.h"
#include "modules/naming/pose_stage.h"

namespace retrotrack {
namespace naming {

// What stage 4 measured: new blobs with their names, and the blobs they
// were split from.
struct SplitResult {
  std::vector<Blob> blobs;
  std::vector<std::string> names;
  std::vector<int> parents;
};

// A sought target of a named object without a blob of its own whose
// prediction falls inside a blob that carries no name (owner[b] == -1) is
// fitted together with every other predicted image there; sought images in
// no blob at all are fitted where their predicted image is bright enough
// (SplitImagesOptions::hostless). A fit must explain the pixels (residuals
// near the noise) and put every image it measures (a plausible amplitude, a
// precise centre) where it was predicted (within its gate, after the local
// offset of the object's matched targets nearby), or nothing it fitted is
// named. min_contrast is IdentifyOptions::min_contrast_dn in the image's
// units.
SplitResult SplitMergedImages(const Image& image, const ObjectNamer& namer,
                              const std::vector<ObjectModel>& objects,
                              const std::vector<PoseResult>& results,
                              const std::vector<Blob>& blobs,
                              const std::vector<int>& owner,
                              const IdentifyOptions& options, double min_contrast);

// The tests of a fit of predicted images (deblend.h), shared by stage 4 and
// the faint tile dots: it explains its pixels (residual RMS within
// split.max_rms_noise noise sigmas plus split.max_rms_fraction of top, the
// brightest sought image's amplitude) and, unless free_scale (a blob holds
// the light), kept its common scale within 1.3 of the prediction;
bool FitExplains(const DeblendResult& fit, double top, bool free_scale,
                 const SplitImagesOptions& split);
// it measured image k (an amplitude of split.min_amplitude of top and
// split.min_amplitude_noise noise sigmas, a model peak of min_peak over the
// background, a centre sigma of split.max_sigma_px at most);
bool FitMeasured(const DeblendResult& fit, size_t k, double top, double min_peak,
                 const SplitImagesOptions& split);
// and the blob of image k (its predicted axes times the fit's scale,
// Blob::deblended).
Blob FittedBlob(const DeblendResult& fit, const BlendImage& image, size_t k,
                double noise);

// True when the targets of `object` that stage 4 measured (split_names,
// "object/target"), added to those pose r matches, make up its confirmation
// (outside its seed tile) and coverage.
bool ConfirmedByFitsOf(const ObjectModel& object, const CodedTile& seed_tile,
                       const PoseResult& r, const std::vector<std::string>& split_names,
                       const PoseAcceptOptions& options);

}  // namespace naming
}  // namespace retrotrack
