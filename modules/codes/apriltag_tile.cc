#include "modules/codes/apriltag_tile.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <set>

#include <Eigen/LU>

#include "modules/core/check.h"

extern "C" {
#include "apriltag.h"
#include "common/matd.h"
#include "common/zarray.h"
#include "tag36h11.h"
#include "tagStandard41h12.h"
}

namespace retrotrack {

namespace {

constexpr double kAprilCorner[4][2] = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
// Blobs nearer the tag centre than the dots by this (tag coordinates, each
// axis) are on the tag: tag36h11's white border ends at 1.25 (dots at 1.6),
// the outer data ring of tagStandard41h12 at 1.8 (dots at 2.2).
constexpr double kAprilDotClearance = 0.3;

// The families whose code tables AprilTagCells draws, created once. No
// detector adds these: apriltag_detector_add_family_bits hangs the decoding
// table it builds on the family itself, and apriltag_detector_destroy frees
// it, so two detectors sharing a family would leave the one destroyed later
// decoding through a freed (NULL) table. Each AprilTagDecoder has its own.
apriltag_family_t* SharedFamily(CodeFamily family) {
  static apriltag_family_t* tag36h11 = tag36h11_create();
  static apriltag_family_t* tag41h12 = tagStandard41h12_create();
  return family == CodeFamily::kApriltag41h12 ? tag41h12 : tag36h11;
}

}  // namespace

double AprilTileDotScale(CodeFamily family) {
  return family == CodeFamily::kApriltag41h12 ? 2.2 : 1.6;
}

double AprilTileFilmScale(CodeFamily family) {
  return family == CodeFamily::kApriltag41h12 ? 1.8 : 1.25;
}

bool AprilTileFilmCornersWhite(CodeFamily family) {
  return family == CodeFamily::kApriltag36h11;
}

Eigen::Vector2d AprilTileDotTag(CodeFamily family, int k) {
  const double s = AprilTileDotScale(family);
  return Eigen::Vector2d(s * kAprilCorner[k][0], s * kAprilCorner[k][1]);
}

Eigen::Vector2d AprilTagReading::DotImage(int k) const {
  const Eigen::Vector2d t = AprilTileDotTag(family, k);
  const Eigen::Vector3d p = H_image_tag * Eigen::Vector3d(t.x(), t.y(), 1.0);
  return p.head<2>() / p.z();
}

bool MatchAprilTileDots(const AprilTagReading& reading,
                        const std::vector<Eigen::Vector2d>& blob_uv,
                        const std::vector<char>& usable, std::array<int, 4>* blobs) {
  std::array<Eigen::Vector2d, 4> dot;
  for (int k = 0; k < 4; ++k) dot[k] = reading.DotImage(k);
  // The gate: 6% of the dots' square's mean side in the image, at least 3 px.
  double side = 0;
  for (int k = 0; k < 4; ++k) side += 0.25 * (dot[k] - dot[(k + 1) % 4]).norm();
  if (!std::isfinite(side)) return false;
  const double gate = std::max(3.0, 0.06 * side);
  const double inner = AprilTileDotScale(reading.family) - kAprilDotClearance;
  const Eigen::Matrix3d H_tag_image = reading.H_image_tag.inverse();
  const size_t n = std::min(blob_uv.size(), usable.size());
  for (int k = 0; k < 4; ++k) {
    if (k == reading.missing_dot) {
      (*blobs)[k] = -1;
      continue;
    }
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    int best = -1;
    for (size_t b = 0; b < n; ++b) {
      if (!usable[b]) continue;
      const double d = (blob_uv[b] - dot[k]).norm();
      if (!(d <= 3 * gate)) continue;
      const Eigen::Vector3d q =
          H_tag_image * Eigen::Vector3d(blob_uv[b].x(), blob_uv[b].y(), 1);
      if (q.z() != 0 && std::abs(q.x() / q.z()) < inner &&
          std::abs(q.y() / q.z()) < inner) {
        continue;
      }
      if (d < d1) {
        d2 = d1;
        d1 = d;
        best = static_cast<int>(b);
      } else if (d < d2) {
        d2 = d;
      }
    }
    if (best < 0) {
      // No usable blob within three gates: a dot too faint for naming, the
      // tag read at its weak blob or at the predicted corner.
      (*blobs)[k] = -1;
      continue;
    }
    if (d1 > gate || d2 <= d1 + gate) return false;
    for (int j = 0; j < k; ++j) {
      if ((*blobs)[j] == best) return false;
    }
    (*blobs)[k] = best;
  }
  return true;
}

struct AprilTagDecoder::Impl {
  apriltag_detector_t* detector = nullptr;
  apriltag_family_t* tag36h11 = nullptr;  // this decoder's own (see Family)
  apriltag_family_t* tag41h12 = nullptr;
  AprilTagOptions options;
  std::vector<uint8_t> buffer;  // 8-bit copy of 16-bit images, reused
};

AprilTagDecoder::AprilTagDecoder(bool tag36h11, bool tag41h12,
                                 const AprilTagOptions& options)
    : impl_(new Impl) {
  impl_->options = options;
  impl_->detector = apriltag_detector_create();
  impl_->detector->quad_decimate = options.quad_decimate;
  impl_->detector->nthreads = std::max(1, options.threads);
  if (tag36h11) {
    impl_->tag36h11 = tag36h11_create();
    apriltag_detector_add_family_bits(impl_->detector, impl_->tag36h11,
                                      options.max_hamming);
  }
  if (tag41h12) {
    impl_->tag41h12 = tagStandard41h12_create();
    apriltag_detector_add_family_bits(impl_->detector, impl_->tag41h12,
                                      options.max_hamming);
  }
}

AprilTagDecoder::~AprilTagDecoder() {
  // The detector first: it frees the decoding tables it hung on the families.
  apriltag_detector_destroy(impl_->detector);
  if (impl_->tag36h11 != nullptr) tag36h11_destroy(impl_->tag36h11);
  if (impl_->tag41h12 != nullptr) tagStandard41h12_destroy(impl_->tag41h12);
}

std::vector<AprilTagReading> AprilTagDecoder::Decode(const Image& image) {
  std::vector<AprilTagReading> readings;
  if (image.empty()) return readings;
  const uint8_t* pixels = image.data8.data();
  if (image.bits == 16) {
    // Scale by the image's own maximum so a dim 16-bit frame keeps contrast.
    const uint16_t top = std::max<uint16_t>(
        1, *std::max_element(image.data16.begin(), image.data16.end()));
    impl_->buffer.resize(image.data16.size());
    for (size_t i = 0; i < image.data16.size(); ++i) {
      impl_->buffer[i] = static_cast<uint8_t>((255u * image.data16[i]) / top);
    }
    pixels = impl_->buffer.data();
  }
  image_u8_t im = {image.width, image.height, image.width,
                   const_cast<uint8_t*>(pixels)};
  zarray_t* detections = apriltag_detector_detect(impl_->detector, &im);
  for (int i = 0; i < zarray_size(detections); ++i) {
    apriltag_detection_t* det;
    zarray_get(detections, i, &det);
    if (det->hamming > impl_->options.max_hamming ||
        det->decision_margin < impl_->options.min_decision_margin) {
      continue;
    }
    AprilTagReading r;
    r.family = det->family == impl_->tag41h12 && impl_->tag41h12 != nullptr
                   ? CodeFamily::kApriltag41h12
                   : CodeFamily::kApriltag36h11;
    r.id = det->id;
    r.hamming = det->hamming;
    r.decision_margin = det->decision_margin;
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col)
        r.H_image_tag(row, col) = MATD_EL(det->H, row, col);
    }
    // libapriltag's pixel coordinates put (0, 0) at the corner of the first
    // pixel; ours at its centre (spec section 1).
    Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
    shift(0, 2) = shift(1, 2) = -0.5;
    r.H_image_tag = shift * r.H_image_tag;
    readings.push_back(r);
  }
  apriltag_detections_destroy(detections);
  return readings;
}

