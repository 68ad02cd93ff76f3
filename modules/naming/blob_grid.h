// Internal to naming: blobs binned on a coarse grid of the image, for the
// gated searches of the pose stage (images hold hundreds of rejected blobs:
// hot pixels, noise specks).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace retrotrack {
namespace naming {

class BlobGrid {
 public:
  // Bins the blobs i with usable[i] by their centres uv[i].
  void Build(const std::vector<Eigen::Vector2d>& uv, const std::vector<char>& usable);

  // Calls f(blob) for every binned blob in the cells that the square of
  // half-width r about p touches.
  template <typename F>
  void ForEachNear(const Eigen::Vector2d& p, double r, F&& f) const {
    if (nx_ == 0) return;
    const int x0 = std::max(0, static_cast<int>(std::floor((p.x() - r) / kCell)));
    const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((p.x() + r) / kCell)));
    const int y0 = std::max(0, static_cast<int>(std::floor((p.y() - r) / kCell)));
    const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((p.y() + r) / kCell)));
    for (int cy = y0; cy <= y1; ++cy) {
      for (int cx = x0; cx <= x1; ++cx) {
        const int c = cy * nx_ + cx;
        for (int k = start_[c]; k < start_[c + 1]; ++k) f(items_[k]);
      }
    }
  }

 private:
  static constexpr double kCell = 32.0;
  int nx_ = 0, ny_ = 0;
  std::vector<int> start_, items_;
};

}  // namespace naming
}  // namespace retrotrack
