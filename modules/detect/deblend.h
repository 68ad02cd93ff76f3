// Measuring targets whose images merge into one blob.
//
// At grazing views the dots of a tile come so close in the image that their
// blurred images join above the threshold: the detector then sees one blob
// (accepted with a centre between the dots, or rejected as merged or
// ragged), and neither target has a centre of its own. Once the object's
// pose is known (target naming), the shape of every image in such a blob is
// predicted: an ellipse with the projected disc's axes. DeblendImages fits
// the pixels around them with the sum of those ellipses, each a uniform disc
// blurred by a Gaussian edge (PSF and pixel together), over a constant
// background:
//   mu(x) = B + sum_k A_k Phi((s_k(x) - sigma_e^2 kappa_k(x) / 2) / sigma_e),
//   s_k = (1 - rho_k^2) / |grad rho_k^2|,  rho_k^2 the quadratic form of
//   ellipse k (semi-axes scaled by a common factor c) about its centre,
// so s_k is the signed distance to the rim of image k to first order.
// kappa_k is the rim's curvature where the pixel's direction meets it:
// blurring moves a curved edge's half-light contour inwards by
// sigma^2 kappa / 2. Without that term images were fitted 3-5% small (discs
// of 5 to 12 px) and up to 25% small (5 x 2.5 px images of the tile tests),
// which failed the fits that must keep the predicted size; with it, within
// 2% (6% for images under two blurs across). Amplitudes come out 3-10% low
// (14-23% for the thin ones: the first-order distance puts the middle of a
// small image deeper inside than it is, and the middle of one under two
// blurs across gets the blur of both rims). The exact distance
// (1 - rho) / |grad rho| with the same term measured sizes and amplitudes
// better on synthetic discs but merged pairs of the simulator's grazing
// views worse (0.159 against 0.140 px RMS, bench codes), and capping the
// term at the thin images' tips named three targets wrongly there.
//
// The unknowns are every centre and amplitude, B, sigma_e and c, by
// Levenberg-Marquardt with the analytic Jacobian; saturated pixels are left
// out; amplitudes are kept non-negative. The centres' standard deviations
// come from the covariance scaled by the residual variance (at least the
// noise's). This is the crowded-field photometry of astronomy (PSF fitting
// of blended stars, DAOPHOT) with the shapes fixed by geometry.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "modules/image/image.h"

namespace retrotrack {

// One image in a blend: its predicted centre and the ellipse of the disc
// (full axes, px, before blur), the minor axis along minor_dir.
//
// Or a corner of bright film (kind kCorner, always context): the region
// between two straight edges leaving its apex uv along edge_dir[0] and
// edge_dir[1] (unit vectors, the region between them, less than a half
// plane), blurred like the discs. Its model is the product of the two
// edges' profiles, Phi(d_0 / sigma_e) Phi(d_1 / sigma_e) with d_i the
// signed distance to edge i (inside > 0): exact for a right angle, and for
// the corners of a film seen at a tilt within the blur's width. Its apex
// and amplitude are fitted; it has no size. The film of an AprilTag tile
// beside one of its dots is such a corner.
struct BlendImage {
  enum class Kind { kDisc, kCorner };
  Kind kind = Kind::kDisc;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  double major_px = 0;
  double minor_px = 0;
  Eigen::Vector2d minor_dir = Eigen::Vector2d(0, 1);  // unit
  Eigen::Vector2d edge_dir[2] = {Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1)};
  // Where a corner's apex is not known that well (a film cut wider than
  // documented): it is sought on the segment uv -> uv + search (steps of
  // half a pixel, the best linear fit of the amplitudes kept) before the
  // nonlinear fit, whose prior then holds it about the place found.
  Eigen::Vector2d search = Eigen::Vector2d::Zero();
  // Another source's light reaching into the window (a neighbouring blob):
  // fitted like the others, but it does not widen the window, so a long
  // streak or a large glint nearby does not make the fit huge.
  bool context = false;
};

struct DeblendOptions {
  double margin_px = 1.0;  // window around the ellipses (plus 3 blur sigmas)
  double initial_blur_px = 0.8;
  int max_iterations = 15;
  int max_pixels = 6000;  // larger windows are not fitted
  // A weak Gaussian prior on every centre about its starting place (1-sigma,
  // px): an image that receives no light (a predicted target that is not
  // there, a context blob cut by the window) then keeps its place with a
  // sigma near this, instead of making the whole fit singular.
  double centre_prior_px = 3.0;
};

struct DeblendResult {
  bool ok = false;
  std::vector<Eigen::Vector2d> uv;  // fitted centres, aligned with the images
  std::vector<double> sigma_px;     // 1-sigma of each centre (larger axis)
  std::vector<double> amplitude;    // A_k, DN over the background
  std::vector<double> peak;         // highest pixel of image k's model, over B
  double background = 0;            // B
  double blur_px = 0;               // sigma_e
  double scale = 1;                 // c
  double rms = 0;                   // residual RMS, DN
  double noise = 0;                 // noise the residuals are judged against
  int pixels = 0;
  int iterations = 0;
};

// Fits the images to the pixels of their window. `noise` is the image's
// noise 1-sigma near them (DN), used to judge the residuals; `background`
// the starting value of B.
DeblendResult DeblendImages(const Image& image, const std::vector<BlendImage>& images,
                            double background, double noise,
                            const DeblendOptions& options = DeblendOptions());

}  // namespace retrotrack