std::pair<double, double> AprilTileSideOverDot(
    const CodeBook& book, const std::vector<ObjectModel>& objects) {
  std::pair<double, double> range{std::numeric_limits<double>::infinity(), 0.0};
  for (const CodedTile& tile : book.tiles) {
    if (tile.family == CodeFamily::kDot4 || !(tile.dot_diameter_mm > 0)) continue;
    const ObjectModel& object = objects[tile.object];
    double side = 0;
    for (int k = 0; k < 4; ++k) {
      side += 0.25 * (object.targets[tile.targets[k]].xyz -
                      object.targets[tile.targets[(k + 1) % 4]].xyz)
                         .norm();
    }
    const double ratio = side / tile.dot_diameter_mm;
    range.first = std::min(range.first, ratio);
    range.second = std::max(range.second, ratio);
  }
  return range;
}

void AprilTileReadOptions::Check() const {
  CHECK_OPTION("AprilTileReadOptions", max_hamming,
               max_hamming >= 0 && max_hamming <= 3);
  CHECK_OPTION("AprilTileReadOptions", max_border_errors, max_border_errors >= 0);
  CHECK_OPTION("AprilTileReadOptions", min_relative_margin,
               min_relative_margin >= 0 && min_relative_margin < 0.5);
  CHECK_OPTION("AprilTileReadOptions", min_contrast_noise, min_contrast_noise >= 0);
  CHECK_OPTION("AprilTileReadOptions", max_size_ratio, max_size_ratio >= 1);
  CHECK_OPTION("AprilTileReadOptions", max_corner_offset,
               max_corner_offset > 0 && max_corner_offset < 0.5);
  CHECK_OPTION("AprilTileReadOptions", perspective_offset, perspective_offset >= 0);
}

