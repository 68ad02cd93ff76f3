// What a camera's observations say about the model fitted to them (issue 13):
// how much of the image they cover, and whether their residuals are noise or
// carry a pattern over the image that the lens model leaves (a sign that the
// lens needs more distortion terms).
//
// Both use a grid of cells over the image (10 x 8 by default). The residual
// test compares each cell's weighted mean residual with what noise alone
// gives: S = sum over cells of W_c |m_c|^2 / s^2, with W_c the cell's summed
// weights (1 / sigma_px^2), m_c its weighted mean residual and s^2 the
// weighted scatter within cells (pooled); without structure S follows a
// chi-square with 2 x cells degrees of freedom. The fit itself absorbs a
// little of any pattern, so the test errs on the side of "no structure".
//
// Usage:
//   const ImageCoverage coverage = MeasureCoverage(problem, camera);
//   const ResidualStructure s = MeasureResidualStructure(problem, camera);
//   if (s.p_value < 1e-4) ...  // a pattern of about s.systematic_px
#pragma once

#include "modules/bundle/adjust.h"

namespace retrotrack {

struct ImageGrid {
  int columns = 10, rows = 8;
  int Cell(const Camera& camera, const Eigen::Vector2d& uv) const;  // -1 outside
};

struct ImageCoverage {
  int cells = 0, covered = 0;  // covered: cells with an observation in use
  double fraction = 0;
};

struct ResidualStructure {
  int cells = 0;         // cells with at least min_per_cell observations
  int observations = 0;  // in those cells
  double statistic = 0;  // S
  int dof = 0;           // 2 x cells
  double p_value = 1;    // P(chi2(dof) >= S)
  // The pattern's size: RMS over the cells of |m_c|, less what noise gives
  // (px, 0 when noise explains it).
  double systematic_px = 0;
  // s: the normalised residuals' scatter per axis (1 when sigma_px is right).
  double noise_scale = 0;
};

ImageCoverage MeasureCoverage(const NetworkProblem& problem, int camera,
                              const ImageGrid& grid = ImageGrid());

ResidualStructure MeasureResidualStructure(const NetworkProblem& problem, int camera,
                                           const ImageGrid& grid = ImageGrid(),
                                           int min_per_cell = 6);
// The same from the problem's residuals (Residuals below), computed once for
// all cameras.
ResidualStructure MeasureResidualStructure(
    const NetworkProblem& problem, int camera,
    const std::vector<Eigen::Vector2d>& residuals, const ImageGrid& grid = ImageGrid(),
    int min_per_cell = 6);

// Per observation, the reprojection residual in px (uv - observed); zero for
// an observation behind its camera.
std::vector<Eigen::Vector2d> Residuals(const NetworkProblem& problem);

}  // namespace retrotrack
