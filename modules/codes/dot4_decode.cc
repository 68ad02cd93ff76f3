#include "modules/codes/dot4_decode.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Dense>

#include "modules/codes/dot4.h"
#include "modules/core/check.h"

namespace retrotrack {

namespace {

// Dictionary descriptors as seen in an image: v points down, so the
// orientation is the opposite of the tile frame's (dot4.h).
const std::vector<Dot4Descriptor>& ImageDictionary() {
  static const std::vector<Dot4Descriptor> descriptors = [] {
    std::vector<Dot4Descriptor> d;
    for (const Dot4Code& code : Dot4Dictionary()) {
      Dot4Descriptor x = ComputeDot4Descriptor(code.dots_mm);
      x.orientation = -x.orientation;
      d.push_back(x);
    }
    return d;
  }();
  return descriptors;
}

double BlobSize(const Blob& b) { return b.major_px > 0 ? b.major_px : b.diameter_px; }

bool SizeAgrees(double measured, double predicted, double slack, double max_ratio) {
  const double r = (measured + slack) / (predicted + slack);
  return r <= max_ratio && r * max_ratio >= 1.0;
}

}  // namespace

void Dot4DecodeOptions::Check(const std::string& name) const {
  CHECK_OPTION(name, max_neighbours, max_neighbours >= 3);
  CHECK_OPTION(name, reach_diameters, reach_diameters > 0);
  CHECK_OPTION(name, max_size_ratio, max_size_ratio >= 1);
  // Below half the dictionary's code distance, so a reading is one code's.
  CHECK_OPTION(name, accept_distance,
               accept_distance > 0 && accept_distance < 0.5 * kDot4MinCodeDistance);
  CHECK_OPTION(name, max_dot_size_ratio, max_dot_size_ratio >= 1);
  CHECK_OPTION(name, dot_size_slack_px, dot_size_slack_px >= 0);
  CHECK_OPTION(name, max_fit_residual, max_fit_residual > 0);
}

void DecodeDot4Tiles(const std::vector<Eigen::Vector2d>& points,
                     const std::vector<Blob>& blobs, const std::vector<char>& usable,
                     const std::vector<double>& dot_diameter_mm,
                     const Dot4DecodeOptions& options,
                     std::vector<Dot4Reading>* readings) {
  const int n = static_cast<int>(points.size());
  const auto& dictionary = ImageDictionary();
  const size_t first_reading = readings->size();
  // Blobs sorted by u, so neighbours are found in a window.
  std::vector<int> by_u;
  for (int i = 0; i < n; ++i) {
    if (usable[i]) by_u.push_back(i);
  }
  std::sort(by_u.begin(), by_u.end(),
            [&](int a, int b) { return points[a].x() < points[b].x(); });
  std::vector<double> sorted_u(by_u.size());
  for (size_t k = 0; k < by_u.size(); ++k) sorted_u[k] = points[by_u[k]].x();

  std::vector<std::pair<double, int>> near;
  std::vector<uint64_t> seen;
  for (int i : by_u) {
    const double size_i = BlobSize(blobs[i]);
    const double reach = options.reach_diameters * std::max(size_i, 1.0);
    near.clear();
    const auto lo =
        std::lower_bound(sorted_u.begin(), sorted_u.end(), points[i].x() - reach);
    for (size_t k = lo - sorted_u.begin();
         k < by_u.size() && sorted_u[k] <= points[i].x() + reach; ++k) {
      const int j = by_u[k];
      if (j == i) continue;
      const double d2 = (points[j] - points[i]).squaredNorm();
      if (d2 > reach * reach) continue;
      const double size_j = BlobSize(blobs[j]);
      if (size_j > options.max_size_ratio * size_i ||
          size_i > options.max_size_ratio * size_j) {
        continue;
      }
      near.emplace_back(d2, j);
    }
    if (near.size() < 3) continue;
    if (static_cast<int>(near.size()) > options.max_neighbours) {
      std::partial_sort(near.begin(), near.begin() + options.max_neighbours,
                        near.end());
      near.resize(options.max_neighbours);
    }
    const int m = static_cast<int>(near.size());
    const double reach2 = reach * reach;
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b) {
        const int ja = near[a].second, jb = near[b].second;
        if ((points[ja] - points[jb]).squaredNorm() > reach2) continue;
        for (int c = b + 1; c < m; ++c) {
          const int jc = near[c].second;
          if ((points[ja] - points[jc]).squaredNorm() > reach2 ||
              (points[jb] - points[jc]).squaredNorm() > reach2) {
            continue;
          }
          const std::array<int, 4> quad = {i, ja, jb, jc};
          const std::array<Eigen::Vector2d, 4> p = {points[i], points[ja], points[jb],
                                                    points[jc]};
          const Dot4Descriptor d = ComputeDot4Descriptor(p);
          if (!d.valid) continue;
          int best = -1;
          double best_distance = options.accept_distance;
          for (size_t code = 0; code < dictionary.size(); ++code) {
            const double dist = Dot4Distance(d, dictionary[code]);
            if (dist <= best_distance) {
              best_distance = dist;
              best = static_cast<int>(code);
            }
          }
          if (best < 0 || best >= static_cast<int>(dot_diameter_mm.size()) ||
              !(dot_diameter_mm[best] > 0)) {
            continue;
          }
          std::array<int, 4> sorted = quad;
          std::sort(sorted.begin(), sorted.end());
          const uint64_t key = (static_cast<uint64_t>(sorted[0]) << 48) ^
                               (static_cast<uint64_t>(sorted[1]) << 32) ^
                               (static_cast<uint64_t>(sorted[2]) << 16) ^
                               static_cast<uint64_t>(sorted[3]);
          if (std::find(seen.begin(), seen.end(), key) != seen.end()) continue;
          seen.push_back(key);
          // Affine fit tile mm -> image, least squares over the 4 dots.
          Dot4Reading r;
          r.code_id = best;
          r.distance = best_distance;
          Eigen::Matrix<double, 4, 3> M;
          Eigen::Matrix<double, 4, 2> P;
          const Dot4Code& code = Dot4Dictionary()[best];
          for (int k = 0; k < 4; ++k) {
            r.blobs[k] = quad[d.order[k]];
            M.row(k) << code.dots_mm[k].x(), code.dots_mm[k].y(), 1.0;
            P.row(k) = points[r.blobs[k]].transpose();
          }
          const Eigen::Matrix<double, 3, 2> X =
              (M.transpose() * M).ldlt().solve(M.transpose() * P);
          r.affine_image_tile = X.transpose();
          const Eigen::Matrix2d A = r.affine_image_tile.leftCols<2>();
          const double scale = std::sqrt(std::abs(A.determinant()));
          const double residual = (M * X - P).rowwise().norm().maxCoeff();
          if (residual > options.max_fit_residual * scale * 2 * kDot4HalfSpanMm)
            continue;
          const Eigen::JacobiSVD<Eigen::Matrix2d> svd(A);
          const double dot = dot_diameter_mm[best];
          const double pred_major = dot * svd.singularValues()(0);
          const double pred_diameter = dot * scale;
          bool sizes_agree = true;
          for (int k = 0; k < 4 && sizes_agree; ++k) {
            const Blob& blob = blobs[r.blobs[k]];
            if (blob.major_px > 0) {
              sizes_agree =
                  SizeAgrees(blob.major_px, pred_major, options.dot_size_slack_px,
                             options.max_dot_size_ratio);
            }
            if (sizes_agree && blob.diameter_px > 0) {
              sizes_agree =
                  SizeAgrees(blob.diameter_px, pred_diameter, options.dot_size_slack_px,
                             options.max_dot_size_ratio);
            }
          }
          if (sizes_agree) readings->push_back(r);
        }
      }
    }
  }
  std::sort(readings->begin() + first_reading, readings->end(),
            [](const Dot4Reading& a, const Dot4Reading& b) {
              return a.distance < b.distance;
            });
}

}  // namespace retrotrack