namespace {

// A grid of n x n cells as bits (cell r * n + c), white = 1.
using CellBits = std::array<uint64_t, 2>;

void SetCell(CellBits* bits, int i) { (*bits)[i >> 6] |= uint64_t{1} << (i & 63); }
bool Cell(const CellBits& bits, int i) { return (bits[i >> 6] >> (i & 63)) & 1; }
int Count(const CellBits& a) {
  return __builtin_popcountll(a[0]) + __builtin_popcountll(a[1]);
}
CellBits And(const CellBits& a, const CellBits& b) {
  return {a[0] & b[0], a[1] & b[1]};
}
CellBits Xor(const CellBits& a, const CellBits& b) {
  return {a[0] ^ b[0], a[1] ^ b[1]};
}

// The grid turned by 90 degrees: cell (r, c) takes cell (n - 1 - c, r).
CellBits Rotate(const CellBits& bits, int n) {
  CellBits out{0, 0};
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      if (Cell(bits, (n - 1 - c) * n + r)) SetCell(&out, r * n + c);
    }
  }
  return out;
}

// The homography taking a tile's dot k, at s * corner k in tag
// coordinates, to dots[k]; false when degenerate. In closed form through
// the unit square (Heckbert's square-to-quad mapping): a few dozen
// operations, as it is computed for every candidate.
bool TileHomography(const std::array<Eigen::Vector2d, 4>& dots, double s,
                    Eigen::Matrix3d* H) {
  // Unit square (0,0), (1,0), (1,1), (0,1) -> dots 0..3.
  const double x0 = dots[0].x(), y0 = dots[0].y(), x1 = dots[1].x(), y1 = dots[1].y();
  const double x2 = dots[2].x(), y2 = dots[2].y(), x3 = dots[3].x(), y3 = dots[3].y();
  const double dx1 = x1 - x2, dx2 = x3 - x2, dx3 = x0 - x1 + x2 - x3;
  const double dy1 = y1 - y2, dy2 = y3 - y2, dy3 = y0 - y1 + y2 - y3;
  const double det = dx1 * dy2 - dx2 * dy1;
  if (!(std::abs(det) > 1e-12)) return false;
  const double g = (dx3 * dy2 - dx2 * dy3) / det;
  const double h = (dx1 * dy3 - dx3 * dy1) / det;
  Eigen::Matrix3d Q;
  Q << x1 - x0 + g * x1, x3 - x0 + h * x3, x0,  //
      y1 - y0 + g * y1, y3 - y0 + h * y3, y0,   //
      g, h, 1.0;
  // Tag coordinates -> unit square: (-s, s) -> (0, 0), (s, -s) -> (1, 1).
  Eigen::Matrix3d S;
  S << 0.5 / s, 0, 0.5,  //
      0, -0.5 / s, 0.5,  //
      0, 0, 1;
  *H = Q * S;
  return H->allFinite();
}

