#include "modules/detect/detect.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include <Eigen/Dense>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "modules/core/errors.h"
#include "modules/detect/edge_model.h"

namespace retrotrack {

namespace {

constexpr int kCellSize = 64;     // background cells, multiple of 16
constexpr int kSampleStep = 8;    // lattice of background samples in a cell (rows)
constexpr int kSampleStepX = 16;  // (columns)
constexpr int kWindowMargin = 3;  // px around a component for its centre
constexpr int kCentroidIterations = 5;
// Centroid window: the moment ellipse grown by kWindowInnerPx, then a smooth
// taper of kWindowTaperPx. Chosen on renders with truth (bench detect): a
// wider window adds background noise, a tighter one cuts the blurred edge.
constexpr double kWindowInnerPx = 0.25;
constexpr double kWindowTaperPx = 1.5;

struct Run {
  int y, x0, x1;  // inclusive
};

struct Component {
  int x0, y0, x1, y1;  // bounding box of above-threshold pixels
  int area;
  int first_run, n_runs;  // into the runs sorted by component
};

}  // namespace

struct DetectWorkspace::Impl {
  // Background grid.
  int cells_x = 0, cells_y = 0;
  std::vector<float> cell_background, cell_noise, cell_threshold, scratch;
  std::vector<uint8_t> cell_fast;  // cell estimated by FastLevelAndSpread
  std::vector<int> samples;
  std::vector<int> cell_samples, cell_count;
  // Scan.
  std::vector<Run> runs;
  std::vector<int> parent;
  std::vector<int> component_of_run;
  std::vector<int> run_order;
  std::vector<Component> components;
  // Measurement.
  std::vector<uint8_t> other_mask;  // window-sized mask of other components
  std::vector<double> profile;
  std::vector<int> grid_head, grid_next;  // components by coarse cell
};

DetectWorkspace::DetectWorkspace() : impl_(new Impl) {}
DetectWorkspace::~DetectWorkspace() { delete impl_; }

const char* RejectReasonName(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNone:
      return "ok";
    case RejectReason::kTooSmall:
      return "too_small";
    case RejectReason::kTooLarge:
      return "too_large";
    case RejectReason::kHotPixel:
      return "hot_pixel";
    case RejectReason::kBorder:
      return "border";
    case RejectReason::kElongated:
      return "elongated";
    case RejectReason::kLowFill:
      return "low_fill";
    case RejectReason::kMerged:
      return "merged";
    case RejectReason::kLowContrast:
      return "low_contrast";
  }
  return "unknown";
}

void DetectOptions::Check() const {
  if (!(threshold_sigma > 0)) throw UsageError("detect: threshold_sigma must be > 0");
  if (min_area_px < 1 || max_area_px < min_area_px) {
    throw UsageError("detect: need 1 <= min_area_px <= max_area_px");
  }
  if (!(min_aspect >= 0 && min_aspect < 1))
    throw UsageError("detect: min_aspect in [0, 1)");
}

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
// (and, checked by the caller, the RMS is not far above that of the other
// cells). Otherwise bright structure crosses the cell (a target, or the
// retro-reflective film of an AprilTag covering much of it, whose mix of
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

// A cell's RMS above this many times the median over cells (plus 1 DN)
// means structure, not noise.
constexpr double kMaxCellNoiseRatio = 3.0;

