// The dot4 code family: four retro-reflective dots on a flat tile.
//
// Geometry. A tile is a 40 mm square plate; its frame has the origin at the
// plate centre, x and y in the plate and z = x × y out of the reflective side.
// Dot centres lie on a 3 mm grid inside [-15, 15]² mm, at least 12 mm apart
// (6 mm dots keep a 6 mm gap). Every code of the dictionary is one such set
// of four centres.
//
// Invariant. For four coplanar points p0..p3 let A_i be the area of the
// triangle that omits p_i. Under any affine map all A_i scale by the same
// factor, so a_i = A_i / (A_0 + A_1 + A_2 + A_3) is affine invariant; under
// perspective it changes only by the depth variation across the tile (below
// 2% for a 40 mm tile at 1 m and 70° obliquity), and lens distortion is
// locally affine over a tile's image. The descriptor of a tile is the sorted
// vector of a_i, which does not depend on how the dots are labelled (so it is
// the same for every rotation of the tile), plus the orientation sign of the
// triangle of the three dots with the smallest a_i, which perspective never
// flips for a tile seen from its reflective side (and which tells a code from
// its mirror image).
//
// Labels. The dots of a code are stored in canonical order: dot k is the one
// whose omission leaves the k-th smallest triangle. Object files list a
// tile's targets in that order, so a decoded tile names its dots directly.
//
// Dictionary. 24 codes (ids 0..23), chosen by max-min greedy search over all
// admissible dot sets: any two codes of the same orientation differ by at
// least kDot4MinCodeDistance in some a_i (max norm), the a_i of a code are at
// least kDot4MinLabelGap apart (so labelling is unambiguous), and every a_i is
// at least kDot4MinArea (no three dots near a line).
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace retrotrack {

constexpr double kDot4TileSizeMm = 40.0;
constexpr double kDot4GridStepMm = 3.0;
constexpr double kDot4HalfSpanMm = 15.0;
constexpr double kDot4MinDotSpacingMm = 12.0;
constexpr double kDot4DotDiameterMm = 6.0;
constexpr double kDot4MinCodeDistance = 0.035;
constexpr double kDot4MinLabelGap = 0.03;
constexpr double kDot4MinArea = 0.06;

struct Dot4Code {
  int id = 0;
  // Dot centres in the tile frame (mm), in canonical order.
  std::array<Eigen::Vector2d, 4> dots_mm;
};

struct Dot4Descriptor {
  std::array<double, 4> sorted_area{};  // a_i ascending
  std::array<int, 4> order{};           // order[k]: input index of canonical dot k
  int orientation = 0;                  // +1 counter-clockwise, -1 clockwise
  bool valid = false;                   // false for degenerate (collinear) sets
};

// The 24 codes, ids 0..23.
const std::vector<Dot4Code>& Dot4Dictionary();

// Descriptor of four points in any 2D frame. The orientation is that of the
// frame the points are given in: a tile seen in an image (v pointing down)
// has the opposite sign of the same tile in its own frame (y up).
Dot4Descriptor ComputeDot4Descriptor(const std::array<Eigen::Vector2d, 4>& points);

// Max-norm distance between the sorted areas; infinity when the
// orientations differ or either descriptor is invalid.
double Dot4Distance(const Dot4Descriptor& a, const Dot4Descriptor& b);

}  // namespace retrotrack