// Bilinear value at (u, v), pixel centres at integers; false outside.
bool Sample(const Image& image, double u, double v, double* value) {
  if (image.width < 2 || image.height < 2) return false;
  if (!(u >= 0 && v >= 0 && u <= image.width - 1 && v <= image.height - 1))
    return false;
  const int x0 = std::min(static_cast<int>(u), image.width - 2);
  const int y0 = std::min(static_cast<int>(v), image.height - 2);
  const double fx = u - x0, fy = v - y0;
  const size_t i = static_cast<size_t>(y0) * image.width + x0;
  const size_t w = static_cast<size_t>(image.width);
  double p00, p10, p01, p11;
  if (image.bits == 8) {
    const uint8_t* d = image.data8.data();
    p00 = d[i], p10 = d[i + 1], p01 = d[i + w], p11 = d[i + w + 1];
  } else {
    const uint16_t* d = image.data16.data();
    p00 = d[i], p10 = d[i + 1], p01 = d[i + w], p11 = d[i + w + 1];
  }
  *value = (1 - fy) * ((1 - fx) * p00 + fx * p10) + fy * ((1 - fx) * p01 + fx * p11);
  return true;
}

}  // namespace

// A family's grid and its tags: each tag's cells in the four rotations, and
// the cells every tag has white (the white border) or black (the black one).
struct AprilTileReader::Family {
  CodeFamily family = CodeFamily::kApriltag36h11;
  int n = 0;     // cells a side
  double b = 0;  // tag coordinate of the grid's edge: n / width_at_border
  int ncodes = 0;
  std::vector<CellBits> codes;  // codes[4 * id + r]: tag id turned r times
  CellBits white{0, 0}, black{0, 0}, data{0, 0};
  int num_white = 0, num_black = 0;
  std::vector<int> probe;  // four white and four black cells, spread round

  // Tag coordinates of sample s (0..4) of cell i.
  Eigen::Vector2d SamplePoint(int i, int s) const {
    static constexpr double kOffsets[5][2] = {
        {0, 0}, {-0.22, 0}, {0.22, 0}, {0, -0.22}, {0, 0.22}};
    const double cell = 2 * b / n;
    const int r = i / n, c = i % n;
    return Eigen::Vector2d(-b + cell * (c + 0.5 + kOffsets[s][0]),
                           -b + cell * (r + 0.5 + kOffsets[s][1]));
  }
};

AprilTileReader::AprilTileReader(bool tag36h11, bool tag41h12,
                                 const AprilTileReadOptions& options)
    : options_(options) {
  options_.Check();
  for (const CodeFamily f : {CodeFamily::kApriltag36h11, CodeFamily::kApriltag41h12}) {
    if (f == CodeFamily::kApriltag36h11 ? !tag36h11 : !tag41h12) continue;
    auto family = std::make_unique<Family>();
    family->family = f;
    family->ncodes = static_cast<int>(SharedFamily(f)->ncodes);
    CellBits all_white{~uint64_t{0}, ~uint64_t{0}}, all_black = all_white;
    for (int id = 0; id < family->ncodes; ++id) {
      int n = 0, w_border = 0;
      const std::vector<uint8_t> cells = AprilTagCells(f, id, &n, &w_border);
      family->n = n;
      family->b = static_cast<double>(n) / w_border;
      CellBits bits{0, 0};
      for (int i = 0; i < n * n; ++i) {
        if (cells[i] > 127) SetCell(&bits, i);
      }
      all_white = And(all_white, bits);
      all_black = And(all_black, {~bits[0], ~bits[1]});
      for (int r = 0; r < 4; ++r) {
        family->codes.push_back(bits);
        bits = Rotate(bits, n);
      }
    }
    const int cells = family->n * family->n;
    for (int i = 0; i < cells; ++i) {
      if (Cell(all_white, i)) {
        SetCell(&family->white, i);
        ++family->num_white;
      } else if (Cell(all_black, i)) {
        SetCell(&family->black, i);
        ++family->num_black;
      } else {
        SetCell(&family->data, i);
      }
    }
    for (const CellBits* set : {&family->white, &family->black}) {
      std::vector<int> members;
      for (int i = 0; i < cells; ++i) {
        if (Cell(*set, i)) members.push_back(i);
      }
      for (size_t k = 0; k < 4 && !members.empty(); ++k)
        family->probe.push_back(members[(k * members.size()) / 4 + members.size() / 8]);
    }
    families_.push_back(std::move(family));
  }
}

