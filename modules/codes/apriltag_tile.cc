#include "modules/codes/apriltag_tile.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include <Eigen/LU>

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
apriltag_family_t* Family(CodeFamily family) {
  static apriltag_family_t* tag36h11 = tag36h11_create();
  static apriltag_family_t* tag41h12 = tagStandard41h12_create();
  return family == CodeFamily::kApriltag41h12 ? tag41h12 : tag36h11;
}

}  // namespace

double AprilTileDotScale(CodeFamily family) {
  return family == CodeFamily::kApriltag41h12 ? 2.2 : 1.6;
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
    if (best < 0 || d1 > gate || d2 <= d1 + gate) return false;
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

std::vector<uint8_t> AprilTagCells(CodeFamily family, int id, int* n, int* w_border) {
  apriltag_family_t* fam = Family(family);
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
