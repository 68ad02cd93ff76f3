// Stage 1 of the detector: background level, noise and threshold on a grid
// of kCellSize cells, from a sparse staggered lattice of samples (about a
// tenth of the image is read). See detect.h for the method.
#pragma once

#include <vector>

#include "modules/detect/detect.h"
#include "modules/detect/detect_workspace.h"

namespace retrotrack {
namespace detect_internal {

// Fills ws->cells_x, cells_y, cell_background and cell_noise (noise at least
// noise_floor).
template <typename Pixel>
void EstimateBackground(const Pixels<Pixel>& image, double noise_floor,
                        DetectWorkspace::Impl* ws);

// ws->cell_threshold: background + threshold_sigma * noise, at least
// min_contrast_dn * dn_scale above the background.
void SetCellThresholds(const DetectOptions& options, double dn_scale,
                       DetectWorkspace::Impl* ws);

// Median of the values (their upper median for an even count), by
// nth_element on a copy in *scratch. 0 for none.
float MedianOf(const std::vector<float>& values, std::vector<float>* scratch);

}  // namespace detect_internal
}  // namespace retrotrack
