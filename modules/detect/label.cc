#include "modules/detect/label.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace retrotrack {
namespace detect_internal {

namespace {

int FindRoot(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

void Unite(std::vector<int>& parent, int a, int b) {
  a = FindRoot(parent, a);
  b = FindRoot(parent, b);
  if (a == b) return;
  if (a < b) std::swap(a, b);
  parent[a] = b;  // the older run is the root: roots stay in scan order
}

// Per cell column of cell row cy, the smallest value that counts as above
// threshold.
void FirstBrightOfCellRow(const DetectWorkspace::Impl& ws, int cy,
                          std::vector<int>* first_bright) {
  first_bright->assign(ws.cells_x, 0);
  for (int cx = 0; cx < ws.cells_x; ++cx) {
    const double t = ws.cell_threshold[cy * ws.cells_x + cx];
    (*first_bright)[cx] = static_cast<int>(std::floor(t)) + 1;
  }
}

// 8-connectivity of a row's runs [row_begin, row_end) with the previous
// row's [prev_begin, prev_end): runs overlap when their x ranges grown by
// one touch. Both rows are sorted by x.
void JoinRows(const std::vector<Run>& runs, int prev_begin, int prev_end, int row_begin,
              int row_end, std::vector<int>* parent) {
  int p = prev_begin;
  for (int r = row_begin; r < row_end; ++r) {
    while (p < prev_end && runs[p].x1 < runs[r].x0 - 1) ++p;
    for (int q = p; q < prev_end && runs[q].x0 <= runs[r].x1 + 1; ++q) {
      Unite(*parent, r, q);
    }
  }
}

}  // namespace

// Row by row: the runs of pixels above the cell thresholds, appended, then
// joined with the runs of the previous row.
template <typename Pixel>
void ScanImage(const Pixels<Pixel>& image, DetectWorkspace::Impl* ws) {
  const int width = image.width, height = image.height;
  auto& runs = ws->runs;
  auto& parent = ws->parent;
  runs.clear();
  parent.clear();
  // Per cell column, the smallest value that counts as above threshold.
  std::vector<int>& first_bright = ws->samples;  // reuse as scratch
  int prev_begin = 0, prev_end = 0;
  for (int y = 0; y < height; ++y) {
    const Pixel* row = image.Row(y);
    const int cy = y / kCellSize;
    if (y % kCellSize == 0) FirstBrightOfCellRow(*ws, cy, &first_bright);
    const int row_begin = static_cast<int>(runs.size());
    int open_x0 = -1;
    auto close_run = [&](int x_end) {
      runs.push_back({y, open_x0, x_end});
      parent.push_back(static_cast<int>(parent.size()));
      open_x0 = -1;
    };
    for (int cx = 0; cx < ws->cells_x; ++cx) {
      const int x_begin = cx * kCellSize;
      const int x_end = std::min(width, x_begin + kCellSize);
      const int t = first_bright[cx];
      if (t > image.max_value) {
        if (open_x0 >= 0) close_run(x_begin - 1);
        continue;
      }
      int x = x_begin;
#if defined(__SSE2__)
      if constexpr (sizeof(Pixel) == 1) {
        const __m128i tv = _mm_set1_epi8(static_cast<char>(t));
        // Whole dark cells (the common case) cost four loads, four compares
        // and one test.
        if (open_x0 < 0 && x_end - x == kCellSize) {
          const __m128i* p = reinterpret_cast<const __m128i*>(row + x);
          const __m128i v0 = _mm_loadu_si128(p), v1 = _mm_loadu_si128(p + 1),
                        v2 = _mm_loadu_si128(p + 2), v3 = _mm_loadu_si128(p + 3);
          const __m128i any =
              _mm_or_si128(_mm_or_si128(_mm_cmpeq_epi8(_mm_max_epu8(v0, tv), v0),
                                        _mm_cmpeq_epi8(_mm_max_epu8(v1, tv), v1)),
                           _mm_or_si128(_mm_cmpeq_epi8(_mm_max_epu8(v2, tv), v2),
                                        _mm_cmpeq_epi8(_mm_max_epu8(v3, tv), v3)));
          if (_mm_movemask_epi8(any) == 0) continue;
        }
        for (; x + 16 <= x_end; x += 16) {
          const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x));
          const int mask = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, tv), v));
          if (mask == 0) {
            if (open_x0 >= 0) close_run(x - 1);
            continue;
          }
          if (mask == 0xFFFF && open_x0 >= 0) continue;
          for (int k = 0; k < 16; ++k) {
            const bool on = (mask >> k) & 1;
            if (on && open_x0 < 0) open_x0 = x + k;
            if (!on && open_x0 >= 0) close_run(x + k - 1);
          }
        }
      } else {
        // Unsigned 16-bit compare through the signed one.
        const __m128i bias = _mm_set1_epi16(static_cast<short>(0x8000));
        const __m128i tv = _mm_set1_epi16(static_cast<short>((t - 1) ^ 0x8000));
        if (open_x0 < 0 && x_end - x == kCellSize) {
          const __m128i* p = reinterpret_cast<const __m128i*>(row + x);
          __m128i any = _mm_setzero_si128();
          for (int k = 0; k < kCellSize / 8; ++k) {
            any = _mm_or_si128(
                any, _mm_cmpgt_epi16(_mm_xor_si128(_mm_loadu_si128(p + k), bias), tv));
          }
          if (_mm_movemask_epi8(any) == 0) continue;
        }
        for (; x + 8 <= x_end; x += 8) {
          const __m128i v = _mm_xor_si128(
              _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x)), bias);
          const int mask = _mm_movemask_epi8(_mm_cmpgt_epi16(v, tv));
          if (mask == 0) {
            if (open_x0 >= 0) close_run(x - 1);
            continue;
          }
          if (mask == 0xFFFF && open_x0 >= 0) continue;
          for (int k = 0; k < 8; ++k) {
            const bool on = (mask >> (2 * k)) & 1;
            if (on && open_x0 < 0) open_x0 = x + k;
            if (!on && open_x0 >= 0) close_run(x + k - 1);
          }
        }
      }
