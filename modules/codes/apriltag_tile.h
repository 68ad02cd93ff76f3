// AprilTag tiles: a tag36h11 or tagStandard41h12 AprilTag printed on
// retro-reflective film, with four retro-reflective dots around it that are
// the tile's targets. libapriltag finds and decodes the tag; its homography
// (tag coordinates -> pixels) predicts the dots, which the blob detector has
// measured, so the dots carry the metrology and the tag only the name.
//
// Tag coordinates are libapriltag's: the detection corners (the outer edge of
// the black border for tag36h11, the inner black/white border for
// tagStandard41h12) are at (+-1, +-1), corner k at kAprilCorner[k] =
// (-1, 1), (1, 1), (1, -1), (-1, -1). Dot k sits at s * kAprilCorner[k] with
// s = AprilTileDotScale(family) (1.6 for tag36h11, whose white border ends
// at 1.25; 2.2 for tagStandard41h12, whose outer data ring ends at 1.8). A
// tile's targets are listed in that order. The printed size is free: with
// border length L mm the dots form a square of side s * L.
//
// Printed orientation: row r, column c of the family's tag image
// (apriltag_to_image) has tag coordinates x = -b + (2b / n) (c + 0.5),
// y = -b + (2b / n) (r + 0.5) with n the image's width in cells and
// b = n / w_border; see AprilTagCellToTag.
#pragma once

#include <array>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "modules/codes/codebook.h"
#include "modules/detect/blob.h"
#include "modules/image/image.h"

namespace retrotrack {

double AprilTileDotScale(CodeFamily family);
// Where the tag's film ends as documented, in tag coordinates (1.25 for
// tag36h11, 1.8 for tagStandard41h12), and whether the film's corners are
// plain white there (tag36h11: its white border; tagStandard41h12's
// corners hold data cells).
double AprilTileFilmScale(CodeFamily family);
bool AprilTileFilmCornersWhite(CodeFamily family);
// Dot k (0..3) in tag coordinates.
Eigen::Vector2d AprilTileDotTag(CodeFamily family, int k);

struct AprilTagReading {
  CodeFamily family = CodeFamily::kApriltag36h11;
  int id = 0;
  int hamming = 0;
  double decision_margin = 0;
  Eigen::Matrix3d H_image_tag = Eigen::Matrix3d::Identity();  // tag coords -> pixels
  // AprilTileReader: the dot (0..3) read from no blob, its image the
  // parallelogram's fourth corner (too faint, or merged with the film); -1
  // when all four were blobs.
  int missing_dot = -1;
  Eigen::Vector2d DotImage(int k) const;  // predicted dot k
};

struct AprilTagOptions {
  float quad_decimate = 2.0f;
  int threads = 1;
  int max_hamming = 1;  // accept at most this many corrected bits
  double min_decision_margin = 30.0;
};

// The blobs of a reading's four dots (dot k's blob in (*blobs)[k]), from the
// blob centres (pixels, aligned with `usable`). Dot k takes the nearest
// usable blob to its prediction (DotImage) within a gate that grows with the
// tile's image (6% of the mean side of the dots' square, at least 3 px: the
// dots lie outside the corners the homography was fitted to, and lens
// distortion bends it), provided no other usable blob is within a gate of
// that distance: a dot with a rival, or none, leaves the reading without a
// seed. Blobs on the tag itself (its film reflects: white cells and
// parts of the border can be blobs) do not compete: blobs whose tag
// coordinates lie inside the dots' square shrunk by 0.3 (tag36h11's white
// border ends 0.35 inside it, tagStandard41h12's outer data ring 0.4).
// A dot with no usable blob within its gate (too faint for naming: the tag
// was read at a weak blob or the predicted corner) gets -1. Returns true
// when two dots or more have their blobs, all distinct, and no dot has a
// rival; *blobs is undefined otherwise.
bool MatchAprilTileDots(const AprilTagReading& reading,
                        const std::vector<Eigen::Vector2d>& blob_uv,
                        const std::vector<char>& usable, std::array<int, 4>* blobs);

// Owns a libapriltag detector with the families wanted; not thread safe (one
// per thread).
class AprilTagDecoder {
 public:
  AprilTagDecoder(bool tag36h11, bool tag41h12, const AprilTagOptions& options);
  ~AprilTagDecoder();
  AprilTagDecoder(const AprilTagDecoder&) = delete;
  AprilTagDecoder& operator=(const AprilTagDecoder&) = delete;

