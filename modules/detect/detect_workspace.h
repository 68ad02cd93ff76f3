// Internal to modules/detect: the types the detector's stages hand each other
// (a view of the pixels, runs, components) and the buffers of a
// DetectWorkspace, kept across images so that no stage allocates once the
// buffers have grown to an image's needs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "modules/detect/detect.h"

namespace retrotrack {
namespace detect_internal {

// Background cells (px, a multiple of 16 for the SSE2 scan). Also the cell
// size of the grid that indexes components by their top-left corner.
constexpr int kCellSize = 64;

// The pixels of one 8- or 16-bit image, row-major without padding.
template <typename Pixel>
struct Pixels {
  const Pixel* data;
  int width, height;
  int max_value;  // saturation
  const Pixel* Row(int y) const { return data + static_cast<size_t>(y) * width; }
};

struct Run {
  int y, x0, x1;  // inclusive
};

struct Component {
  int x0, y0, x1, y1;  // bounding box of above-threshold pixels
  int area;
  int first_run, n_runs;  // into the runs sorted by component (run_order)
};

}  // namespace detect_internal

struct DetectWorkspace::Impl {
  // Background grid.
  int cells_x = 0, cells_y = 0;
  std::vector<float> cell_background, cell_noise, cell_threshold, scratch;
  std::vector<uint8_t> cell_fast;  // cell estimated by FastLevelAndSpread
  std::vector<int> samples;
  std::vector<int> cell_samples, cell_count;
  // Scan.
  std::vector<detect_internal::Run> runs;
  std::vector<int> parent;
  std::vector<int> component_of_run;
  std::vector<int> run_order;
  std::vector<detect_internal::Component> components;
  // Measurement.
  std::vector<uint8_t> other_mask;  // window-sized mask of other components
  std::vector<double> profile;
  std::vector<int> grid_head, grid_next;  // components by coarse cell
};

}  // namespace retrotrack
