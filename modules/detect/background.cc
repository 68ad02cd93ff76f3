#include "modules/detect/background.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace retrotrack {
namespace detect_internal {

namespace {

constexpr int kSampleStep = 8;    // lattice of background samples in a cell (rows)
constexpr int kSampleStepX = 16;  // (columns)
constexpr int kMaxSamples = (kCellSize / kSampleStep) * (kCellSize / kSampleStepX);

// A cell's RMS above this many times the median over cells (plus 1 DN)
// means structure, not noise.
constexpr double kMaxCellNoiseRatio = 3.0;

// Median of nine values by a sorting network (Paeth's 19 compare-swaps).
inline float Median9(float* p) {
  auto sort2 = [](float& a, float& b) {
    if (a > b) std::swap(a, b);
  };
  sort2(p[1], p[2]);
  sort2(p[4], p[5]);
  sort2(p[7], p[8]);
  sort2(p[0], p[1]);
  sort2(p[3], p[4]);
  sort2(p[6], p[7]);
  sort2(p[1], p[2]);
  sort2(p[4], p[5]);
  sort2(p[7], p[8]);
  sort2(p[0], p[3]);
  sort2(p[5], p[8]);
  sort2(p[4], p[7]);
  sort2(p[3], p[6]);
  sort2(p[1], p[4]);
  sort2(p[2], p[5]);
  sort2(p[4], p[7]);
  sort2(p[4], p[2]);
  sort2(p[6], p[4]);
  sort2(p[4], p[2]);
  return p[4];
}

// Level and spread of a cell's samples. Most cells hold only background:
// one pass gives mean and RMS, accepted when no sample is beyond 4 sigma
// (and, checked by RedoNoisyCells, the RMS is not far above that of the
// other cells). Otherwise bright structure crosses the cell (a target, or
// the retro-reflective film of an AprilTag covering much of it, whose mix of
// film and ink passes the tail test with a huge RMS): RobustLevelAndSpread.
bool FastLevelAndSpread(const int* s, int n, float* level, float* spread) {
  long long sum = 0, sum2 = 0;
  int lo = s[0], hi = s[0];
  for (int i = 0; i < n; ++i) {
    const int v = s[i];
    sum += v;
    sum2 += static_cast<long long>(v) * v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  const double mean = static_cast<double>(sum) / n;
  const double sd =
      std::sqrt(std::max(0.0, static_cast<double>(sum2) / n - mean * mean));
  *level = static_cast<float>(mean);
  *spread = static_cast<float>(sd);
  return hi - mean <= 4 * sd + 1.5 && mean - lo <= 4 * sd + 1.5;
}

// The background as the dark mode, read from the lower quantiles, which
// bright pixels do not reach while they cover less than three quarters of
// the cell; then the mean and RMS of the samples within 3 sigma of it.
void RobustLevelAndSpread(std::vector<int>& s, float* level, float* spread) {
  std::sort(s.begin(), s.end());
  const size_t m = s.size();
  const double q05 = s[m / 20], q25 = s[m / 4];
  // Normal quantiles: q25 = mu - 0.674 sigma, q05 = mu - 1.645 sigma.
  const double sigma0 = std::max(0.5, (q25 - q05) / 0.971);
  const double level0 = q25 + 0.674 * sigma0;
  const double clip = std::max(3.0, 3 * sigma0);
  double csum = 0, csum2 = 0;
  int k = 0;
  for (int v : s) {
    const double d = v - level0;
    if (d < -clip) continue;
    if (d > clip) break;
    csum += d;
    csum2 += d * d;
    ++k;
  }
  const double cmean = csum / std::max(1, k);
  *level = static_cast<float>(level0 + cmean);
  *spread = static_cast<float>(
      std::sqrt(std::max(0.0, csum2 / std::max(1, k) - cmean * cmean)));
}

// Every cell's level and spread from its samples. Samples are gathered row
// by row (sequential memory), into one buffer per cell of the current cell
// row; -1 marks a cell with too few samples.
template <typename Pixel>
void EstimateCells(const Pixels<Pixel>& image, DetectWorkspace::Impl* ws) {
  ws->cell_samples.resize(static_cast<size_t>(ws->cells_x) * kMaxSamples);
  ws->cell_count.resize(ws->cells_x);
  auto& s = ws->samples;
  for (int cy = 0; cy < ws->cells_y; ++cy) {
    std::fill(ws->cell_count.begin(), ws->cell_count.end(), 0);
    const int y_end = std::min(image.height, (cy + 1) * kCellSize);
    for (int y = cy * kCellSize + kSampleStep / 2; y < y_end; y += kSampleStep) {
      const Pixel* row = image.Row(y);
      // Staggered lattice: odd sample rows are shifted by half a step.
      for (int x = (y / kSampleStep % 2) * (kSampleStepX / 2); x < image.width;
           x += kSampleStepX) {
        const int cx = x / kCellSize;
        int& n = ws->cell_count[cx];
        ws->cell_samples[static_cast<size_t>(cx) * kMaxSamples + n++] = row[x];
      }
    }
    for (int cx = 0; cx < ws->cells_x; ++cx) {
      const int idx = cy * ws->cells_x + cx;
      const int n = ws->cell_count[cx];
      if (n < 4) {
        ws->cell_background[idx] = -1;  // filled from neighbours by the median
        ws->cell_noise[idx] = -1;
        continue;
      }
      const int* first =
          ws->cell_samples.data() + static_cast<size_t>(cx) * kMaxSamples;
      if (FastLevelAndSpread(first, n, &ws->cell_background[idx],
                             &ws->cell_noise[idx])) {
        ws->cell_fast[idx] = 1;
        continue;
      }
      s.assign(first, first + n);
      RobustLevelAndSpread(s, &ws->cell_background[idx], &ws->cell_noise[idx]);
    }
  }
}

// Cells whose fast estimate has an RMS far above the typical one: again,
// robustly, from their samples gathered anew.
template <typename Pixel>
void RedoNoisyCells(const Pixels<Pixel>& image, DetectWorkspace::Impl* ws) {
  const int n_cells = ws->cells_x * ws->cells_y;
  std::vector<float>& noise = ws->scratch;
  noise.clear();
  for (int i = 0; i < n_cells; ++i) {
    if (ws->cell_noise[i] >= 0) noise.push_back(ws->cell_noise[i]);
  }
  if (!noise.empty()) {
    std::nth_element(noise.begin(), noise.begin() + noise.size() / 2, noise.end());
    const double limit = kMaxCellNoiseRatio * noise[noise.size() / 2] + 1.0;
    auto& s = ws->samples;
    for (int idx = 0; idx < n_cells; ++idx) {
      if (!ws->cell_fast[idx] || !(ws->cell_noise[idx] > limit)) continue;
      const int cx = idx % ws->cells_x, cy = idx / ws->cells_x;
      s.clear();
      const int y_end = std::min(image.height, (cy + 1) * kCellSize);
      const int x_end = std::min(image.width, (cx + 1) * kCellSize);
      for (int y = cy * kCellSize + kSampleStep / 2; y < y_end; y += kSampleStep) {
        const Pixel* row = image.Row(y);
        const int x_first = cx * kCellSize + (y / kSampleStep % 2) * (kSampleStepX / 2);
        for (int x = x_first; x < x_end; x += kSampleStepX) s.push_back(row[x]);
      }
      if (s.size() >= 4) {
        RobustLevelAndSpread(s, &ws->cell_background[idx], &ws->cell_noise[idx]);
      }
    }
  }
  ws->scratch.resize(n_cells);
}

// 3x3 median over cells: a cell crossed by a large target takes its
// neighbours' values. Border cells replicate their neighbours; cells without
// an estimate (-1) take one of their neighbours'.
void MedianOverCells3x3(std::vector<float>& values, DetectWorkspace::Impl* ws) {
  for (int cy = 0; cy < ws->cells_y; ++cy) {
    for (int cx = 0; cx < ws->cells_x; ++cx) {
      float window[9];
      int n = 0;
      float any = -1;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = std::clamp(cy + dy, 0, ws->cells_y - 1);
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = std::clamp(cx + dx, 0, ws->cells_x - 1);
          const float v = values[y * ws->cells_x + x];
          window[n++] = v;
          if (v >= 0) any = v;
        }
      }
      for (float& v : window) {
        if (v < 0) v = any;
      }
      ws->scratch[cy * ws->cells_x + cx] = Median9(window);
    }
  }
  values.swap(ws->scratch);
}

}  // namespace