  // Tags in the image (8-bit used directly, 16-bit scaled to 8).
  std::vector<AprilTagReading> Decode(const Image& image);
  // Tags in the region [x0, x0 + w) x [y0, y0 + h) of the image (clipped to
  // it), its values stretched to 0..255 between the region's least and
  // greatest, so that dim film reads as well as bright; homographies in the
  // image's pixels.
  std::vector<AprilTagReading> DecodeRegion(const Image& image, int x0, int y0, int w,
                                            int h);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reading tags where the blobs say a tile can be, at full resolution
// (issue 17), instead of libapriltag's search of the whole image (about 150
// times the detection's time, and blind to tags of a few pixels per cell
// after its decimation). A candidate is four usable blobs of similar size
// that form a parallelogram (a tile's dots, under a perspective mild over a
// tile), its sides between the code book's ratios of dot square side to dot
// diameter times the blobs' size. The homography of the dots (tag
// coordinates s * corner k -> their centres) places the tag's cells in the
// image; each cell is sampled (five points inside it, bilinear) and
// thresholded halfway between the cells every tag of the family has white
// and those it has black, and the grid is looked up in the family's table in
// its four rotations. A reading needs its data cells within max_hamming of
// a tag, at most max_border_errors of the fixed cells wrong, a contrast of
// min_contrast_noise times the blobs' noise and a decision margin (the
// least distance of a data cell from the threshold over the white-black
// contrast, 0.5 at best) of min_relative_margin: relative, so that dim film
// far away reads as well as bright film close by.
struct AprilTileReadOptions {
  int max_hamming = 1;
  int max_border_errors = 2;
  double min_relative_margin = 0.12;
  double min_contrast_noise = 5.0;
  double max_size_ratio = 1.8;  // of the four blobs' sizes
  // The fourth dot within max_corner_offset diagonals of the parallelogram
  // of the other three, plus perspective_offset times the diagonal's image
  // over the image's width (the perspective across a tile).
  double max_corner_offset = 0.04;
  double perspective_offset = 1.0;
  // Read a tag from three dots and the fourth corner their parallelogram
  // predicts, when no blob is there (AprilTagReading::missing_dot).
  bool read_three_dots = true;
  // Let blobs the detector rejected as ragged, too small or of too little
  // contrast (a dot too faint for naming; of 2 px or more, 5 noise sigmas
  // above its background) be a tile's corners, two of four at most: the tag
  // read there seeds the pose, which then measures them. Off: on the
  // independent plate renders with underexposed film it names 82.6% of the
  // plate's targets against 84.3% (at 9b484b6; 79.4 against 76.1% before
  // the film crops), for 35% more of the reader's time (11.5% of detection
  // against 8.5%), and gains nothing on well-exposed ones.
  bool weak_dots = false;

  void Check() const;
};

// The least and the greatest, over the code book's AprilTag tiles, of the
// mean side of a tile's dot square over its dots' diameter (what
// AprilTileReader::Read takes); {inf, 0} without such tiles.
std::pair<double, double> AprilTileSideOverDot(const CodeBook& book,
                                               const std::vector<ObjectModel>& objects);

class AprilTileReader {
 public:
  AprilTileReader(bool tag36h11, bool tag41h12, const AprilTileReadOptions& options);
  ~AprilTileReader();
  AprilTileReader(const AprilTileReader&) = delete;
  AprilTileReader& operator=(const AprilTileReader&) = delete;

  // usable: the blobs naming may use as dots (aligned with blobs). The side
  // of a tile's dot square over its dots' diameter lies in [min, max]
  // (the code book's tiles). The readings' homographies map the tile's
  // dots onto the blobs they were read from.
  // unread (may be null): the four blobs of each candidate that looks like
  // a tag (its fixed cells right, its contrast enough) but gave no code,
  // in the order of tag corners k = 0..3 up to a rotation: a tile whose tag
  // is too small or too oblique to read, for naming to try as any tile.
  std::vector<AprilTagReading> Read(
      const Image& image, const std::vector<Blob>& blobs,
      const std::vector<char>& usable, double min_side_over_dot,
      double max_side_over_dot,
      std::vector<std::array<int, 4>>* unread = nullptr) const;
  // How many four-dot candidates the last Read sampled.
  int candidates() const { return candidates_; }

 private:
  struct Family;
  // kNoTag: not a tag's image; kTagLike: its fixed cells and contrast are a
  // tag's but no code reads; kRead: *reading set.
  enum class Quad { kNoTag, kTagLike, kRead };
  Quad ReadQuad(const Image& image, const Family& family,
                const std::array<Eigen::Vector2d, 4>& dots, double noise,
                AprilTagReading* reading) const;

  std::vector<std::unique_ptr<Family>> families_;
  AprilTileReadOptions options_;
  mutable int candidates_ = 0;
};

// Image of tag `id` of a family as cells (0 black, 255 white), row-major,
// n x n; n returned. w_border: the width in cells at the detection corners.
std::vector<uint8_t> AprilTagCells(CodeFamily family, int id, int* n, int* w_border);

}  // namespace retrotrack