AprilTileReader::~AprilTileReader() = default;

AprilTileReader::Quad AprilTileReader::ReadQuad(
    const Image& image, const Family& family,
    const std::array<Eigen::Vector2d, 4>& dots, double noise,
    AprilTagReading* reading) const {
  // The tag's grid as seen through the homography of the dots in the given
  // order (dot k <- dots[k]); the order's rotation is found below. Data
  // cells take `data_samples` samples (1 or 5), the fixed ones, which set
  // the white and black levels together, one each.
  const auto sample_grid = [&](const Eigen::Matrix3d& H, int data_samples,
                               std::vector<double>* values) {
    const int cells = family.n * family.n;
    values->resize(cells);
    for (int i = 0; i < cells; ++i) {
      const int samples = Cell(family.data, i) ? data_samples : 1;
      double sum = 0;
      for (int s = 0; s < samples; ++s) {
        const Eigen::Vector2d t = family.SamplePoint(i, s);
        const Eigen::Vector3d p = H * Eigen::Vector3d(t.x(), t.y(), 1.0);
        double v = 0;
        if (!(p.z() > 0) || !Sample(image, p.x() / p.z(), p.y() / p.z(), &v))
          return false;
        sum += v;
      }
      (*values)[i] = sum / samples;
    }
    return true;
  };
  Eigen::Matrix3d H;
  if (!TileHomography(dots, AprilTileDotScale(family.family), &H)) return Quad::kNoTag;
  // A first look at a few cells: every white one of the probe brighter
  // than every black one, or four blobs that are no tile's dots.
  {
    double darkest_white = std::numeric_limits<double>::infinity();
    double brightest_black = -darkest_white;
    for (const int i : family.probe) {
      const Eigen::Vector2d t = family.SamplePoint(i, 0);
      const Eigen::Vector3d p = H * Eigen::Vector3d(t.x(), t.y(), 1.0);
      double v = 0;
      if (!(p.z() > 0) || !Sample(image, p.x() / p.z(), p.y() / p.z(), &v))
        return Quad::kNoTag;
      if (Cell(family.white, i))
        darkest_white = std::min(darkest_white, v);
      else
        brightest_black = std::max(brightest_black, v);
    }
    if (!(darkest_white > brightest_black)) return Quad::kNoTag;
  }
  std::vector<double> values;
  if (!sample_grid(H, 5, &values)) return Quad::kNoTag;
  const int cells = family.n * family.n;
  double white = 0, black = 0;
  for (int i = 0; i < cells; ++i) {
    if (Cell(family.white, i)) white += values[i];
    if (Cell(family.black, i)) black += values[i];
  }
  white /= std::max(1, family.num_white);
  black /= std::max(1, family.num_black);
  const double contrast = white - black;
  if (!(contrast > options_.min_contrast_noise * noise) || !(contrast > 0))
    return Quad::kNoTag;
  const double threshold = 0.5 * (white + black);
  CellBits grid{0, 0};
  for (int i = 0; i < cells; ++i) {
    if (values[i] > threshold) SetCell(&grid, i);
  }
  const int border_errors = Count(Xor(And(grid, family.white), family.white)) +
                            Count(And(grid, family.black));
  if (border_errors > options_.max_border_errors) return Quad::kNoTag;
  int best = -1, best_hamming = options_.max_hamming + 1;
  for (size_t k = 0; k < family.codes.size(); ++k) {
    const int h = Count(And(Xor(grid, family.codes[k]), family.data));
    if (h < best_hamming) {
      best_hamming = h;
      best = static_cast<int>(k);
    }
  }
  if (best < 0) return Quad::kTagLike;
  double margin = 0.5;
  for (int i = 0; i < cells; ++i) {
    if (Cell(family.data, i))
      margin = std::min(margin, std::abs(values[i] - threshold) / contrast);
  }
  if (margin < options_.min_relative_margin) return Quad::kTagLike;
  // The grid matched tag `id` turned `turns` times: the dots, taken in that
  // many steps of the order, give the tag's own homography.
  const int id = best / 4;
  // Taking the dots one step on turns the sampled grid by a quarter, so the
  // tag's own order is `turns` steps one way or the other; checked on the
  // cells' centres.
  const int turns = best % 4;
  for (const int o : {(4 - turns) % 4, turns, (turns + 1) % 4, (turns + 3) % 4}) {
    std::array<Eigen::Vector2d, 4> turned;
    for (int k = 0; k < 4; ++k) turned[k] = dots[(k + o) % 4];
    Eigen::Matrix3d Ho;
    if (!TileHomography(turned, AprilTileDotScale(family.family), &Ho) ||
        !sample_grid(Ho, 1, &values)) {
      continue;
    }
    CellBits g{0, 0};
    for (int i = 0; i < cells; ++i) {
      if (values[i] > threshold) SetCell(&g, i);
    }
    if (Count(And(Xor(g, family.codes[4 * id]), family.data)) > options_.max_hamming)
      continue;
    reading->family = family.family;
    reading->id = id;
    reading->hamming = best_hamming;
    reading->decision_margin = margin;
    reading->H_image_tag = Ho;
    return Quad::kRead;
  }
  return Quad::kTagLike;
}