template <typename Pixel>
void EstimateBackground(const Pixels<Pixel>& image, double noise_floor,
                        DetectWorkspace::Impl* ws) {
  ws->cells_x = (image.width + kCellSize - 1) / kCellSize;
  ws->cells_y = (image.height + kCellSize - 1) / kCellSize;
  const int n_cells = ws->cells_x * ws->cells_y;
  ws->cell_background.resize(n_cells);
  ws->cell_noise.resize(n_cells);
  ws->cell_threshold.resize(n_cells);
  ws->scratch.resize(n_cells);
  ws->cell_fast.assign(n_cells, 0);
  ws->samples.reserve(kMaxSamples);
  EstimateCells(image, ws);
  RedoNoisyCells(image, ws);
  MedianOverCells3x3(ws->cell_background, ws);
  MedianOverCells3x3(ws->cell_noise, ws);
  for (float& v : ws->cell_noise) v = std::max(v, static_cast<float>(noise_floor));
}

template void EstimateBackground(const Pixels<uint8_t>&, double,
                                 DetectWorkspace::Impl*);
template void EstimateBackground(const Pixels<uint16_t>&, double,
                                 DetectWorkspace::Impl*);

void SetCellThresholds(const DetectOptions& options, double dn_scale,
                       DetectWorkspace::Impl* ws) {
  for (size_t i = 0; i < ws->cell_threshold.size(); ++i) {
    ws->cell_threshold[i] = static_cast<float>(
        ws->cell_background[i] + std::max(options.threshold_sigma * ws->cell_noise[i],
                                          options.min_contrast_dn * dn_scale));
  }
}

float MedianOf(const std::vector<float>& values, std::vector<float>* scratch) {
  if (values.empty()) return 0;
  std::vector<float>& tmp = *scratch;
  tmp = values;
  std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
  return tmp[tmp.size() / 2];
}

}  // namespace detect_internal
}  // namespace retrotrack
