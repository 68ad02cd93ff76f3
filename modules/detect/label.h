// Stage 2 of the detector: the pixels above their cell's threshold as runs,
// found by one scan of the image with SSE2 compares (only 16-byte chunks
// holding a bright pixel are looked at), and the runs joined into
// 8-connected components by union-find on runs (Rosenfeld & Pfaltz style,
// one pass plus a flattening).
#pragma once

#include "modules/detect/detect_workspace.h"

namespace retrotrack {
namespace detect_internal {

// ws->runs (in scan order) and ws->parent (their union-find forest), from
// ws->cell_threshold.
template <typename Pixel>
void ScanImage(const Pixels<Pixel>& image, DetectWorkspace::Impl* ws);

// ws->components in scan order of their first run, and ws->run_order: the
// runs grouped by component, scan order kept inside.
void BuildComponents(DetectWorkspace::Impl* ws);

// ws->grid_head / grid_next: the components listed by the kCellSize cell of
// their top-left corner, to find a component's neighbours.
void IndexComponentsByCell(DetectWorkspace::Impl* ws);

}  // namespace detect_internal
}  // namespace retrotrack
