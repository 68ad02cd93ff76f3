// Reading dot4 tiles from blob centres alone.
//
// Grouping: every usable blob is paired with its nearest neighbours of a
// similar size within a tile's reach (the span of a tile's dots, 42.4 mm,
// against the 6 mm dot diameter: about 7 blob diameters, measured along the
// blob's major axis so that oblique tiles keep their reach). Each set of
// four is read through the affine-invariant descriptor of dot4.h and kept
// when it is within `accept_distance` of a dictionary code (the codes are at
// least kDot4MinCodeDistance apart, so the reading also has that margin minus
// the tolerance to every other code) and when the affine map that carries the
// code's dots onto the blobs predicts dot images of the size measured.
// Readings are candidates: sets may share blobs, and a reading can still be
// a chance arrangement of dots from two tiles; the object stage
// (modules/naming/identify.h) decides with the pose.
#pragma once

#include <array>
#include <vector>

#include <string>

#include <Eigen/Core>

#include "modules/detect/blob.h"

namespace retrotrack {

struct Dot4DecodeOptions {
  int max_neighbours = 7;
  double reach_diameters = 8.5;    // neighbour radius in blob major axes
  double max_size_ratio = 1.8;     // of blob sizes in one tile
  double accept_distance = 0.016;  // max-norm descriptor distance to the code
  // Measured dot image vs the one the affine fit predicts: the ratio of
  // (size + slack) must lie in [1 / max, max].
  double max_dot_size_ratio = 1.8;
  double dot_size_slack_px = 1.5;
  double max_fit_residual = 0.06;  // of the tile's image size

  // OptionError naming the field (name: the struct's name in the message).
  void Check(const std::string& name = "Dot4DecodeOptions") const;
};

struct Dot4Reading {
  int code_id = 0;
  std::array<int, 4> blobs{};  // blob indices in the code's canonical order
  double distance = 0;         // descriptor distance to the code
  Eigen::Matrix<double, 2, 3> affine_image_tile;  // tile mm -> points
};

// points[i]: blob i's centre in a frame where a tile's image is affine
// (pixels, better undistorted pixels). usable[i]: blob i may be a dot.
// dot_diameter_mm[code] > 0 selects the codes looked for (others are
// ignored) and gives their dot diameter. Appends to *readings.
void DecodeDot4Tiles(const std::vector<Eigen::Vector2d>& points,
                     const std::vector<Blob>& blobs, const std::vector<char>& usable,
                     const std::vector<double>& dot_diameter_mm,
                     const Dot4DecodeOptions& options,
                     std::vector<Dot4Reading>* readings);

}  // namespace retrotrack