#endif
      for (; x < x_end; ++x) {
        const bool on = row[x] >= t;
        if (on && open_x0 < 0) open_x0 = x;
        if (!on && open_x0 >= 0) close_run(x - 1);
      }
    }
    if (open_x0 >= 0) close_run(width - 1);
    const int row_end = static_cast<int>(runs.size());
    if (prev_end > prev_begin && row_end > row_begin && runs[prev_begin].y == y - 1) {
      JoinRows(runs, prev_begin, prev_end, row_begin, row_end, &parent);
    }
    prev_begin = row_begin;
    prev_end = row_end;
  }
}

template void ScanImage(const Pixels<uint8_t>&, DetectWorkspace::Impl*);
template void ScanImage(const Pixels<uint16_t>&, DetectWorkspace::Impl*);

void BuildComponents(DetectWorkspace::Impl* ws) {
  auto& runs = ws->runs;
  auto& parent = ws->parent;
  auto& comps = ws->components;
  comps.clear();
  ws->component_of_run.assign(runs.size(), -1);
  std::vector<int>& root_component = ws->run_order;  // scratch: root -> component
  root_component.assign(runs.size(), -1);
  for (size_t i = 0; i < runs.size(); ++i) {
    const int root = FindRoot(parent, static_cast<int>(i));
    int c = root_component[root];
    const Run& r = runs[i];
    if (c < 0) {
      c = static_cast<int>(comps.size());
      root_component[root] = c;
      comps.push_back({r.x0, r.y, r.x1, r.y, 0, 0, 0});
    }
    Component& comp = comps[c];
    comp.x0 = std::min(comp.x0, r.x0);
    comp.x1 = std::max(comp.x1, r.x1);
    comp.y1 = std::max(comp.y1, r.y);
    comp.area += r.x1 - r.x0 + 1;
    comp.n_runs += 1;
    ws->component_of_run[i] = c;
  }
  // Runs grouped by component (counting sort), scan order kept inside.
  int offset = 0;
  for (Component& c : comps) {
    c.first_run = offset;
    offset += c.n_runs;
    c.n_runs = 0;
  }
  ws->run_order.assign(runs.size(), 0);
  for (size_t i = 0; i < runs.size(); ++i) {
    Component& c = comps[ws->component_of_run[i]];
    ws->run_order[c.first_run + c.n_runs++] = static_cast<int>(i);
  }
}

void IndexComponentsByCell(DetectWorkspace::Impl* ws) {
  ws->grid_head.assign(static_cast<size_t>(ws->cells_x) * ws->cells_y, -1);
  ws->grid_next.assign(ws->components.size(), -1);
  for (size_t c = 0; c < ws->components.size(); ++c) {
    const Component& comp = ws->components[c];
    const int g = (comp.y0 / kCellSize) * ws->cells_x + comp.x0 / kCellSize;
    ws->grid_next[c] = ws->grid_head[g];
    ws->grid_head[g] = static_cast<int>(c);
  }
}

}  // namespace detect_internal
}  // namespace retrotrack