std::vector<AprilTagReading> AprilTileReader::Read(
    const Image& image, const std::vector<Blob>& blobs, const std::vector<char>& usable,
    double min_side_over_dot, double max_side_over_dot,
    std::vector<std::array<int, 4>>* unread) const {
  std::vector<AprilTagReading> readings;
  candidates_ = 0;
  if (image.empty() || families_.empty()) return readings;
  const int n = static_cast<int>(std::min(blobs.size(), usable.size()));
  const auto at = [&](int i) { return Eigen::Vector2d(blobs[i].u, blobs[i].v); };
  const auto size = [&](int i) {
    return std::max(1.0,
                    blobs[i].major_px > 0 ? blobs[i].major_px : blobs[i].diameter_px);
  };
  // Weak blobs: a dot too faint for naming (the detector rejected it as
  // ragged, too small or of too little contrast), a tile's corner when the
  // tag reads there; never where a search starts, and at most two of four.
  std::vector<char> weak(n, 0);
  if (options_.weak_dots) {
    for (int i = 0; i < n; ++i) {
      const RejectReason r = blobs[i].reject;
      // Of a few pixels and clear of the noise: not a speck of noise.
      weak[i] =
          !usable[i] &&
          (r == RejectReason::kLowFill || r == RejectReason::kTooSmall ||
           r == RejectReason::kLowContrast) &&
          blobs[i].area_px >= 2 &&
          blobs[i].peak - blobs[i].background >= 5 * std::max(blobs[i].noise, 0.5);
    }
  }
  // Usable and weak blobs sorted by u: neighbours and fourth corners in a
  // window.
  std::vector<int> by_u;
  for (int i = 0; i < n; ++i) {
    if ((usable[i] || weak[i]) && std::isfinite(blobs[i].u) &&
        std::isfinite(blobs[i].v))
      by_u.push_back(i);
  }
  std::sort(by_u.begin(), by_u.end(),
            [&](int a, int b) { return blobs[a].u < blobs[b].u; });
  std::vector<double> sorted_u(by_u.size());
  for (size_t k = 0; k < by_u.size(); ++k) sorted_u[k] = blobs[by_u[k]].u;
  const auto window = [&](double u, double r) {
    const size_t lo = static_cast<size_t>(
        std::lower_bound(sorted_u.begin(), sorted_u.end(), u - r) - sorted_u.begin());
    const size_t hi = static_cast<size_t>(
        std::upper_bound(sorted_u.begin(), sorted_u.end(), u + r) - sorted_u.begin());
    return std::make_pair(lo, hi);
  };
  std::set<std::array<int, 4>> tried;
  std::vector<int> near;
  // Four dots first; then, from blobs no reading took, three dots and
  // the fourth corner predicted.
  std::vector<char> used(blobs.size(), 0);
  for (int pass = 0; pass < (options_.read_three_dots ? 2 : 1); ++pass) {
    for (int i : by_u) {
      if (weak[i] || (pass == 1 && used[i])) continue;
      // A tile's neighbouring dots: one side of its square away, its side
      // between min and max_side_over_dot dot sizes (the major axis, which
      // a tilt does not shorten), the side itself shortened by a tilt to 60
      // degrees down to half, and small dots' images grown by the blur.
      const double si = size(i);
      const double lo = 0.3 * min_side_over_dot * si;
      const double hi = 1.15 * max_side_over_dot * si;
      near.clear();
      const auto [w0, w1] = window(blobs[i].u, hi);
      for (size_t k = w0; k < w1; ++k) {
        const int j = by_u[k];
        if (j == i) continue;
        const double d = (at(j) - at(i)).norm();
        const double sj = weak[j] ? si : size(j);
        if (d < lo || d > hi || sj > options_.max_size_ratio * si ||
            si > options_.max_size_ratio * sj) {
          continue;
        }
        near.push_back(j);
      }
      const int m = static_cast<int>(near.size());
      for (int a = 0; a < m; ++a) {
        for (int b = a + 1; b < m; ++b) {
          const int ja = near[a], jb = near[b];
          if (weak[ja] && weak[jb] && pass == 1) continue;  // one dot of four left
          const Eigen::Vector2d ea = at(ja) - at(i), eb = at(jb) - at(i);
          // Two sides of a parallelogram from blob i, between 30 and 150
          // degrees apart; the fourth corner opposite i.
          const double cos_ab = ea.dot(eb) / (ea.norm() * eb.norm());
          if (!(std::abs(cos_ab) < 0.866)) continue;
          const Eigen::Vector2d fourth = at(i) + ea + eb;
          const double diagonal = (ea + eb).norm();
          // Off the parallelogram by the perspective across the tile, about
          // the tile's angular size (its image over the focal length, here
          // the image's width) times its image, and by the centres' noise.
          const double tolerance = std::max(
              2.0, options_.max_corner_offset * diagonal +
                       options_.perspective_offset * diagonal * diagonal / image.width);
          int jc = -1;
          double best = tolerance;
          const auto [v0, v1] = window(fourth.x(), tolerance);
          for (size_t k = v0; k < v1; ++k) {
            const int j = by_u[k];
            if (j == i || j == ja || j == jb) continue;
            const double d = (at(j) - fourth).norm();
            if (d <= best) {
              best = d;
              jc = j;
            }
          }
          // No blob there: the fourth dot too faint, or merged with the
          // tag's film; the tag may still read with that corner predicted,
          // when the other three are about a tile's square (sides within a
          // factor 3, as a tilt to 70 degrees leaves them).
          const bool predicted = jc < 0;
          // Two dots of four at least must be usable: the seed's.
          if (!predicted && weak[ja] + weak[jb] + weak[jc] > 2) continue;
          if (predicted != (pass == 1)) continue;
          if (predicted) {
            // The longer side keeps 0.79 of a side under a tilt to 60
            // degrees about any axis; blur grows a dot's image by a third
            // at most: a dot4 tile's dots (closer) do not pass.
            const double ratio = ea.norm() / eb.norm();
            if (used[ja] || used[jb] || ratio < 1.0 / 3 || ratio > 3 ||
                std::max(ea.norm(), eb.norm()) < 0.6 * min_side_over_dot * si) {
              continue;
            }
          }
          std::array<int, 4> key = {i, ja, jb, jc};
          std::sort(key.begin(), key.end());
          if (!tried.insert(key).second) continue;
          // The four by decreasing angle about their centre: tag corners
          // k = 0..3 run that way in the image (y is down in both).
          const auto corner = [&](int j) { return j >= 0 ? at(j) : fourth; };
          const Eigen::Vector2d centre = 0.25 * (at(i) + at(ja) + at(jb) + corner(jc));
          std::array<std::pair<double, int>, 4> q;
          int k = 0;
          for (int j : {i, ja, jb, jc}) {
            const Eigen::Vector2d e = corner(j) - centre;
            q[k++] = {std::atan2(e.y(), e.x()), j};
          }
          std::sort(q.begin(), q.end(),
                    [](const auto& x, const auto& y) { return x.first > y.first; });
          std::array<Eigen::Vector2d, 4> dots;
          double noise = 0;
          for (int j = 0; j < 4; ++j) {
            dots[j] = corner(q[j].second);
            if (q[j].second >= 0) noise = std::max(noise, blobs[q[j].second].noise);
          }
          ++candidates_;
          bool tag_like = false;
          for (const auto& family : families_) {
            AprilTagReading r;
            const Quad quad = ReadQuad(image, *family, dots, std::max(noise, 0.5), &r);
            if (quad == Quad::kRead) {
              if (predicted) {
                // The dot whose predicted image is the corner without a blob.
                double nearest = std::numeric_limits<double>::infinity();
                for (int d = 0; d < 4; ++d) {
                  const double e = (r.DotImage(d) - fourth).norm();
                  if (e < nearest) {
                    nearest = e;
                    r.missing_dot = d;
                  }
                }
              }
              readings.push_back(r);
              for (int j = 0; j < 4; ++j) {
                if (q[j].second >= 0) used[q[j].second] = 1;
              }
              tag_like = false;
              break;
            }
            tag_like = tag_like || quad == Quad::kTagLike;
          }
          if (tag_like && !predicted && unread != nullptr) {
            std::array<int, 4> order;
            for (int j = 0; j < 4; ++j) order[j] = q[j].second;
            unread->push_back(order);
          }
        }
      }
    }
  }
  return readings;
}

