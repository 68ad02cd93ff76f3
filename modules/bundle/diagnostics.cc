#include "modules/bundle/diagnostics.h"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/chi_squared.hpp>

#include "modules/core/check.h"

namespace retrotrack {

int ImageGrid::Cell(const Camera& camera, const Eigen::Vector2d& uv) const {
  if (camera.width <= 0 || camera.height <= 0) return -1;
  const int col = static_cast<int>(std::floor((uv.x() + 0.5) * columns / camera.width));
  const int row = static_cast<int>(std::floor((uv.y() + 0.5) * rows / camera.height));
  if (col < 0 || col >= columns || row < 0 || row >= rows) return -1;
  return row * columns + col;
}

std::vector<Eigen::Vector2d> Residuals(const NetworkProblem& problem) {
  std::vector<Eigen::Vector2d> r(problem.observations.size(), Eigen::Vector2d::Zero());
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const NetworkProblem::Observation& o = problem.observations[i];
    const NetworkProblem::CameraState& c = problem.cameras[o.camera];
    Eigen::Vector2d uv;
    if (c.camera.Project(
            c.T_camera_world * (problem.frames[o.frame].T_world_object * o.xyz_object),
            &uv)) {
      r[i] = uv - o.uv_px;
    }
  }
  return r;
}

ImageCoverage MeasureCoverage(const NetworkProblem& problem, int camera,
                              const ImageGrid& grid) {
  THROW_CHECK(camera >= 0 && camera < static_cast<int>(problem.cameras.size()));
  const Camera& cam = problem.cameras[camera].camera;
  std::vector<char> seen(grid.columns * grid.rows, 0);
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.camera != camera || o.rejected) continue;
    const int cell = grid.Cell(cam, o.uv_px);
    if (cell >= 0) seen[cell] = 1;
  }
  ImageCoverage coverage;
  coverage.cells = grid.columns * grid.rows;
  coverage.covered = static_cast<int>(std::count(seen.begin(), seen.end(), 1));
  coverage.fraction = static_cast<double>(coverage.covered) / coverage.cells;
  return coverage;
}

ResidualStructure MeasureResidualStructure(const NetworkProblem& problem, int camera,
                                           const ImageGrid& grid, int min_per_cell) {
  return MeasureResidualStructure(problem, camera, Residuals(problem), grid,
                                  min_per_cell);
}

ResidualStructure MeasureResidualStructure(const NetworkProblem& problem, int camera,
                                           const std::vector<Eigen::Vector2d>& r,
                                           const ImageGrid& grid, int min_per_cell) {
  THROW_CHECK(camera >= 0 && camera < static_cast<int>(problem.cameras.size()));
  THROW_CHECK_EQ(r.size(), problem.observations.size());
  const Camera& cam = problem.cameras[camera].camera;
  struct Cell {
    int n = 0;
    double w = 0;
    Eigen::Vector2d wr = Eigen::Vector2d::Zero();
    double wrr = 0;
  };
  std::vector<Cell> cells(grid.columns * grid.rows);
  for (size_t i = 0; i < problem.observations.size(); ++i) {
    const NetworkProblem::Observation& o = problem.observations[i];
    if (o.camera != camera || o.rejected) continue;
    const int c = grid.Cell(cam, o.uv_px);
    if (c < 0) continue;
    const double w = 1.0 / (o.sigma_px * o.sigma_px);
    cells[c].n += 1;
    cells[c].w += w;
    cells[c].wr += w * r[i];
    cells[c].wrr += w * r[i].squaredNorm();
  }
  ResidualStructure s;
  double within = 0, between = 0, mean_sq = 0, noise_sq = 0;
  for (const Cell& c : cells) {
    if (c.n < min_per_cell) continue;
    const Eigen::Vector2d m = c.wr / c.w;
    within += c.wrr - c.w * m.squaredNorm();
    between += c.w * m.squaredNorm();
    ++s.cells;
    s.observations += c.n;
  }
  if (s.cells == 0 || s.observations <= s.cells) return s;
  const double s2 = within / (2.0 * (s.observations - s.cells));  // per axis
  if (!(s2 > 0)) return s;
  s.noise_scale = std::sqrt(s2);
  s.statistic = between / s2;
  s.dof = 2 * s.cells;
  s.p_value = boost::math::cdf(
      boost::math::complement(boost::math::chi_squared(s.dof), s.statistic));
  for (const Cell& c : cells) {
    if (c.n < min_per_cell) continue;
    mean_sq += (c.wr / c.w).squaredNorm();
    noise_sq += 2.0 * s2 / c.w;
  }
  s.systematic_px = std::sqrt(std::max(0.0, (mean_sq - noise_sq) / s.cells));
  return s;
}

}  // namespace retrotrack