template <typename Pixel>
void EstimateBackground(const Pixel* pixels, int width, int height,
                        DetectWorkspace::Impl* ws, double noise_floor) {
  ws->cells_x = (width + kCellSize - 1) / kCellSize;
  ws->cells_y = (height + kCellSize - 1) / kCellSize;
  const int n_cells = ws->cells_x * ws->cells_y;
  ws->cell_background.resize(n_cells);
  ws->cell_noise.resize(n_cells);
  ws->cell_threshold.resize(n_cells);
  ws->scratch.resize(n_cells);
  ws->cell_fast.assign(n_cells, 0);
  // Samples are gathered row by row (sequential memory, about a tenth of the
  // image touched), into one buffer per cell of the current cell row.
  constexpr int kMaxSamples = (kCellSize / kSampleStep) * (kCellSize / kSampleStepX);
  ws->cell_samples.resize(static_cast<size_t>(ws->cells_x) * kMaxSamples);
  ws->cell_count.resize(ws->cells_x);
  auto& s = ws->samples;
  s.reserve(kMaxSamples);
  for (int cy = 0; cy < ws->cells_y; ++cy) {
    std::fill(ws->cell_count.begin(), ws->cell_count.end(), 0);
    const int y_end = std::min(height, (cy + 1) * kCellSize);
    for (int y = cy * kCellSize + kSampleStep / 2; y < y_end; y += kSampleStep) {
      const Pixel* row = pixels + static_cast<size_t>(y) * width;
      // Staggered lattice: odd sample rows are shifted by half a step.
      for (int x = (y / kSampleStep % 2) * (kSampleStepX / 2); x < width;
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
        ws->cell_background[idx] = -1;  // filled from neighbours below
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
  // Cells whose fast estimate has an RMS far above the typical one: again,
  // robustly, from their samples gathered anew.
  {
    std::vector<float>& noise = ws->scratch;
    noise.clear();
    for (int i = 0; i < n_cells; ++i) {
      if (ws->cell_noise[i] >= 0) noise.push_back(ws->cell_noise[i]);
    }
    if (!noise.empty()) {
      std::nth_element(noise.begin(), noise.begin() + noise.size() / 2, noise.end());
      const double limit = kMaxCellNoiseRatio * noise[noise.size() / 2] + 1.0;
      for (int idx = 0; idx < n_cells; ++idx) {
        if (!ws->cell_fast[idx] || !(ws->cell_noise[idx] > limit)) continue;
        const int cx = idx % ws->cells_x, cy = idx / ws->cells_x;
        s.clear();
        const int y_end = std::min(height, (cy + 1) * kCellSize);
        const int x_end = std::min(width, (cx + 1) * kCellSize);
        for (int y = cy * kCellSize + kSampleStep / 2; y < y_end; y += kSampleStep) {
          const Pixel* row = pixels + static_cast<size_t>(y) * width;
          const int x_first =
              cx * kCellSize + (y / kSampleStep % 2) * (kSampleStepX / 2);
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
  // neighbours' values. Border cells replicate their neighbours.
  auto median3x3 = [&](std::vector<float>& values) {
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
  };
  median3x3(ws->cell_background);
  median3x3(ws->cell_noise);
  for (float& v : ws->cell_noise) v = std::max(v, static_cast<float>(noise_floor));
}

// Appends the runs of pixels above the cell thresholds in row y and joins
// them with the runs of the previous row.
template <typename Pixel>
void ScanImage(const Pixel* pixels, int width, int height, DetectWorkspace::Impl* ws,
               int max_value) {
  auto& runs = ws->runs;
  auto& parent = ws->parent;
  runs.clear();
  parent.clear();
  // Per cell column, the smallest value that counts as above threshold.
  std::vector<int>& first_bright = ws->samples;  // reuse as scratch
  int prev_begin = 0, prev_end = 0;
  for (int y = 0; y < height; ++y) {
    const Pixel* row = pixels + static_cast<size_t>(y) * width;
    const int cy = y / kCellSize;
    if (y % kCellSize == 0) {
      first_bright.assign(ws->cells_x, 0);
      for (int cx = 0; cx < ws->cells_x; ++cx) {
        const double t = ws->cell_threshold[cy * ws->cells_x + cx];
        first_bright[cx] = static_cast<int>(std::floor(t)) + 1;
      }
    }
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
      if (t > max_value) {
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
    // 8-connectivity with the previous row: runs overlap when their x ranges
    // grown by one touch. Both rows are sorted by x.
    if (prev_end > prev_begin && row_end > row_begin && runs[prev_begin].y == y - 1) {
      int p = prev_begin;
      for (int r = row_begin; r < row_end; ++r) {
        while (p < prev_end && runs[p].x1 < runs[r].x0 - 1) ++p;
        for (int q = p; q < prev_end && runs[q].x0 <= runs[r].x1 + 1; ++q) {
          Unite(parent, r, q);
        }
      }
    }
    prev_begin = row_begin;
    prev_end = row_end;
  }
}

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

struct EllipseFit {
  double u, v;  // centre
  double sigma_u, sigma_v;
  double edge_sigma;  // blur of the edge, px
  double amplitude;
  bool ok = false;
};

// Least-squares fit of a blurred elliptical disc,
//   mu(x) = B + A Phi(s(x) / sigma_e),  s = (1 - rho^2) / |grad rho^2|,
// rho^2 the ellipse's quadratic form about (u, v) with the axes of the
// moments scaled by k. s is the signed distance to the rim to first order,
// so the model is a disc whose edge is blurred by a Gaussian (PSF and pixel
// together). Parameters u, v, A, B, k, sigma_e by Gauss-Newton; saturated
// pixels and other components' pixels are left out. The information about
// the centre is at the edge, which a centroid weights no more than the flat
// top or the background; the fit weights it by the model's slope.
template <typename Pixel>
EllipseFit FitBlurredEllipse(const Pixel* pixels, int width, int wx0, int wy0, int wx1,
                             int wy1, const uint8_t* mask, bool any_other,
                             int max_value, double u0, double v0, double semi1,
                             double semi2, double angle, double plane_a, double plane_b,
                             double plane_c, double xc, double yc, double noise) {
  const EdgeTables& edges = Edges();
  EllipseFit fit;
  const int ww = wx1 - wx0 + 1;
  double u = u0, v = v0;
  double k = 1.0;
  double sigma_e = 0.8;
  // Semi-axes of the disc itself: the moments include the blur.
  const double r1 = std::sqrt(std::max(0.25, semi1 * semi1 - 4 * sigma_e * sigma_e));
  const double r2 = std::sqrt(std::max(0.25, semi2 * semi2 - 4 * sigma_e * sigma_e));
  const double ca = std::cos(angle), sa = std::sin(angle);
  double A = 0, B = 0;  // B: offset over the plane
  bool have_amplitude = false;
  Eigen::Matrix<double, 6, 6> H;
  Eigen::Matrix<double, 6, 1> g;
  double chi2 = 0;
  int n_used = 0;
  for (int iter = 0; iter < 8; ++iter) {
    H.setZero();
    g.setZero();
    chi2 = 0;
    n_used = 0;
    const double ia2 = 1 / (k * k * r1 * r1), ib2 = 1 / (k * k * r2 * r2);
    // Amplitude and offset first (linear), at the current shape.
    if (!have_amplitude) {
      double s11 = 0, s12 = 0, s22 = 0, t1 = 0, t2 = 0;
      for (int y = wy0; y <= wy1; ++y) {
        const Pixel* row = pixels + static_cast<size_t>(y) * width;
        for (int x = wx0; x <= wx1; ++x) {
          if (any_other && mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)])
            continue;
          if (row[x] >= max_value) continue;
          const double dx = x - u, dy = y - v;
          const double p = ca * dx + sa * dy, q = -sa * dx + ca * dy;
          const double rho2 = p * p * ia2 + q * q * ib2;
          const double gn =
              2 * std::sqrt(p * p * ia2 * ia2 + q * q * ib2 * ib2) + 1e-12;
          double c, d;
          edges.Eval((1 - rho2) / gn / sigma_e, &c, &d);
          const double obs =
              row[x] - (plane_a + plane_b * (x - xc) + plane_c * (y - yc));
          s11 += c * c;
          s12 += c;
          s22 += 1;
          t1 += c * obs;
          t2 += obs;
        }
      }
      const double det = s11 * s22 - s12 * s12;
      if (!(det > 0)) return fit;
      A = (t1 * s22 - s12 * t2) / det;
      B = (s11 * t2 - s12 * t1) / det;
      have_amplitude = true;
      if (!(A > 0)) return fit;
    }
    for (int y = wy0; y <= wy1; ++y) {
      const Pixel* row = pixels + static_cast<size_t>(y) * width;
      for (int x = wx0; x <= wx1; ++x) {
        if (any_other && mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)]) continue;
        if (row[x] >= max_value) continue;
        const double dx = x - u, dy = y - v;
        const double p = ca * dx + sa * dy, q = -sa * dx + ca * dy;
        const double gp = 2 * p * ia2, gq = 2 * q * ib2;  // grad rho^2 in (p, q)
        const double rho2 = p * p * ia2 + q * q * ib2;
        const double gn = std::sqrt(gp * gp + gq * gq) + 1e-12;
        const double dist = (1 - rho2) / gn;
        const double z = dist / sigma_e;
        double c, d;
        edges.Eval(z, &c, &d);
        if (d == 0 && c == 0 && z < 0) {
          // Far outside: only the offset is informative.
        }
        const double obs = row[x] - (plane_a + plane_b * (x - xc) + plane_c * (y - yc));
        const double model = B + A * c;
        const double r = obs - model;
        // Jacobian: centre moves the rim (d dist / d centre = unit normal),
        // k scales it (d dist / d k ~ 2 rho^2 / (k |grad|)), sigma_e widens it.
        const double slope = A * d / sigma_e;
        const double nx = (ca * gp - sa * gq) / gn, ny = (sa * gp + ca * gq) / gn;
        double J[6];
        J[0] = slope * nx;
        J[1] = slope * ny;
        J[2] = c;
        J[3] = 1.0;
        J[4] = slope * 2 * rho2 / (k * gn);
        J[5] = -slope * z;
        for (int a = 0; a < 6; ++a) {
          g[a] += J[a] * r;
          for (int b = a; b < 6; ++b) H(a, b) += J[a] * J[b];
        }
        chi2 += r * r;
        ++n_used;
      }
    }
    if (n_used < 12) return fit;
    for (int a = 0; a < 6; ++a) {
      for (int b = 0; b < a; ++b) H(a, b) = H(b, a);
    }
    // Levenberg damping keeps k and sigma_e sane on small targets.
    Eigen::Matrix<double, 6, 6> Hd = H;
    for (int a = 0; a < 6; ++a) Hd(a, a) *= 1.0 + 1e-3;
    const Eigen::Matrix<double, 6, 1> step = Hd.ldlt().solve(g);
    if (!step.allFinite()) return fit;
    u += std::clamp(step[0], -0.5, 0.5);
    v += std::clamp(step[1], -0.5, 0.5);
    A += step[2];
    B += step[3];
    k = std::clamp(k + std::clamp(step[4], -0.2, 0.2), 0.5, 2.0);
    sigma_e = std::clamp(sigma_e + std::clamp(step[5], -0.3, 0.3), 0.3, 4.0);
    if (std::abs(step[0]) < 1e-4 && std::abs(step[1]) < 1e-4 && iter >= 2) break;
  }
  if (!(A > 0) || std::hypot(u - u0, v - v0) > 1.0) return fit;
  // Covariance from the noise model, scaled up by the fit's own chi^2 when
  // the residuals are larger (shot noise, model mismatch).
  const Eigen::Matrix<double, 6, 6> cov = H.inverse();
  const double scale = std::max(noise * noise, chi2 / std::max(1, n_used - 6));
  fit.u = u;
  fit.v = v;
  fit.sigma_u = std::sqrt(std::max(0.0, cov(0, 0) * scale));
  fit.sigma_v = std::sqrt(std::max(0.0, cov(1, 1) * scale));
  fit.edge_sigma = sigma_e;
  fit.amplitude = A;
  fit.ok = std::isfinite(fit.sigma_u) && std::isfinite(fit.sigma_v);
  return fit;
}

template <typename Pixel>
void MeasureComponent(const Pixel* pixels, int width, int height, int max_value,
                      const DetectOptions& options, DetectWorkspace::Impl* ws,
                      int index, Blob* blob) {
  const Component& comp = ws->components[index];
  const int cell =
      (std::min(height - 1, (comp.y0 + comp.y1) / 2) / kCellSize) * ws->cells_x +
      std::min(width - 1, (comp.x0 + comp.x1) / 2) / kCellSize;
  const double cell_background = ws->cell_background[cell];
  const double noise = ws->cell_noise[cell];
  blob->background = cell_background;
  blob->noise = noise;
  blob->area_px = comp.area;

  // Peak and saturation from the component's own pixels.
  int peak = 0;
  bool saturated = false;
  for (int k = 0; k < comp.n_runs; ++k) {
    const Run& r = ws->runs[ws->run_order[comp.first_run + k]];
    const Pixel* row = pixels + static_cast<size_t>(r.y) * width;
    for (int x = r.x0; x <= r.x1; ++x) {
      peak = std::max<int>(peak, row[x]);
    }
  }
  saturated = peak >= max_value;
  blob->peak = peak;
  blob->saturated = saturated;
  blob->u = 0.5 * (comp.x0 + comp.x1);
  blob->v = 0.5 * (comp.y0 + comp.y1);
  blob->diameter_px = 2 * std::sqrt(comp.area / M_PI);

  if (comp.area <= 2) {
    // A hot pixel has dark neighbours; a faint small target does not.
    double neighbours = 0;
    int n = 0;
    for (int y = comp.y0 - 1; y <= comp.y1 + 1; ++y) {
      for (int x = comp.x0 - 1; x <= comp.x1 + 1; ++x) {
        if (x < 0 || y < 0 || x >= width || y >= height) continue;
        if (x >= comp.x0 && x <= comp.x1 && y >= comp.y0 && y <= comp.y1) continue;
        neighbours += pixels[static_cast<size_t>(y) * width + x];
        ++n;
      }
    }
    const double lift = n > 0 ? neighbours / n - cell_background : 0;
    blob->reject = lift < 0.12 * (peak - cell_background) ? RejectReason::kHotPixel
                                                          : RejectReason::kTooSmall;
    return;
  }
  if (comp.area < options.min_area_px) {
    blob->reject = RejectReason::kTooSmall;
    return;
  }
  if (comp.area > options.max_area_px) {
    blob->reject = RejectReason::kTooLarge;
    return;
  }
  if (comp.x0 < options.border_px || comp.y0 < options.border_px ||
      comp.x1 >= width - options.border_px || comp.y1 >= height - options.border_px) {
    blob->reject = RejectReason::kBorder;
    return;
  }

  // Measurement window.
  const int wx0 = std::max(0, comp.x0 - kWindowMargin);
  const int wy0 = std::max(0, comp.y0 - kWindowMargin);
  const int wx1 = std::min(width - 1, comp.x1 + kWindowMargin);
  const int wy1 = std::min(height - 1, comp.y1 + kWindowMargin);
  const int ww = wx1 - wx0 + 1, wh = wy1 - wy0 + 1;

  // Mask of other components' pixels (grown by one) inside the window, so a
  // near neighbour does not pull the centre.
  auto& mask = ws->other_mask;
  mask.assign(static_cast<size_t>(ww) * wh, 0);
  bool any_other = false;
  {
    const int gx0 = std::max(0, wx0 / kCellSize - 1),
              gx1 = std::min(ws->cells_x - 1, wx1 / kCellSize + 1);
    const int gy0 = std::max(0, wy0 / kCellSize - 1),
              gy1 = std::min(ws->cells_y - 1, wy1 / kCellSize + 1);
    for (int gy = gy0; gy <= gy1; ++gy) {
      for (int gx = gx0; gx <= gx1; ++gx) {
        for (int c = ws->grid_head[gy * ws->cells_x + gx]; c >= 0;
             c = ws->grid_next[c]) {
          if (c == index) continue;
          const Component& o = ws->components[c];
          if (o.x1 + 1 < wx0 || o.x0 - 1 > wx1 || o.y1 + 1 < wy0 || o.y0 - 1 > wy1)
            continue;
          for (int k = 0; k < o.n_runs; ++k) {
            const Run& r = ws->runs[ws->run_order[o.first_run + k]];
            for (int y = r.y - 1; y <= r.y + 1; ++y) {
              if (y < wy0 || y > wy1) continue;
              for (int x = std::max(wx0, r.x0 - 1); x <= std::min(wx1, r.x1 + 1); ++x) {
                mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)] = 1;
                any_other = true;
              }
            }
          }
        }
      }
    }
  }

  // Background plane a + b (x - xc) + c (y - yc) over the window's frame,
  // dropping frame pixels that are bright (other targets, glints).
  const double xc = 0.5 * (wx0 + wx1), yc = 0.5 * (wy0 + wy1);
  double plane_a = cell_background, plane_b = 0, plane_c = 0;
  {
    double s1 = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, sv = 0, sxv = 0, syv = 0;
    const double limit = cell_background + 4 * noise + 1;
    auto add = [&](int x, int y) {
      if (mask[static_cast<size_t>(y - wy0) * ww + (x - wx0)]) return;
      const double v = pixels[static_cast<size_t>(y) * width + x];
      if (v > limit) return;
      const double dx = x - xc, dy = y - yc;
      s1 += 1;
      sx += dx;
      sy += dy;
      sxx += dx * dx;
      syy += dy * dy;
      sxy += dx * dy;
      sv += v;
      sxv += dx * v;
      syv += dy * v;
    };
    for (int x = wx0; x <= wx1; ++x) {
      add(x, wy0);
      if (wy1 > wy0) add(x, wy1);
    }
    for (int y = wy0 + 1; y < wy1; ++y) {
      add(wx0, y);
      if (wx1 > wx0) add(wx1, y);
    }
    if (s1 >= 12) {
      Eigen::Matrix3d A;
      A << s1, sx, sy, sx, sxx, sxy, sy, sxy, syy;
      const Eigen::Vector3d rhs(sv, sxv, syv);
      const Eigen::Vector3d sol = A.ldlt().solve(rhs);
      if (sol.allFinite()) {
        plane_a = sol[0];
        plane_b = sol[1];
        plane_c = sol[2];
      }
    } else if (s1 >= 1) {
      plane_a = sv / s1;
    }
  }

  // Soft circular window re-centred on the estimate: weight 1 inside
  // r_in, a cosine taper to 0 at r_out. Starts from the component's
  // intensity centroid.
  double u = 0, v = 0;
  {
    double sw = 0, su = 0, sv = 0;
    for (int k = 0; k < comp.n_runs; ++k) {
      const Run& r = ws->runs[ws->run_order[comp.first_run + k]];
      const Pixel* row = pixels + static_cast<size_t>(r.y) * width;
      for (int x = r.x0; x <= r.x1; ++x) {
        const double w = row[x] - (plane_a + plane_b * (x - xc) + plane_c * (r.y - yc));
        sw += w;
        su += w * x;
        sv += w * r.y;
      }
    }
    u = su / sw;
    v = sv / sw;
  }
  // The window starts as a circle around the component and becomes, after
  // the first pass, the second-moment ellipse grown by kWindowInnerPx with a
  // cosine taper of kWindowTaperPx: pixels outside the blurred disc add noise
  // to the centroid and no information.
  const double half_extent =
      0.5 * std::max(comp.x1 - comp.x0 + 1, comp.y1 - comp.y0 + 1);
  double q11 = 1.0 / ((half_extent + 1) * (half_extent + 1)), q22 = q11, q12 = 0;
  double taper = 2.0 / (half_extent + 1);  // in units of the window "radius"
  double m00 = 0, mu20 = 0, mu02 = 0, mu11 = 0, var_u = 0, var_v = 0;
  const double noise_var = noise * noise;
  const double inv_gain = options.gain_e_per_dn > 0 ? 1.0 / options.gain_e_per_dn : 0.0;
  for (int iter = 0; iter < kCentroidIterations; ++iter) {
    double sw = 0, su = 0, sv = 0, s20 = 0, s02 = 0, s11 = 0, vu = 0, vv = 0;
    const double rho_out = 1 + taper;
    const double rho_out2 = rho_out * rho_out;
    // Only the rows and columns inside the outer ellipse are visited.
    const double q_det = q11 * q22 - q12 * q12;
    const double y_reach = rho_out * std::sqrt(q11 / q_det);
    const int ya = std::max(wy0, static_cast<int>(std::ceil(v - y_reach)));
    const int yb = std::min(wy1, static_cast<int>(std::floor(v + y_reach)));
    for (int y = ya; y <= yb; ++y) {
      const Pixel* row = pixels + static_cast<size_t>(y) * width;
      const uint8_t* mrow = mask.data() + static_cast<size_t>(y - wy0) * ww;
      const double dy = y - v;
      const double plane_row = plane_a + plane_c * (y - yc);
      const double disc_x = q12 * q12 * dy * dy - q11 * (q22 * dy * dy - rho_out2);
      if (disc_x <= 0) continue;
      const double root = std::sqrt(disc_x);
      const int xa =
          std::max(wx0, static_cast<int>(std::ceil(u + (-q12 * dy - root) / q11)));
      const int xb =
          std::min(wx1, static_cast<int>(std::floor(u + (-q12 * dy + root) / q11)));
      for (int x = xa; x <= xb; ++x) {
        if (any_other && mrow[x - wx0]) continue;
        const double dx = x - u;
        const double rho2 = q11 * dx * dx + 2 * q12 * dx * dy + q22 * dy * dy;
        if (rho2 >= rho_out2) continue;
        double window = 1.0;
        if (rho2 > 1.0) {
          const double rho = std::sqrt(rho2);
          // Smooth step from 1 to 0 across the taper (a cubic: the cosine
          // costs more and measures no better).
          const double t = (rho - 1) / taper;
          window = 1 - t * t * (3 - 2 * t);
        }
        const double signal = row[x] - (plane_row + plane_b * (x - xc));
        const double w = window * signal;
        sw += w;
        su += w * dx;
        sv += w * dy;
        s20 += w * dx * dx;
        s02 += w * dy * dy;
        s11 += w * dx * dy;
        // Noise of this pixel: read noise plus shot noise when the gain is
        // known.
        const double var = noise_var + (signal > 0 ? signal * inv_gain : 0.0);
        vu += window * window * dx * dx * var;
        vv += window * window * dy * dy * var;
      }
    }
    if (!(sw > 0)) break;
    const double du = su / sw, dv = sv / sw;
    u += du;
    v += dv;
    m00 = sw;
    mu20 = s20 / sw - du * du;
    mu02 = s02 / sw - dv * dv;
    mu11 = s11 / sw - du * dv;
    var_u = vu / (sw * sw);
    var_v = vv / (sw * sw);
    // Window from the moments: semi-axes 2 sqrt(eigenvalue) (the radius of a
    // uniform disc) plus the inner margin.
    const double tr = mu20 + mu02;
    const double disc =
        std::sqrt(std::max(0.0, 0.25 * (mu20 - mu02) * (mu20 - mu02) + mu11 * mu11));
    const double l1 = std::max(0.25, 0.5 * tr + disc),
                 l2 = std::max(0.25, 0.5 * tr - disc);
    const double a1 = 2 * std::sqrt(l1) + kWindowInnerPx,
                 a2 = 2 * std::sqrt(l2) + kWindowInnerPx;
    const double phi = 0.5 * std::atan2(2 * mu11, mu20 - mu02);
    const double c = std::cos(phi), s = std::sin(phi);
    // Q = R diag(1/a1^2, 1/a2^2) R^T.
    q11 = c * c / (a1 * a1) + s * s / (a2 * a2);
    q22 = s * s / (a1 * a1) + c * c / (a2 * a2);
    q12 = c * s * (1 / (a1 * a1) - 1 / (a2 * a2));
    taper = kWindowTaperPx / std::sqrt(a1 * a2);
    if (iter > 0 && std::abs(du) < 2e-4 && std::abs(dv) < 2e-4) break;
  }
  blob->u = u;
  blob->v = v;
  blob->flux = m00;
  blob->sigma_px = std::sqrt(0.5 * (var_u + var_v));

  // Ellipse from the second moments: full axes 4 sqrt(eigenvalue), which is
  // the diameter for a uniform disc.
  const double tr = mu20 + mu02;
  const double det_term =
      std::sqrt(std::max(0.0, 0.25 * (mu20 - mu02) * (mu20 - mu02) + mu11 * mu11));
  const double l1 = std::max(0.0, 0.5 * tr + det_term),
               l2 = std::max(0.0, 0.5 * tr - det_term);
  blob->major_px = 4 * std::sqrt(l1);
  blob->minor_px = 4 * std::sqrt(l2);
  blob->angle_deg = 0.5 * std::atan2(2 * mu11, mu20 - mu02) * 180 / M_PI;

  const double contrast = peak - cell_background;
  const double aspect = blob->major_px > 0 ? blob->minor_px / blob->major_px : 0;
  const double ellipse_area = M_PI / 4 * blob->major_px * blob->minor_px;
  const double fill = ellipse_area > 0 ? comp.area / ellipse_area : 0;
  // Small and faint: a noise cluster or a target at the film's limit; the
  // latter still rises 7 sigma above the background.
  if (!(contrast > 1.4 * options.threshold_sigma * noise) &&
      comp.area < 3 * options.min_area_px) {
    blob->reject = RejectReason::kLowContrast;
  } else if (aspect < options.min_aspect) {
    blob->reject = RejectReason::kElongated;
  } else if (fill < options.min_fill) {
    blob->reject = RejectReason::kLowFill;
  }
  if (blob->reject == RejectReason::kNone && aspect < 0.8 && blob->major_px > 4) {
    // Merged pair: the profile along the major axis has two maxima with a
    // saddle between them. A single tilted disc has one.
    const double angle = blob->angle_deg * M_PI / 180;
    const double ca = std::cos(angle), sa = std::sin(angle);
    const int half_bins = static_cast<int>(std::ceil(0.5 * blob->major_px + 3));
    auto& profile = ws->profile;
    profile.assign(2 * half_bins + 1, 0.0);
    for (int y = wy0; y <= wy1; ++y) {
      const Pixel* row = pixels + static_cast<size_t>(y) * width;
      const uint8_t* mrow = mask.data() + static_cast<size_t>(y - wy0) * ww;
      for (int x = wx0; x <= wx1; ++x) {
        if (any_other && mrow[x - wx0]) continue;
        // Linear split between the two nearest bins: plain binning of a
        // rotated pixel grid puts a varying number of pixels in each bin and
        // fakes dips.
        const double t = (x - u) * ca + (y - v) * sa + half_bins;
        const int bin = static_cast<int>(std::floor(t));
        if (bin < 0 || bin + 1 >= static_cast<int>(profile.size())) continue;
        const double f = t - bin;
        const double value =
            row[x] - (plane_a + plane_b * (x - xc) + plane_c * (y - yc));
        profile[bin] += (1 - f) * value;
        profile[bin + 1] += f * value;
      }
    }
    const int n = static_cast<int>(profile.size());
    int best = 0;
    for (int k = 1; k < n; ++k) {
      if (profile[k] > profile[best]) best = k;
    }
    // The highest maximum on each side of the global one, beyond a dip.
    for (int dir : {-1, 1}) {
      double lowest = profile[best];
      for (int k = best + dir; k >= 0 && k < n; k += dir) {
        lowest = std::min(lowest, profile[k]);
        const bool local_max = (k - 1 < 0 || profile[k] >= profile[k - 1]) &&
                               (k + 1 >= n || profile[k] >= profile[k + 1]);
        if (local_max && profile[k] > 0.25 * profile[best] &&
            lowest < options.merged_dip * profile[k] &&
            profile[k] - lowest > 6 * noise * std::sqrt(2.0 * blob->minor_px + 1)) {
          blob->reject = RejectReason::kMerged;
          break;
        }
      }
    }
  }
  if (blob->reject == RejectReason::kNone && options.fit_model) {
    const double semi1 = 2 * std::sqrt(l1), semi2 = 2 * std::sqrt(l2);
    const EllipseFit fit =
        FitBlurredEllipse(pixels, width, wx0, wy0, wx1, wy1, mask.data(), any_other,
                          max_value, u, v, semi1, semi2, blob->angle_deg * M_PI / 180,
                          plane_a, plane_b, plane_c, xc, yc, noise);
    if (fit.ok) {
      blob->u = fit.u;
      blob->v = fit.v;
      blob->sigma_px =
          std::sqrt(0.5 * (fit.sigma_u * fit.sigma_u + fit.sigma_v * fit.sigma_v));
    }
  }
  const double snr = contrast / std::max(noise, 1e-6);
  blob->quality =
      std::clamp(std::sqrt(std::min(1.0, aspect / 0.6)) * std::min(1.0, fill / 0.8) *
                     (1 - std::exp(-snr / 25.0)),
                 0.0, 1.0);
}

template <typename Pixel>
void DetectTyped(const Pixel* pixels, const Image& image, const DetectOptions& options,
                 DetectWorkspace::Impl* ws, std::vector<Blob>* blobs,
                 DetectStats* stats) {
  const int width = image.width, height = image.height;
  const int max_value = image.MaxValue();
  const double scale = image.bits == 8 ? 1.0 : 256.0;
  EstimateBackground(pixels, width, height, ws, 0.3 * scale);
  for (size_t i = 0; i < ws->cell_threshold.size(); ++i) {
    ws->cell_threshold[i] = static_cast<float>(
        ws->cell_background[i] + std::max(options.threshold_sigma * ws->cell_noise[i],
                                          options.min_contrast_dn * scale));
  }
  ScanImage(pixels, width, height, ws, max_value);
  BuildComponents(ws);

  // Components by cell of their top-left corner, to find neighbours.
  ws->grid_head.assign(static_cast<size_t>(ws->cells_x) * ws->cells_y, -1);
  ws->grid_next.assign(ws->components.size(), -1);
  for (size_t c = 0; c < ws->components.size(); ++c) {
    const Component& comp = ws->components[c];
    const int g = (comp.y0 / kCellSize) * ws->cells_x + comp.x0 / kCellSize;
    ws->grid_next[c] = ws->grid_head[g];
    ws->grid_head[g] = static_cast<int>(c);
  }

  DetectStats local;
  local.components = static_cast<int>(ws->components.size());
  for (size_t c = 0; c < ws->components.size(); ++c) {
    Blob blob;
    MeasureComponent(pixels, width, height, max_value, options, ws, static_cast<int>(c),
                     &blob);
    local.rejected[static_cast<int>(blob.reject)] += blob.reject != RejectReason::kNone;
    if (blob.reject == RejectReason::kNone) {
      ++local.accepted;
      blobs->push_back(blob);
    } else if (options.keep_rejected) {
      blobs->push_back(blob);
    }
  }
  if (!ws->cell_background.empty()) {
    std::vector<float>& tmp = ws->scratch;
    tmp = ws->cell_background;
    std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
    local.background = tmp[tmp.size() / 2];
    tmp = ws->cell_noise;
    std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
    local.noise = tmp[tmp.size() / 2];
  }
  if (stats) *stats = local;
}

}  // namespace

void DetectBlobs(const Image& image, const DetectOptions& options,
                 DetectWorkspace* workspace, std::vector<Blob>* blobs,
                 DetectStats* stats) {
  blobs->clear();
  if (image.empty()) {
    if (stats) *stats = DetectStats();
    return;
  }
  if (image.bits == 8) {
    DetectTyped(image.data8.data(), image, options, workspace->impl(), blobs, stats);
  } else {
    DetectTyped(image.data16.data(), image, options, workspace->impl(), blobs, stats);
  }
}

}  // namespace retrotrack