std::vector<AprilTagReading> AprilTagDecoder::DecodeRegion(const Image& image, int x0,
                                                           int y0, int w, int h) {
  const int u0 = std::clamp(x0, 0, image.width), v0 = std::clamp(y0, 0, image.height);
  const int u1 = std::clamp(x0 + w, 0, image.width),
            v1 = std::clamp(y0 + h, 0, image.height);
  Image crop;
  if (u1 - u0 < 8 || v1 - v0 < 8) return {};
  crop.Allocate(u1 - u0, v1 - v0, 8);
  const auto value = [&](int u, int v) -> int {
    const size_t i = static_cast<size_t>(v) * image.width + u;
    return image.bits == 8 ? image.data8[i] : image.data16[i];
  };
  int lo = std::numeric_limits<int>::max(), hi = 0;
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) {
      lo = std::min(lo, value(u, v));
      hi = std::max(hi, value(u, v));
    }
  }
  const double scale = hi > lo ? 255.0 / (hi - lo) : 0.0;
  for (int v = v0; v < v1; ++v) {
    for (int u = u0; u < u1; ++u) {
      crop.data8[static_cast<size_t>(v - v0) * crop.width + (u - u0)] =
          static_cast<uint8_t>(std::lround((value(u, v) - lo) * scale));
    }
  }
  std::vector<AprilTagReading> readings = Decode(crop);
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = u0;
  shift(1, 2) = v0;
  for (AprilTagReading& r : readings) r.H_image_tag = shift * r.H_image_tag;
  return readings;
}

std::vector<uint8_t> AprilTagCells(CodeFamily family, int id, int* n, int* w_border) {
  apriltag_family_t* fam = SharedFamily(family);
  image_u8_t* im = apriltag_to_image(fam, id);
  *n = im->width;
  *w_border = fam->width_at_border;
  std::vector<uint8_t> cells(static_cast<size_t>(im->width) * im->height);
  for (int r = 0; r < im->height; ++r) {
    for (int c = 0; c < im->width; ++c)
      cells[r * im->width + c] = im->buf[r * im->stride + c];
  }
  // image_u8_destroy lives in libapriltag-utils; it frees these two blocks.
  std::free(im->buf);
  std::free(im);
  return cells;
}

}  // namespace retrotrack
